"""ROS plumbing shared by the twin's nodes: topic names, QoS, stamps, diagnostics, spinning."""

from __future__ import annotations

import array
import os
import sys
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

from rotor_twin.errors import RotorTwinError
from rotor_twin.nodes.loopback import apply_loopback_profile

# ---------------------------------------------------------------- names
PROBES_TOPIC = "/rotor/probes"
PREDICTION_TOPIC = "/rotor/prediction"
SPEED_COMMAND_TOPIC = "/rotor/speed_command"
FAULT_REPORTS_TOPIC = "/rotor/fault_reports"
DIAGNOSTICS_TOPIC = "/diagnostics"
CLOCK_TOPIC = "/clock"
#: Simulated time (s) the integrator may step up to (std_msgs/Float64, latched); a
#: scenario runner uses it to hold the twin until it is ready and at each step's time.
HOLD_UNTIL_TOPIC = "/rotor/hold_until"
#: How far each consumer of the probe blocks has got (rotor_twin_msgs/Progress): in fast
#: mode the integrator publishes a block only when the consumers it paces with took the
#: previous one, so every node works within one block of the simulated clock.
PROGRESS_TOPIC = "/rotor/progress"
SET_SPEED_SERVICE = "/rotor/set_speed"
SET_FAULT_SERVICE = "/rotor/set_fault"
TWIN_TOPICS = (PROBES_TOPIC, PREDICTION_TOPIC, SPEED_COMMAND_TOPIC, FAULT_REPORTS_TOPIC,
               DIAGNOSTICS_TOPIC)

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


def declare(node: Node, params: Mapping[str, object]) -> dict[str, object]:
    """Declare every parameter up front; return their (possibly overridden) values."""
    for name, default in params.items():
        node.declare_parameter(name, default)
    return {name: node.get_parameter(name).value for name in params}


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
    candidates = [here.parents[3] / "config" / p.name,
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
def run_node(factory: Callable[[], Node], args: list[str] | None = None,
             threads: int = 1) -> int:
    """Create the node, spin it until Ctrl-C / SIGTERM / shutdown, clean up; exit status."""
    try:
        apply_loopback_profile()  # DDS sockets on 127.0.0.1 / shared memory only
    except ValueError as exc:
        print(f"{sys.argv[0]}: error: {exc}", file=sys.stderr)
        return 2
    rclpy.init(args=args)
    node = None
    status = 0
    try:
        node = factory()
        if threads > 1:
            executor = MultiThreadedExecutor(num_threads=threads)
            executor.add_node(node)
            executor.spin()
        else:
            rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (RotorTwinError, ValueError, FileNotFoundError, KeyError) as exc:  # bad input
        print(f"{sys.argv[0]}: error: {exc}", file=sys.stderr)
        status = 2
    finally:
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return status
