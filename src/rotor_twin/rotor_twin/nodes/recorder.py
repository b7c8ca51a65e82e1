"""``recorder`` node: record topics to a rosbag2-compatible MCAP bag (no rosbag2 needed).

A thin rclpy shell over :class:`rotor_twin.io.bag_writer.BagWriter`. It subscribes
with ``raw=True`` (CDR bytes are written as received, never decoded), keeps
``log_time`` = receive time (with ``use_sim_time``: the node clock, i.e. the simulated
receive time; discovery still runs on a steady timer) and
``publish_time`` = source time, adapts its QoS to what the publishers offer (as rosbag2
does) and stores those offers in the bag. Status goes to ``/diagnostics`` at 1 Hz.
SIGINT/SIGTERM stop it cleanly: messages already received by the middleware are
drained into the bag before it is closed. A full disk (or another write error) stops it
with one error line saying what the bag holds (closed and indexed by the writer) and exit
status 1.

Parameters: ``bag_dir`` (default ``bags/twin_<UTC timestamp>``), ``topics`` (string
array; empty = every topic seen that has a publisher other than this node),
``split_size_mb`` and ``split_duration_s`` (0 = no split), ``compression``,
``queue_depth``, ``discovery_period_s``, plus the standard ``use_sim_time``.
"""

from __future__ import annotations

import signal
import socket
import sys
import time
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
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription

from rotor_twin.io.bag_writer import BagWriteError, BagWriter
from rotor_twin.io.msgdef import MessageDefinitionError, message_class
from rotor_twin.nodes import status as node_status
from rotor_twin.nodes.loopback import apply_loopback_profile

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


class Recorder(Node):
    """Record topics into a bag; see the module docstring for parameters and behaviour."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("recorder", **kwargs)
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
        self.declare_parameter("bag_dir", f"bags/twin_{stamp}")
        self.declare_parameter("topics", Parameter.Type.STRING_ARRAY)
        self.declare_parameter("split_size_mb", 0.0)
        self.declare_parameter("split_duration_s", 0.0)
        self.declare_parameter("compression", "zstd")
        self.declare_parameter("queue_depth", 1000)
        self.declare_parameter("discovery_period_s", 0.5)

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
        self._hardware_id = socket.gethostname()
        self._diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._own_topics = {"/diagnostics", "/rosout", "/parameter_events"}
        period = float(self.get_parameter("discovery_period_s").value)
        # discovery and status run on a steady (wall) clock, never on the node clock: with
        # use_sim_time a ROS-time timer would not fire before the first /clock, so the
        # recorder would not subscribe to the topics whose publisher starts that clock
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(period, self._discover, clock=self._steady)
        self.create_timer(1.0, self._publish_status, clock=self._steady)
        self._discover()
        self.get_logger().info(
            f"recording {'all topics' if not self._wanted else self._wanted} "
            f"to {self.writer.path}"
        )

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
        if self._use_sim_time:
            log_time = self.get_clock().now().nanoseconds
        else:
            log_time = int(info.get("received_timestamp") or time.time_ns())
        publish_time = int(info.get("source_timestamp") or log_time)
        try:
            self.writer.write(topic, data, log_time, publish_time)
        except BagWriteError as exc:
            self._write_failed(exc)
            return
        self._counts[topic] = self._counts.get(topic, 0) + 1
        self._received += 1

    def _publish_status(self) -> None:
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
    except (BagWriteError, FileExistsError) as exc:  # cannot start the bag
        print(f"{sys.argv[0]}: error: {exc}", file=sys.stderr)
        status, final = 1, f"failed: {exc}"
    finally:
        if node is not None:
            reporter.set("closing the bag", busy=False)
            node.close()
            node.destroy_node()
            if node.write_error is not None:
                status, final = 1, f"failed: {node.write_error}"
        rclpy.try_shutdown()
        reporter.close(final)
    if status:
        sys.exit(status)


if __name__ == "__main__":
    main()
