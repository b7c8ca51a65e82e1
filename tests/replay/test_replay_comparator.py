"""A recorded twin run replayed into a fresh comparator reproduces the live run's fault
flags: the same kinds in the same order, onsets within one analysis window."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "twin.yaml"
SCENARIO = """\
name: replay_check
mode: fast
initial_speed_rad_s: 420.0
steps:
  - {at_s: 0.3, set_speed: {target_rad_s: 450.0, ramp_rad_s2: 100.0}}
  - {at_s: 3.0, fault: {name: rub, action: inject}}
  - {at_s: 5.0, fault: {name: rub, action: clear}}
  - {at_s: 6.0, set_speed: {target_rad_s: 215.0, ramp_rad_s2: 200.0}}
  - {at_s: 9.0, fault: {name: crack, action: inject}}
  - {at_s: 11.0, stop: true}
"""




def test_replay_into_a_fresh_comparator_reproduces_the_live_flags(tmp_path, ros_node,
                                                                 node_processes):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rotor_twin.nodes.launch import launch
    from rotor_twin.nodes.scenario import load_scenario

    from rotor_twin_msgs.msg import FaultReport

    sc = tmp_path / "scenario.yaml"
    sc.write_text(SCENARIO)
    live = launch(CONFIG, output_dir=tmp_path / "live", scenario=load_scenario(sc),
                  progress=lambda s: None)
    live_flags = [(f.kind, f.active, f.onset_s, f.stamp_s) for f in live.fault_flags]
    assert {"rub", "crack"} <= {k for k, a, *_ in live_flags if a}, live_flags

    replayed: list = []
    ros_node.create_subscription(
        FaultReport, "/rotor/fault_reports", replayed.append,
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_ALL))
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    comparator = node_processes.start("comparator", tmp_path / "comparator.log",
                                      "use_sim_time:=true", params_file=CONFIG)
    try:
        node_processes.wait(lambda: ros_node.count_subscribers("/rotor/probes") >= 1, 60,
                            "the fresh comparator to subscribe")
        rep = subprocess.run(
            [sys.executable, "-m", "rotor_twin.cli.main", "replay", str(live.bag_dir),
             "--topics", "/rotor/probes", "/rotor/prediction", "/rotor/speed_command",
             "--rate", "1.0", "--wait-for-subscribers", "30"],
            env=env, capture_output=True, text=True, timeout=300)
        assert rep.returncode == 0, rep.stdout + rep.stderr
        # the comparator may still be working through its queue (slow on a loaded machine)
        deadline = time.monotonic() + 240
        while len(replayed) < len(live_flags) and time.monotonic() < deadline:
            threading.Event().wait(0.1)
    finally:
        node_processes.stop(comparator)

    got = [(r.kind, bool(r.active), r.onset.sec + 1e-9 * r.onset.nanosec,
            r.header.stamp.sec + 1e-9 * r.header.stamp.nanosec) for r in replayed]
    assert [(k, a) for k, a, *_ in got] == [(k, a) for k, a, *_ in live_flags], (got,
                                                                                 live_flags)
    # onsets within one analysis window (the comparator's 32 revolutions at the speed of
    # the flag; 215 rad/s is the slowest speed of the scenario)
    window = 32 * 2 * math.pi / 215.0
    for g, lv in zip(got, live_flags, strict=True):
        print(f"{g[0]:12s} {'raised' if g[1] else 'cleared':8s} onset live {lv[2]:.3f} s, "
              f"replayed {g[2]:.3f} s")
    for (_, _, onset_r, _), (_, _, onset_l, _) in zip(got, live_flags, strict=True):
        assert abs(onset_r - onset_l) <= window, (got, live_flags)
