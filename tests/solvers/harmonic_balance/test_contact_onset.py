"""Contact onsets on a continuation branch: located exactly, never stepped over.

Independent expectation: where the branch leaves or rejoins the no-contact branch, the
orbit grazes the stator, so that speed is where the *linear* unbalance response's orbit
radius at the rub node equals the clearance (a different code path: the linear analysis,
solved by root finding). It does not depend on the contact stiffness, and the fold where
the branch turns back at grazing (the jump-up) lies exactly there, at amplitude = clearance.
"""

from __future__ import annotations

import numpy as np
import pytest
from rotor_twin.analysis.unbalance import unbalance_response
from rotor_twin.solvers.harmonic_balance.api import sweep
from scipy.optimize import brentq

CLEARANCE = 8e-5


@pytest.fixture(scope="module")
def grazing_speeds(two_span):
    """(rising flank, falling flank) speeds where the linear orbit at node 24 reaches the
    clearance."""

    def gap(w):
        r = unbalance_response(two_span, np.array([w]), method="direct")
        return r.amplitude("24", "major")[0] - CLEARANCE

    return brentq(gap, 300.0, 440.0, xtol=1e-10), brentq(gap, 480.0, 640.0, xtol=1e-10)


@pytest.mark.parametrize("kc", [5e8, 1e9, 2e9])
def test_jump_up_at_grazing_is_located_exactly(two_span, grazing_speeds, kc):
    br = sweep(two_span, 350.0, 850.0, ["rub"], node=24,
               overrides={"rub": {"contact_stiffness_n_per_m": kc}})
    rise, fall = grazing_speeds
    assert not br.failures
    ups = [f for f in br.folds if f["kind"] == "jump_up"]
    assert len(ups) == 1, br.folds
    up = ups[0]
    assert up["non_smooth"]
    assert up["speed"] == pytest.approx(fall, rel=1e-7)
    assert up["amplitude"] == pytest.approx(CLEARANCE, rel=1e-6)
    # no fold is reported where nothing touches
    assert all(f["amplitude"] >= CLEARANCE * (1 - 1e-6) for f in br.folds)
    # both onsets are points of the branch
    speeds = sorted(e["speed"] for e in br.events)
    np.testing.assert_allclose(speeds, [rise, fall], rtol=1e-7)
    assert [e["contact"] for e in sorted(br.events, key=lambda e: e["index"])] == [
        "begins", "ends"]
    # the jump-down (a smooth fold) is still fitted, above the clearance
    down, = (f for f in br.folds if f["kind"] == "jump_down")
    assert not down.get("non_smooth") and down["amplitude"] > 1.1 * CLEARANCE


def test_partial_rub_onsets_are_events_too(two_span, grazing_speeds):
    """A partial rub over half the ring: the (nearly circular) linear orbit grazes it
    at the same speeds; the generic event handles it through its own margin."""
    from rotor_twin.faults import make_fault

    rub = make_fault(two_span, "half", "partial_rub", {
        "node": 24, "clearance_m": CLEARANCE, "contact_stiffness_n_per_m": 1e9,
        "friction": 0.15, "arc_start_deg": 30.0, "arc_end_deg": 210.0})
    br = sweep(two_span, 350.0, 600.0, [rub], node=24)
    rise, fall = grazing_speeds
    speeds = sorted(e["speed"] for e in br.events)
    assert len(speeds) >= 1
    assert speeds[0] == pytest.approx(rise, rel=1e-5)
    assert all(abs(p.amplitude - CLEARANCE) < 1e-6 * CLEARANCE
               for p in br.points if p.event)


def test_margin_signs(two_span):
    from rotor_twin.faults import make_fault

    rub = make_fault(two_span, "r", "rub", {"node": 24, "clearance_m": 1e-4,
                                            "contact_stiffness_n_per_m": 1e9})
    q = np.array([[0.0, 0.0], [1e-4, 0.0], [0.0, 2e-4]])
    np.testing.assert_allclose(rub.contact_margin(q), [-1e-4, 0.0, 1e-4], atol=1e-18)
    part = make_fault(two_span, "p", "partial_rub", {
        "node": 24, "clearance_m": 1e-4, "contact_stiffness_n_per_m": 1e9,
        "arc_start_deg": 0.0, "arc_end_deg": 90.0, "arc_edge_deg": 0.0})
    m = part.contact_margin(np.array([[1.5e-4, 1.5e-4], [-2e-4, 0.0], [5e-5, 5e-5]]))
    assert m[0] > 0 and m[1] < 0 and m[2] < 0
