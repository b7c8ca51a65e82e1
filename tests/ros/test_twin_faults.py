"""The twin's node set diagnosing injected faults, and its bag after a recorder crash.

Nodes run as separate processes on the test's own ROS_DOMAIN_ID (loopback); waits are on
conditions, never timed assertions.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "twin.yaml"

SCENARIO = """\
name: faults_short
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
RUB_ON, RUB_OFF, CRACK_ON, END = 3.0, 5.0, 9.0, 11.0


def test_comparator_flags_injected_rub_and_crack_and_nothing_healthy(tmp_path,
                                                                       recorder_domain):
    from rotor_twin.io.bag_reader import open_bag
    from rotor_twin.nodes.launch import launch
    from rotor_twin.nodes.scenario import load_scenario

    sc = tmp_path / "faults.yaml"
    sc.write_text(SCENARIO)
    res = launch(CONFIG, output_dir=tmp_path / "run", scenario=load_scenario(sc),
                 progress=lambda s: None)
    assert all(s[2] for s in res.steps), res.steps
    # steps act at their simulated times (the launcher holds the integrator there)
    assert [round(s[0], 3) for s in res.steps] == [0.3, RUB_ON, RUB_OFF, 6.0, CRACK_ON, END]
    flags = res.fault_flags
    raised = [(f.stamp_s, f.kind, f.plane) for f in flags if f.active]
    # healthy 420 -> 450 rad/s (orbit over the 80 um clearance, as predicted): nothing
    assert not [r for r in raised if r[0] < RUB_ON], raised
    # the rub: flagged at node 24 within 2 s of simulated time, named rub
    rub = [r for r in raised if r[1] == "rub"]
    assert rub and rub[0][2] == "node 24" and RUB_ON < rub[0][0] < RUB_ON + 2.0, raised
    # while rubbing, only the rub and its 1x consequence elsewhere; no crack/oil flags
    assert {r[1] for r in raised if RUB_ON <= r[0] < CRACK_ON} <= {"rub", "sync_change"}
    # it clears after the rub is removed, before the crack
    cleared = {f.kind: f.stamp_s for f in flags if not f.active}
    assert RUB_OFF < cleared["rub"] < CRACK_ON
    # the crack: flagged within 2 s at 215 rad/s (half the first critical), named crack
    crack = [r for r in raised if r[1] == "crack"]
    assert crack and CRACK_ON < crack[0][0] < CRACK_ON + 2.0, raised
    assert not [r for r in raised if r[1] not in ("rub", "crack", "sync_change")]
    # the recorded FaultReports are the ones the launcher saw live
    with open_bag(res.bag_dir) as bag:
        recorded = [bag.decode(m) for m in bag.messages(["/rotor/fault_reports"])]
    assert [(r.kind, r.active) for r in recorded] == [(f.kind, f.active) for f in flags]
    # raised rub and crack reports carry their severity (the rotor file's fault fitted to
    # the windows that raised it); the others and the cleared ones none
    for f, r in zip(flags, recorded, strict=True):
        if f.active and f.kind in ("rub", "crack"):
            assert f.severity is not None and r.severity.status in (1, 2), f
            print(f.kind, f.severity)
        else:
            assert f.severity is None and r.severity.status == 0, f
    # the crack is the rotor file's own (a/D 0.4): its interval must hold it
    sev = crack[0] and next(f.severity for f in flags if f.active and f.kind == "crack")
    assert sev.status == 1, sev.reason
    value, low, high = sev.interval("depth_ratio")
    assert low <= 0.4 <= high, sev






def test_recorder_killed_leaves_bag_readable_up_to_last_chunk(tmp_path, recorder_domain,
                                                              node_processes):
    nodes = node_processes
    nodes.params_file = CONFIG
    from rotor_twin.io.bag_reader import open_bag

    bag_dir = tmp_path / "bag"
    rec = nodes.start("recorder", tmp_path / "recorder.log", f"bag_dir:={bag_dir}",
                "topics:=['probes']")  # relative: the integrator's /probes
    integ = nodes.start("integrator", tmp_path / "integrator.log", "mode:=fast",
                  "max_real_time_factor:=2.0", "wait_for_subscribers:=1")
    try:
        mcap = bag_dir / "bag_0.mcap"
        # wait until several chunks are on disk (the file grows chunk by chunk)
        nodes.wait(lambda: mcap.exists() and mcap.stat().st_size > 400_000, 120,
              "the recorder to write chunks")
        os.killpg(rec.pid, signal.SIGKILL)
        rec.wait(timeout=10)
    finally:
        for p in (integ, rec):
            nodes.stop(p)
    assert rec.returncode == -signal.SIGKILL
    with open_bag(bag_dir) as bag:
        assert bag.truncated
        seqs = []
        for m in bag.messages(["/probes"]):
            msg = bag.decode(m)
            assert len(msg.data) == msg.samples_per_probe * len(msg.probe_names)
            seqs.append(int(msg.sequence))
    # every block up to the cut, none missing (the integrator waited for the recorder)
    assert len(seqs) > 50
    assert seqs == list(range(len(seqs)))
