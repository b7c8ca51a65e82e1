"""``rotor-twin replay``: a recorded bag goes out again on its topics, in order, with /clock."""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time

import pytest
from synthetic_bags import BLOCK, FS, probe_blocks, write_bag

pytestmark = pytest.mark.ros


def test_replay_republishes_every_block_in_order_with_clock(tmp_path, ros_node):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from rotor_twin_msgs.msg import ProbeBlock

    msgs, _ = probe_blocks(duration_s=1.0)
    bag = tmp_path / "run"
    write_bag(bag, msgs)

    got: list = []
    clocks: list[int] = []
    done = threading.Event()

    def on_block(m):
        got.append(m)
        if len(got) == len(msgs):
            done.set()

    ros_node.create_subscription(ProbeBlock, "/rotor/probes", on_block,
                                 QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    ros_node.create_subscription(
        Clock, "/clock", lambda c: clocks.append(c.clock.sec * 10**9 + c.clock.nanosec), 100)

    rate = 2.0
    t0 = time.monotonic()
    proc = subprocess.Popen(
        [sys.executable, "-m", "rotor_twin.cli.main", "replay", str(bag), "--rate", str(rate),
         "--wait-for-subscribers", "30"],
        env=os.environ.copy(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert done.wait(60), f"received {len(got)} of {len(msgs)} blocks"
        out, _ = proc.communicate(timeout=30)
    finally:
        proc.kill()
    elapsed = time.monotonic() - t0
    assert proc.returncode == 0, out
    assert [m.sequence for m in got] == [m.sequence for m in msgs]
    assert list(got[3].data) == list(msgs[3].data)
    # Original spacing, scaled by the rate: the replay cannot be faster than its schedule.
    bag_span = (len(msgs) - 1) * BLOCK / FS
    assert elapsed >= 0.9 * bag_span / rate
    # /clock follows the bag's log time (stamp + 1 s in synthetic.write_bag), monotonically.
    assert clocks == sorted(clocks)
    first_stamp = msgs[0].header.stamp.sec * 10**9 + msgs[0].header.stamp.nanosec
    assert clocks[0] == first_stamp + 10**9
    assert clocks[-1] - clocks[0] == pytest.approx(bag_span * 1e9, abs=1e3)


def test_replay_of_something_that_is_not_a_bag_says_so(tmp_path):
    junk = tmp_path / "notabag.mcap"
    junk.write_bytes(b"hello world")
    proc = subprocess.run(
        [sys.executable, "-m", "rotor_twin.cli.main", "replay", str(junk)],
        env=os.environ.copy(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "notabag.mcap" in proc.stderr and "Traceback" not in proc.stderr
