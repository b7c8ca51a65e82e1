"""Bring-up of the twin's node set (there is no ros2 launch in the wheels).

:func:`launch` starts integrator, steady_state, comparator and recorder as separate
processes (their console scripts, ``--ros-args --params-file <config>``), each in its own
process group with its log in ``<output>/logs``. SIGINT/SIGTERM to the launcher stop the
set in order: first the producers, then the recorder, so the bag is closed complete.
A client node in the launcher process (``twin_launcher``, on simulated time) waits until
the recorder listens to every twin topic, the comparator and steady_state nodes to their
inputs and the integrator to ``hold_until``; the integrator (``wait_for_start``)
holds simulated time at 0 until then. It then runs a
:class:`~rotor_twin.nodes.scenario.Scenario` — for each step it lets the integrator run
up to the step's time (``hold_until``), so the step's service call acts at exactly
that simulated time — or simply runs for ``duration_s``.
The result is read back from the bag with :mod:`rotor_twin.io.bag_reader`.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from rotor_twin.errors import RotorTwinError
from rotor_twin.nodes.loopback import loopback_env
from rotor_twin.nodes.scenario import Scenario
from rotor_twin.records import FaultFlag

NODES = (  # (node name, console script, module)
    ("integrator", "rotor-twin-integrator", "rotor_twin.nodes.integrator"),
    ("steady_state", "rotor-twin-steady-state", "rotor_twin.nodes.steady_state"),
    ("comparator", "rotor-twin-comparator", "rotor_twin.nodes.comparator"),
    ("recorder", "rotor-twin-recorder", "rotor_twin.nodes.recorder"),
)
#: started with ``foxglove=True`` (after the recorder, stopped with it)
FOXGLOVE_BRIDGE = ("foxglove_bridge", "rotor-twin-foxglove-bridge",
                   "rotor_twin.nodes.foxglove_bridge")
STARTUP_TIMEOUT_S = 90.0
STEP_TIMEOUT_S = 120.0  # wall time allowed for simulated time to reach one step
DRAIN_TIMEOUT_S = 60.0  # wall time allowed for comparator/recorder to take the last blocks
PREDICTION_TIMEOUT_S = 60.0  # wall time a scenario waits for the new speed's prediction


class LaunchError(RotorTwinError, RuntimeError):
    """The node set could not be started or died; the message says which node and why."""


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
    interrupted: bool = False

    def summary(self) -> str:
        lines = [f"twin run: {self.sim_time_s:.2f} s simulated in {self.wall_time_s:.1f} s wall"
                 + (" (interrupted)" if self.interrupted else "")]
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


def child_env() -> dict[str, str]:
    """The node processes' environment: loopback DDS, message packages findable.

    With no ``ROS_DOMAIN_ID`` set, the launcher picks one of its own (also for its own
    in-process scenario node), so the twin does not meet other ROS graphs."""
    os.environ.setdefault("ROS_DOMAIN_ID", str(os.getpid() % 101 + 1))
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    prefixes = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in prefixes:
        prefixes.append(sys.prefix)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join(prefixes)
    env.setdefault("PYTHONUNBUFFERED", "1")
    env.update(loopback_env(env))  # DDS on 127.0.0.1 / shared memory only (nodes/loopback.py)
    return env


def node_command(script: str, module: str) -> list[str]:
    """The node's console script next to this interpreter, else ``python -m module``."""
    exe = Path(sys.executable).parent / script
    if exe.is_file() and os.access(exe, os.X_OK):
        return [str(exe)]
    found = shutil.which(script)
    if found and Path(found).parent == Path(sys.executable).parent:
        return [found]
    return [sys.executable, "-m", module]


class NodeProcess:
    """One node running as a child process in its own process group."""

    def __init__(self, name: str, cmd: list[str], log_path: Path, env: dict[str, str]):
        self.name, self.cmd, self.log_path = name, cmd, log_path
        self.log = open(log_path, "wb")  # noqa: SIM115 (closed in wait)
        self.proc = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, env=env,
                                     stdin=subprocess.DEVNULL, start_new_session=True)

    def alive(self) -> bool:
        return self.proc.poll() is None

    def signal(self, sig: int) -> None:
        if self.alive():
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, timeout_s: float) -> int:
        """SIGINT, then SIGTERM, then SIGKILL; the exit status."""
        for sig, wait in ((signal.SIGINT, timeout_s), (signal.SIGTERM, 5.0),
                          (signal.SIGKILL, 5.0)):
            self.signal(sig)
            try:
                rc = self.proc.wait(timeout=wait)
                break
            except subprocess.TimeoutExpired:
                continue
        else:
            rc = self.proc.wait()
        self.log.close()
        return rc

    def tail(self, n: int = 15) -> str:
        try:
            lines = self.log_path.read_text(errors="replace").splitlines()[-n:]
        except OSError:
            return ""
        return "\n".join("    " + s for s in lines)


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

    def ready(self, topics: tuple[str, ...]) -> bool:
        """Every node listens: recorder to the twin topics, comparator to the probes,
        steady_state to the speed command, integrator to the hold; services up; the
        initial speed's prediction received."""
        from rotor_twin.nodes import common

        def has(topic: str, node: str) -> bool:
            return any(s.node_name == node and s.node_namespace == self.node.get_namespace()
                       for s in self.node.get_subscriptions_info_by_topic(topic))

        return (self.recorder_listening(topics) and has(common.PROBES_TOPIC, "comparator")
                and has(common.SPEED_COMMAND_TOPIC, "steady_state")
                and has(common.HOLD_UNTIL_TOPIC, "integrator")
                and self.set_speed.service_is_ready() and self.set_fault.service_is_ready()
                and self.node.count_publishers(common.CLOCK_TOPIC) > 0
                and self.has_prediction())

    def has_prediction(self) -> bool:
        """The prediction for the initial speed has arrived (so none is missed later)."""
        with self.lock:
            return bool(self.predictions)

    def sim_time_s(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def recorder_listening(self, topics: tuple[str, ...]) -> bool:
        for t in topics:
            subs = self.node.get_subscriptions_info_by_topic(t)
            if not any(s.node_name == "recorder" and
                       s.node_namespace == self.node.get_namespace() for s in subs):
                return False
        return True

    def call(self, client, request, timeout_s: float = 30.0):
        if not client.wait_for_service(timeout_sec=timeout_s):
            raise LaunchError(f"service {client.srv_name} not available")
        future = client.call_async(request)
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout_s):
            raise LaunchError(f"service {client.srv_name} did not answer in {timeout_s:g} s")
        return future.result()

    def close(self) -> None:
        import rclpy

        self.executor.shutdown(timeout_sec=2.0)
        self.thread.join(timeout=5.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.ctx)


def launch(config: Path, *, output_dir: Path | None = None, duration_s: float | None = None,
           scenario: Scenario | None = None, mode: str | None = None,
           namespace: str = "rotor", foxglove: bool = False,
           progress=print) -> LaunchResult:
    """Run the node set in ``namespace`` (every topic and service under it, /diagnostics
    global) until the scenario ends, ``duration_s`` of simulated time has passed, or
    SIGINT/SIGTERM; stop it cleanly and return what happened. ``foxglove``: also start
    the Foxglove bridge (stopped with the recorder)."""
    from rotor_twin.nodes import common

    namespace = common.normalize_namespace(namespace)
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    out = Path(output_dir or Path("runs") / f"twin_{stamp}")
    (out / "logs").mkdir(parents=True, exist_ok=True)
    bag_dir = out / "bag"
    result = LaunchResult(bag_dir=bag_dir)
    mode = mode or (scenario.mode if scenario else None)
    overrides = {"integrator": {"wait_for_subscribers": 2, "wait_for_start": True},
                 "recorder": {"bag_dir": str(bag_dir)}}
    if mode:
        overrides["integrator"]["mode"] = mode
    if scenario:
        overrides["integrator"]["max_real_time_factor"] = scenario.max_real_time_factor
        if scenario.initial_speed_rad_s is not None:
            overrides["integrator"]["initial_speed_rad_s"] = scenario.initial_speed_rad_s

    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT,
                                                                     signal.SIGTERM)}
    env = child_env()
    procs: list[NodeProcess] = []
    monitor: _Monitor | None = None
    t_wall = time.monotonic()
    try:
        for name, script, module in NODES + ((FOXGLOVE_BRIDGE,) if foxglove else ()):
            cmd = node_command(script, module) + ["--ros-args", "--params-file", str(config)]
            cmd += common.namespace_args(namespace)
            for k, v in overrides.get(name, {}).items():
                cmd += ["-p", f"{k}:={_param_text(v)}"]
            procs.append(NodeProcess(name, cmd, out / "logs" / f"{name}.log", env))
        progress(f"started {', '.join(p.name for p in procs)} (logs: {out / 'logs'})")
        monitor = _Monitor(namespace)

        def check() -> None:
            for p in procs:
                if not p.alive():
                    raise LaunchError(f"node {p.name} exited with status {p.proc.returncode}:"
                                      f"\n{p.tail()}")

        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        while not monitor.ready(common.TWIN_TOPICS):
            check()
            if stop.is_set():
                break
            if time.monotonic() > deadline:
                raise LaunchError(f"the node set did not come up within {STARTUP_TIMEOUT_S:g} s")
            time.sleep(0.05)
        progress("node set up; recorder listening" + (f"; running scenario {scenario.name!r}"
                                                      if scenario else ""))

        def wait_sim(t_s: float) -> bool:
            monitor.hold_until(t_s)
            limit = time.monotonic() + STEP_TIMEOUT_S
            while monitor.sim_time_s() < t_s - 1e-6:
                check()
                if stop.is_set():
                    return False
                if time.monotonic() > limit:
                    raise LaunchError(f"simulated time did not reach {t_s:g} s "
                                      f"(at {monitor.sim_time_s():.3f} s)")
                time.sleep(0.005)
            return True

        if scenario:
            for step in scenario.steps:
                if not wait_sim(step.at_s):
                    break
                ok, reason = _execute(monitor, step)
                if ok and step.action == "set_speed":
                    # hold simulated time until the healthy prediction for the new speed
                    # is out: in fast mode the comparator would otherwise reach the new
                    # speed's windows before the prediction it compares them with
                    _wait_prediction(monitor, step.args["target_rad_s"], check, stop)
                now = monitor.sim_time_s()
                result.steps.append((now, step.describe(), ok, reason))
                progress(f"t = {now:7.3f} s  {step.describe()}"
                         + ("" if ok else f": refused ({reason})"))
                if step.action == "stop":
                    break
        elif duration_s is not None:
            wait_sim(duration_s)
        else:
            monitor.hold_until(float("inf"))
            while not stop.is_set():
                check()
                time.sleep(0.1)
        result.interrupted = stop.is_set()
        result.sim_time_s = monitor.sim_time_s()
        # let in-flight predictions for the commanded speeds arrive before stopping
        wanted = {round(s.args["target_rad_s"], 6) for s, r in zip(
            [s for s in (scenario.steps if scenario else []) if s.action != "stop"],
            [r for r in result.steps if r[1] != "stop"], strict=False)
            if s.action == "set_speed" and r[2]}
        mon = monitor

        def predicted() -> bool:
            with mon.lock:
                return wanted <= {round(p[0], 6) for p in mon.predictions}

        _poll_until(predicted, 30.0, stop)

        # the integrator is held at the end time: its count of published blocks is final
        # once a pacing status from the hold has arrived
        def integrator_final() -> bool:
            with mon.lock:
                st = dict(mon.integrator_status)
            if st.get("held") == "True" and \
                    float(st.get("sim_time_s", "nan")) >= result.sim_time_s - 1e-3:
                result.integrator_blocks = int(st["blocks_published"])
                return True
            return False

        _poll_until(integrator_final, 5.0)

        # the comparator takes every block (keep-all) and may lag in fast mode: let it
        # finish the blocks published before stopping it
        def comparator_drained() -> bool:
            with mon.lock:
                return int(mon.comparator_status.get("blocks", "-1")) >= \
                    result.integrator_blocks

        # likewise the recorder (keep-all): every block and every fault report written
        def recorder_drained() -> bool:
            with mon.lock:
                st = dict(mon.recorder_status)
                n_reports = len(mon.flags)
            return int(st.get(f"count {mon.topic(common.PROBES_TOPIC)}", "-1")) >= \
                result.integrator_blocks and \
                int(st.get(f"count {mon.topic(common.FAULT_REPORTS_TOPIC)}", "0")) >= n_reports

        if result.integrator_blocks >= 0:
            _poll_until(comparator_drained, DRAIN_TIMEOUT_S, stop)
            _poll_until(recorder_drained, DRAIN_TIMEOUT_S, stop)
    finally:
        # producers first, then the recorder (it drains what is still in flight)
        for p in procs[:3]:
            p.signal(signal.SIGINT)
        for p in procs[:3]:
            p.stop(timeout_s=10.0)
        for p in procs[3:]:
            p.stop(timeout_s=20.0)
        if monitor is not None:
            with monitor.lock:
                result.predictions = list(monitor.predictions)
                result.fault_flags = list(monitor.flags)
            monitor.close()
        for s, h in previous.items():
            signal.signal(s, h)
    result.wall_time_s = time.monotonic() - t_wall
    _read_back(result)
    return result


def _poll_until(cond, timeout_s: float, stop: threading.Event | None = None,
                period_s: float = 0.05) -> bool:
    """Poll ``cond()`` until it holds, ``timeout_s`` passes or ``stop`` is set."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not (stop is not None and stop.is_set()):
        if cond():
            return True
        time.sleep(period_s)
    return False


def _wait_prediction(monitor: _Monitor, speed: float, check, stop: threading.Event) -> None:
    deadline = time.monotonic() + PREDICTION_TIMEOUT_S
    while not stop.is_set() and time.monotonic() < deadline:
        check()
        with monitor.lock:
            if any(abs(p[0] - speed) <= 1e-6 for p in monitor.predictions):
                return
        time.sleep(0.01)


def _param_text(v: object) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _execute(monitor: _Monitor, step) -> tuple[bool, str]:
    from diagnostic_msgs.msg import KeyValue

    if step.action == "stop":
        return True, ""
    if step.action == "set_speed":
        req = monitor.SetSpeed.Request(target_rad_s=step.args["target_rad_s"],
                                       ramp_rad_s2=step.args["ramp_rad_s2"],
                                       source=f"{monitor.node.get_fully_qualified_name()}: "
                                              f"scenario step at {step.at_s:g} s")
        res = monitor.call(monitor.set_speed, req)
    else:
        req = monitor.SetFault.Request(
            name=step.args["name"], kind=step.args["kind"],
            action=getattr(monitor.SetFault.Request, f"ACTION_{step.args['action'].upper()}"),
            parameters=[KeyValue(key=k, value=v) for k, v in step.args["parameters"].items()])
        res = monitor.call(monitor.set_fault, req)
    return bool(res.accepted), str(res.reason)


def _read_back(result: LaunchResult) -> None:
    from rotor_twin.io.bag_reader import BagError, open_bag
    from rotor_twin.io.reindex import repair_for_tools

    # a recorder that died leaves a cut-off bag: index it for every reader (io/reindex.py)
    repair_for_tools(result.bag_dir, say=lambda s: print(f"rotor-twin launch: {s}",
                                                         file=sys.stderr))
    try:
        with open_bag(result.bag_dir) as bag:
            result.mcap_files = bag.files
            result.truncated = bag.truncated
            result.topic_counts = {t: s.message_count for t, s in bag.topics().items()}
    except BagError as exc:
        result.topic_counts = {}
        print(f"rotor-twin launch: warning: cannot read the bag back: {exc}", file=sys.stderr)
