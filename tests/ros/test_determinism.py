"""Fast mode is deterministic and its bag is dated in simulated time.

The default scenario (config/scenario_default.yaml: run-up, 450 rad/s, rub in and out,
215 rad/s, crack) is run by the launcher twice, the second time stepping a different
number of blocks per stepper call: probe data, predictions, speed commands and fault
reports (kinds, planes, times, confidences, evidence) must be the same, exactly. The
first run's bag must date every message at the simulated time of its publication: within
one block period of its header stamp, speed commands at the scenario's step times.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
STEP_TIMES = [0.0, 0.5, 4.5, 13.5]  # initial speed, then the scenario's set_speed steps
RUB_ON, RUB_OFF, CRACK_ON, END = 9.5, 12.0, 21.0, 25.0


def test_the_default_scenario_twice_gives_the_same_run(default_scenario_run, launch_default,
                                                       tmp_path):
    from rotor_twin.analysis.run_digest import run_digest

    first = default_scenario_run
    config = tmp_path / "twin.yaml"  # the same node set, 3 blocks per call instead of 10
    text = (ROOT / "config" / "twin.yaml").read_text()
    assert "blocks_per_call: 10" in text
    config.write_text(text.replace("blocks_per_call: 10", "blocks_per_call: 3"))
    second = launch_default(tmp_path / "again", config=config)

    a, b = run_digest(first.bag_dir), run_digest(second.bag_dir)
    assert a.differences(b) == []
    assert a.probe_blocks == 2500
    assert [round(t, 9) for t, _ in a.speed_commands] == STEP_TIMES
    assert [p[0] for p in a.predictions] == STEP_TIMES  # stamped when commanded
    live_a = [(f.kind, f.plane, f.active, f.confidence, f.onset_s, f.stamp_s)
              for f in first.fault_flags]
    live_b = [(f.kind, f.plane, f.active, f.confidence, f.onset_s, f.stamp_s)
              for f in second.fault_flags]
    assert live_a == live_b
    # what the launcher saw live is what the bag holds: (stamp, kind, plane, active,
    # confidence, onset, evidence)
    assert [(k[1], k[2], k[3], k[4], k[5], k[0]) for k in a.fault_reports] == \
        [(k, p, act, c, round(o, 9), round(s, 9)) for k, p, act, c, o, s in live_a]
    # and it is the scenario's story, not two empty runs: the rub flagged at its node
    # while rubbing and cleared after, the crack after its injection
    reports = a.fault_reports
    rub = [r for r in reports if r[1] == "rub"]
    assert [(r[2], r[3]) for r in rub] == [("node 24", True), ("node 24", False)]
    assert RUB_ON < rub[0][0] < RUB_OFF < rub[1][0] < CRACK_ON
    crack = [r for r in reports if r[1] == "crack" and r[3]]
    assert crack and CRACK_ON < crack[0][0] < END
    assert all(r[6] for r in reports)  # evidence is part of what is compared


def test_the_fast_mode_bag_dates_messages_at_their_simulated_publication(
        default_scenario_run):
    from rotor_twin.analysis.run_digest import log_time_offsets
    from rotor_twin.io.bag_reader import open_bag

    res = default_scenario_run
    with open_bag(res.bag_dir) as bag:
        blocks = [(r.log_time_ns, bag.decode(r)) for r in bag.records(["/rotor/probes"])]
        commands = [r.log_time_ns * 1e-9 for r in bag.records(["/rotor/speed_command"])]
    period = blocks[0][1].samples_per_probe / blocks[0][1].sample_rate_hz  # one block (s)
    assert [b.sequence for _, b in blocks] == list(range(2500))
    # a block's stamp is its first sample, from the sample counter (independent of log)
    for _, b in blocks:
        stamp = b.header.stamp.sec + 1e-9 * b.header.stamp.nanosec
        assert stamp == pytest.approx((100 * b.sequence + 1) / b.sample_rate_hz, abs=1e-9)
    logs = [t for t, _ in blocks]
    assert logs == sorted(logs)  # log time runs with the data, never back
    # at most two blocks out at one simulated instant (two in flight; the issue: 1504 of
    # 2500 blocks shared one log time)
    assert max(Counter(logs).values()) <= 2

    offsets = log_time_offsets(res.bag_dir)
    assert set(offsets) == {"/rotor/probes", "/rotor/prediction", "/rotor/fault_reports",
                            "/rotor/speed_command", "/diagnostics"}
    for topic, o in offsets.items():
        print(f"{topic:24s} {o.messages:6d} messages  max |log - stamp| "
              f"{o.max_abs_s * 1e3:.3f} ms  mean {o.mean_s * 1e3:+.3f} ms")
        assert o.max_abs_s <= period + 1e-6, (topic, o)
    # speed commands were published at the scenario's step times, stamped with them
    assert commands == pytest.approx(STEP_TIMES, abs=1e-9)
