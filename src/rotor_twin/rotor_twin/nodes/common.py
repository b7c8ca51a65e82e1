"""ROS plumbing shared by the twin's nodes: topic names, QoS, stamps, diagnostics, spinning."""

from __future__ import annotations

import array
import faulthandler
import os
import signal
import sys
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import (
    ExternalShutdownException,
    MultiThreadedExecutor,
    SingleThreadedExecutor,
)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)
from rclpy.signals import SignalHandlerOptions

from rotor_twin.errors import RotorTwinError
from rotor_twin.nodes import status
from rotor_twin.nodes.loopback import apply_loopback_profile

# ---------------------------------------------------------------- names
# Every topic and service of a twin is relative: it resolves in the nodes' namespace, so
# one twin per machine runs side by side with others in one graph (``rotor-twin launch
# --namespace m1``, or ``--ros-args -r __ns:=/m1`` on each node). The launcher's default
# namespace is ``rotor`` (``/rotor/probes``); a node started alone in the root namespace
# uses ``/probes``. Only ``/diagnostics`` is global (REP-107), each status's hardware_id
# naming the machine. ``clock`` is the twin's own simulated clock (``/clock`` in the root
# namespace): nodes on ``use_sim_time`` in a namespace follow it through the remap
# ``/clock:=clock`` (:data:`CLOCK_REMAP`, which the launcher adds).
PROBES_TOPIC = "probes"
PREDICTION_TOPIC = "prediction"
#: rotor_twin_msgs/SpeedCommand, latched: the command the integrator acts on.
SPEED_COMMAND_TOPIC = "speed_command"
FAULT_REPORTS_TOPIC = "fault_reports"
DIAGNOSTICS_TOPIC = "/diagnostics"
CLOCK_TOPIC = "clock"
#: Simulated time the integrator may step up to (rotor_twin_msgs/HoldUntil, latched); a
#: scenario runner uses it to hold the twin until it is ready and at each step's time.
HOLD_UNTIL_TOPIC = "hold_until"
#: How far each consumer of the probe blocks has got (rotor_twin_msgs/Progress): in fast
#: mode the integrator publishes a block only when the consumers it paces with took the
#: previous one, so every node works within one block of the simulated clock.
PROGRESS_TOPIC = "progress"
SET_SPEED_SERVICE = "set_speed"
SET_FAULT_SERVICE = "set_fault"
TWIN_TOPICS = (PROBES_TOPIC, PREDICTION_TOPIC, SPEED_COMMAND_TOPIC, FAULT_REPORTS_TOPIC,
               DIAGNOSTICS_TOPIC)
#: The launcher's namespace when none is given.
DEFAULT_NAMESPACE = "rotor"
#: Remap rule that points a node's time source (``/clock``) at its twin's clock.
CLOCK_REMAP = "/clock:=clock"


def namespace_args(namespace: str) -> list[str]:
    """``--ros-args`` rules that put a node into ``namespace`` (with its twin's clock);
    none for the root namespace."""
    ns = normalize_namespace(namespace)
    return [] if ns == "/" else ["-r", f"__ns:={ns}", "-r", CLOCK_REMAP]


def normalize_namespace(namespace: str) -> str:
    """``m1`` / ``/plant/m1/`` -> ``/m1`` / ``/plant/m1``; "" -> "/" (checked: ROS names)."""
    ns = "/" + "/".join(p for p in str(namespace).split("/") if p)
    for part in ns.strip("/").split("/"):
        if part and not (part[0].isalpha() or part[0] == "_") or \
                not all(c.isalnum() or c == "_" for c in part):
            raise ValueError(f"namespace {namespace!r} is not a ROS name: each part must be "
                             "letters, digits and underscores, not starting with a digit")
    return ns


def machine_name(node: Node, fallback: str) -> str:
    """The machine a node serves: its namespace without the leading slash (``m1``,
    ``plant/m1``), or ``fallback`` (the rotor file's name) in the root namespace. It is
    the hardware_id of the node's diagnostics and the ``machine`` field of its messages."""
    ns = node.get_namespace().strip("/")
    return ns or fallback


# ---------------------------------------------------------------- QoS
#: Probe blocks: reliable, keep all. In fast mode the integrator outruns its consumers for
#: a while; with a fixed depth the writer would overwrite blocks a reader has not yet
#: acknowledged (lost blocks, gaps in the bag). Keep-all queues them instead.
PROBES_PUB_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE,
                            history=HistoryPolicy.KEEP_ALL)
#: Consumers that may drop blocks (the comparator) subscribe with sensor-data QoS.
PROBES_SUB_QOS = qos_profile_sensor_data
#: Latched state (speed command, current prediction): reliable + transient_local.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Subscribers to latched topics keep a history, so back-to-back updates are not merged.
LATCHED_SUB_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Events (fault reports, diagnostics).
EVENTS_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
#: /clock: reliable, keep all, so a reliable keep-all reader (the recorder, which dates
#: every message by the clock of its publication) gets every tick; the nodes' own time
#: sources subscribe best effort, depth 1, and never hold the writer back.
CLOCK_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       history=HistoryPolicy.KEEP_ALL)
#: A clock reader that must see every tick, in order.
CLOCK_ALL_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                           history=HistoryPolicy.KEEP_ALL)
#: Progress reports (small, frequent; a newer one supersedes the older).
PROGRESS_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE)
#: The twin's services (set_speed, set_fault): reliable, keep all. The default services
#: profile keeps 10 requests: calls sent faster than the node answers them (a burst while
#: it steps) would be dropped unanswered, the callers left waiting for ever.
SERVICES_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                          history=HistoryPolicy.KEEP_ALL)


# ---------------------------------------------------------------- conversions
def stamp(t_s: float) -> Time:
    """builtin_interfaces/Time of a simulated time in seconds (>= 0)."""
    ns = int(round(t_s * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_s(t: Time) -> float:
    return t.sec + 1e-9 * t.nanosec


def doubles(x: np.ndarray) -> array.array:
    """A float64 ``array.array`` (what rclpy stores for ``float64[]``), copied fast."""
    out = array.array("d")
    out.frombytes(np.ascontiguousarray(x, dtype=np.float64).tobytes())
    return out


def key_values(d: Mapping[str, object]) -> list[KeyValue]:
    return [KeyValue(key=str(k), value=_fmt(v)) for k, v in d.items()]


def _fmt(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


LEVELS = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN,
          "ERROR": DiagnosticStatus.ERROR, "STALE": DiagnosticStatus.STALE}


def diagnostic_status(name: str, level: str, message: str, values: Mapping[str, object],
                      hardware_id: str) -> DiagnosticStatus:
    """A DiagnosticStatus with a REP-107 name (``"node: subcomponent"``)."""
    return DiagnosticStatus(level=LEVELS[level], name=name, message=message,
                            hardware_id=hardware_id, values=key_values(values))


def diagnostic_array(node: Node, statuses: list[DiagnosticStatus],
                     stamp_s: float | None = None) -> DiagnosticArray:
    """A /diagnostics message stamped with simulated time ``stamp_s`` (the data the
    statuses describe), else the node's clock, so every node's diagnostics share a
    time axis with the probe blocks and fault reports."""
    msg = DiagnosticArray(status=statuses)
    msg.header.stamp = stamp(stamp_s) if stamp_s is not None else node.get_clock().now().to_msg()
    return msg


@dataclass(frozen=True)
class Param:
    """A node parameter: default (a value, or a ``Parameter.Type`` for "unset unless
    given"), what it is, its unit, its range (inclusive; numbers), and whether a change
    applies while the node runs (``live``; otherwise it is read-only once the node is up,
    with ``why`` saying why)."""

    default: object
    description: str
    unit: str = ""
    range: tuple[float, float] | None = None
    live: bool = False
    why: str = "read when the node starts: restart the node to change it"

    def descriptor(self) -> ParameterDescriptor:
        d = ParameterDescriptor(description=self.description + (f" [{self.unit}]"
                                                                 if self.unit else ""),
                                read_only=not self.live)
        d.additional_constraints = "applies live" if self.live else f"read-only: {self.why}"
        if self.range is not None:
            lo, hi = self.range
            if isinstance(self.default, int) and not isinstance(self.default, bool):
                d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
            else:
                d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                             to_value=float(hi), step=0.0)]
        return d


def declare(node: Node, params: Mapping[str, Param | object],
            apply: Callable[[str, object], str] | None = None) -> dict[str, object]:
    """Declare every parameter up front with its descriptor; return the (possibly
    overridden) values, None for an unset one. A value outside its range stops the node
    with a clear error. ``apply(name, value)`` applies a live change, returning '' or why
    the value cannot be used (the change is then refused with that reason); read-only
    parameters are refused by rclpy ("Trying to set a read-only parameter")."""
    for name, spec in params.items():
        spec = spec if isinstance(spec, Param) else Param(spec, name, live=False)
        try:
            node.declare_parameter(name, spec.default, spec.descriptor())
        except (InvalidParameterValueException, InvalidParameterTypeException) as exc:
            raise ValueError(f"parameter {name}: {exc}") from None
    if apply is not None:
        def on_set(changes: list[Parameter]) -> SetParametersResult:
            for change in changes:
                if change.name in params:
                    why = apply(change.name, change.value)
                    if why:
                        return SetParametersResult(successful=False,
                                                   reason=f"{change.name}: {why}")
            return SetParametersResult(successful=True)

        node.add_on_set_parameters_callback(on_set)
    return {name: node.get_parameter_or(name, Parameter(name)).value for name in params}


# ---------------------------------------------------------------- files
def resolve_config(path: str, default: str, what: str = "config file") -> Path:
    """A config file path: as given (absolute or relative to the working directory), else
    in the repository's or the installed ``share/rotor_twin/config``. ``what`` names the
    file in the error ("scenario file", "params file"), which lists the folders looked in
    that exist."""
    name = path or default
    p = Path(name).expanduser()
    if p.is_file():
        return p
    here = Path(__file__).resolve()
    candidates = [here.parents[4] / "config" / p.name,  # the repository's (editable install)
                  Path(sys.prefix) / "share" / "rotor_twin" / "config" / p.name]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / "share" / "rotor_twin" / "config" / p.name)
    for c in candidates:
        if c.is_file():
            return c
    looked = [str(Path.cwd())] + list(dict.fromkeys(
        str(c.parent) for c in candidates if c.parent.is_dir()))
    raise FileNotFoundError(f"{what} {name!r} not found (looked in: {', '.join(looked)})")


# ---------------------------------------------------------------- spinning
class StopRequested(BaseException):  # noqa: N818 (not an error: a requested stop)
    """SIGINT/SIGTERM arrived while the node was still starting (loading, compiling)."""


class _StopSignals:
    """SIGINT/SIGTERM handlers of a node process (instead of rclpy's, which shut the
    context down under a running executor: ``take_message`` then fails mid-callback, and
    SIGINT's KeyboardInterrupt surfaces in whichever thread or join it hits).

    Before the node spins a signal raises :class:`StopRequested` (a start-up that compiles
    for minutes must end now, not when it is done); while it spins a signal only sets
    :attr:`requested`, and the spin loop ends at its next turn."""

    def __init__(self) -> None:
        self.requested: int = 0  # the signal number, once one arrived
        self.armed = False  # a signal raises (start-up, inside run_node's try)
        self.spinning = False
        self._raised = False
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)

    def arm(self) -> None:
        """From now until :attr:`spinning`, a signal raises :class:`StopRequested` (one
        that came before raises now)."""
        self.armed = True
        if self.requested and not self._raised:
            self._raised = True
            raise StopRequested(self.requested)

    def _handle(self, signum: int, frame) -> None:
        del frame
        first = not self.requested
        self.requested = self.requested or signum
        if first and self.armed and not self.spinning and not self._raised:
            self._raised = True
            raise StopRequested(signum)


_stops: _StopSignals | None = None


def stopping() -> bool:
    """Whether this node process was asked to stop (SIGINT/SIGTERM): a callback that
    waits on a peer (a lagging subscriber) gives up instead of holding the stop."""
    return bool(_stops is not None and _stops.requested)


def run_node(factory: Callable[[], Node], args: list[str] | None = None,
             threads: int = 1, name: str | None = None) -> int:
    """Create the node, spin it until SIGINT / SIGTERM / shutdown, clean up; exit status.

    The node reports its phase through :mod:`rotor_twin.nodes.status` (``starting`` while
    ``factory`` runs, which may report finer phases, then ``ready``, ``stopped``); it dies
    with its launcher (:func:`~rotor_twin.nodes.status.die_with_parent`). Every way out
    (a signal, the context shut down, a bad parameter) ends without a traceback."""
    global _stops
    stops = _stops = _StopSignals()  # first: a signal from here on is a clean stop
    status.die_with_parent()
    try:
        apply_loopback_profile()  # DDS sockets on 127.0.0.1 / shared memory only
    except ValueError as exc:
        print(f"{sys.argv[0]}: error: {exc}", file=sys.stderr)
        return 2
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # kill -USR1: stacks to the log
    name = name or getattr(factory, "__name__", "node").lower()
    reporter = status.StatusReporter(name)
    status.install(reporter)
    node = None
    executor = None
    exit_status = 0
    final = "stopped"
    try:
        stops.arm()
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        node = factory()
        if not stops.requested:
            reporter.set("ready", busy=False)
        executor = MultiThreadedExecutor(num_threads=threads) if threads > 1 \
            else SingleThreadedExecutor()
        executor.add_node(node)
        stops.spinning = True
        while not stops.requested and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except StopRequested as stop:
        final = f"stopped by {signal.Signals(stop.args[0]).name} during start-up " \
                f"(was: {reporter.phase})"
    except ExternalShutdownException:
        pass
    except (RotorTwinError, ValueError, FileNotFoundError, KeyError) as exc:  # bad input
        print(f"{sys.argv[0]}: error: {exc}", file=sys.stderr)
        exit_status, final = 2, f"failed: {exc}"
    except Exception as exc:  # a bug: its traceback is what a report needs
        traceback.print_exc()
        exit_status, final = 1, f"failed: {type(exc).__name__}: {exc}"
    finally:
        stops.spinning = True  # from here on a signal only sets the flag
        if stops.requested and final == "stopped":
            final = f"stopped by {signal.Signals(stops.requested).name}"
        reporter.set("stopping", busy=False)
        steps = [("closing", getattr(node, "close", None)),
                 ("stopping the executor",
                  executor and (lambda: executor.shutdown(timeout_sec=5.0))),
                 ("destroying the node", node and node.destroy_node),
                 ("shutting down rclpy", rclpy.try_shutdown)]
        for what, step in steps:
            if step is None:
                continue
            try:
                step()
            except Exception as exc:  # noqa: BLE001 (one line in the log, then go on)
                print(f"{name}: while {what}: {type(exc).__name__}: {exc}", file=sys.stderr)
        reporter.close(final)
        for sig in (signal.SIGINT, signal.SIGTERM):  # stopped: a late signal changes nothing
            signal.signal(sig, signal.SIG_IGN)
    return exit_status
