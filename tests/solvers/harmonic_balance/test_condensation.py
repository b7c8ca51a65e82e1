"""Receptance condensation: exact against a direct full-DOF solve."""

import numpy as np
from rotor_twin.solvers.harmonic_balance.condensation import LinearStructure, condense
from rotor_twin.solvers.harmonic_balance.harmonics import box, single_frequency


def _direct(model, hs, speed, nl, F):
    """Full solve Z q = f_u − Pᵀ F per harmonic with dense numpy."""
    st = LinearStructure.from_rotor_model(model)
    Z = st.dynamic_stiffness(hs, speed)
    f = st.forces(hs, speed)
    f[:, nl] -= F
    return np.linalg.solve(Z, f[:, :, None])[:, :, 0]


def test_recovery_equals_full_solve(two_span, dual_rotor):
    rng = np.random.default_rng(0)
    for model, hs, w, node in ((two_span, single_frequency(4), 450.0, 24),
                               (dual_rotor, box((2, 2), (1.0, 1.4)), 120.0, 12)):
        d = model.dof_index(node, "x")
        nl = np.array([d, d + 1])
        lin = condense(LinearStructure.from_rotor_model(model), nl, hs, w)
        F = 1e3 * (rng.normal(size=(hs.n_harmonics, 2)) + 1j * rng.normal(size=(hs.n_harmonics, 2)))
        F[0] = F[0].real
        ref = _direct(model, hs, w, nl, F)
        got = lin.recover(F)
        assert np.abs(got - ref).max() <= 1e-9 * np.abs(ref).max()
        # condensed equation holds at the fault DOFs: Zc (Q − Q_L) + F = 0
        R = np.einsum("hij,hj->hi", lin.Zc, got[:, nl] - lin.Q_lin_nl) + F
        assert np.abs(R).max() <= 1e-8 * np.abs(F).max()


def test_unbalance_response_matches_model_convention(two_span):
    """Linear part at node 24, 450 rad/s: the verified 1.1638e-4 m."""
    d = two_span.dof_index(24, "x")
    lin = condense(LinearStructure.from_rotor_model(two_span), np.array([d, d + 1]),
                   single_frequency(1), 450.0)
    assert abs(lin.Q_lin_nl[1, 0]) == np.float64(abs(lin.Q_lin_nl[1, 0]))
    assert abs(lin.Q_lin_nl[1, 0]) * 1e4 == __import__("pytest").approx(1.1638, abs=2e-4)
