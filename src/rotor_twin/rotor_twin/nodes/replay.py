"""Replay node: republish a recorded bag on its topics, with ``/clock``.

Thin shell over :class:`rotor_twin.io.replay.ReplayPlan`: messages go out as
the recorded CDR bytes (no decode), at their original log-time spacing scaled
by ``rate``; ``/clock`` carries the bag's log time so nodes started with
``use_sim_time:=true`` (the comparator, the steady-state node) run against a
replay exactly as against the live integrator. A publisher needs the type's generated
class: only types of allow-listed packages (:data:`rotor_twin.io.msgdef.TRUSTED_PACKAGES`)
are imported, and only when their recorded type hash matches the local definition; other
topics are skipped, named in one warning. A type name in a bag never makes this process
import the module it names.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import rclpy
import yaml
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from rotor_twin.io.bag_reader import Bag
from rotor_twin.io.msgdef import (
    MessageDefinitionError,
    UntrustedTypeError,
    message_class,
    type_hash,
)
from rotor_twin.io.replay import ReplayPlan


def qos_from_offers(offered: str) -> QoSProfile:
    """QoS to republish with: reliable / transient-local when every recorded offer was."""
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100)
    try:
        offers = yaml.safe_load(offered) if offered else []
    except yaml.YAMLError:
        offers = []
    offers = offers if isinstance(offers, list) else []
    rel = [str(o.get("reliability", "")).lower() for o in offers if isinstance(o, dict)]
    dur = [str(o.get("durability", "")).lower() for o in offers if isinstance(o, dict)]
    qos.reliability = (ReliabilityPolicy.BEST_EFFORT if rel and all(r in ("best_effort", "2")
                       for r in rel) else ReliabilityPolicy.RELIABLE)
    if qos.reliability == ReliabilityPolicy.RELIABLE:
        # a slow subscriber must get every message, as it would have live
        qos.history = HistoryPolicy.KEEP_ALL
    qos.durability = (DurabilityPolicy.TRANSIENT_LOCAL if dur and all(
        d in ("transient_local", "1") for d in dur) else DurabilityPolicy.VOLATILE)
    return qos


def replayable_type(type_name: str, recorded_hash: str = "") -> tuple[type | None, str]:
    """The local class to republish ``type_name`` with, or (None, why not).

    Imports only allow-listed packages (never a module just because a bag names it); a
    recorded RIHS01 hash that differs from the local one means other bytes: not replayed."""
    try:
        cls = message_class(type_name)
    except UntrustedTypeError as exc:
        return None, str(exc).split(": ", 1)[-1]
    except (ImportError, AttributeError, ValueError, MessageDefinitionError):
        return None, "type not installed here"
    if recorded_hash:
        try:
            local = type_hash(type_name)
        except MessageDefinitionError:
            local = ""
        if local and local != recorded_hash:
            return None, "recorded definition differs from the local one (type hash)"
    return cls, ""


class Replayer(Node):
    """Publish the messages of a :class:`ReplayPlan` in time."""

    def __init__(self, plan: ReplayPlan, *, publish_clock: bool = True, **kwargs: Any) -> None:
        super().__init__("replay", **kwargs)
        self.plan = plan
        self.publishers_by_topic: dict[str, Any] = {}
        self.skipped: dict[str, str] = {}
        for name, info in plan.topics.items():
            if name == "/clock":
                continue
            msg_type, why = replayable_type(info.type_name, info.type_hash)
            if msg_type is None:
                self.skipped[name] = f"{info.type_name}: {why}"
                continue
            self.publishers_by_topic[name] = self.create_publisher(
                msg_type, name, qos_from_offers(info.offered_qos_profiles))
        if self.skipped:
            self.get_logger().warning(
                f"not replaying {len(self.skipped)} topic(s): "
                + "; ".join(f"{k} [{v}]" for k, v in self.skipped.items()))
        self.clock_pub = (self.create_publisher(Clock, "/clock", 10) if publish_clock else None)
        self.published = 0
        self._stop = threading.Event()

    def stop(self) -> None:
        self._stop.set()

    def _publish_clock(self, log_time_ns: int) -> None:
        if self.clock_pub is None:
            return
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(log_time_ns), 1_000_000_000)
        self.clock_pub.publish(msg)

    def wait_for_acknowledgements(self, timeout_s: float) -> bool:
        """Wait (up to ``timeout_s``) until reliable subscribers acknowledged everything."""
        deadline = time.monotonic() + timeout_s
        ok = True
        for pub in self.publishers_by_topic.values():
            left = max(0.0, deadline - time.monotonic())
            ok &= pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
        if not ok:
            self.get_logger().warning("some subscribers did not acknowledge every message")
        return ok

    def run_once(self) -> int:
        """One pass over the plan; returns the number of messages published."""
        start = time.monotonic()
        n = 0
        last_clock = -1
        for item in self.plan:
            if self._stop.is_set():
                break
            delay = start + item.wall_offset_s - time.monotonic()
            if delay > 0 and self._stop.wait(delay):
                break
            if item.record.log_time_ns != last_clock:
                self._publish_clock(item.record.log_time_ns)
                last_clock = item.record.log_time_ns
            pub = self.publishers_by_topic.get(item.record.topic)
            if pub is not None:
                pub.publish(item.record.data)
                n += 1
        self.published += n
        return n


def replay(
    bag_path: str,
    *,
    rate: float = 1.0,
    topics: list[str] | None = None,
    loop: bool = False,
    start_s: float = 0.0,
    duration_s: float | None = None,
    wait_for_subscribers_s: float = 2.0,
    ack_timeout_s: float = 60.0,
    args: list[str] | None = None,
) -> int:
    """Replay a bag (blocking); returns the number of messages published."""
    bag = Bag(bag_path)
    plan = ReplayPlan(bag, topics=topics, start_s=start_s, duration_s=duration_s, rate=rate)
    rclpy.init(args=args)
    node = Replayer(plan)
    total = 0
    try:
        # Give subscribers a moment to match before the first message goes out.
        deadline = time.monotonic() + wait_for_subscribers_s
        while time.monotonic() < deadline and not any(
            p.get_subscription_count() for p in node.publishers_by_topic.values()
        ):
            time.sleep(0.05)
        while True:
            total += node.run_once()
            if not loop or node._stop.is_set():
                break
        # Reliable subscribers that lag (a busy comparator) still get the last messages:
        # exiting earlier would drop what they have not acknowledged yet.
        node.wait_for_acknowledgements(ack_timeout_s)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        bag.close()
        rclpy.try_shutdown()
    return total
