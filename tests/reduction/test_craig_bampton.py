"""Craig–Bampton reduction against the full model."""

import itertools

import numpy as np
import pytest
import scipy.linalg as sla
from rotor_twin.reduction.craig_bampton import craig_bampton, full_order


def iface(model, node=24):
    return [model.dof_index(node, "x"), model.dof_index(node, "y")]


def forced(M, K, C, G, U, W):
    return np.linalg.solve(K - W**2 * M + 1j * W * (C + W * G), W**2 * U)


def test_interface_statics_are_exact(two_span):
    b = iface(two_span) + [two_span.dof_index(8, "x")]
    rm = craig_bampton(two_span, b, 3)
    F = np.zeros(two_span.n_dof)
    F[b] = [1e4, -3e3, 2e4]
    q_full = np.linalg.solve(two_span.K, F)
    u = np.linalg.solve(rm.Kr, rm.project_force(F))
    np.testing.assert_allclose(u[rm.interface_positions], q_full[np.sort(b)], rtol=1e-10)
    # and the whole static shape, recovered at any node
    np.testing.assert_allclose(rm.recover(u), q_full, rtol=1e-8, atol=1e-12 * abs(q_full).max())


def test_all_modes_reproduce_the_full_forced_response(dual_rotor):
    b = iface(dual_rotor, 12)
    n_int = dual_rotor.n_dof - 2
    rm = craig_bampton(dual_rotor, b, n_int)
    W = 150.0
    Gs = np.tensordot(dual_rotor.speed_ratios, dual_rotor.G, axes=1)
    X = forced(dual_rotor.M, dual_rotor.K, dual_rotor.C, Gs, dual_rotor.unbalance_vectors()[0], W)
    Grs = np.tensordot(rm.speed_ratios, rm.Gr, axes=1)
    u = forced(rm.Mr, rm.Kr, rm.Cr, Grs, rm.Ur[0], W)
    np.testing.assert_allclose(rm.recover(u), X, rtol=1e-7, atol=1e-9 * abs(X).max())


def test_converges_to_full_model_as_modes_are_added(two_span):
    """Linear unbalance response at 450 rad/s, node 24 and node 8."""
    W = 450.0
    X = forced(two_span.M, two_span.K, two_span.C, two_span.G[0],
               two_span.unbalance_vectors()[0], W)
    d = [two_span.dof_index(24, "x"), two_span.dof_index(8, "x")]
    errs = []
    for k in (5, 10, 20, 40):
        rm = craig_bampton(two_span, iface(two_span), k)
        u = forced(rm.Mr, rm.Kr, rm.Cr, rm.Gr[0], rm.Ur[0], W)
        errs.append(np.abs(rm.recover(u)[d] - X[d]).max() / np.abs(X[d]).max())
    assert all(a > b for a, b in itertools.pairwise(errs)), errs
    assert errs[-1] < 3e-3, errs


def test_frequencies_are_upper_bounds_and_converge(two_span):
    """Rayleigh–Ritz: reduced undamped frequencies lie above the full ones."""
    w_full = np.sqrt(sla.eigh(two_span.K, two_span.M, eigvals_only=True)[:6])
    prev = None
    for k in (5, 10, 20):
        rm = craig_bampton(two_span, iface(two_span), k)
        w = np.sqrt(sla.eigh(rm.Kr, rm.Mr, eigvals_only=True)[:6])
        assert np.all(w >= w_full * (1 - 1e-10))
        if prev is not None:
            assert np.all(w <= prev * (1 + 1e-10))
        prev = w
    assert prev[0] == pytest.approx(w_full[0], rel=3e-4)


def test_gyroscopics_projected_per_rotor(dual_rotor):
    rm = craig_bampton(dual_rotor, iface(dual_rotor, 12), 10)
    for j in range(2):
        np.testing.assert_allclose(rm.Gr[j], rm.Psi.T @ dual_rotor.G[j] @ rm.Psi)
        np.testing.assert_allclose(rm.Gr[j], -rm.Gr[j].T, atol=1e-12 * abs(rm.Gr[j]).max())
    np.testing.assert_allclose(rm.Ur, dual_rotor.unbalance_vectors() @ rm.Psi)


def test_full_order_container_is_identity(two_span):
    rm = full_order(two_span, iface(two_span))
    assert rm.n == two_span.n_dof
    np.testing.assert_array_equal(rm.interface_positions, iface(two_span))


def test_bad_input(two_span):
    with pytest.raises(ValueError, match="n_modes"):
        craig_bampton(two_span, iface(two_span), 500)
    with pytest.raises(ValueError, match="interface DOFs"):
        craig_bampton(two_span, [10_000], 5)


def _cross_coupled(tmp_path, base):
    """The paper's case A with a cross-coupled (non-symmetric) bearing stiffness, as a
    fluid-film bearing's linear coefficients give."""
    text = (base.parent / "two_span.yaml").read_text()
    old = "{name: left_drive_end, node: 2, kxx: 1.5e8, kyy: 1.5e8}"
    assert old in text
    text = text.replace(old, "{name: left_drive_end, node: 2, kxx: 1.5e8, kyy: 1.5e8, "
                             "kxy: 4.0e7, kyx: -6.0e7}")
    path = tmp_path / "cross_coupled.yaml"
    path.write_text(text)
    from rotor_twin.io.rotor_file import load_model

    return load_model(path)


def test_cross_coupled_stiffness_is_reduced_exactly(tmp_path, two_span):
    """With every internal mode kept the basis spans the whole space, so the reduced
    forced response is the full one, also when K is not symmetric (the constraint
    modes must solve with K_ii, not with a Cholesky factor of one triangle)."""
    from pathlib import Path

    model = _cross_coupled(tmp_path, Path(two_span.source))
    assert not np.array_equal(model.K, model.K.T)
    b = iface(model) + [model.dof_index(2, "x"), model.dof_index(2, "y")]
    rm = craig_bampton(model, b, model.n_dof - len(b))
    W = 450.0
    X = forced(model.M, model.K, model.C, model.G[0], model.unbalance_vectors()[0], W)
    u = forced(rm.Mr, rm.Kr, rm.Cr, rm.Gr[0], rm.Ur[0], W)
    np.testing.assert_allclose(rm.recover(u), X, rtol=1e-7, atol=1e-9 * abs(X).max())
    # and the interface statics stay exact
    F = np.zeros(model.n_dof)
    F[b] = [1e4, -3e3, 2e4, 5e3]
    q = np.linalg.solve(model.K, F)
    np.testing.assert_allclose(rm.recover(np.linalg.solve(rm.Kr, rm.project_force(F))), q,
                               rtol=1e-8, atol=1e-10 * abs(q).max())


def test_positions_of_interface_dofs(two_span):
    b = iface(two_span) + [two_span.dof_index(8, "x")]
    rm = craig_bampton(two_span, b, 4)
    np.testing.assert_array_equal(rm.interface_dofs[rm.positions(b[::-1]) - 4], b[::-1])
    with pytest.raises(ValueError, match="not interface DOFs"):
        rm.positions([0])
    full = full_order(two_span, b)
    np.testing.assert_array_equal(full.positions([0, 7]), [0, 7])  # every DOF is one
