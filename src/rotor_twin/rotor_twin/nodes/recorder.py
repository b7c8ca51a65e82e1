"""``recorder`` node: record topics to a rosbag2-compatible MCAP bag (no rosbag2 needed).

A thin rclpy shell over :class:`rotor_twin.io.bag_writer.BagWriter`. It subscribes
with ``raw=True`` (CDR bytes are written as received, never decoded), keeps
``publish_time`` = source time (wall clock, as rosbag2) and ``log_time`` = receive time;
with ``use_sim_time`` ``log_time`` is the *simulated time at which the message was
published*: the recorder follows every ``/clock`` tick (reliable, keep all) with its
source timestamp and dates each message by the clock of its publication instant
(:class:`~rotor_twin.nodes.publication_clock.PublicationClock`), so neither its own lag
nor the order in which topics arrive shifts a message in time (a message waits until a
later tick has come; when no tick has come for ``clock_wait_s`` of wall time, the
clock has stopped and it is dated by the last one). Discovery runs on a steady
timer. It adapts its QoS to what the publishers offer (as rosbag2 does) and stores those
offers in the bag. Recording ``probes`` (in its namespace), it reports each block taken on
``progress``, which paces the integrator in fast mode. Status goes to
``/diagnostics`` at 1 Hz. In a namespace (one twin of a fleet) it records, of the global
``/diagnostics``, only the arrays whose statuses name its machine (hardware_id = the
namespace), and by default only topics in its namespace: each bag holds its own twin.
SIGINT/SIGTERM stop it cleanly: messages already received by the middleware are
drained into the bag before it is closed. A full disk (or another write error) stops it
with one error line saying what the bag holds (closed and indexed by the writer) and exit
status 1.

Parameters: ``bag_dir`` (default ``bags/twin_<UTC timestamp>``), ``topics`` (string
array, relative names resolve in the node's namespace; empty = every topic seen that has a
publisher other than this node, under the node's namespace when it has one),
``split_size_mb`` and ``split_duration_s`` (0 = no split), ``compression``,
``queue_depth``, ``discovery_period_s``, ``clock_wait_s``, plus the standard
``use_sim_time``.
"""

from __future__ import annotations

import signal
import socket
import sys
import time
from collections import deque
from datetime import UTC, datetime
from types import FrameType
from typing import Any

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.exceptions import ParameterUninitializedException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.serialization import deserialize_message
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock as ClockMsg

from rotor_twin.io.bag_writer import BagWriteError, BagWriter
from rotor_twin.io.msgdef import MessageDefinitionError, message_class
from rotor_twin.nodes import common
from rotor_twin.nodes import status as node_status
from rotor_twin.nodes.loopback import apply_loopback_profile
from rotor_twin.nodes.publication_clock import PublicationClock
from rotor_twin_msgs.msg import ProbeBlock, Progress

__all__ = ["Recorder", "main", "qos_to_dict"]

STATUS_NAME = "recorder: bag"


def _duration_dict(duration: Duration) -> dict[str, int]:
    sec, nsec = divmod(int(duration.nanoseconds), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def qos_to_dict(qos: QoSProfile) -> dict[str, Any]:
    """A graph-reported QoS profile in rosbag2's v9 ``offered_qos_profiles`` form."""
    return {
        "history": qos.history.name.lower(),
        "depth": int(qos.depth),
        "reliability": qos.reliability.name.lower(),
        "durability": qos.durability.name.lower(),
        "deadline": _duration_dict(qos.deadline),
        "lifespan": _duration_dict(qos.lifespan),
        "liveliness": qos.liveliness.name.lower(),
        "liveliness_lease_duration": _duration_dict(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def parameters(stamp: str) -> dict[str, common.Param]:
    """The recorder's parameters (``stamp``: the default bag name's UTC time)."""
    P = common.Param
    return {
        "bag_dir": P(f"bags/twin_{stamp}", "bag directory (must not exist)",
                     why="the bag is opened at start-up"),
        "topics": P(Parameter.Type.STRING_ARRAY, "topics to record (relative: in the node's "
                    "namespace); unset: every topic with another publisher (in the "
                    "namespace, if any)", why="subscriptions are chosen at start-up"),
        "split_size_mb": P(0.0, "start a new file at this size; 0 = no split", "MiB",
                           (0.0, 1e7), live=True),
        "split_duration_s": P(0.0, "start a new file after this log-time span; 0 = no "
                              "split", "s", (0.0, 1e9), live=True),
        "compression": P("zstd", "MCAP chunk compression: zstd, lz4 or none",
                         why="the bag's files are opened with it"),
        "queue_depth": P(1000, "subscription depth (best-effort topics)", range=(1, 10**7),
                         why="subscriptions are created with it"),
        "discovery_period_s": P(0.5, "topic discovery period (steady clock)", "s",
                                (0.01, 3600.0), why="the discovery timer is set up at "
                                "start-up"),
        "clock_wait_s": P(1.0, "wall time without a clock tick after which waiting messages "
                          "are dated by the last one", "s", (0.0, 3600.0), live=True),
    }


class Recorder(Node):
    """Record topics into a bag; see the module docstring for parameters and behaviour."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", **kwargs)
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
        common.declare(self, parameters(stamp), self._apply_parameter)

        split_mb = float(self.get_parameter("split_size_mb").value)
        split_s = float(self.get_parameter("split_duration_s").value)
        self._use_sim_time = bool(self.get_parameter("use_sim_time").value)
        self._depth = int(self.get_parameter("queue_depth").value)
        try:
            wanted = list(self.get_parameter("topics").value or [])
        except ParameterUninitializedException:
            wanted = []
        self._wanted = [self.resolve_topic_name(t) for t in wanted if t]

        self.writer = BagWriter(
            str(self.get_parameter("bag_dir").value),
            compression=str(self.get_parameter("compression").value),
            split_size_bytes=int(split_mb * 1024 * 1024) if split_mb > 0 else None,
            split_duration_s=split_s if split_s > 0 else None,
        )
        self._subs: dict[str, Subscription] = {}
        self._reliability: dict[str, ReliabilityPolicy] = {}
        self._skipped: dict[str, str] = {}
        self._received = 0
        self._counts: dict[str, int] = {}  # messages written per topic
        self._stopping = False
        self.write_error: BagWriteError | None = None  # what stopped the recording, if any
        ns = self.get_namespace().rstrip("/")
        self._ns_prefix = ns + "/" if ns else ""  # "" in the root namespace
        self._machine = ns.strip("/")
        self._hardware_id = self._machine or socket.gethostname()
        self._diagnostics = self.resolve_topic_name(common.DIAGNOSTICS_TOPIC)
        self._probes = self.resolve_topic_name(common.PROBES_TOPIC)
        self._diag_pub = self.create_publisher(DiagnosticArray, common.DIAGNOSTICS_TOPIC, 10)
        self._own_topics = {self._diagnostics, "/rosout", "/parameter_events"}
        self._progress_pub = None  # created when the probes are recorded
        # simulated time of publication: every /clock tick with its source timestamp;
        # messages whose publication instant no tick has passed yet wait in _pending
        self._clock_wait_s = float(self.get_parameter("clock_wait_s").value)
        self._pubclock: PublicationClock | None = None
        self._last_clock_wall = time.monotonic()  # when the last /clock tick came
        self._pending: deque[tuple[str, bytes, int, float]] = deque()  # (topic, cdr, src, wall)
        if self._use_sim_time:
            self._pubclock = PublicationClock()
            self.create_subscription(ClockMsg, common.CLOCK_TOPIC, self._on_clock,
                                     common.CLOCK_ALL_QOS, raw=True)
        period = float(self.get_parameter("discovery_period_s").value)
        # discovery and status run on a steady (wall) clock, never on the node clock: with
        # use_sim_time a ROS-time timer would not fire before the first /clock, so the
        # recorder would not subscribe to the topics whose publisher starts that clock
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(period, self._discover, clock=self._steady)
        self._status_due = False
        self._last_block_wall = -1e9
        self._last_block_end_ns: int | None = None  # last sample of the last block taken
        self.create_timer(1.0, self._status_tick, clock=self._steady)
        if self._pubclock is not None:
            self.create_timer(0.1, self._write_overdue, clock=self._steady)
        self._discover()
        self.get_logger().info(
            f"recording {'all topics' if not self._wanted else self._wanted} "
            f"to {self.writer.path}"
        )

    def _apply_parameter(self, name: str, value: Any) -> str:
        """Apply a live parameter change ('' = applied)."""
        if not hasattr(self, "writer"):
            return ""
        if name in ("split_size_mb", "split_duration_s"):
            mb = float(value if name == "split_size_mb" else
                       self.get_parameter("split_size_mb").value)
            sec = float(value if name == "split_duration_s" else
                        self.get_parameter("split_duration_s").value)
            self.writer.set_split(int(mb * 1024 * 1024) if mb > 0 else None,
                                  sec if sec > 0 else None)
        elif name == "clock_wait_s":
            self._clock_wait_s = float(value)
        self.get_logger().info(f"parameter {name} = {value!r} applied")
        return ""

    # ------------------------------------------------------------------ discovery

    def _is_only_mine(self, topic: str) -> bool:
        infos = self.get_publishers_info_by_topic(topic)
        me = (self.get_name(), self.get_namespace())
        return all((i.node_name, i.node_namespace) == me for i in infos)

    def _discover(self) -> None:
        if self._stopping:
            return
        for topic, types in self.get_topic_names_and_types():
            if self._wanted and topic not in self._wanted:
                continue
            if not self._wanted and self._ns_prefix and not topic.startswith(self._ns_prefix) \
                    and topic != self._diagnostics:
                continue  # another twin's
            if topic in self._skipped:
                continue
            if not self._wanted and topic in self._own_topics and self._is_only_mine(topic):
                continue
            offers = self.get_publishers_info_by_topic(topic)
            if not offers:
                continue
            if topic in self._subs:
                self._maybe_relax_qos(topic, offers)
                continue
            if len(types) != 1:
                self._skip(topic, f"several types on one topic: {types}")
                continue
            self._subscribe(topic, types[0], offers)

    def _skip(self, topic: str, reason: str) -> None:
        self._skipped[topic] = reason
        self.get_logger().warning(f"not recording {topic}: {reason}")

    def _adapted_qos(self, offers: list[Any]) -> QoSProfile:
        reliable = all(o.qos_profile.reliability == ReliabilityPolicy.RELIABLE for o in offers)
        latched = all(
            o.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers
        )
        # reliable publishers: keep all (a burst larger than any fixed depth, e.g. a twin
        # in fast mode, is queued, not overwritten); best effort: the last queue_depth
        return QoSProfile(
            history=HistoryPolicy.KEEP_ALL if reliable else HistoryPolicy.KEEP_LAST,
            depth=self._depth,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )

    def _subscribe(self, topic: str, type_name: str, offers: list[Any]) -> None:
        try:
            # a name from the graph: import only registered ROS interface packages
            msg_type = message_class(type_name, allow_registered=True)
        except (ImportError, AttributeError, ValueError, MessageDefinitionError) as exc:
            self._skip(topic, f"type {type_name} is not importable here ({exc})")
            return
        try:
            self.writer.add_topic(topic, type_name, [qos_to_dict(o.qos_profile) for o in offers])
        except MessageDefinitionError as exc:
            self._skip(topic, str(exc))
            return
        except BagWriteError as exc:
            self._write_failed(exc)
            return
        qos = self._adapted_qos(offers)
        self._reliability[topic] = qos.reliability
        if topic == self._probes and self._progress_pub is None:
            self._progress_pub = self.create_publisher(Progress, common.PROGRESS_TOPIC,
                                                       common.PROGRESS_QOS)

        def on_message(data: bytes, info: dict[str, int], _topic: str = topic) -> None:
            self._on_message(_topic, data, info)

        self._subs[topic] = self.create_subscription(
            msg_type, topic, on_message, qos, raw=True
        )
        self.get_logger().info(
            f"recording {topic} [{type_name}] ({qos.reliability.name.lower()}, "
            f"{qos.durability.name.lower()})"
        )

    def _maybe_relax_qos(self, topic: str, offers: list[Any]) -> None:
        """A best-effort publisher joined a topic subscribed reliably: resubscribe best effort."""
        qos = self._adapted_qos(offers)
        if (
            self._reliability.get(topic) == ReliabilityPolicy.RELIABLE
            and qos.reliability == ReliabilityPolicy.BEST_EFFORT
        ):
            old = self._subs.pop(topic)
            msg_type = old.msg_type
            self.destroy_subscription(old)
            self._reliability[topic] = qos.reliability

            def on_message(data: bytes, info: dict[str, int], _topic: str = topic) -> None:
                self._on_message(_topic, data, info)

            self._subs[topic] = self.create_subscription(
                msg_type, topic, on_message, qos, raw=True
            )
            self.get_logger().info(f"{topic}: a best-effort publisher joined, resubscribed")

    # ------------------------------------------------------------------ recording

    def _on_message(self, topic: str, data: bytes, info: dict[str, int]) -> None:
        if self.writer.closed:
            return
        self._received += 1
        if topic == self._diagnostics and self._machine and not self._mine(data):
            return  # another machine's diagnostics
        received = int(info.get("received_timestamp") or time.time_ns())
        source = int(info.get("source_timestamp") or received)
        if self._pubclock is None:  # wall time: rosbag2's receive time
            self._write(topic, data, received, source)
        elif self._pubclock.decided(source):
            self._write(topic, data, self._pubclock.at(source), source)
        else:
            self._pending.append((topic, data, source, time.monotonic()))
        if topic == self._probes and self._progress_pub is not None:
            self._report_progress(data)

    def _mine(self, data: bytes) -> bool:
        """A /diagnostics array with a status of this recorder's machine."""
        try:
            msg = deserialize_message(data, DiagnosticArray)
        except Exception:  # noqa: BLE001 - undecodable: not ours to judge, keep it
            return True
        return any(st.hardware_id == self._machine for st in msg.status)

    def _write(self, topic: str, data: bytes, log_time: int, publish_time: int) -> None:
        if self.write_error is not None:
            return  # recording stopped (disk full): said once
        try:
            self.writer.write(topic, data, log_time, publish_time)
        except BagWriteError as exc:
            self._write_failed(exc)
            return
        self._counts[topic] = self._counts.get(topic, 0) + 1

    def _on_clock(self, data: bytes, info: dict[str, int]) -> None:
        clock = deserialize_message(data, ClockMsg).clock
        source = int(info.get("source_timestamp") or info.get("received_timestamp") or 0)
        self._pubclock.add(source, clock.sec * 1_000_000_000 + clock.nanosec)
        self._last_clock_wall = time.monotonic()
        if self._pending and not self.writer.closed:
            self._write_pending(lambda src, _wall: self._pubclock.decided(src))

    def _write_pending(self, due) -> None:
        """Write the waiting messages for which ``due(source, arrival_wall)`` holds."""
        keep = deque()
        for item in self._pending:
            topic, data, source, wall = item
            if due(source, wall):
                log_time = self._pubclock.at(source)
                if log_time is None:  # no clock at all: the node's (simulated) time
                    log_time = self.get_clock().now().nanoseconds
                self._write(topic, data, log_time, source)
            else:
                keep.append(item)
        self._pending = keep

    def _write_overdue(self) -> None:
        """No tick for ``clock_wait_s``: the clock has stopped (held without repeats, or
        gone), so no tick will decide the waiting messages: date them by the last one.
        (A recorder behind on its queue still takes ticks: its messages keep waiting.)"""
        if self._pending and not self.writer.closed and \
                time.monotonic() - self._last_clock_wall >= self._clock_wait_s:
            self._write_pending(lambda _src, _wall: True)

    def _report_progress(self, data: bytes) -> None:
        """Say which block was taken (the integrator's fast mode waits for it)."""
        block = deserialize_message(data, ProbeBlock)
        self._last_block_wall = time.monotonic()
        self._last_block_end_ns = \
            block.header.stamp.sec * 1_000_000_000 + block.header.stamp.nanosec + \
            round((block.samples_per_probe - 1) * 1e9 / block.sample_rate_hz)
        if self._status_due:
            self._publish_status(self._last_block_end_ns)
        progress = Progress(node=self.get_fully_qualified_name(), sequence=int(block.sequence))
        progress.header.stamp = block.header.stamp
        self._progress_pub.publish(progress)

    def _status_tick(self) -> None:
        """Status once a second: while probe blocks flow, with the next block (stamped
        with its last sample, before its progress report lets the clock move on: the
        status is then published at the simulated time it is stamped with); else now."""
        if time.monotonic() - self._last_block_wall < 0.2:
            self._status_due = True
        else:
            self._publish_status()

    def _publish_status(self, stamp_ns: int | None = None) -> None:
        self._status_due = False
        if self.writer.closed:
            return
        try:
            self.writer.poll()  # bound crash loss when traffic is slow
        except BagWriteError as exc:
            self._write_failed(exc)
            return
        status = DiagnosticStatus()
        status.name = STATUS_NAME
        status.hardware_id = self._hardware_id
        status.level = DiagnosticStatus.WARN if self._skipped else DiagnosticStatus.OK
        status.message = f"recording {len(self._subs)} topics"
        if self._skipped:
            status.message += f", {len(self._skipped)} skipped"
        status.values = [
            KeyValue(key="messages written", value=str(self.writer.message_count)),
            KeyValue(key="bytes", value=str(self.writer.bytes_written)),
            KeyValue(key="file", value=str(self.writer.current_file)),
            KeyValue(key="topics", value=",".join(sorted(self._subs))),
        ] + [KeyValue(key=f"count {t}", value=str(n)) for t, n in sorted(self._counts.items())]
        msg = DiagnosticArray()
        if stamp_ns is None and self._pubclock is not None:
            # the simulated time the recorder got to: the last tick it took, or the last
            # probe block (ticks and blocks arrive on separate topics)
            known = [t for t in (self._pubclock.latest_ns, self._last_block_end_ns)
                     if t is not None]
            stamp_ns = max(known) if known else None
        if stamp_ns is not None:
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        else:
            msg.header.stamp = self.get_clock().now().to_msg()
        msg.status = [status]
        self._diag_pub.publish(msg)

    def _write_failed(self, exc: BagWriteError) -> None:
        """The bag cannot be written (disk full): say so once and stop recording."""
        if self.write_error is None:
            self.write_error = exc
            self.get_logger().error(str(exc))
        self.request_stop()

    # ------------------------------------------------------------------ lifecycle

    def request_stop(self, *_: Any) -> None:
        """Ask :meth:`run` to drain and return (safe to call from a signal handler)."""
        self._stopping = True

    def install_signal_handlers(self) -> None:
        """Make SIGINT and SIGTERM stop recording cleanly instead of killing the process."""

        def handler(signum: int, frame: FrameType | None) -> None:
            del frame
            self.get_logger().info(f"signal {signal.Signals(signum).name}: closing the bag")
            self.request_stop()

        signal.signal(signal.SIGINT, handler)
        signal.signal(signal.SIGTERM, handler)

    def run(self, executor: SingleThreadedExecutor | None = None) -> None:
        """Spin until :meth:`request_stop`, then take what is still queued and close the bag."""
        executor = executor or SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        try:
            while not self._stopping and self.context.ok():
                executor.spin_once(timeout_sec=0.1)
            self._drain(executor)
        finally:
            executor.remove_node(self)
        self.close()

    def _drain(self, executor: SingleThreadedExecutor, quiet_s: float = 0.3) -> None:
        """Spin until no message arrived for ``quiet_s`` (max 5 s): nothing queued is lost."""
        deadline = time.monotonic() + 5.0
        last_count, last_change = self._received, time.monotonic()
        while self.context.ok() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if self._received != last_count:
                last_count, last_change = self._received, time.monotonic()
            elif time.monotonic() - last_change >= quiet_s:
                break

    def close(self) -> None:
        """Stop subscriptions and close the bag (idempotent)."""
        for sub in list(self._subs.values()):
            self.destroy_subscription(sub)
        self._subs.clear()
        if self._pending and not self.writer.closed:
            self._write_pending(lambda _src, _wall: True)  # dated by the last tick
        if not self.writer.closed:
            try:
                self.writer.close()
            except BagWriteError as exc:
                self._write_failed(exc)
                return
            self.get_logger().info(
                f"bag closed: {self.writer.path} ({self.writer.message_count} messages)"
            )


def main(args: list[str] | None = None) -> None:
    """Entry point: ``python -m rotor_twin.nodes.recorder --ros-args -p bag_dir:=...``."""
    node_status.die_with_parent()
    try:
        apply_loopback_profile()  # DDS sockets on 127.0.0.1 / shared memory only
    except ValueError as exc:
        sys.exit(f"{sys.argv[0]}: error: {exc}")
    reporter = node_status.StatusReporter("recorder")
    node_status.install(reporter)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node: Recorder | None = None
    status, final = 0, "stopped"
    try:
        reporter.set("opening the bag")
        node = Recorder()
        node.install_signal_handlers()
        reporter.set("ready", busy=False)
        node.run()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (BagWriteError, FileExistsError, ValueError) as exc:  # cannot start the bag
        # (or a parameter out of its range)
        print(f"{sys.argv[0]}: error: {exc}", file=sys.stderr)
        status, final = 1, f"failed: {exc}"
    finally:
        if node is not None:
            reporter.set("closing the bag", busy=False)
            node.close()
            node.destroy_node()
            if node.write_error is not None:
                status, final = 1, "failed: writing the bag (the error above)"
        rclpy.try_shutdown()
        reporter.close(final)
    if status:
        sys.exit(status)


if __name__ == "__main__":
    main()
