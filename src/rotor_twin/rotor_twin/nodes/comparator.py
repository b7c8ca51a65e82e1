"""Comparator node: measured probe blocks vs the healthy prediction → fault flags.

Subscribes ``/rotor/probes`` (ProbeBlock; reliable, compatible with the integrator) and
``/rotor/prediction`` (SteadyStatePrediction, transient_local). Blocks go through the
library's :class:`~rotor_twin.diagnosis.tracker.OrderTracker` (one measurement plane per
probe pair at a node); each window's features go to a per-plane
:class:`~rotor_twin.diagnosis.comparator.Comparator` with the predicted 1×. Publishes
``/diagnostics`` (one status per detector: "comparator: rub", "comparator: crack",
"comparator: oil_whirl", plus "comparator: input" with the blocks taken) when a flag
changes and once per second of wall time (a steady timer: it also reports while simulated
time is held), and a ``/rotor/fault_reports`` FaultReport whenever a flag is raised or
cleared, stamped with the simulated time of the window end that raised or cleared it (the
data's time, not the moment a lagging comparator got to it).
"""

from __future__ import annotations

import math

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from rotor_twin.diagnosis.comparator import ERROR, OK, WARN, Comparator, FaultFlag
from rotor_twin.diagnosis.features import SyncPrediction
from rotor_twin.diagnosis.tracker import OrderTracker, PlaneSpec
from rotor_twin.io.rotor_file import load_model
from rotor_twin.model.assembly import RotorModel
from rotor_twin.nodes import common, status
from rotor_twin_msgs.msg import FaultReport, ProbeBlock, SteadyStatePrediction

PARAMETERS = {
    "rotor_file": "two_span.yaml",
    "n_revs": 32,  # revolutions per analysis window (even)
    "step_revs": 16,  # window advance (overlap when < n_revs)
    "status_period_s": 1.0,
}
DETECTORS = ("rub", "crack", "oil_whirl")
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}
#: Probe blocks to the comparator: reliable, keep all (a lost block restarts the windows
#: and the settling, so the comparator takes every block, late rather than never).
PROBES_QOS = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_ALL)


def measurement_planes(model: RotorModel) -> list[PlaneSpec]:
    """One plane per node with two probes at different angles; the clearance of a rub
    fault declared at that node (if any) enables the contact fraction."""
    clearance = {}
    for spec in model.fault_specs:
        if "rub" in spec.kind and "node" in spec.params and "clearance_m" in spec.params:
            clearance[model.node_index(spec.params["node"])] = float(spec.params["clearance_m"])
    planes, seen = [], set()
    for i, a in enumerate(model.probes):
        if a.node in seen:
            continue
        for j in range(i + 1, len(model.probes)):
            b = model.probes[j]
            if b.node == a.node and abs(math.sin(b.angle_rad - a.angle_rad)) > 0.5:
                planes.append(PlaneSpec(f"node {model.node_labels[a.node]}", i, j, a.angle_rad,
                                        b.angle_rad, clearance.get(a.node)))
                seen.add(a.node)
                break
    if not planes:
        raise ValueError(f"{model.source}: the comparator needs two probes at one node "
                         "(at different angles) to form a measurement plane")
    return planes


def sync_prediction(msg: SteadyStatePrediction, plane: PlaneSpec) -> SyncPrediction | None:
    """The predicted 1× (first base frequency) of a plane, in x/y, from a prediction."""
    nb = int(msg.n_base_frequencies)
    if nb < 1 or not len(msg.speeds_rad_s):
        return None
    idx = np.asarray(msg.harmonic_indices, dtype=int).reshape(-1, nb)
    unit = np.zeros(nb, dtype=int)
    unit[0] = 1
    rows = np.flatnonzero((idx == unit).all(axis=1))
    if rows.size == 0 or max(plane.channel_a, plane.channel_b) >= len(msg.probes):
        return None
    h = int(rows[0])
    pa, pb = msg.probes[plane.channel_a], msg.probes[plane.channel_b]
    a = complex(pa.real[h], pa.imag[h])
    b = complex(pb.real[h], pb.imag[h])
    T = np.array([[math.cos(plane.angle_a_rad), math.sin(plane.angle_a_rad)],
                  [math.cos(plane.angle_b_rad), math.sin(plane.angle_b_rad)]])
    x, y = np.linalg.solve(T, np.array([a, b]))
    return SyncPrediction(float(msg.speeds_rad_s[0]), complex(x), complex(y))


class ComparatorNode(Node):
    """ROS shell over OrderTracker + Comparator (one per measurement plane)."""

    def __init__(self, **kwargs) -> None:
        super().__init__("comparator", **kwargs)
        p = common.declare(self, PARAMETERS)
        self.rotor_path = common.resolve_config(str(p["rotor_file"]), "two_span.yaml")
        status.report(f"loading model {self.rotor_path.name}")
        model = load_model(self.rotor_path)
        self.planes = measurement_planes(model)
        self.n_revs, self.step_revs = int(p["n_revs"]), int(p["step_revs"])
        self.tracker = self.new_tracker()
        self.comparators = {pl.name: Comparator() for pl in self.planes}
        # predictions by speed: a comparator lagging behind (fast mode) compares each window
        # with the prediction for the speed of that window, not the newest one
        self.predictions: dict[float, SteadyStatePrediction] = {}
        self.active: dict[tuple[str, str], FaultFlag] = {}  # (kind, plane) -> raised flag
        self.last_sequence: int | None = None
        self.blocks = 0
        self.data_time_s: float | None = None  # simulated time of the latest sample taken
        self.gaps = 0
        self.windows = 0
        self.hardware_id = f"rotor_twin:{model.name}"

        self.report_pub = self.create_publisher(FaultReport, common.FAULT_REPORTS_TOPIC,
                                                common.EVENTS_QOS)
        self.diag_pub = self.create_publisher(common.DiagnosticArray, common.DIAGNOSTICS_TOPIC,
                                              common.EVENTS_QOS)
        self.create_subscription(ProbeBlock, common.PROBES_TOPIC, self.on_block, PROBES_QOS)
        self.create_subscription(SteadyStatePrediction, common.PREDICTION_TOPIC,
                                 self.on_prediction, common.LATCHED_QOS)
        self.create_timer(float(p["status_period_s"]), self.publish_diagnostics,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info("planes: " + ", ".join(pl.name for pl in self.planes))

    def new_tracker(self) -> OrderTracker:
        return OrderTracker(self.planes, n_revs=self.n_revs, step_revs=self.step_revs)

    # ------------------------------------------------------------------ inputs
    def on_prediction(self, msg: SteadyStatePrediction) -> None:
        if len(msg.speeds_rad_s):
            self.predictions[round(float(msg.speeds_rad_s[0]), 6)] = msg

    def prediction_for(self, speed: float) -> SteadyStatePrediction | None:
        """The prediction nearest in speed (the Comparator ignores it beyond tolerance)."""
        if not self.predictions:
            return None
        return self.predictions[min(self.predictions, key=lambda s: abs(s - speed))]

    def on_block(self, msg: ProbeBlock) -> None:
        n = int(msg.samples_per_probe)
        if self.last_sequence is not None and msg.sequence != self.last_sequence + 1:
            self.gaps += 1  # lost or restarted blocks: windows must not span the gap
            self.tracker = self.new_tracker()
        self.last_sequence = msg.sequence
        self.blocks += 1
        t = common.stamp_s(msg.header.stamp) + np.arange(n) / msg.sample_rate_hz
        self.data_time_s = float(t[-1]) if n else self.data_time_s
        samples = np.frombuffer(msg.data, dtype=np.float64).reshape(len(msg.probe_names), n)
        angle = np.frombuffer(msg.shaft_angle_rad, dtype=np.float64)
        try:
            features = self.tracker.push(t, samples, shaft_angle_rad=angle)
        except ValueError as exc:
            self.get_logger().warning(f"block {msg.sequence} not tracked ({exc}); restarting")
            self.tracker = self.new_tracker()
            return
        changed = False
        for f in features:
            self.windows += 1
            plane = next(pl for pl in self.planes if pl.name == f.plane)
            msg_pred = self.prediction_for(f.speed_rad_s)
            pred = sync_prediction(msg_pred, plane) if msg_pred is not None else None
            for flag in self.comparators[f.plane].update(f, pred):
                changed |= self.track_flag(flag, f.t_end_s)
        if changed:
            self.publish_diagnostics()

    def track_flag(self, flag: FaultFlag, t_s: float) -> bool:
        """Publish a FaultReport (stamped ``t_s``, simulated) when a flag is raised or
        cleared; whether it changed."""
        key = (flag.kind, flag.plane)
        was = key in self.active
        if flag.active and not was:
            self.active[key] = flag
        elif not flag.active and was:
            del self.active[key]
        else:
            return False
        report = FaultReport(kind=flag.kind, confidence=float(flag.confidence),
                             evidence=common.key_values({"plane": flag.plane, **flag.evidence}),
                             onset=common.stamp(max(flag.onset_time_s, 0.0)),
                             active=bool(flag.active))
        report.header.stamp = common.stamp(t_s)
        report.header.frame_id = flag.plane
        self.report_pub.publish(report)
        self.get_logger().info(f"{flag.kind} at {flag.plane} "
                               f"{'RAISED' if flag.active else 'cleared'} "
                               f"(confidence {flag.confidence:.2f}, onset "
                               f"{flag.onset_time_s:.3f} s)")
        return True

    # ------------------------------------------------------------------ diagnostics
    def publish_diagnostics(self) -> None:
        statuses = []
        for kind in DETECTORS:
            flags = [f for (k, _), f in self.active.items() if k == kind]
            scores = {pl: c.last_scores.get(kind, 0.0) for pl, c in self.comparators.items()}
            values: dict[str, object] = {f"confidence {pl}": s for pl, s in scores.items()}
            values.update(windows=self.windows, block_gaps=self.gaps,
                          settled=all(c.settled for c in self.comparators.values()))
            if flags:
                worst = max(flags, key=lambda f: (f.level, f.confidence))
                level, message = LEVEL_NAMES.get(worst.level, "WARN"), worst.message
                values.update(onset_s=worst.onset_time_s, plane=worst.plane, **worst.evidence)
            else:
                level, message = "OK", f"no {kind} signature"
            statuses.append(common.diagnostic_status(f"comparator: {kind}", level, message,
                                                     values, self.hardware_id))
        statuses.append(common.diagnostic_status(
            "comparator: input", "WARN" if self.gaps else "OK",
            f"{self.blocks} probe blocks taken, {self.gaps} gaps",
            {"blocks": self.blocks, "last_sequence": -1 if self.last_sequence is None
             else self.last_sequence, "gaps": self.gaps, "windows": self.windows},
            self.hardware_id))
        self.diag_pub.publish(common.diagnostic_array(self, statuses, stamp_s=self.data_time_s))


def main(args: list[str] | None = None) -> int:
    return common.run_node(ComparatorNode, args, name="comparator")


if __name__ == "__main__":
    raise SystemExit(main())
