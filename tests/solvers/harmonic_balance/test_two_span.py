"""Two-span rotor with full annular rub at node 24 (paper case A)."""

import numpy as np
import pytest
from rotor_twin.solvers.harmonic_balance.api import resolve_faults, steady_state, sweep
from rotor_twin.solvers.harmonic_balance.results import periodic_state


def _lines(t, x, freqs):
    """One-sided amplitudes of x(t) at the given frequencies (whole periods)."""
    return np.array([(2 if f > 0 else 1) * np.mean(x * np.exp(-1j * f * t)) for f in freqs])


def test_against_full_newmark_at_450(two_span):
    from rotor_twin.solvers.time_response import simulate

    w = 450.0
    sol = steady_state(two_span, w, ["rub"], harmonics=5)
    i24 = two_span.node_index(24)
    r = simulate(two_span, w, 0.4, faults=["rub"], nodes=["24"], steps_per_rev=400)
    assert r.n_modes is None  # full model
    T = 2 * np.pi / w
    sel = r.t > r.t[-1] - 4 * T + 1e-12
    x, y = r.outputs[sel, 0], r.outputs[sel, 1]
    radius_nm = np.hypot(x, y).max()
    assert sol.max_radius(i24) == pytest.approx(radius_nm, rel=5e-3)
    assert sol.max_radius(i24) > 8e-5  # in contact (clearance 80 µm)
    X, Y = sol.node_harmonics(i24)
    nu = sol.frequencies
    Xn, Yn = _lines(r.t[sel], x, nu), _lines(r.t[sel], y, nu)
    lead = np.argsort(-np.abs(X))[:1]
    assert np.abs(X[lead]) == pytest.approx(np.abs(Xn[lead]), rel=1e-2)
    assert np.abs(Y[lead]) == pytest.approx(np.abs(Yn[lead]), rel=1e-2)
    # phase too: the complex line, relative to its size
    assert abs(X[1] - Xn[1]) < 1e-2 * abs(X[1])
    assert sol.stable


def test_periodic_state_is_consistent_with_harmonics(two_span):
    sol = steady_state(two_span, 450.0, ["rub"], harmonics=3)
    q0, qd0 = periodic_state(sol, 0.0)
    X = sol.harmonics()
    assert np.allclose(q0, X.real.sum(axis=0))
    assert np.allclose(qd0, (1j * sol.frequencies[:, None] * X).real.sum(axis=0))
    T = 2 * np.pi / 450.0
    q1, _ = periodic_state(sol, T)
    assert np.allclose(q0, q1, atol=1e-12)


@pytest.fixture(scope="module")
def branch_500_700(two_span):
    return sweep(two_span, 500.0, 700.0, ["rub"], node=24, harmonics=3)


def test_branch_folds_and_coexisting_solutions(branch_500_700):
    br = branch_500_700
    assert not br.failures
    kinds = sorted(f["kind"] for f in br.folds)
    assert kinds == ["jump_down", "jump_up"]
    down = next(f for f in br.folds if f["kind"] == "jump_down")
    up = next(f for f in br.folds if f["kind"] == "jump_up")
    # the peer study: with kc = 1e9 three solutions coexist near 575–625 rad/s
    assert up["speed"] < 580 and down["speed"] > 620
    at600 = [p for p in br.points if abs(p.speed - 600) < 8]
    assert any(p.stable and p.amplitude > 1.1e-4 for p in at600)
    assert any(p.stable is False for p in at600)
    assert any(p.stable and p.amplitude < 8e-5 for p in at600)


def test_stability_confirmed_by_time_integration(two_span, branch_500_700):
    """Start full-order Newmark on the stable and on the unstable contact
    solution near 600 rad/s, perturbed by 1 %: the first stays, the second leaves."""
    from rotor_twin.solvers.stepper import NewmarkIntegrator
    from rotor_twin.solvers.time_response import reduce_model

    br = branch_500_700
    i24 = two_span.node_index(24)
    _, objs = resolve_faults(two_span, ["rub"])
    rm = reduce_model(two_span, objs, None)
    P = np.zeros((2, two_span.n_dof))
    P[0, 4 * i24], P[1, 4 * i24 + 1] = 1.0, 1.0
    outcome = {}
    for stable in (True, False):
        cands = [p for p in br.points if p.stable is stable and abs(p.speed - 600) < 15
                 and p.amplitude > 8.5e-5]
        sol = min(cands, key=lambda p: abs(p.speed - 600)).solution
        assert (sol.stability.kind == "stable") is stable
        q0, qd0 = periodic_state(sol, 0.0)
        dt = 2 * np.pi / sol.speed / 200
        ig = NewmarkIntegrator(rm, dt, speed=sol.speed, faults=objs, output_matrix=P,
                               u0=1.01 * q0, ud0=1.01 * qd0)
        r = np.hypot(*ig.step_block(200 * 50).outputs.T)
        outcome[stable] = (sol.max_radius(i24), r[-200:].max())
    a, nm = outcome[True]
    assert nm == pytest.approx(a, rel=2e-3)  # stays on the stable solution
    a, nm = outcome[False]
    assert abs(nm - a) > 0.1 * a  # leaves the unstable one
