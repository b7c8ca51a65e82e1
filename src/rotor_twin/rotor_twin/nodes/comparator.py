"""Comparator node: measured probe blocks vs the healthy prediction → fault flags.

Subscribes ``probes`` (ProbeBlock; reliable, keep all, compatible with the
integrator) and ``prediction`` (SteadyStatePrediction, transient_local). Blocks go
through the library's :class:`~rotor_twin.diagnosis.tracker.OrderTracker` (one
measurement plane per probe pair at a node); each window's features of all planes go to
the library's model-based :class:`~rotor_twin.diagnosis.comparator.Comparator` (it
evaluates the healthy model itself at every window's speed profile, so ramps are scored
too; the offline study and replay analysis use the same class).

What comes out is a function of the data alone, however the messages arrive: blocks are
taken in order, and each one waits for the prediction for the speed it names
(``target_speed_rad_s``, the commanded speed; up to ``prediction_wait_s`` of wall time;
a steady-state node that failed says so with an empty prediction), so the node set's
pacing and its bags stay the same whichever node is slow. After each block it reports on
``progress`` (rotor_twin_msgs/Progress), which paces the integrator in fast mode.

Publishes ``/diagnostics`` (one status per detector: "comparator: rub", "comparator:
crack", "comparator: oil_whirl", plus "comparator: input" with the blocks taken) when a
flag changes and once per second of wall time (a steady timer: it also reports while
simulated time is held), and a ``fault_reports`` FaultReport whenever a flag is
raised or cleared, stamped with the simulated time of the window end that raised or
cleared it (the data's time, not the moment a lagging comparator got to it).
"""

from __future__ import annotations

import math
import time
from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from rotor_twin.diagnosis.candidates import measurement_planes
from rotor_twin.diagnosis.comparator import ERROR, OK, WARN, Comparator, FaultFlag
from rotor_twin.diagnosis.features import SyncPrediction
from rotor_twin.diagnosis.tracker import OrderTracker, PlaneSpec
from rotor_twin.estimation.flag_severity import fit_severity
from rotor_twin.io.rotor_file import load_model
from rotor_twin.nodes import common, status
from rotor_twin.nodes.messages import fault_flag_to_msg
from rotor_twin.records import SEVERITY_ESTIMATED, SEVERITY_FAILED, Severity
from rotor_twin_msgs.msg import FaultReport, ProbeBlock, Progress, SteadyStatePrediction

P = common.Param
PARAMETERS = {
    "rotor_file": P("two_span.yaml", "rotor YAML file (as given, else in config/)",
                    why="the planes and the healthy model are set up at start-up"),
    "n_revs": P(32, "revolutions per analysis window (even)", range=(2, 4096),
                why="windows in progress were cut with it: restart the node"),
    "step_revs": P(16, "window advance (overlap when < n_revs)", "rev", (1, 4096),
                   why="windows in progress were cut with it: restart the node"),
    "status_period_s": P(1.0, "period of the /diagnostics status", "s", (0.01, 3600.0),
                         why="the status timer is set up at start-up"),
    "mode": P("realtime", "the integrator's mode: in fast the progress of the blocks taken "
              "is held while a severity fit runs (the integrator waits: the same reports "
              "every run); in realtime it is not (the twin does not wait for the fit)",
              why="set as the integrator's, whose pacing is set up at start-up"),
    "prediction_wait_s": P(120.0, "wall time a block waits for its speed's prediction",
                           "s", (0.0, 1e6), live=True),
}
DETECTORS = ("rub", "crack", "oil_whirl")
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}
#: Probe blocks to the comparator: reliable, keep all (a lost block restarts the windows
#: and the settling, so the comparator takes every block, late rather than never).
PROBES_QOS = QoSProfile(depth=500, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_ALL)


def speed_key(speed_rad_s: float) -> float:
    """Speeds name predictions to 1e-6 rad/s (the steady-state node's cache key)."""
    return round(float(speed_rad_s), 6)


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
        p = common.declare(self, PARAMETERS, self.apply_parameter)
        self.rotor_path = common.resolve_config(str(p["rotor_file"]), "two_span.yaml")
        status.report(f"loading model {self.rotor_path.name}")
        model = load_model(self.rotor_path)
        self.planes = measurement_planes(model)
        self.n_revs, self.step_revs = int(p["n_revs"]), int(p["step_revs"])
        self.tracker = self.new_tracker()
        self.comparator = Comparator(model, self.planes, severity_fit=fit_severity)
        # predictions by commanded speed (rounded to 1e-6 rad/s): a block waits for the one
        # for the speed it names (the pacing contract of the node set)
        self.predictions: dict[float, SteadyStatePrediction] = {}
        self.given_up: set[float] = set()  # speeds whose prediction never came in time
        self.queue: deque[ProbeBlock] = deque()  # blocks received, not yet taken
        self.waiting_since: float | None = None  # wall time the head block began to wait
        self.prediction_wait_s = float(p["prediction_wait_s"])
        self.mode = str(p["mode"])
        if self.mode not in ("realtime", "fast"):
            raise ValueError(f"parameter mode must be 'realtime' or 'fast', got {self.mode!r}")
        self.active: dict[tuple[str, str], FaultFlag] = {}  # (kind, plane) -> raised flag
        self.last_sequence: int | None = None
        self.blocks = 0
        self.data_time_s: float | None = None  # simulated time of the latest sample taken
        self.gaps = 0
        self.windows = 0
        self.machine = common.machine_name(self, model.name)
        self.hardware_id = self.machine

        self.progress_pub = self.create_publisher(Progress, common.PROGRESS_TOPIC,
                                                  common.PROGRESS_QOS)
        self.report_pub = self.create_publisher(FaultReport, common.FAULT_REPORTS_TOPIC,
                                                common.EVENTS_QOS)
        self.diag_pub = self.create_publisher(common.DiagnosticArray, common.DIAGNOSTICS_TOPIC,
                                              common.EVENTS_QOS)
        self.create_subscription(SteadyStatePrediction, common.PREDICTION_TOPIC,
                                 self.on_prediction, common.LATCHED_SUB_QOS)
        self.create_subscription(ProbeBlock, common.PROBES_TOPIC, self.on_block, PROBES_QOS)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.status_due = False
        self.last_block_wall = -math.inf
        self.take_s = 0.0  # wall time per block taken (moving average)
        self.create_timer(float(p["status_period_s"]), self.status_tick, clock=steady)
        self.create_timer(0.5, self.take_blocks, clock=steady)  # prediction wait limit
        # severity fits (worker thread) and the reports waiting for them, in order:
        # [flag, stamp, request or None, future or None]
        self.fits = ThreadPoolExecutor(max_workers=1, thread_name_prefix="severity")
        self.outbox: deque[list] = deque()
        self.held: deque[Progress] = deque()  # progress held while a fit runs
        self.released: Progress | None = None  # the last progress published
        self.heartbeat_wall = 0.0
        self.create_timer(0.05, self.flush_reports, clock=steady)
        self.get_logger().info("planes: " + ", ".join(pl.name for pl in self.planes))

    def apply_parameter(self, name: str, value) -> str:
        """Apply a live parameter change ('' = applied)."""
        if name == "prediction_wait_s":
            self.prediction_wait_s = float(value)
            self.take_blocks()  # a block waiting longer than the new limit goes on now
        return ""

    def new_tracker(self) -> OrderTracker:
        return OrderTracker(self.planes, n_revs=self.n_revs, step_revs=self.step_revs)

    # ------------------------------------------------------------------ inputs
    def on_prediction(self, msg: SteadyStatePrediction) -> None:
        if len(msg.speeds_rad_s):
            key = speed_key(msg.speeds_rad_s[0])
            self.predictions[key] = msg
            self.given_up.discard(key)
            self.take_blocks()

    def on_block(self, msg: ProbeBlock) -> None:
        self.queue.append(msg)
        self.take_blocks()

    def prediction_for(self, msg: ProbeBlock) -> tuple[bool, SteadyStatePrediction | None]:
        """(ready, prediction) for a block: the prediction for the speed it names;
        a block naming none (not positive) needs none."""
        target = float(msg.target_speed_rad_s)
        if not (math.isfinite(target) and target > 0):
            return True, None
        key = speed_key(target)
        if key in self.predictions:
            return True, self.predictions[key]
        return key in self.given_up, None

    def take_blocks(self) -> None:
        """Take the queued blocks in order, each once its prediction is there."""
        while self.queue:
            msg = self.queue[0]
            ready, pred = self.prediction_for(msg)
            if not ready:
                wall = time.monotonic()
                self.waiting_since = self.waiting_since or wall
                if wall - self.waiting_since < self.prediction_wait_s:
                    return
                key = speed_key(msg.target_speed_rad_s)
                self.given_up.add(key)
                self.get_logger().warning(
                    f"no prediction for {key:g} rad/s after {self.prediction_wait_s:g} s: "
                    "comparing without it (a run where it arrives may flag differently)")
            self.waiting_since = None
            self.queue.popleft()
            t = time.perf_counter()
            self.take(msg, pred)
            self.take_s = 0.95 * self.take_s + 0.05 * (time.perf_counter() - t)
            self.last_block_wall = time.monotonic()
            if self.status_due:  # before the progress report lets the clock move on
                self.publish_diagnostics()
            progress = Progress(node=self.get_fully_qualified_name(),
                                sequence=int(msg.sequence))
            progress.header.stamp = msg.header.stamp
            self.held.append(progress)
            self.flush_reports()

    def fitting(self) -> bool:
        """Whether a severity fit has been started and is not done."""
        return any(e[3] is not None and not e[3].done() for e in self.outbox)

    def flush_reports(self) -> None:
        """Publish the reports whose severity is in (in order), then the progress held
        while a fit ran; while one runs, repeat the last progress released now and then."""
        while self.outbox:
            flag, t_s, req, fut = self.outbox[0]
            if req is not None:
                if fut is None or not fut.done():
                    break
                flag.severity = _result(fut)
                self.get_logger().info(f"{flag.kind} at {flag.plane} severity: "
                                       f"{_describe(flag.severity)}")
            self.outbox.popleft()
            self.report_pub.publish(fault_flag_to_msg(flag, t_s, self.machine))
        if self.mode == "fast" and self.fitting():
            wall = time.monotonic()
            if self.released is not None and wall - self.heartbeat_wall > 2.0:
                self.heartbeat_wall = wall
                self.progress_pub.publish(self.released)
            return
        while self.held:
            self.released = self.held.popleft()
            self.progress_pub.publish(self.released)

    def take(self, msg: ProbeBlock, msg_pred: SteadyStatePrediction | None) -> None:
        """Track one block; compare the windows it completes with the healthy model
        (``msg_pred``, the block's prediction, was waited for by the pacing contract; the
        model-based comparator evaluates the healthy model itself)."""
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
            for flag in self.comparator.update(f):
                changed |= self.track_flag(flag, f.t_end_s)
            for req in self.comparator.severity_due:
                for entry in self.outbox:
                    if entry[2] is req:
                        entry[3] = self.fits.submit(req.run)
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
        req = next((r for r in self.comparator.severity_requested if r.flag.kind == flag.kind
                    and flag.active), None)
        self.outbox.append([flag, t_s, req, None])  # published by flush_reports
        self.get_logger().info(f"{flag.kind} at {flag.plane} "
                               f"{'RAISED' if flag.active else 'cleared'} "
                               f"(confidence {flag.confidence:.2f}, onset "
                               f"{flag.onset_s:.3f} s)")
        return True

    # ------------------------------------------------------------------ diagnostics
    def status_tick(self) -> None:
        """Status once per ``status_period_s``: while blocks flow, right after the next
        one is taken (so it is published at the simulated time it describes); else now
        (held, or waiting)."""
        if time.monotonic() - self.last_block_wall < 0.2:
            self.status_due = True
        else:
            self.publish_diagnostics()

    def publish_diagnostics(self) -> None:
        self.status_due = False
        statuses = []
        for kind in DETECTORS:
            flags = [f for (k, _), f in self.active.items() if k == kind]
            values: dict[str, object] = {
                "confidence": self.comparator.last_scores.get(kind, 0.0),
                **self.comparator.calibration()}
            values.update(windows=self.windows, block_gaps=self.gaps,
                          settled=self.comparator.settled)
            if flags:
                worst = max(flags, key=lambda f: (f.level, f.confidence))
                level, message = LEVEL_NAMES.get(worst.level, "WARN"), worst.message
                values.update(onset_s=worst.onset_s, plane=worst.plane, **worst.evidence)
            else:
                level, message = "OK", f"no {kind} signature"
            statuses.append(common.diagnostic_status(f"comparator: {kind}", level, message,
                                                     values, self.hardware_id))
        waiting = ""
        if self.queue and self.waiting_since is not None:
            waiting = f"{speed_key(self.queue[0].target_speed_rad_s):g}"
        statuses.append(common.diagnostic_status(
            "comparator: input", "WARN" if self.gaps or self.given_up else "OK",
            f"{self.blocks} probe blocks taken, {self.gaps} gaps"
            + (f", waiting for the prediction for {waiting} rad/s" if waiting else ""),
            {"blocks": self.blocks, "last_sequence": -1 if self.last_sequence is None
             else self.last_sequence, "gaps": self.gaps, "windows": self.windows,
             "queued": len(self.queue), "waiting_for_prediction_rad_s": waiting,
             "block_take_ms": 1e3 * self.take_s,
             "predictions": ",".join(f"{k:g}" for k in sorted(self.predictions)),
             "predictions_missing": ",".join(f"{k:g}" for k in sorted(self.given_up))},
            self.hardware_id))
        self.diag_pub.publish(common.diagnostic_array(self, statuses, stamp_s=self.data_time_s))

    def destroy_node(self) -> None:
        """Stop the severity worker (a fit in progress is abandoned) and the node."""
        self.fits.shutdown(wait=False, cancel_futures=True)
        super().destroy_node()


def _result(fut: Future) -> Severity:
    """A fit's severity; a fit that raised is a FAILED estimate with the error."""
    try:
        return fut.result()
    except Exception as exc:  # noqa: BLE001 - reported in the message, not raised
        return Severity(SEVERITY_FAILED, reason=f"{type(exc).__name__}: {exc}")


def _describe(sev: Severity) -> str:
    if sev.status != SEVERITY_ESTIMATED:
        return f"not estimated ({sev.reason})"
    return ", ".join(f"{n} {v:.3g} [{lo:.3g}, {hi:.3g}] {u}" for n, u, v, lo, hi in
                     zip(sev.names, sev.units, sev.values, sev.low, sev.high, strict=True))


def main(args: list[str] | None = None) -> int:
    return common.run_node(ComparatorNode, args, name="comparator")


if __name__ == "__main__":
    raise SystemExit(main())
