"""PublicationClock: simulated time at a publication instant, from (source, sim) ticks."""

from __future__ import annotations

import numpy as np
import pytest
from rotor_twin.nodes.publication_clock import PublicationClock

MS = 1_000_000  # ns


def test_the_last_tick_at_or_before_the_instant_dates_it():
    c = PublicationClock()
    assert c.at(5 * MS) is None and not c.decided(5 * MS) and c.latest_ns is None
    for k in range(10):  # tick k published at wall 10k ms, sets simulated time k*0.01 s
        c.add(10 * k * MS, k * 10 * MS)
    assert c.at(0) == 0 and c.at(10 * MS) == 10 * MS  # published with the tick: its time
    assert c.at(25 * MS) == 20 * MS  # between ticks 2 and 3: the clock said 20 ms then
    assert c.at(-1) == 0  # before the first tick: the simulation had not started
    assert c.decided(89 * MS) and not c.decided(90 * MS) and not c.decided(95 * MS)
    assert c.latest_ns == 90 * MS


def test_random_publications_match_a_stepped_clock():
    """Against an independent model: the simulated clock is a step function of wall
    time; any instant must get the step's value, whatever order queries come in."""
    rng = np.random.default_rng(3)
    wall = np.cumsum(rng.integers(1, 2000, 500)) * 1000  # tick instants (ns), increasing
    sim = np.cumsum(rng.integers(0, 3, 500)) * 10 * MS  # held (0) or advanced
    c = PublicationClock()
    for w, s in zip(wall, sim, strict=True):
        c.add(int(w), int(s))
    q = rng.integers(int(wall[0]), int(wall[-1]), 2000)
    expect = sim[np.searchsorted(wall, q, side="right") - 1]
    assert [c.at(int(x)) for x in q] == expect.tolist()


def test_old_ticks_are_forgotten_but_the_newest_kept():
    c = PublicationClock(keep_ns=100 * MS)
    for k in range(1000):
        c.add(k * MS, k * MS)
    assert len(c) <= 102
    assert c.at(999 * MS) == 999 * MS and c.at(950 * MS) == 950 * MS
    assert c.at(0) == c.at(880 * MS) == pytest.approx(c._sim[0])
