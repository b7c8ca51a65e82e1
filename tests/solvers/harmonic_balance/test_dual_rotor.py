"""Dual rotor (paper case B): multi-frequency HB on the torus and on one base ω1/5.

The case file's partial-rub contact stiffness (1e9 N/m, an assumption) gives no
bounded periodic response at ω1 = 100 rad/s with the other assumptions (Newmark
diverges to millimetre orbits too), so these checks use kc = 1e6 N/m.
"""

import numpy as np
import pytest
from nonlinearities import CubicSpring
from rotor_twin.solvers.harmonic_balance.api import problem_for, resolve_faults, steady_state
from rotor_twin.solvers.harmonic_balance.harmonics import box, collapse_to_one_frequency

SOFT = {"partial_rub": {"contact_stiffness_n_per_m": 1e6}}


def _map_to_1d(h2, h1):
    _, m = __import__("rotor_twin.solvers.harmonic_balance.harmonics",
                      fromlist=["x"]).commensurate_base(h2.base_ratios)
    return [h1.position([int(k)]) for k in h2.indices @ m]


def test_torus_solver_equals_one_dimensional_base_w1_over_5(dual_rotor):
    """A smooth nonlinearity (cubic springs at node 12): the 2-D torus solution
    and the 1-D solution with base ω1/5 agree to solver tolerance."""
    d = dual_rotor.dof_index(12, "x")
    springs = [CubicSpring(d, 1e12), CubicSpring(d + 1, 1e12)]
    for s in springs:
        s.rotor = 1
    h2 = box((3, 3), (1.0, 1.4))
    h1 = collapse_to_one_frequency(h2)
    s2 = problem_for(dual_rotor, springs, h2).solve(100.0)
    s1 = problem_for(dual_rotor, springs, h1).solve(100.0)
    X2, X1 = s2.harmonics(), s1.harmonics()[_map_to_1d(h2, h1)]
    assert np.abs(X2 - s2.linear.Q_lin).max() > 0.05 * np.abs(X2).max()  # really nonlinear
    assert np.abs(X2 - X1).max() < 1e-7 * np.abs(X2).max()
    assert s1.stable and s2.stable


def test_partial_rub_torus_vs_one_dimensional(dual_rotor):
    """With the partial rub the two agree to the lattice aliasing of the 7:5
    resonance (terms l and l ± (7, −5) share one frequency in 1-D): < 1 %."""
    _, objs = resolve_faults(dual_rotor, ["partial_rub"], SOFT)
    h2 = box((3, 3), (1.0, 1.4), oversampling=32)  # 128 x 128: the 5° arc edge resolved
    h1 = collapse_to_one_frequency(h2)
    s2 = steady_state(dual_rotor, 100.0, objs, hset=h2)
    s1 = steady_state(dual_rotor, 100.0, objs, hset=h1)
    X2, X1 = s2.harmonics(), s1.harmonics()[_map_to_1d(h2, h1)]
    assert np.abs(s2.F_nl).max() > 10.0  # contact
    assert np.abs(X2 - X1).max() < 1e-2 * np.abs(X2).max()


def test_against_full_newmark_at_100(dual_rotor):
    from rotor_twin.solvers.time_response import simulate

    _, objs = resolve_faults(dual_rotor, ["partial_rub"], SOFT)
    w = 100.0
    # 128 x 128 torus grid: the 5° arc edge resolved (aliasing 0.7 %, 5.5 % on the default
    # 64 x 64 grid, which shows on the third line at node 4)
    sol = steady_state(dual_rotor, w, objs, hset=box((3, 3), (1.0, 1.4), oversampling=32))
    r = simulate(dual_rotor, w, 5.0, faults=objs, nodes=["12", "4"], steps_per_rev=400)
    T = 2 * np.pi * 5 / w  # common period of ω1 and 1.4 ω1
    sel = r.t > r.t[-1] - 4 * T + 1e-12
    tw = r.t[sel]
    for col, node in ((0, "12"), (2, "4")):
        X = sol.harmonics([dual_rotor.dof_index(node, "x")])[:, 0]
        lines = np.array([(2 if f > 0 else 1) * np.mean(r.outputs[sel, col]
                                                      * np.exp(-1j * f * tw))
                          for f in sol.frequencies])
        if node == "4":  # the paper's output node: its three leading lines
            lead = np.argsort(-np.abs(lines))[:3]
        else:  # at the rub node: the ω1 and ω2 lines
            lead = [sol.hset.position([1, 0]), sol.hset.position([0, 1])]
        for k in lead:
            assert abs(X[k]) == pytest.approx(abs(lines[k]), rel=2e-2)
        if node == "12":
            # the contact's 2·ω2 line: Newmark converges to HB as dt → 0 (9.5 % at
            # 400 steps/rev, 5.9 % at 1600); only a loose check here
            k2 = sol.hset.position([0, 2])
            assert abs(X[k2]) == pytest.approx(abs(lines[k2]), rel=0.15)


def test_steady_state_default_one_frequency_set_agrees_with_the_torus(dual_rotor):
    """The default set for 1 : 1.4 is the 1-D one (base ω1/5); ``torus=True`` the
    64 x 64 box. Matched by their (l1, l2) labels, the leading lines at the
    paper's output node and the orbit agree within 2 % (the torus grid's aliasing,
    docs/harmonic-balance.md); the run-up's Floquet steps are the same."""
    from rotor_twin.solvers.harmonic_balance.api import stability_steps

    _, objs = resolve_faults(dual_rotor, ["partial_rub"], SOFT)
    s1 = steady_state(dual_rotor, 100.0, objs, stability=False)
    s2 = steady_state(dual_rotor, 100.0, objs, stability=False, torus=True)
    assert s1.hset.n_base == 1 and s1.hset.n_harmonics == 25 and s1.hset.is_collapsed
    assert s2.hset == box((3, 3), (1.0, 1.4))
    assert stability_steps(s1.hset) == stability_steps(s2.hset)
    order = [s1.hset.label_position(li) for li in s2.hset.multi_indices]
    np.testing.assert_allclose(s1.frequencies[order], s2.frequencies, rtol=1e-12)
    dof = dual_rotor.dof_index(4, "x")
    X1, X2 = s1.harmonics([dof])[order, 0], s2.harmonics([dof])[:, 0]
    assert np.abs(s2.F_nl).max() > 10.0  # in contact
    lead = np.argsort(-np.abs(X2))[:2]
    assert {tuple(s2.hset.indices[k]) for k in lead} == {(1, 0), (0, 1)}  # ω1, ω2
    for k in lead:
        assert abs(X1[k]) == pytest.approx(abs(X2[k]), rel=2e-2)
    i4 = dual_rotor.node_index(4)
    assert s1.max_radius(i4) == pytest.approx(s2.max_radius(i4), rel=2e-2)
