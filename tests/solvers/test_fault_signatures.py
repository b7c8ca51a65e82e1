"""Time-domain signatures of the crack and the oil film against independent
linear predictions (critical speed from the Campbell diagram; oil-whirl
threshold from the eigenvalues of the model with linearised film coefficients)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from rotor_twin.analysis.campbell import campbell
from rotor_twin.faults import build_faults
from rotor_twin.signals.order_tracking import waterfall
from rotor_twin.solvers.time_response import interface_deflection, simulate
from scipy.optimize import brentq


def order_track(r, node, orders, n_revs, step_revs):
    x, y = r.orbit(node)
    return waterfall(np.vstack([x, y]), r.fs, shaft_angle_rad=r.theta[:, 0], t0=r.t[0],
                     n_revs=n_revs, step_revs=step_revs, orders=orders)


@pytest.fixture(scope="module")
def first_forward_critical(two_span):
    cr = campbell(two_span, np.linspace(0.0, 600.0, 13), n_modes=4)
    fwd = [c.speed_rad_s for c in cr.critical_speeds if c.whirl == "forward" and c.order == 1]
    return min(fwd)


def test_crack_2x_resonance_at_half_the_first_critical_in_a_run_up(two_span,
                                                                   first_forward_critical):
    """Breathing crack (element 21-22): in a slow run-up 150 -> 300 rad/s the 2x
    order at the cracked station peaks where 2 Omega meets the first forward mode;
    the healthy rotor has no 2x at all."""
    half = 0.5 * first_forward_critical
    kw = {"n_modes": 10, "nodes": [21], "ramp_to": 300.0, "ramp_rate": 50.0,
          "steps_per_rev": 64}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cracked = simulate(two_span, 150.0, 3.0, faults=["crack"], **kw)
        healthy = simulate(two_span, 150.0, 3.0, **kw)
    wf_c = order_track(cracked, "21", (1.0, 2.0), 8, 2)
    wf_h = order_track(healthy, "21", (1.0, 2.0), 8, 2)
    speed, a2, _ = wf_c.bode(2.0)
    k = int(np.argmax(a2))
    assert speed[k] == pytest.approx(half, rel=0.03), (speed[k], half)
    # a resonance, not a trend (broad: the first mode has ζ ≈ β0 ω/2 ≈ 0.2)
    assert 0.1 * speed.size < k < 0.9 * speed.size
    assert a2[0] < 0.5 * a2[k] and a2[-1] < 0.7 * a2[k]
    # healthy: the 2x order is leakage only (unbalance gives 1x)
    _, a2_h, _ = wf_h.bode(2.0)
    _, a1_h, _ = wf_h.bode(1.0)
    assert a2_h.max() < 2e-3 * a2[k]
    assert a2[k] > 0.02 * a1_h.max()  # the crack's 2x is a real signature


def _oil_setup(two_span):
    oil, = build_faults(two_span, ["oil_whirl"], overrides={"oil_whirl": {"active": True}})
    lin = two_span.without_bearings([oil.replaces_bearing])
    return oil, lin


def _least_stable_eigenvalue(lin, oil, speed):
    """Rightmost eigenvalue of the model with the film's linearised K, C."""
    K = lin.K.copy()
    C = lin.C + lin.gyroscopic(speed)
    k, c = oil.linearised(speed)
    d = np.asarray(oil.dofs)
    K[np.ix_(d, d)] += k
    C[np.ix_(d, d)] += c
    n = K.shape[0]
    Minv = np.linalg.inv(lin.M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    lam = np.linalg.eigvals(A)
    return lam[np.argmax(lam.real)]


@pytest.fixture(scope="module")
def oil_threshold(two_span):
    oil, lin = _oil_setup(two_span)
    th = brentq(lambda s: _least_stable_eigenvalue(lin, oil, s).real, 300.0, 1000.0, xtol=0.5)
    ratio = abs(_least_stable_eigenvalue(lin, oil, th).imag) / th
    return th, ratio


@pytest.mark.parametrize("factor", [0.9, 1.1])
def test_oil_whirl_appears_above_the_linear_threshold_only(two_span, oil_threshold, factor):
    """From a small perturbation of the journal about its static position:
    below the threshold the sub-synchronous content decays, above it a line at
    0.4-0.5x running speed grows (the linear whirl ratio)."""
    threshold, ratio = oil_threshold
    assert 0.4 < ratio < 0.5
    oil, lin = _oil_setup(two_span)
    speed = factor * threshold
    C = oil.values["clearance_m"]
    q0 = interface_deflection(lin, oil.dofs,
                              oil.static_position(speed) + np.array([0.03 * C, 0.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = simulate(two_span, speed, 2.0, faults=[oil], n_modes=10, nodes=[2],
                     steps_per_rev=50, initial_displacement=q0)
    wf = order_track(r, "2", (1.0,), 16, 16)
    so, S = wf.spectrum_orders, wf.spectrum[:, 0, :]
    band = (so > 0.2) & (so < 0.8)
    sub = S[:, band].max(axis=1)
    one_x = S[:, np.argmin(np.abs(so - 1.0))]
    if factor < 1:
        assert sub[-1] < 0.1 * sub[0]
        assert sub[-1] < 0.1 * one_x[-1]
    else:
        assert sub[-1] > 10 * sub[0]
        peak = so[band][np.argmax(S[-1, band])]
        assert 0.4 <= peak <= 0.5, peak
        assert sub[-1] > one_x[-1]  # whirl dominates the journal orbit
