"""The paper cases against the published ROSS 2.3.0 figures for the same model
(docs/peer-figures.md)."""

from __future__ import annotations

import numpy as np
import pytest
from rotor_twin.analysis.campbell import campbell
from rotor_twin.analysis.modes import complex_modes
from rotor_twin.analysis.unbalance import unbalance_response


def test_two_span_undamped_frequencies(two_span):
    r = complex_modes(two_span, 0.0, damped=False)
    np.testing.assert_allclose(r.natural_frequency_rad_s[:8:2],
                               [429.04, 521.98, 1181.30, 1261.96], atol=0.01)
    r = complex_modes(two_span, 450.0, damped=False)
    np.testing.assert_allclose(r.natural_frequency_rad_s[:4], [427.88, 430.20, 521.49, 522.46],
                               atol=0.01)
    assert r.whirl[:4] == ["backward", "forward", "backward", "forward"]


def test_two_span_damped_at_450(two_span):
    r = complex_modes(two_span, 450.0)
    assert r.damping_ratio[:2] == pytest.approx([0.15, 0.15], abs=0.006)
    assert r.damping_ratio[2:4] == pytest.approx([0.12, 0.12], abs=0.006)
    np.testing.assert_allclose(r.log_decrement, 2 * np.pi * r.damping_ratio
                               / np.sqrt(1 - r.damping_ratio**2))
    np.testing.assert_allclose(r.undamped_frequency_rad_s[:4], [427.88, 430.20, 521.49, 522.46],
                               atol=0.01)


def test_two_span_critical_speeds(two_span):
    cr = campbell(two_span, np.linspace(0.0, 1000.0, 11), n_modes=4)
    fwd = [c.speed_rad_s for c in cr.critical_speeds if c.whirl == "forward"]
    bwd = [c.speed_rad_s for c in cr.critical_speeds if c.whirl == "backward"]
    np.testing.assert_allclose(fwd, [430.15, 522.54], atol=0.01)
    np.testing.assert_allclose(bwd, [427.93, 521.41], atol=0.01)


def test_two_span_unbalance_peak(two_span):
    res = unbalance_response(two_span, np.linspace(400.0, 500.0, 101))
    (s, a), = res.peaks("24", "x")
    assert s == pytest.approx(448.3, abs=0.05)
    assert a == pytest.approx(1.1641e-4, rel=2e-4)
    assert res.amplitude("24", "x")[50] == pytest.approx(1.1638e-4, rel=2e-4)


def test_dual_rotor_frequencies_and_two_speed_sweep(dual_rotor):
    r = complex_modes(dual_rotor, 0.0, damped=False)
    np.testing.assert_allclose(r.natural_frequency_rad_s[:10:2],
                               [127.84, 218.27, 276.61, 416.48, 538.29], atol=0.01)
    speeds = np.linspace(0.0, 400.0, 81)
    a = unbalance_response(dual_rotor, speeds, method="modal")
    b = unbalance_response(dual_rotor, speeds, method="direct")
    np.testing.assert_allclose(a.response, b.response, rtol=1e-6,
                               atol=1e-8 * np.abs(b.response).max())
    # the outer rotor's unbalance turns at 1.4 Ω: one hand-built solve at Ω = 200 rad/s
    W = 200.0
    w = 1.4 * W
    m = dual_rotor
    Z = m.K - w**2 * m.M + 1j * w * (m.C + W * (m.G[0] + 1.4 * m.G[1]))
    x = np.linalg.solve(Z, w**2 * dual_rotor.unbalance_vectors()[1])
    i11 = dual_rotor.dof_index(11, "x")
    assert a.component("11", rotor=1)[0][40] == pytest.approx(x[i11], rel=1e-6)
    assert abs(a.component("11", rotor=1)[0][40]) > 1e-3 * abs(a.component("11", rotor=0)[0][40])
