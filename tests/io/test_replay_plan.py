"""ReplayPlan: topic choice, start/duration window and rate scaling (no ROS)."""

from __future__ import annotations

import pytest
from rotor_twin.io.bag_reader import BagError
from rotor_twin.io.replay import ReplayPlan
from synthetic_bags import BLOCK, FS, probe_blocks, write_bag


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    msgs, _ = probe_blocks(duration_s=2.0)
    path = tmp_path_factory.mktemp("plan") / "run"
    write_bag(path, msgs)
    return path, len(msgs)


def test_whole_bag_keeps_spacing_scaled_by_rate(bag):
    path, n = bag
    items = list(ReplayPlan.open(path, rate=4.0))
    assert len(items) == n
    dt_block = BLOCK / FS
    offsets = [i.wall_offset_s for i in items]
    assert offsets[0] == 0.0
    for k, off in enumerate(offsets):
        assert off == pytest.approx(k * dt_block / 4.0, abs=1e-9)


def test_start_and_duration_select_a_window(bag):
    path, _ = bag
    items = list(ReplayPlan.open(path, start_s=0.5, duration_s=0.5))
    seqs = [i.record.sequence for i in items]
    dt_block = BLOCK / FS  # 0.05 s
    assert len(items) == int(round(0.5 / dt_block)) + 1  # both ends included
    assert items[0].wall_offset_s == pytest.approx(0.0)
    assert seqs == sorted(seqs)


def test_bad_requests_are_refused_with_reasons(bag):
    path, _ = bag
    with pytest.raises(BagError, match="no topic /nope"):
        ReplayPlan.open(path, topics=["/nope"])
    with pytest.raises(ValueError, match="rate"):
        ReplayPlan.open(path, rate=0.0)
    with pytest.raises(ValueError, match="start"):
        ReplayPlan.open(path, start_s=-1.0)
