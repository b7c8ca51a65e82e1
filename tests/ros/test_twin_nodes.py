"""The twin's node set over real DDS (loopback, own domain), nodes in separate processes."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "twin.yaml"








def test_speed_service_ramp_prediction_and_refusals(ros_node, tmp_path, node_processes):
    nodes = node_processes
    nodes.params_file = CONFIG
    from rotor_twin.nodes import common

    from rotor_twin_msgs.msg import ProbeBlock, SpeedCommand, SteadyStatePrediction
    from rotor_twin_msgs.srv import SetSpeed

    blocks, preds, commands = [], [], []
    ros_node.create_subscription(ProbeBlock, common.PROBES_TOPIC, blocks.append,
                                 common.PROBES_SUB_QOS)
    ros_node.create_subscription(SteadyStatePrediction, common.PREDICTION_TOPIC, preds.append,
                                 common.LATCHED_SUB_QOS)
    ros_node.create_subscription(SpeedCommand, common.SPEED_COMMAND_TOPIC,
                                 lambda m: commands.append(m.target_rad_s), common.LATCHED_QOS)
    integ = nodes.start("integrator", tmp_path / "integrator.log", "mode:=fast",
                  "max_real_time_factor:=2.0", "initial_speed_rad_s:=300.0")
    steady = nodes.start("steady_state", tmp_path / "steady.log")
    try:
        client = ros_node.create_client(SetSpeed, common.SET_SPEED_SERVICE)
        assert client.wait_for_service(timeout_sec=60.0), (tmp_path / "integrator.log").read_text()
        nodes.wait(lambda: preds and commands and len(blocks) > 20, 60.0, "first prediction")
        assert commands == [300.0] and preds[-1].speeds_rad_s[0] == pytest.approx(300.0)

        def call(target, ramp=0.0):
            fut = client.call_async(SetSpeed.Request(target_rad_s=target, ramp_rad_s2=ramp))
            nodes.wait(fut.done, 30.0, "set_speed answer")
            return fut.result()

        for bad, word in ((math.nan, "finite"), (-5.0, ">= 0"), (1500.0, "maximum")):
            res = call(bad)
            assert not res.accepted and word in res.reason
        n_pred, n_cmd, n_blk = len(preds), len(commands), len(blocks)
        nodes.wait(lambda: len(blocks) > n_blk + 30, 30.0, "blocks after refusals")
        assert len(commands) == n_cmd and len(preds) == n_pred
        assert all(np.allclose(b.speed_rad_s, 300.0) for b in blocks[n_blk:])

        # accepted: 300 -> 320 at 40 rad/s^2 (0.5 s of simulated time)
        res = call(320.0, 40.0)
        assert res.accepted and res.reason == "" and res.current_rad_s == pytest.approx(300.0)
        nodes.wait(lambda: preds[-1].speeds_rad_s[0] == pytest.approx(320.0), 60.0,
              "prediction for 320 rad/s")
        nodes.wait(lambda: blocks[-1].speed_rad_s[-1] == 320.0, 30.0, "speed at 320 rad/s")
        t = np.concatenate([common.stamp_s(b.header.stamp)
                            + np.arange(b.samples_per_probe) / b.sample_rate_hz for b in blocks])
        w = np.concatenate([np.asarray(b.speed_rad_s) for b in blocks])
        ramp = (w > 300.0 + 1e-6) & (w < 320.0 - 1e-6)
        assert ramp.sum() > 1000
        assert np.polyfit(t[ramp], w[ramp], 1)[0] == pytest.approx(40.0, rel=1e-3)
        assert commands[-1] == 320.0
        assert preds[-1].converged and len(preds[-1].probes) == 4
    finally:
        nodes.stop(integ)
        nodes.stop(steady)


def test_launch_healthy_run_records_everything_and_flags_nothing(tmp_path,
                                                                  recorder_domain):
    """rotor-twin launch machinery: scenario with speed changes over a healthy rotor."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    from rotor_twin.nodes.launch import launch
    from rotor_twin.nodes.scenario import load_scenario

    sc = tmp_path / "healthy.yaml"
    sc.write_text("name: healthy\nmode: fast\nmax_real_time_factor: 3.0\n"
                  "initial_speed_rad_s: 300.0\nsteps:\n"
                  "  - {at_s: 1.0, set_speed: {target_rad_s: 340.0, ramp_rad_s2: 80.0}}\n"
                  "  - {at_s: 2.5, set_speed: {target_rad_s: 320.0, ramp_rad_s2: 80.0}}\n"
                  "  - {at_s: 6.0, stop: true}\n")
    res = launch(CONFIG, output_dir=tmp_path / "run", scenario=load_scenario(sc),
                 progress=lambda s: None)
    assert [s[2] for s in res.steps] == [True, True, True]
    assert res.fault_flags == []
    assert sorted(p[0] for p in res.predictions) == pytest.approx([300.0, 320.0, 340.0])
    assert not res.truncated

    # independent reader: every message decodes; ProbeBlock sequence has no gap
    seqs, counts = [], {}
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([res.bag_dir], default_typestore=store) as reader:
        for conn, _, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/rotor/probes":
                seqs.append(int(msg.sequence))
                assert len(msg.data) == msg.samples_per_probe * len(msg.probe_names)
    assert counts == {t: n for t, n in res.topic_counts.items() if n}
    assert seqs == list(range(len(seqs))) and len(seqs) >= 590  # 6 s at 100 blocks/s
    assert counts["/rotor/prediction"] == len(res.predictions) == 3
    assert counts["/rotor/speed_command"] == 3
    # every block the integrator published (its own count, from /diagnostics) is in the bag
    assert res.integrator_blocks == len(seqs) == res.topic_counts["/rotor/probes"]

    # the recorder runs on simulated time: log_time is the simulated time at which each
    # block was published - within one block of its stamp, not wall time (~1.8e9 s) and
    # not the recorder's late receive time
    from rotor_twin.io.bag_reader import open_bag

    with open_bag(res.bag_dir) as bag:
        offsets = []
        for r in bag.records(["/rotor/probes"]):
            stamp = bag.decode(r).header.stamp
            offsets.append(r.log_time_ns * 1e-9 - (stamp.sec + 1e-9 * stamp.nanosec))
    assert max(abs(d) for d in offsets) <= 0.01 + 1e-6  # one block (100 samples at 10 kHz)
