"""A recorded twin run replayed into a fresh comparator reproduces the live run's fault
reports exactly: kinds, planes, times, confidences, evidence. (The comparator's output is
a function of the data alone: blocks in order, each with the prediction for the speed it
names, however fast the replay and however the topics interleave.)"""

from __future__ import annotations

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


def test_replay_into_a_fresh_comparator_reproduces_the_live_reports(
        default_scenario_run, ros_node, node_processes, tmp_path):
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rotor_twin.analysis.run_digest import fault_report_key, run_digest

    from rotor_twin_msgs.msg import FaultReport

    live = run_digest(default_scenario_run.bag_dir).fault_reports
    assert {"rub", "crack"} <= {r[1] for r in live if r[3]}, live

    replayed: list = []
    ros_node.create_subscription(
        FaultReport, "/rotor/fault_reports", replayed.append,
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                   durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_ALL))
    env = dict(os.environ, AMENT_PREFIX_PATH=sys.prefix)
    # in the recorded twin's namespace; its time source on the replay's /clock
    comparator = node_processes.start("comparator", tmp_path / "comparator.log",
                                      "use_sim_time:=true", params_file=CONFIG,
                                      ros_args=["-r", "__ns:=/rotor"])
    try:
        node_processes.wait(lambda: ros_node.count_subscribers("/rotor/probes") >= 1, 60,
                            "the fresh comparator to subscribe")
        # four times faster than recorded: the comparator lags, takes every block anyway
        rep = subprocess.run(
            [sys.executable, "-m", "rotor_twin.cli.main", "replay",
             str(default_scenario_run.bag_dir),
             "--topics", "/rotor/probes", "/rotor/prediction", "/rotor/speed_command",
             "--rate", "4.0", "--wait-for-subscribers", "30"],
            env=env, capture_output=True, text=True, timeout=300)
        assert rep.returncode == 0, rep.stdout + rep.stderr
        # the comparator may still be working through its queue (slow on a loaded machine)
        deadline = time.monotonic() + 240
        while len(replayed) < len(live) and time.monotonic() < deadline:
            threading.Event().wait(0.1)
        threading.Event().wait(0.5)  # (nothing more may come)
    finally:
        node_processes.stop(comparator)
    got = [fault_report_key(r) for r in replayed]
    for r in got:
        print(f"t = {r[0]:7.3f} s  {r[1]:11s} at {r[2]:8s} {'RAISED ' if r[3] else 'cleared'} "
              f"confidence {r[4]:.6f}")
    assert got == live
