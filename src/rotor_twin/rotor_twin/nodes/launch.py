"""Bring-up of the twin's node set (there is no ros2 launch in the wheels).

:func:`launch` starts integrator, steady_state, comparator and recorder as separate
processes (their console scripts, ``--ros-args --params-file <config>``), each in its own
process group with its log and its status file in ``<output>/logs``
(:mod:`rotor_twin.nodes.supervisor`). Every wait is on progress, never a blind deadline:
start-up waits as long as a node works (a cold kernel cache compiles for minutes: the node
says so, its CPU time advances), a run as long as simulated time advances; a wait fails
only when nothing moved for a while, naming the node, what it was doing and its log. A node
that dies ends the run with its name and last log lines; the others stop cleanly and the
bag is closed. SIGINT/SIGTERM to the launcher stop the set in order: first the producers,
then the recorder, so the bag is closed complete; if the launcher itself is killed its
nodes get SIGTERM from the kernel (``PR_SET_PDEATHSIG``) and stop the same way.
A client node in the launcher process (``twin_launcher``, on simulated time) waits until
the recorder listens to every twin topic, the comparator and steady_state nodes to their
inputs and the integrator to ``hold_until``; the integrator (``wait_for_start``)
holds simulated time at 0 until then. It then runs a
:class:`~rotor_twin.nodes.scenario.Scenario` — for each step it lets the integrator run
up to the step's time (``hold_until``), so the step's service call acts at exactly
that simulated time — or simply runs for ``duration_s``. Where the integrator stands is
its own report (``/diagnostics`` "integrator: pacing": simulated time, held at the hold),
with the twin's clock as the faster of the two signals.
The result is read back from the bag with :mod:`rotor_twin.io.bag_reader`.
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from rotor_twin.nodes.scenario import Scenario
from rotor_twin.nodes.supervisor import (
    LaunchError,
    NodeDied,
    NodeProcess,
    NodeSet,
    child_env,
    fmt_duration,
    node_command,
)
from rotor_twin.records import FaultFlag

__all__ = ["NODES", "FaultFlag", "LaunchError", "LaunchResult", "NodeDied", "NodeProcess",
           "at_hold", "check_params_file", "child_env", "launch", "node_command",
           "rotor_file_parameters"]

NODES = (  # (node name, console script, module)
    ("integrator", "rotor-twin-integrator", "rotor_twin.nodes.integrator"),
    ("steady_state", "rotor-twin-steady-state", "rotor_twin.nodes.steady_state"),
    ("comparator", "rotor-twin-comparator", "rotor_twin.nodes.comparator"),
    ("recorder", "rotor-twin-recorder", "rotor_twin.nodes.recorder"),
)
#: started with ``foxglove=True`` (after the recorder, stopped with it)
FOXGLOVE_BRIDGE = ("foxglove_bridge", "rotor-twin-foxglove-bridge",
                   "rotor_twin.nodes.foxglove_bridge")
N_PRODUCERS = 3  # the first three are stopped first, the recorder after them
#: The nodes with a ``rotor_file`` parameter (the recorder records whatever it is).
ROTOR_FILE_NODES = ("integrator", "steady_state", "comparator", "foxglove_bridge")
#: Start-up: wall time (s) with no progress at all (no node entered a new phase, no busy
#: node used CPU time, no part of the graph came up) before the launcher gives up. A node
#: that compiles is busy and uses CPU time: it is never cut off, however long it takes.
STARTUP_STALL_S = 90.0
#: Running: wall time (s) without simulated time advancing before the launcher gives up.
RUN_STALL_S = 120.0
#: A service call: wall time (s) without an answer and without the integrator reporting
#: busy work.
SERVICE_STALL_S = 60.0
#: A prediction for a new speed: wall time (s) without it while steady_state is not busy.
PREDICTION_STALL_S = 60.0
#: The comparator / recorder taking the last blocks: wall time (s) without their count
#: advancing.
DRAIN_STALL_S = 30.0
#: Wall time (s) between progress lines of a run.
PROGRESS_PERIOD_S = 10.0


@dataclass
class LaunchResult:
    """What a run did: service calls, predictions seen, faults flagged, the bag read back."""

    bag_dir: Path
    mcap_files: list[Path] = field(default_factory=list)
    topic_counts: dict[str, int] = field(default_factory=dict)
    truncated: bool = False
    predictions: list[tuple[float, float]] = field(default_factory=list)  # (speed, solve s)
    fault_flags: list[FaultFlag] = field(default_factory=list)
    steps: list[tuple[float, str, bool, str]] = field(default_factory=list)
    integrator_blocks: int = -1  # ProbeBlocks the integrator says it published (-1: unknown)
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    startup_s: float = math.nan  # wall time until the node set was up
    repaired: bool = False  # the bag was cut off (recorder died) and reindexed on read-back
    interrupted: bool = False

    def summary(self) -> str:
        lines = [f"twin run: {self.sim_time_s:.2f} s simulated in {self.wall_time_s:.1f} s wall"
                 + ((" (interrupted during start-up)" if math.isnan(self.startup_s)
                     else " (interrupted)") if self.interrupted else "")]
        if self.steps:
            lines.append("scenario steps:")
            for t, what, ok, reason in self.steps:
                lines.append(f"  t = {t:7.3f} s  {what}: "
                             + ("accepted" if ok else f"REFUSED ({reason})"))
        lines.append(f"predictions: {len(self.predictions)}")
        for speed, solve in self.predictions:
            lines.append(f"  {speed:9.3f} rad/s  (solve {1e3 * solve:.1f} ms)")
        lines.append(f"fault reports: {len(self.fault_flags)}")
        for f in self.fault_flags:
            lines.append(f"  t = {f.stamp_s:7.3f} s  {f.kind:11s} at {f.plane:8s} "
                         f"{'RAISED ' if f.active else 'cleared'}  onset {f.onset_s:.3f} s, "
                         f"confidence {f.confidence:.2f}")
        if self.integrator_blocks >= 0:
            lines.append(f"integrator published {self.integrator_blocks} probe blocks")
        lines.append("recorded topics (read back from the bag):")
        for topic, n in sorted(self.topic_counts.items()):
            lines.append(f"  {topic:28s} {n:8d} messages")
        for p in self.mcap_files:
            lines.append(f"MCAP: {p}" + ("  (truncated)" if self.truncated else ""))
        return "\n".join(lines)


def _float(d: dict[str, str], key: str) -> float:
    try:
        return float(d.get(key, "nan"))
    except ValueError:
        return math.nan


def at_hold(clock_s: float, integrator_status: dict[str, str], t_s: float) -> bool:
    """Whether the integrator stands at (or beyond) simulated time ``t_s`` (s): by
    ``/clock``, or by its own report ("integrator: pacing") that it is held at a hold of
    ``t_s`` or later (a lost last ``/clock`` message does not hide the end of a run)."""
    if clock_s >= t_s - 1e-6:
        return True
    return integrator_status.get("held") == "True" and \
        _float(integrator_status, "hold_until_s") >= t_s - 1e-9


def rotor_file_parameters(rotor_file: Path) -> dict[str, dict[str, object]]:
    """Parameters (for :func:`launch`) that point every node of a set at ``rotor_file``."""
    return {name: {"rotor_file": str(rotor_file)} for name in ROTOR_FILE_NODES}


#: One monitor's rclpy context is set up at a time (a fleet starts its twins in threads).
_MONITOR_INIT = threading.Lock()


class _Monitor:
    """The launcher's client node: simulated clock, predictions, fault reports, services."""

    def __init__(self, namespace: str = "/") -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter import Parameter

        from rotor_twin.nodes import common
        from rotor_twin_msgs.msg import FaultReport, HoldUntil, SteadyStatePrediction
        from rotor_twin_msgs.srv import SetFault, SetSpeed

        self.ctx = Context()
        rclpy.init(context=self.ctx, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.node = rclpy.create_node(
            "twin_launcher", namespace=namespace, context=self.ctx,
            cli_args=["--ros-args", "-r", common.CLOCK_REMAP] if namespace != "/" else None,
            parameter_overrides=[Parameter("use_sim_time", Parameter.Type.BOOL, True)])
        self.machine = namespace.strip("/")  # the hardware_id of this twin's diagnostics
        self.topic = self.node.resolve_topic_name  # relative name -> this twin's topic
        self.lock = threading.Lock()
        self.predictions: list[tuple[float, float]] = []
        self.flags: list[FaultFlag] = []
        self.node.create_subscription(SteadyStatePrediction, common.PREDICTION_TOPIC,
                                      self._on_prediction, common.LATCHED_SUB_QOS)
        self.node.create_subscription(FaultReport, common.FAULT_REPORTS_TOPIC, self._on_report,
                                      common.EVENTS_QOS)
        self.integrator_status: dict[str, str] = {}
        self.comparator_status: dict[str, str] = {}
        self.recorder_status: dict[str, str] = {}
        self.node.create_subscription(DiagnosticArray, common.DIAGNOSTICS_TOPIC,
                                      self._on_diagnostics, common.EVENTS_QOS)
        self.HoldUntil = HoldUntil
        self.hold_pub = self.node.create_publisher(HoldUntil, common.HOLD_UNTIL_TOPIC,
                                                   common.LATCHED_QOS)
        self.set_speed = self.node.create_client(SetSpeed, common.SET_SPEED_SERVICE)
        self.set_fault = self.node.create_client(SetFault, common.SET_FAULT_SERVICE)
        self.SetSpeed, self.SetFault = SetSpeed, SetFault
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True, name="launcher-spin")
        self.thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            self.executor.spin()
        except ExternalShutdownException:
            pass

    def _on_prediction(self, msg) -> None:
        with self.lock:
            speed = msg.speeds_rad_s[0] if len(msg.speeds_rad_s) else float("nan")
            self.predictions.append((float(speed), float(msg.solve_time_s)))

    def _on_report(self, msg) -> None:
        with self.lock:
            self.flags.append(FaultFlag.from_msg(msg))

    def _on_diagnostics(self, msg) -> None:
        for st in msg.status:
            if self.machine and st.hardware_id != self.machine:
                continue  # another twin's (/diagnostics is global)
            if st.name == "integrator: pacing":
                with self.lock:
                    self.integrator_status = {kv.key: kv.value for kv in st.values}
            elif st.name == "comparator: input":
                with self.lock:
                    self.comparator_status = {kv.key: kv.value for kv in st.values}
            elif st.name == "recorder: bag":
                with self.lock:
                    self.recorder_status = {kv.key: kv.value for kv in st.values}

    def hold_until(self, t_s: float) -> None:
        """Let the integrator step up to simulated time ``t_s`` (s) and hold there."""
        msg = self.HoldUntil(sim_time_s=float(t_s))
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.hold_pub.publish(msg)

    def missing(self, topics: tuple[str, ...]) -> list[tuple[str, str]]:
        """What is still missing for the set to be up, as (node, what) pairs: the
        recorder listening to the twin topics, the comparator to the probes, steady_state
        to the speed command, the integrator to the hold, its services and /clock; the
        initial speed's prediction received (so none is missed later)."""
        from rotor_twin.nodes import common

        def has(topic: str, node: str) -> bool:
            return any(s.node_name == node and s.node_namespace == self.node.get_namespace()
                       for s in self.node.get_subscriptions_info_by_topic(topic))

        out = []
        unheard = [t for t in topics if not has(t, "recorder")]
        if unheard:
            out.append(("recorder", "subscribe to " + ", ".join(unheard)))
        if not has(common.PROBES_TOPIC, "comparator"):
            out.append(("comparator", f"subscribe to {common.PROBES_TOPIC}"))
        if not has(common.SPEED_COMMAND_TOPIC, "steady_state"):
            out.append(("steady_state", f"subscribe to {common.SPEED_COMMAND_TOPIC}"))
        if not has(common.HOLD_UNTIL_TOPIC, "integrator"):
            out.append(("integrator", f"subscribe to {common.HOLD_UNTIL_TOPIC}"))
        for client in (self.set_speed, self.set_fault):
            if not client.service_is_ready():
                out.append(("integrator", f"offer {client.srv_name}"))
        if self.node.count_publishers(common.CLOCK_TOPIC) == 0:
            out.append(("integrator", f"publish {common.CLOCK_TOPIC}"))
        if not self.has_prediction():
            out.append(("steady_state", "publish the prediction for the initial speed"))
        return out

    def ready(self, topics: tuple[str, ...]) -> bool:
        return not self.missing(topics)

    def has_prediction(self) -> bool:
        """The prediction for the initial speed has arrived (so none is missed later)."""
        with self.lock:
            return bool(self.predictions)

    def sim_time_s(self) -> float:
        """Simulated time (s) by ``/clock``."""
        return self.node.get_clock().now().nanoseconds * 1e-9

    def where(self) -> float:
        """Simulated time (s) the integrator has reached: the later of ``/clock`` and its
        own report (a lost last ``/clock`` does not hide the end of a run)."""
        with self.lock:
            st = dict(self.integrator_status)
        times = [self.sim_time_s(), _float(st, "sim_time_s")]
        if st.get("held") == "True":  # held at its hold: every block up to it is stepped
            times.append(_float(st, "hold_until_s"))  # (/clock waits for the consumers)
        return max(t for t in times if math.isfinite(t))

    def reached(self, t_s: float) -> bool:
        """Whether the integrator stands at (or beyond) simulated time ``t_s``."""
        with self.lock:
            st = dict(self.integrator_status)
        return at_hold(self.sim_time_s(), st, t_s)

    def close(self) -> None:
        import rclpy

        self.executor.shutdown(timeout_sec=2.0)
        self.thread.join(timeout=5.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


class _Run:
    """One run of the set once it is up: holds, steps, waits on progress."""

    def __init__(self, monitor: _Monitor, nodes: NodeSet, say: Callable[[str], None],
                 end_s: float | None) -> None:
        self.monitor, self.nodes, self.say, self.end_s = monitor, nodes, say, end_s
        self.wall0 = time.monotonic()
        self.line_at = time.monotonic()
        self.sim_mark = monitor.where()

    def _advanced(self) -> bool:
        t = self.monitor.where()
        if t <= self.sim_mark + 1e-9:
            return False
        self.sim_mark = t
        now = time.monotonic()
        if now - self.line_at >= PROGRESS_PERIOD_S:
            self.line_at = now
            of = f" of {self.end_s:g} s ({100 * t / self.end_s:.0f} %)" \
                if self.end_s and math.isfinite(self.end_s) else ""
            self.say(f"t = {t:.2f} s simulated{of}, {t / max(now - self.wall0, 1e-9):.1f}x "
                     "real time")
        return True

    def to(self, t_s: float) -> bool:
        """Let the integrator run to simulated time ``t_s``; False if a stop came first."""
        self.monitor.hold_until(t_s)

        def missing() -> list[tuple[str, str]]:
            if self.monitor.reached(t_s):
                return []
            return [("integrator", f"simulated time to reach {t_s:g} s "
                                   f"(at {self.monitor.where():.3f} s)")]

        return self.nodes.wait(missing, stall_s=RUN_STALL_S, progress=self._advanced,
                               what=f"simulated time stopped short of {t_s:g} s",
                               context=f"while running to t = {t_s:g} s simulated")

    def call(self, client, request, what: str):
        """A service call, waited on as long as it is answered or the integrator works;
        None if a stop came first."""
        ctx = f"during {what}"
        if not self.nodes.wait(client.service_is_ready, stall_s=SERVICE_STALL_S,
                               what=f"service {client.srv_name} went away", context=ctx):
            return None
        future = client.call_async(request)
        if not self.nodes.wait(
                future.done, stall_s=SERVICE_STALL_S, context=ctx,
                what=f"service {client.srv_name} did not answer ({what})",
                progress=lambda: self.nodes.busy_progress("integrator", 5.0)):
            return None
        return future.result()

    def prediction(self, speed: float) -> None:
        """Hold until steady_state's prediction for ``speed`` is out (in fast mode the
        comparator would otherwise reach the new speed's windows before it); going on
        with a warning if steady_state stops working without one."""
        mon = self.monitor

        def have() -> bool:
            with mon.lock:
                return any(abs(p[0] - speed) <= 1e-6 for p in mon.predictions)

        ok = self.nodes.wait(have, stall_s=PREDICTION_STALL_S, fail=False,
                             what=f"prediction for {speed:g} rad/s",
                             context=f"waiting for the prediction at {speed:g} rad/s",
                             progress=lambda: self.nodes.busy_progress("steady_state", 5.0))
        if not ok and not self.nodes.stop.is_set():
            self.say(f"warning: no prediction for {speed:g} rad/s from steady_state "
                     f"(see {self.nodes['steady_state'].log_path}); going on")


def launch(config: Path, *, output_dir: Path | None = None, duration_s: float | None = None,
           scenario: Scenario | None = None, mode: str | None = None,
           namespace: str = "rotor", foxglove: bool = False,
           parameters: dict[str, dict[str, object]] | None = None,
           stop: threading.Event | None = None,
           progress: Callable[[str], None] = print) -> LaunchResult:
    """Run the node set in ``namespace`` (every topic and service under it, /diagnostics
    global) until the scenario ends, ``duration_s`` of simulated time has passed, or
    SIGINT/SIGTERM; stop it cleanly and return what happened. ``foxglove``: also start
    the Foxglove bridge (stopped with the recorder). ``parameters``: node name ->
    parameters set over the params file's (e.g. :func:`rotor_file_parameters`).
    ``stop``: the caller's stop request (a fleet's supervisor, :mod:`rotor_twin.nodes.fleet`,
    which then owns SIGINT/SIGTERM); without it the launcher installs its own handlers.

    Raises :class:`LaunchError` (a node died: :class:`NodeDied`; or something stopped
    making progress) after stopping the others and closing the bag; its ``result`` holds
    what the run got to."""
    from rotor_twin.nodes import common

    namespace = common.normalize_namespace(namespace)
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    out = Path(output_dir or Path("runs") / f"twin_{stamp}")
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    bag_dir = out / "bag"
    result = LaunchResult(bag_dir=bag_dir)
    mode = mode or (scenario.mode if scenario else None)
    overrides = {"integrator": {"wait_for_subscribers": 2, "wait_for_start": True},
                 "recorder": {"bag_dir": str(bag_dir)}}
    for name, params in (parameters or {}).items():
        overrides.setdefault(name, {}).update(params)
    if mode:
        overrides["integrator"]["mode"] = mode
        overrides.setdefault("comparator", {})["mode"] = mode  # holds for severity fits
    if scenario:
        overrides["integrator"]["max_real_time_factor"] = scenario.max_real_time_factor
        if scenario.initial_speed_rad_s is not None:
            overrides["integrator"]["initial_speed_rad_s"] = scenario.initial_speed_rad_s

    previous = {}
    if stop is None:
        stop = threading.Event()
        previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT,
                                                                         signal.SIGTERM)}
    env = child_env(logs)
    nodes = NodeSet([], say=progress, stop=stop)
    monitor: _Monitor | None = None
    failure: LaunchError | None = None
    t_wall = time.monotonic()
    try:
        for name, script, module in NODES + ((FOXGLOVE_BRIDGE,) if foxglove else ()):
            cmd = node_command(script, module) + ["--ros-args", "--params-file", str(config)]
            cmd += common.namespace_args(namespace)
            for k, v in overrides.get(name, {}).items():
                cmd += ["-p", f"{k}:={_param_text(v)}"]
            nodes.add(NodeProcess(name, cmd, logs / f"{name}.log", env))
        progress(f"started {', '.join(p.name for p in nodes.procs)} (logs: {logs})")
        with _MONITOR_INIT:
            monitor = _Monitor(namespace)
        up = nodes.wait(lambda: monitor.missing(common.TWIN_TOPICS),
                        stall_s=STARTUP_STALL_S, what="the node set did not come up",
                        context="while the node set was starting")
        nodes.announce_phases = False
        if up:
            result.startup_s = time.monotonic() - t_wall
            progress(f"node set up in {fmt_duration(result.startup_s)}; recorder listening"
                     + (f"; running scenario {scenario.name!r}" if scenario else ""))
            _run(monitor, nodes, progress, result, scenario, duration_s)
        result.interrupted = stop.is_set()
        result.sim_time_s = monitor.where()
        if up:
            _finish(monitor, nodes, result, scenario)
    except LaunchError as exc:
        failure = exc
    finally:
        nodes.stop_all(N_PRODUCERS)
        if monitor is not None:
            with monitor.lock:
                result.predictions = list(monitor.predictions)
                result.fault_flags = list(monitor.flags)
            if failure is not None:
                result.sim_time_s = monitor.where()
            monitor.close()
        for s, h in previous.items():
            signal.signal(s, h)
    result.wall_time_s = time.monotonic() - t_wall
    _read_back(result, quiet=failure is not None)
    if failure is not None:
        failure.args = (f"{failure}\n{_after_failure(result, nodes)}",)
        failure.result = result
        raise failure
    return result


def _run(monitor: _Monitor, nodes: NodeSet, say: Callable[[str], None],
         result: LaunchResult, scenario: Scenario | None, duration_s: float | None) -> None:
    """The scenario's steps, or ``duration_s``, or until a stop."""
    if scenario:
        run = _Run(monitor, nodes, say, scenario.end_s)
        for step in scenario.steps:
            if not run.to(step.at_s):
                return
            ok, reason = _execute(run, step)
            if ok is None:  # stopped while calling
                return
            if ok and step.action == "set_speed":
                run.prediction(step.args["target_rad_s"])
            now = monitor.where()
            result.steps.append((now, step.describe(), ok, reason))
            say(f"t = {now:7.3f} s  {step.describe()}" + ("" if ok else f": refused ({reason})"))
            if step.action == "stop":
                return
    elif duration_s is not None:
        _Run(monitor, nodes, say, duration_s).to(duration_s)
    else:
        run = _Run(monitor, nodes, say, None)
        monitor.hold_until(math.inf)
        while not nodes.stop.is_set():
            nodes.check("while running")
            run._advanced()
            time.sleep(0.1)


def _finish(monitor: _Monitor, nodes: NodeSet, result: LaunchResult,
            scenario: Scenario | None) -> None:
    """Let in-flight predictions arrive, read the integrator's final count, and let the
    comparator and the recorder take every block published, before the set is stopped."""
    from rotor_twin.nodes import common

    mon = monitor
    accepted = [s for s, r in zip([s for s in (scenario.steps if scenario else [])],
                                  result.steps, strict=False) if r[2]]
    wanted = {round(s.args["target_rad_s"], 6) for s in accepted if s.action == "set_speed"}

    def predicted() -> bool:
        with mon.lock:
            return wanted <= {round(p[0], 6) for p in mon.predictions}

    nodes.wait(predicted, stall_s=PREDICTION_STALL_S, fail=False, what="predictions",
               context="after the run", progress=lambda: nodes.busy_progress("steady_state",
                                                                            5.0))

    # the integrator is held at the end time: its count of published blocks is final
    # once a pacing status from the hold has arrived
    def integrator_final() -> bool:
        with mon.lock:
            st = dict(mon.integrator_status)
        if st.get("held") == "True" and max(_float(st, "sim_time_s"), _float(
                st, "hold_until_s")) >= result.sim_time_s - 1e-3:
            result.integrator_blocks = int(st["blocks_published"])
            return True
        return False

    nodes.wait(integrator_final, stall_s=10.0, fail=False, what="integrator's count",
               context="after the run")
    if result.integrator_blocks < 0:
        return

    def counter(get: Callable[[], int]) -> Callable[[], bool]:
        last = [get()]

        def moved() -> bool:
            now = get()
            if now != last[0]:
                last[0] = now
                return True
            return False
        return moved

    def comparator_blocks() -> int:
        with mon.lock:
            return int(mon.comparator_status.get("blocks", "-1"))

    def recorder_blocks() -> int:
        with mon.lock:
            return int(mon.recorder_status.get(f"count {mon.topic(common.PROBES_TOPIC)}", "-1"))

    def recorder_reports() -> int:
        with mon.lock:
            key = f"count {mon.topic(common.FAULT_REPORTS_TOPIC)}"
            return int(mon.recorder_status.get(key, "0"))

    # the comparator takes every block (keep-all) and may lag in fast mode: let it finish
    # the blocks published before stopping it; likewise the recorder (keep-all): every
    # block and every fault report written
    nodes.wait(lambda: comparator_blocks() >= result.integrator_blocks,
               stall_s=DRAIN_STALL_S, fail=False, what="comparator's blocks",
               context="while the comparator took the last blocks",
               progress=counter(comparator_blocks))
    nodes.wait(lambda: recorder_blocks() >= result.integrator_blocks
               and recorder_reports() >= len(mon.flags),
               stall_s=DRAIN_STALL_S, fail=False, what="recorder's blocks",
               context="while the recorder took the last blocks",
               progress=counter(recorder_blocks))


def _param_text(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _execute(run: _Run, step) -> tuple[bool | None, str]:
    """A scenario step's service call: (accepted, reason); (None, "") if stopped."""
    from diagnostic_msgs.msg import KeyValue

    mon = run.monitor
    if step.action == "stop":
        return True, ""
    if step.action == "set_speed":
        req = mon.SetSpeed.Request(target_rad_s=step.args["target_rad_s"],
                                   ramp_rad_s2=step.args["ramp_rad_s2"],
                                   source=f"{mon.node.get_fully_qualified_name()}: "
                                          f"scenario step at {step.at_s:g} s")
        res = run.call(mon.set_speed, req, step.describe())
    else:
        req = mon.SetFault.Request(
            name=step.args["name"], kind=step.args["kind"],
            action=getattr(mon.SetFault.Request, f"ACTION_{step.args['action'].upper()}"),
            parameters=[KeyValue(key=k, value=v) for k, v in step.args["parameters"].items()])
        res = run.call(mon.set_fault, req, step.describe())
    if res is None:
        return None, ""
    return bool(res.accepted), str(res.reason)


def _after_failure(result: LaunchResult, nodes: NodeSet) -> str:
    """What a failed run leaves: the others stopped, the bag and what it holds."""
    n = sum(result.topic_counts.values())
    blocks = sum(c for t, c in result.topic_counts.items() if t.rsplit("/", 1)[-1] == "probes")
    if result.mcap_files:
        bag = (f"the bag {result.bag_dir} holds {n} messages ({blocks} probe blocks)"
               + (", cut short (truncated)" if result.truncated else
                  ", cut short and repaired (reindexed)" if result.repaired else
                  ", closed complete"))
    else:
        bag = f"no bag was written ({result.bag_dir})"
    ended = [f"{p.name} {p.exit_description()}" for p in nodes.procs]
    where = (f"the set did not come up; stopped after {fmt_duration(result.wall_time_s)}"
             if math.isnan(result.startup_s) else
             f"the run stopped at t = {result.sim_time_s:.3f} s simulated after "
             f"{fmt_duration(result.wall_time_s)}")
    return f"{where}; nodes: {', '.join(ended)}; {bag}"


def _read_back(result: LaunchResult, quiet: bool = False) -> None:
    from rotor_twin.io.bag_reader import BagError, open_bag
    from rotor_twin.io.reindex import repair_for_tools

    # a recorder that died leaves a cut-off bag: index it for every reader (io/reindex.py)
    report = repair_for_tools(result.bag_dir, say=lambda s: print(f"rotor-twin launch: {s}",
                                                                  file=sys.stderr))
    result.repaired = bool(report is not None and report.repaired)
    try:
        with open_bag(result.bag_dir) as bag:
            result.mcap_files = bag.files
            result.truncated = bag.truncated
            result.topic_counts = {t: s.message_count for t, s in bag.topics().items()}
    except BagError as exc:
        result.topic_counts = {}
        if not quiet:
            print(f"rotor-twin launch: warning: cannot read the bag back: {exc}",
                  file=sys.stderr)


def check_params_file(path: Path) -> None:
    """The params file is a readable YAML mapping of node names (UserError otherwise):
    refused here in one line rather than by every node's ROS argument parser."""
    import yaml

    from rotor_twin.errors import UserError
    from rotor_twin.io.yaml_reader import TextFileError, describe_yaml_error, load_yaml, read_text

    try:
        data = load_yaml(read_text(path, what="params file"))
    except TextFileError as exc:
        raise UserError(str(exc)) from None
    except yaml.YAMLError as exc:
        where, problem = describe_yaml_error(exc)
        raise UserError(f"{path}: {where}: {problem}") from None
    if not isinstance(data, dict) or not all(
            isinstance(v, dict) and isinstance(v.get("ros__parameters", {}), dict)
            for v in data.values()):
        raise UserError(f"{path}: not a ROS 2 params file (node name -> ros__parameters: "
                        "{name: value})")
