"""Integrator node: steps the rotor in blocks and publishes the simulated probe signals.

Publishes ``/rotor/probes`` (rotor_twin_msgs/ProbeBlock, stamped with simulated time),
``/clock`` (simulated time, so other nodes run with ``use_sim_time``), ``/rotor/speed_command``
(std_msgs/Float64, transient_local, on every change) and ``/diagnostics`` at 1 Hz
("integrator: pacing", "integrator: solver"). Services ``~/set_speed`` and
``/rotor/set_speed`` (SetSpeed), ``~/set_fault`` and ``/rotor/set_fault`` (SetFault). With
``wait_for_start`` the integrator holds simulated time at 0 until a ``/rotor/hold_until``
(std_msgs/Float64, latched) arrives, and never steps past the last value received: a
scenario runner (the launcher) releases it once every node listens and holds it at each
step's time, so steps act at exactly their simulated time.
Mode ``realtime`` keeps pace with the wall clock; ``fast`` steps as fast as it can
(optionally capped by ``max_real_time_factor``), ``blocks_per_call`` blocks per stepper call
(never past the hold; commands apply between calls), published one by one exactly as if
stepped one at a time. All decisions are in
:class:`rotor_twin.nodes.simulation.TwinSimulation`.
"""

from __future__ import annotations

import math
import time

from rclpy._rclpy_pybind11 import RCLError
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from rotor_twin.io.rotor_file import load_model
from rotor_twin.nodes import common, status
from rotor_twin.nodes.simulation import ProbeBlockData, TwinSimulation
from rotor_twin_msgs.msg import ProbeBlock
from rotor_twin_msgs.srv import SetFault, SetSpeed

PARAMETERS = {
    "rotor_file": "two_span.yaml",
    "n_modes": 20,
    "sample_rate_hz": 10_000.0,
    "block_size": 100,
    "mode": "realtime",
    "initial_speed_rad_s": -1.0,  # < 0: the rotor file's speed.default_rad_s
    "default_ramp_rad_s2": 50.0,
    "faults_active": [""],  # names of rotor-file faults active from the start
    "max_real_time_factor": 0.0,  # fast mode cap; 0 = none
    "blocks_per_call": 10,  # fast mode: blocks per stepper call (split when published)
    "wait_for_subscribers": 0,  # hold simulated time at 0 until /rotor/probes has this many
    "wait_for_start": False,  # hold at 0 until /rotor/hold_until says how far to step
}
FAST_SLICE_S = 0.02  # fast mode: wall time stepped per timer callback, then services run
PUBLISH_WAIT_S = 5.0  # longest wait for a lagging reliable subscriber before giving up


class Integrator(Node):
    """ROS shell over :class:`TwinSimulation`."""

    def __init__(self, **kwargs) -> None:
        super().__init__("integrator", **kwargs)
        p = common.declare(self, PARAMETERS)
        if p["mode"] not in ("realtime", "fast"):
            raise ValueError(f"parameter mode must be 'realtime' or 'fast', got {p['mode']!r}")
        if int(p["block_size"]) < 1:
            raise ValueError(f"parameter block_size must be >= 1, got {p['block_size']}")
        self.rotor_path = common.resolve_config(str(p["rotor_file"]), "two_span.yaml")
        status.report(f"loading model {self.rotor_path.name}")
        model = load_model(self.rotor_path)
        speed0 = float(p["initial_speed_rad_s"])
        self.sim = TwinSimulation(
            model,
            n_modes=int(p["n_modes"]),
            sample_rate_hz=float(p["sample_rate_hz"]),
            initial_speed_rad_s=None if speed0 < 0 else speed0,
            default_ramp_rad_s2=float(p["default_ramp_rad_s2"]),
            faults_active=[f for f in p["faults_active"] if f],
            progress=status.report,
        )
        self.mode = str(p["mode"])
        self.block_size = int(p["block_size"])
        self.block_s = self.block_size / self.sim.sample_rate_hz
        self.max_rtf = float(p["max_real_time_factor"])
        self.blocks_per_call = int(p["blocks_per_call"])
        if self.blocks_per_call < 1:
            raise ValueError(f"parameter blocks_per_call must be >= 1, got {self.blocks_per_call}")
        self.wait_for = int(p["wait_for_subscribers"])
        self.hold_until = 0.0 if bool(p["wait_for_start"]) else math.inf
        self.held = False
        self.hardware_id = f"rotor_twin:{model.name}"

        self.probe_pub = self.create_publisher(ProbeBlock, common.PROBES_TOPIC,
                                               common.PROBES_PUB_QOS)
        self.clock_pub = self.create_publisher(Clock, common.CLOCK_TOPIC, common.CLOCK_QOS)
        self.speed_pub = self.create_publisher(Float64, common.SPEED_COMMAND_TOPIC,
                                               common.LATCHED_QOS)
        self.diag_pub = self.create_publisher(common.DiagnosticArray, common.DIAGNOSTICS_TOPIC,
                                              common.EVENTS_QOS)
        self.twin_services = [
            self.create_service(SetSpeed, name, self.on_set_speed)
            for name in ("~/set_speed", common.SET_SPEED_SERVICE)
        ] + [
            self.create_service(SetFault, name, self.on_set_fault)
            for name in ("~/set_fault", common.SET_FAULT_SERVICE)
        ]
        self.create_subscription(Float64, common.HOLD_UNTIL_TOPIC, self.on_hold_until,
                                 common.LATCHED_SUB_QOS)

        # pacing bookkeeping (wall clock)
        self.wall_start = time.monotonic()
        self.sim_start = self.sim.time_s
        self.overruns = 0
        self.window = (time.monotonic(), self.sim.time_s)
        self.rtf = 0.0
        self.step_wall_s = 0.0
        self.blocks_published = 0
        self.publish_retries = 0  # publishes that found a reliable subscriber lagging
        self.failure_reported = 0

        self.publish_speed_command()
        period = self.block_s if self.mode == "realtime" else 1e-4
        self.step_timer = self.create_timer(period, self.on_step)
        self.diag_timer = self.create_timer(1.0, self.publish_diagnostics)
        self.get_logger().info(
            f"{model.name} from {self.rotor_path}: {len(self.sim.probe_names)} probes at "
            f"{self.sim.sample_rate_hz:g} Hz, blocks of {self.block_size}, mode {self.mode}, "
            f"speed {self.sim.speed_rad_s:g} rad/s; stepper: {self.sim.stepper.note}")

    # ------------------------------------------------------------------ stepping
    def on_hold_until(self, msg: Float64) -> None:
        self.hold_until = float(msg.data)

    def may_step(self) -> bool:
        """Whether the next block is allowed: simulated time is below the hold."""
        return self.sim.time_s < self.hold_until - 0.5 * self.sim.dt

    def on_step(self) -> None:
        wall = time.monotonic()
        if not self.may_step():
            if not self.held:  # just reached the hold: report where it stands
                self.held = True
                self.publish_diagnostics()
            # realtime: the wall clock does not run ahead of a held simulation
            self.wall_start = wall - (self.sim.time_s - self.sim_start)
            return
        self.held = False
        if self.wait_for:  # start only when the consumers (recorder, comparator) listen
            if wall - self.wall_start < 0.05:
                return
            self.wall_start = wall
            if self.probe_pub.get_subscription_count() < self.wait_for:
                return
            self.get_logger().info(f"{self.wait_for} subscriber(s) on /rotor/probes: starting")
            self.wait_for = 0
            self.window = (wall, self.sim.time_s)
        if self.mode == "realtime":
            due = (wall - self.wall_start) - (self.sim.time_s - self.sim_start)
            n_due = int(due / self.block_s) + 1 if due >= 0 else 0
            if n_due > 5:  # too far behind: count it and re-anchor instead of bursting
                self.overruns += 1
                self.wall_start = wall - (self.sim.time_s - self.sim_start)
                n_due = 1
            elif n_due > 1:
                self.overruns += 1
            for _ in range(n_due):
                if not self.may_step():
                    break
                self.step_and_publish()
            return
        deadline = wall + FAST_SLICE_S
        while time.monotonic() < deadline and self.may_step():
            limit = self.blocks_per_call
            if self.max_rtf > 0:
                ahead = self.max_rtf * (time.monotonic() - self.wall_start) - \
                    (self.sim.time_s - self.sim_start)
                if ahead < 0:
                    return
                limit = min(limit, int(ahead / self.block_s) + 1)
            self.step_and_publish(self.blocks_allowed(limit))

    def blocks_allowed(self, limit: int) -> int:
        """How many blocks (at most ``limit``) the next stepper call may take: each block
        must start below the hold, exactly as if :meth:`may_step` were asked before it."""
        n, start = self.block_size, self.sim.samples_done
        count = 1
        while count < limit and \
                (start + count * n) * self.sim.dt < self.hold_until - 0.5 * self.sim.dt:
            count += 1
        return count

    def step_and_publish(self, count: int = 1) -> None:
        """Step ``count`` blocks in one stepper call; publish each block and the clock
        after it, as if stepped one by one (commands wait for the next call)."""
        t = time.perf_counter()
        start = self.sim.samples_done
        blocks = self.sim.step_blocks(self.block_size, count)
        per_block = (time.perf_counter() - t) / len(blocks)
        for i, block in enumerate(blocks):
            self.step_wall_s = 0.9 * self.step_wall_s + 0.1 * per_block
            if block is not None:
                self.publish_block(self.to_msg(block))
                self.blocks_published += 1
            done = start + (i + 1) * self.block_size  # the clock after each block, as before
            self.clock_pub.publish(Clock(clock=common.stamp(done * self.sim.dt)))
        if self.sim.failures != self.failure_reported:
            self.failure_reported = self.sim.failures
            self.get_logger().error(self.sim.last_failure)
            self.publish_diagnostics()

    def publish_block(self, msg: ProbeBlock) -> None:
        """Publish a block; when a reliable subscriber (the recorder) lags so far that the
        writer's history is full (fast mode), each try blocks until room is made or DDS
        gives up (0.1 s): try again, so the twin runs at the subscriber's pace instead of
        dropping blocks or stopping; give up after ``PUBLISH_WAIT_S``."""
        give_up = time.monotonic() + PUBLISH_WAIT_S
        while True:
            try:
                self.probe_pub.publish(msg)
                return
            except RCLError:
                if common.stopping():  # a stop was asked for: do not hold it up
                    return
                if time.monotonic() > give_up:
                    raise
                self.publish_retries += 1

    def to_msg(self, b: ProbeBlockData) -> ProbeBlock:
        msg = ProbeBlock()
        msg.header.stamp = common.stamp(b.t0_s)
        msg.header.frame_id = self.sim.model.name
        msg.sample_rate_hz = b.sample_rate_hz
        msg.probe_names = list(b.probe_names)
        msg.samples_per_probe = b.probes.shape[1]
        msg.data = common.doubles(b.probes.ravel())
        msg.speed_rad_s = common.doubles(b.speed_rad_s)
        msg.shaft_angle_rad = common.doubles(b.shaft_angle_rad)
        msg.keyphasor_times = common.doubles(b.keyphasor_times)
        msg.sequence = b.sequence
        return msg

    # ------------------------------------------------------------------ services
    def on_set_speed(self, request: SetSpeed.Request, response: SetSpeed.Response):
        response.current_rad_s = self.sim.speed_rad_s
        old_target = self.sim.target_rad_s
        result = self.sim.command_speed(request.target_rad_s, request.ramp_rad_s2)
        response.accepted, response.reason = result.accepted, result.reason
        if result.accepted:
            self.get_logger().info(f"speed command {request.target_rad_s:g} rad/s "
                                   f"(ramp {request.ramp_rad_s2 or self.sim.default_ramp_rad_s2:g}"
                                   " rad/s^2)")
            if self.sim.target_rad_s != old_target:
                self.publish_speed_command()
        else:
            self.get_logger().warning(f"speed command refused: {result.reason}")
        return response

    def on_set_fault(self, request: SetFault.Request, response: SetFault.Response):
        params = {kv.key: kv.value for kv in request.parameters}
        result = self.sim.command_fault(request.name, request.kind, request.action, params)
        response.accepted, response.reason = result.accepted, result.reason
        if result.accepted:
            self.get_logger().info(f"fault {request.action} {request.name!r} at "
                                   f"t = {self.sim.time_s:.3f} s")
        else:
            self.get_logger().warning(f"fault command refused: {result.reason}")
        return response

    def publish_speed_command(self) -> None:
        self.speed_pub.publish(Float64(data=self.sim.target_rad_s))

    # ------------------------------------------------------------------ diagnostics
    def publish_diagnostics(self) -> None:
        wall, sim_t = time.monotonic(), self.sim.time_s
        w0, s0 = self.window
        if wall - w0 > 0.5:
            self.rtf = (sim_t - s0) / (wall - w0)
            self.window = (wall, sim_t)
        pacing_level = "OK"
        if self.mode == "realtime" and self.rtf < 0.9 and sim_t > 2.0:
            pacing_level = "WARN"
        pacing = common.diagnostic_status(
            "integrator: pacing", pacing_level,
            f"{self.mode}, real-time factor {self.rtf:.2f}",
            {"mode": self.mode, "real_time_factor": self.rtf, "overruns": self.overruns,
             "sim_time_s": repr(float(sim_t)), "blocks_published": self.blocks_published,
             "publish_retries": self.publish_retries,
             "held": self.held, "hold_until_s": repr(float(self.hold_until)),
             "block_step_ms": 1e3 * self.step_wall_s, "speed_rad_s": self.sim.speed_rad_s,
             "target_rad_s": self.sim.target_rad_s},
            self.hardware_id)
        failed = self.sim.failures > 0 and \
            sim_t - getattr(self.sim, "last_failure_time_s", -math.inf) < 5.0
        solver = common.diagnostic_status(
            "integrator: solver", "ERROR" if failed else "OK",
            self.sim.last_failure if failed else "stepping",
            {"stepper": self.sim.stepper.note, "failures": self.sim.failures,
             "last_failure": self.sim.last_failure,
             "active_faults": ",".join(sorted(self.sim.active_faults))},
            self.hardware_id)
        self.diag_pub.publish(common.diagnostic_array(self, [pacing, solver], stamp_s=sim_t))


def main(args: list[str] | None = None) -> int:
    return common.run_node(Integrator, args, name="integrator")


if __name__ == "__main__":
    raise SystemExit(main())
