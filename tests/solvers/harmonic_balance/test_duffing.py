"""Analytic anchor: Duffing oscillator through the generic HB core."""

import numpy as np
import pytest
from nonlinearities import CubicSpring
from rotor_twin.solvers.harmonic_balance.condensation import Excitation, LinearStructure
from rotor_twin.solvers.harmonic_balance.continuation import ContinuationOptions, continue_branch
from rotor_twin.solvers.harmonic_balance.harmonics import single_frequency
from rotor_twin.solvers.harmonic_balance.solve import HarmonicBalanceProblem

MU, ZETA, KAPPA, GAMMA, P = 1.0, 0.05, 1.0, 0.1, 0.18


def _branch(H):
    st = LinearStructure(MU * np.eye(1), KAPPA * np.eye(1), ZETA * np.eye(1),
                         np.zeros((1, 1, 1)), np.array([1.0]),
                         [Excitation(0, np.array([P + 0j]), 0.0)])
    prob = HarmonicBalanceProblem(st, [CubicSpring(0, GAMMA)], single_frequency(H))
    opt = ContinuationOptions(ds=0.02, ds_max=0.06, amplitude_scale=1.0)
    return continue_branch(prob, 0.5, 1.6, lambda s: abs(s.Q_nl[1, 0]), options=opt)


def _peak(br):
    """Local maximum of the fundamental amplitude along the branch (parabola
    through the three best points)."""
    a, w = br.amplitudes, br.speeds
    i = int(np.argmax(a))
    c = np.polyfit([-1, 0, 1], a[i - 1:i + 2], 2)
    s0 = -c[1] / (2 * c[0])
    cw = np.polyfit([-1, 0, 1], w[i - 1:i + 2], 2)
    return np.polyval(c, s0), np.polyval(cw, s0)


def test_single_term_peak_matches_formula():
    """H = 1: the peak of the one-term HB equations (a closed form)."""
    a_pk, w_pk = _peak(_branch(1))
    # one-term: ((κ − μΩ² + 3γa²/4)² + (ζΩ)²) a² = P²; the peak has κ − μΩ² + 3γa²/4 = 0
    # to first order, i.e. a ≈ P/(ζΩ) with Ω² = (κ + 3γa²/4)/μ
    a = 2.8
    for _ in range(50):
        w = np.sqrt((KAPPA + 0.75 * GAMMA * a * a) / MU)
        a = P / (ZETA * w)
    assert a_pk == pytest.approx(2.8416, abs=2e-3)
    assert w_pk == pytest.approx(1.2666, abs=2e-3)
    assert a_pk == pytest.approx(a, rel=3e-3)


def test_seven_harmonics_reference_peak_folds_and_stability():
    br = _branch(7)
    a_pk, w_pk = _peak(br)
    assert a_pk == pytest.approx(2.8302, abs=1e-3)
    assert w_pk == pytest.approx(1.2687, abs=2e-3)
    kinds = sorted(f["kind"] for f in br.folds)
    assert kinds == ["jump_down", "jump_up"]
    down = next(f for f in br.folds if f["kind"] == "jump_down")
    up = next(f for f in br.folds if f["kind"] == "jump_up")
    assert down["speed"] > up["speed"]
    # between the folds the middle branch is unstable (fold type), outside stable
    mid = br.points[down["index"] + 1:up["index"] - 1]
    assert len(mid) > 3 and all(p.stable is False and p.kind == "fold" for p in mid)
    upper = [p for p in br.points[:down["index"] - 1] if p.speed > up["speed"] + 0.01]
    lower = [p for p in br.points[up["index"] + 1:] if p.speed < down["speed"] - 0.01]
    assert upper and lower and all(p.stable for p in upper + lower)
    ends = [br.points[0], br.points[-1]]
    assert all(p.stable for p in ends)
    # stability changes coincide with the folds
    for b in br.bifurcations:
        assert min(abs(b["speed"] - f["speed"]) for f in br.folds) < 0.01
