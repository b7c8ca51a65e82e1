"""What makes fast mode deterministic, node by node (real DDS, loopback, own domain):

- the comparator takes a block only once the prediction for the speed it names is there
  (it waits, rather than compare with another prediction or none);
- the integrator publishes at most two blocks beyond what every paced consumer has taken,
  keeps the clock at the block the slowest one works on, and goes on without a consumer
  that stays silent for ``pace_timeout_s``.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "twin.yaml"


def _wait(cond, timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        threading.Event().wait(0.02)


def test_comparator_waits_for_the_prediction_of_the_speed_a_block_names(
        default_scenario_run, ros_node, node_processes, tmp_path):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.serialization import deserialize_message
    from rotor_twin.io.bag_reader import open_bag
    from rotor_twin.nodes import common

    from rotor_twin_msgs.msg import ProbeBlock, Progress, SteadyStatePrediction

    with open_bag(default_scenario_run.bag_dir) as bag:
        blocks = [deserialize_message(r.data, ProbeBlock)
                  for r in bag.records(["/rotor/probes"])][:80]
        preds = {round(m.speeds_rad_s[0]): m for m in
                 (deserialize_message(r.data, SteadyStatePrediction)
                  for r in bag.records(["/rotor/prediction"]))}
    # the run-up: 100 rad/s until the command at 0.5 s (block 50), then toward 300
    assert {b.target_speed_rad_s for b in blocks[:50]} == {100.0}
    assert {b.target_speed_rad_s for b in blocks[50:]} == {300.0}

    taken: list[int] = []
    ros_node.create_subscription(Progress, common.PROGRESS_TOPIC,
                                 lambda m: taken.append(int(m.sequence)), common.PROGRESS_QOS)
    block_pub = ros_node.create_publisher(
        ProbeBlock, common.PROBES_TOPIC,
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                   history=HistoryPolicy.KEEP_ALL))
    pred_pub = ros_node.create_publisher(SteadyStatePrediction, common.PREDICTION_TOPIC,
                                         common.LATCHED_QOS)
    comparator = node_processes.start("comparator", tmp_path / "comparator.log",
                                      "use_sim_time:=true", params_file=CONFIG)
    try:
        _wait(lambda: block_pub.get_subscription_count() >= 1
              and pred_pub.get_subscription_count() >= 1, 60, "the comparator")
        for b in blocks:
            block_pub.publish(b)
        threading.Event().wait(2.0)
        assert taken == []  # no prediction for 100 rad/s yet: nothing is taken
        pred_pub.publish(preds[100])
        _wait(lambda: taken and taken[-1] == 49, 30, "blocks 0-49 taken")
        threading.Event().wait(1.0)
        # in order, and the 300 rad/s ones wait (Progress is keep-last 20: a reader on a
        # loaded machine may miss some of a burst of 50, never get them out of order)
        assert taken == sorted(set(taken)) and taken[-1] == 49
        pred_pub.publish(preds[300])
        _wait(lambda: taken[-1] == 79, 30, "blocks 50-79 taken")
        assert taken == sorted(set(taken)) and 49 in taken
    finally:
        node_processes.stop(comparator)


def test_integrator_runs_at_most_two_blocks_ahead_of_a_paced_consumer(
        ros_node, node_processes, tmp_path):
    from rosgraph_msgs.msg import Clock
    from rotor_twin.nodes import common

    from rotor_twin_msgs.msg import ProbeBlock, Progress

    me = ros_node.get_fully_qualified_name()
    got: list[int] = []
    clocks: list[float] = []
    progress_pub = ros_node.create_publisher(Progress, common.PROGRESS_TOPIC,
                                             common.PROGRESS_QOS)
    stop_at = 30  # the consumer takes blocks 0..29, then goes silent

    def on_block(m):
        got.append(int(m.sequence))
        if m.sequence < stop_at:
            progress_pub.publish(Progress(node=me, sequence=int(m.sequence)))

    ros_node.create_subscription(ProbeBlock, common.PROBES_TOPIC, on_block,
                                 common.PROBES_PUB_QOS)
    ros_node.create_subscription(
        Clock, common.CLOCK_TOPIC,
        lambda c: clocks.append(c.clock.sec + 1e-9 * c.clock.nanosec), common.CLOCK_ALL_QOS)
    integ = node_processes.start(
        "integrator", tmp_path / "integrator.log", "mode:=fast", "wait_for_subscribers:=1",
        f"pace_with:=['{ros_node.get_name()}']", "pace_timeout_s:=3.0",
        "initial_speed_rad_s:=300.0", params_file=CONFIG)
    try:
        _wait(lambda: len(got) >= stop_at + 2, 120, "the first blocks")
        threading.Event().wait(1.5)
        # held: two blocks beyond the last one taken, the clock at the end of the first
        # of them (the one the consumer works on)
        assert got == list(range(stop_at + 2)), got[-5:]
        assert clocks[-1] == pytest.approx((stop_at + 1) * 0.01, abs=1e-9)
        # silent for pace_timeout_s: no longer waited for, the twin goes on
        _wait(lambda: len(got) > stop_at + 50, 60, "blocks after the pacing timeout")
        assert got == list(range(len(got)))
    finally:
        node_processes.stop(integ)
    log = (tmp_path / "integrator.log").read_text()
    assert f"pacing with {me} from block 0" in log
    assert "not waited for until it catches up" in log
