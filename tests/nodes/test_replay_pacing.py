"""Replay of a fast-mode twin bag paces by simulated time: ``--start``, ``--duration`` and
``--rate`` select and scale simulated seconds (the bag's log time is the simulated time
of publication), checked against the blocks' own header stamps."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

import pytest

pytestmark = pytest.mark.ros

START, DURATION, RATE = 9.5, 2.5, 2.0  # the rub phase of the default scenario, 2x


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_plan_selects_and_scales_simulated_time(default_scenario_run):
    from rotor_twin.io.bag_reader import open_bag
    from rotor_twin.io.replay import ReplayPlan

    with open_bag(default_scenario_run.bag_dir) as bag:
        plan = ReplayPlan(bag, topics=["/rotor/probes"], start_s=START, duration_s=DURATION,
                          rate=RATE)
        items = list(plan)
        stamps = [_stamp(bag.decode(i.record)) for i in items]
        period = bag.decode(items[0].record).samples_per_probe / 10_000.0
    # the simulated seconds asked for: blocks from 9.5 s to 12 s, each block once
    assert stamps[0] == pytest.approx(START, abs=period)
    assert stamps[-1] == pytest.approx(START + DURATION, abs=period)
    assert len(stamps) == pytest.approx(DURATION / period, abs=2)
    # each goes out (stamp - start) / rate after the first: 2 simulated s per wall s
    for item, stamp in zip(items, stamps, strict=True):
        assert item.wall_offset_s == pytest.approx((stamp - START) / RATE, abs=period / RATE)


def test_replay_node_delivers_simulated_seconds_at_the_rate(default_scenario_run, ros_node):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from rotor_twin_msgs.msg import ProbeBlock

    got: list[tuple[float, float]] = []  # (stamp, wall time received)
    ros_node.create_subscription(
        ProbeBlock, "/rotor/probes", lambda m: got.append((_stamp(m), time.monotonic())),
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                   history=HistoryPolicy.KEEP_ALL))
    proc = subprocess.run(
        [sys.executable, "-m", "rotor_twin.cli.main", "replay",
         str(default_scenario_run.bag_dir), "--topics", "/rotor/probes", "--start", str(START),
         "--duration", str(DURATION), "--rate", str(RATE), "--wait-for-subscribers", "30"],
        env=os.environ.copy(), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    deadline = time.monotonic() + 10
    while (len(got) < 2 or got[-1][0] < START + DURATION - 0.01) and time.monotonic() < deadline:
        threading.Event().wait(0.05)
    period = 0.01
    stamps = [s for s, _ in got]
    assert stamps == sorted(stamps)
    assert stamps[0] == pytest.approx(START, abs=period)
    assert stamps[-1] == pytest.approx(START + DURATION, abs=period)
    # never ahead of the schedule (the issue: blocks of 12-25 s in 1.8 s of wall time);
    # measured from the 10th block on (the first ones may wait for the match). Times are
    # taken on receipt, so the anchor block's own delivery delay on a loaded machine shows
    # up as every later block seeming early: 0.4 s of slack for it, against a schedule
    # that spans DURATION / RATE of wall time (all blocks at once would be that far ahead).
    slack = 0.4
    assert slack < 0.5 * DURATION / RATE
    s0, w0 = got[10]
    for s, w in got[10:]:
        assert w - w0 >= (s - s0) / RATE - slack, (s, w - w0)
