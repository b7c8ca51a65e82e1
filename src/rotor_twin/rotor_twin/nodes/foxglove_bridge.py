"""Foxglove bridge node: the twin's topics, live, on a Foxglove WebSocket server.

Serves, on the foxglove-sdk WebSocket server (protocol ``foxglove.sdk.v1``; loopback by
default, ``host``/``port`` parameters; ``port`` 0 picks a free one), every twin topic as
it is on the wire — CDR with the ``ros2msg`` schema text rosbag2 would store
(:mod:`rotor_twin.io.msgdef`), so Foxglove decodes ``probes``, ``prediction``,
``fault_reports``, ``speed_command`` and ``/diagnostics`` without ROS — plus JSON views
computed from the probe stream (:mod:`rotor_twin.signals.live_view`), under ``view/``
in the twin's namespace:

- ``view/traces``: the last ``trace_s`` seconds of every probe (µm);
- ``view/orbits``: the orbit of each measurement plane over ``n_revs`` revolutions (µm);
- ``view/vectors``: 1× and 2× (amplitude µm, phase deg) of every probe, measured and
  predicted (the current steady-state prediction): prediction vs measurement;
- ``view/fault_state``: the faults raised now, with plane, confidence and onset.

``config/foxglove_layout.json`` lays these out as a dashboard. The bridge takes the probes
best effort: it never holds the integrator back (fast mode does not pace with it). Its
own status ("foxglove_bridge: server": port, clients' traffic, its CPU time) goes to
``/diagnostics``.
"""

from __future__ import annotations

import time

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.serialization import deserialize_message

from rotor_twin.io.msgdef import full_text
from rotor_twin.nodes import common
from rotor_twin.nodes.comparator import measurement_planes
from rotor_twin.nodes.messages import plane_frame
from rotor_twin.records import FaultFlag
from rotor_twin.signals.live_view import LiveView, Plane, predicted_vectors
from rotor_twin_msgs.msg import FaultReport, ProbeBlock, SpeedCommand, SteadyStatePrediction

P = common.Param
PARAMETERS = {
    "rotor_file": P("two_span.yaml", "rotor YAML file (for the measurement planes)",
                    why="the planes are set up at start-up"),
    "host": P("127.0.0.1", "address the WebSocket server binds to (loopback by default; "
              "0.0.0.0 opens it to the network)", why="the server is bound at start-up"),
    "port": P(8765, "WebSocket port; 0 = any free port (logged and in /diagnostics)",
              range=(0, 65535), why="the server is bound at start-up"),
    "n_revs": P(8, "revolutions in the orbit and 1x/2x views", "rev", (1, 1024), live=True),
    "trace_s": P(0.1, "span of the trace view", "s", (0.001, 10.0), live=True),
    "view_period_s": P(0.1, "how often the views are sent (wall clock)", "s", (0.01, 10.0),
                       why="the view timer is set up at start-up"),
}
#: ROS topics forwarded as they are (relative: in the twin's namespace) and their types.
FORWARDED = {
    common.PROBES_TOPIC: ProbeBlock,
    common.PREDICTION_TOPIC: SteadyStatePrediction,
    common.FAULT_REPORTS_TOPIC: FaultReport,
    common.SPEED_COMMAND_TOPIC: SpeedCommand,
    common.DIAGNOSTICS_TOPIC: common.DiagnosticArray,
}


def _type_name(cls) -> str:
    module = cls.__module__.split(".")
    return f"{module[0]}/{module[1]}/{cls.__name__}"


class FoxgloveBridge(Node):
    """ROS shell: raw subscriptions -> foxglove channels; probe blocks -> LiveView."""

    def __init__(self, **kwargs) -> None:
        import foxglove

        super().__init__("foxglove_bridge", **kwargs)
        p = common.declare(self, PARAMETERS, self.apply_parameter)
        from rotor_twin.io.rotor_file import load_model

        model = load_model(common.resolve_config(str(p["rotor_file"]), "two_span.yaml"))
        self.machine = common.machine_name(self, model.name)
        planes = [Plane(plane_frame(pl.name), pl.channel_a, pl.channel_b, pl.angle_a_rad,
                        pl.angle_b_rad) for pl in measurement_planes(model)]
        self.view = LiveView([pr.name for pr in model.probes], planes, n_revs=int(p["n_revs"]))
        self.trace_s = float(p["trace_s"])
        self.sample_rate_hz = 0.0
        self.prediction: SteadyStatePrediction | None = None
        self.active: dict[tuple[str, str], FaultFlag] = {}
        self.forwarded = 0
        self.server = foxglove.start_server(name=f"rotor_twin {self.machine}",
                                            host=str(p["host"]), port=int(p["port"]))
        self.port = int(self.server.port)
        self.channels = {}
        for topic, cls in FORWARDED.items():
            name = self.resolve_topic_name(topic)
            schema = foxglove.Schema(name=_type_name(cls), encoding="ros2msg",
                                     data=full_text(_type_name(cls)).encode())
            self.channels[name] = foxglove.Channel(name, message_encoding="cdr", schema=schema)
            qos = common.PROBES_SUB_QOS if topic == common.PROBES_TOPIC else (
                common.LATCHED_SUB_QOS if topic in (common.PREDICTION_TOPIC,
                                                    common.SPEED_COMMAND_TOPIC)
                else common.EVENTS_QOS)
            self.create_subscription(cls, topic, self._forwarder(name, cls), qos, raw=True)
        base = self.resolve_topic_name("view")
        self.views = {v: foxglove.Channel(f"{base}/{v}", message_encoding="json")
                      for v in ("traces", "orbits", "vectors", "fault_state")}
        self.diag_pub = self.create_publisher(common.DiagnosticArray,
                                              common.DIAGNOSTICS_TOPIC, common.EVENTS_QOS)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(float(p["view_period_s"]), self.send_views, clock=steady)
        self.create_timer(1.0, self.publish_status, clock=steady)
        self.get_logger().info(f"Foxglove WebSocket server on ws://{p['host']}:{self.port} "
                               f"(protocol foxglove.sdk.v1): {', '.join(self.channels)}")

    def apply_parameter(self, name: str, value) -> str:
        if not hasattr(self, "view"):
            return ""
        if name == "n_revs":
            self.view.n_revs = int(value)
        elif name == "trace_s":
            self.trace_s = float(value)
        return ""

    # ------------------------------------------------------------------ inputs
    def _forwarder(self, channel: str, cls):
        def forward(data: bytes, info: dict) -> None:
            self.forwarded += 1
            msg = None
            if cls in (ProbeBlock, SteadyStatePrediction, FaultReport):
                msg = deserialize_message(data, cls)
            stamp = getattr(getattr(msg, "header", None), "stamp", None)
            log_ns = (stamp.sec * 1_000_000_000 + stamp.nanosec) if stamp is not None \
                else self.get_clock().now().nanoseconds
            self.channels[channel].log(bytes(data), log_time=log_ns)
            if cls is ProbeBlock:
                self.on_block(msg)
            elif cls is SteadyStatePrediction:
                self.prediction = msg
            elif cls is FaultReport:
                flag = FaultFlag.from_msg(msg)
                key = (flag.kind, flag.plane)
                if flag.active:
                    self.active[key] = flag
                else:
                    self.active.pop(key, None)
                self.send_fault_state()
        return forward

    def on_block(self, msg: ProbeBlock) -> None:
        n = int(msg.samples_per_probe)
        if list(msg.probe_names) != self.view.probe_names or n == 0:
            return
        self.sample_rate_hz = float(msg.sample_rate_hz)
        t = common.stamp_s(msg.header.stamp) + np.arange(n) / msg.sample_rate_hz
        samples = np.frombuffer(msg.data, dtype=np.float64).reshape(-1, n)
        self.view.push(t, samples, np.frombuffer(msg.shaft_angle_rad, dtype=np.float64))

    # ------------------------------------------------------------------ views
    def send_views(self) -> None:
        if self.view.t.size == 0:
            return
        ns = int(round(self.view.t[-1] * 1e9))
        n = max(1, int(self.trace_s * self.sample_rate_hz))
        self.views["traces"].log(self.view.traces(n), log_time=ns)
        self.views["orbits"].log({"planes": [{"name": k, **v} for k, v in
                                             self.view.orbits().items()]}, log_time=ns)
        measured = self.view.vectors()
        predicted = {}
        if self.prediction is not None and self.prediction.n_base_frequencies > 0:
            pr = self.prediction
            idx = np.asarray(pr.harmonic_indices, dtype=int).reshape(-1, pr.n_base_frequencies)
            predicted = predicted_vectors([a.probe_name for a in pr.probes],
                                          [list(a.real) for a in pr.probes],
                                          [list(a.imag) for a in pr.probes], idx)
        self.views["vectors"].log({
            "predicted_speed_rad_s": float(self.prediction.speeds_rad_s[0])
            if self.prediction is not None and len(self.prediction.speeds_rad_s) else None,
            "probes": [{"name": name, "measured": v, "predicted": predicted.get(name, {})}
                       for name, v in measured.items()]}, log_time=ns)

    def send_fault_state(self) -> None:
        ns = int(round(self.view.t[-1] * 1e9)) if self.view.t.size else 0
        self.views["fault_state"].log({"machine": self.machine, "active": [
            {"kind": f.kind, "plane": f.plane, "confidence": f.confidence,
             "onset_s": f.onset_s, "since_s": f.stamp_s} for f in self.active.values()]},
            log_time=ns)

    def publish_status(self) -> None:
        status = common.diagnostic_status(
            "foxglove_bridge: server", "OK", f"ws on port {self.port}",
            {"port": self.port, "messages_forwarded": self.forwarded,
             "cpu_s": time.process_time()}, self.machine)
        self.diag_pub.publish(common.diagnostic_array(self, [status]))

    def close(self) -> None:
        self.server.stop()


def main(args: list[str] | None = None) -> int:
    return common.run_node(FoxgloveBridge, args)


if __name__ == "__main__":
    raise SystemExit(main())
