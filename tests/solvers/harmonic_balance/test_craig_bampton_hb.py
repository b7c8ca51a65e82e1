"""Harmonic balance on the Craig–Bampton model (``n_modes``): the same reduced
model Newmark CMS-k integrates, recovered in physical DOFs."""

import numpy as np
import pytest
from rotor_twin.dense_solve import solve_dynamic
from rotor_twin.solvers.harmonic_balance.api import (
    linear_structure,
    problem_for,
    resolve_faults,
    steady_state,
)
from rotor_twin.solvers.harmonic_balance.condensation import ReducedStructure, condense
from rotor_twin.solvers.harmonic_balance.harmonics import (
    box,
    collapse_to_one_frequency,
    single_frequency,
)
from rotor_twin.solvers.time_response import reduce_model, simulate


def _rel(a, b):
    return float(np.abs(a - b).max() / np.abs(b).max())


def test_hb_on_craig_bampton_converges_to_exact_condensation(two_span):
    """Two-span rub at 450 rad/s, H = 3: the fault-DOF harmonics approach the exact
    condensation as modes are added, and with every internal mode (a change of
    basis, not a reduction) they are equal."""
    _, objs = resolve_faults(two_span, ["rub"])
    dofs_before = [np.array(f.dofs) for f in objs]
    hs = single_frequency(3)
    i24 = two_span.node_index(24)
    exact = problem_for(two_span, objs, hs).solve(450.0)
    r0 = exact.max_radius(i24)
    errs = []
    for k in (5, 10, 20, 40):
        sol = problem_for(two_span, objs, hs, n_modes=k).solve(450.0)
        assert sol.condensation == f"craig_bampton {k}"
        assert sol.harmonics().shape == (hs.n_harmonics, two_span.n_dof)
        assert sol.dof_names == list(two_span.dof_names)
        assert sol.stability.kind == exact.stability.kind == "stable"
        errs.append(_rel(sol.Q_nl, exact.Q_nl))
    assert all(b < a for a, b in zip(errs, errs[1:], strict=False)), errs
    # measured 1.2e-1, 1.9e-2, 6.0e-3, 2.5e-4; node-24 radius at k = 40: 1.4e-4. The
    # tail converges slowly because the damping (β·K_shaft, not ∝ the full K) couples
    # the truncated high modes (with C = 0 the k = 40 error on Z_c is 4e-5, not 1e-3).
    assert errs[-1] < 1e-3
    rad40 = problem_for(two_span, objs, hs, n_modes=40).solve(450.0, stability=False)
    assert abs(rad40.max_radius(i24) / r0 - 1) < 3e-4
    n_int = two_span.n_dof - 2
    full = problem_for(two_span, objs, hs, n_modes=n_int).solve(450.0, stability=False)
    assert _rel(full.Q_nl, exact.Q_nl) < 1e-9
    assert _rel(full.harmonics(), exact.harmonics()) < 1e-9
    for f, d in zip(objs, dofs_before, strict=True):  # faults keep their physical DOFs
        assert np.array_equal(f.dofs, d)


def test_recovery_is_psi_times_the_reduced_solution(two_span):
    """At a non-interface node the recovered harmonics equal Ψ Q_u, Q_u from a direct
    dense solve of the reduced equations with the fault forces of the solution."""
    _, objs = resolve_faults(two_span, ["rub"])
    hs = single_frequency(3)
    w = 450.0
    sol = steady_state(two_span, w, objs, hset=hs, n_modes=10, stability=False,
                       use_cache=False)
    rm = reduce_model(two_span, objs, 10)
    nu = hs.frequencies(w)
    D = rm.Cr + rm.gyroscopic(w)
    Z = rm.Kr[None] - (nu**2)[:, None, None] * rm.Mr[None] + 1j * nu[:, None, None] * D[None]
    f = np.zeros((hs.n_harmonics, rm.n), complex)
    f[1] = w**2 * rm.Ur[0]  # one rotor turning at Ω: unbalance on harmonic 1
    f[:, rm.interface_positions] -= sol.F_nl
    Qu = np.linalg.solve(Z, f[:, :, None])[:, :, 0]
    d10 = [two_span.dof_index(10, c) for c in ("x", "y", "rx", "ry")]
    assert not set(d10) & set(rm.interface_dofs.tolist())
    assert _rel(sol.harmonics(d10), Qu @ rm.Psi[d10].T) < 1e-9
    assert _rel(sol.Q_nl, Qu[:, rm.interface_positions]) < 1e-9
    X, Y = sol.node_harmonics(two_span.node_index(10))
    assert _rel(np.stack([X, Y], 1), (Qu @ rm.Psi[d10[:2]].T)) < 1e-9


def test_linear_response_on_craig_bampton_converges(two_span):
    """No contact: the unbalance response at a non-interface node (node 10) and at
    the interface converges to the exact condensation as modes are added."""
    _, objs = resolve_faults(two_span, ["rub"])
    hs = single_frequency(3)
    nl = objs[0].dofs
    d10 = [two_span.dof_index(10, "x"), two_span.dof_index(10, "y")]
    ex = condense(linear_structure(two_span, objs), nl, hs, 450.0)
    zero = np.zeros((hs.n_harmonics, len(nl)))
    ref, ref_nl = ex.recover(zero, d10), ex.Q_lin_nl
    errs = []
    for k in (5, 10, 20, 40, two_span.n_dof - 2):
        c = condense(linear_structure(two_span, objs, k), nl, hs, 450.0)
        errs.append(max(_rel(c.recover(zero, d10), ref), _rel(c.Q_lin_nl, ref_nl)))
    assert all(b < a for a, b in zip(errs, errs[1:], strict=False)), errs
    assert errs[-1] < 1e-9


def test_dual_rotor_hb_and_newmark_on_the_same_cms10_model(dual_rotor):
    """ω1 = 100 rad/s, partial rub kc = 1e6 N/m: HB on CB-10 and Newmark CMS-10 solve
    the same reduced model, so their leading lines at node 4 agree to < 1 % and
    closer than HB on the full model does with Newmark CMS-10."""
    over = {"partial_rub": {"contact_stiffness_n_per_m": 1e6}}
    model, objs = resolve_faults(dual_rotor, ["partial_rub"], over)
    h25 = box((3, 3), (1.0, 1.4))
    h1 = collapse_to_one_frequency(h25)
    w, T = 100.0, 2 * np.pi * 5 / 100.0
    prob = problem_for(model, objs, h1, n_modes=10)
    rm = reduce_model(model, objs, 10)
    for a, b in ((prob.structure.M, rm.Mr), (prob.structure.K, rm.Kr),
                 (prob.structure.C, rm.Cr), (prob.structure.G, rm.Gr)):
        assert np.array_equal(a, b)  # literally the model Newmark CMS-10 integrates
    cb = prob.solve(w, stability=False)
    exact = problem_for(model, objs, h1).solve(w, stability=False)
    r = simulate(model, w, 3.0, faults=objs, nodes=["4"], n_modes=10, steps_per_rev=200)
    sel = r.t > r.t[-1] - 2 * T + 1e-12  # two common periods after 3 s from rest
    tw, x = r.t[sel], r.outputs[sel, 0]
    f = h25.frequencies(w)
    L = np.array([(2 if v > 0 else 1) * np.mean(x * np.exp(-1j * v * tw)) for v in f])
    lead = np.argsort(-np.abs(L))[:2]
    assert sorted(np.round(f[lead])) == [100.0, 140.0]  # ω1 and ω2
    idx = [h1.position([int(n)]) for n in h25.indices[lead] @ np.array([5, 7])]
    i4 = 4 * model.node_index(4)

    def err(sol):
        X = sol.harmonics([i4])[:, 0]
        return np.abs(np.abs(X[idx]) / np.abs(L[lead]) - 1).max()

    e_cb, e_exact = err(cb), err(exact)
    assert e_cb < 0.01  # measured 0.05 %
    assert e_cb < e_exact  # measured 0.34 % for HB on the full model


def test_stability_and_derivatives_on_the_reduced_model(two_span):
    """Floquet reuses the reduced model (all its modes) and the speed derivatives of
    the dense reduced condensation match finite differences."""
    _, objs = resolve_faults(two_span, ["rub"])
    hs = single_frequency(3)
    st = linear_structure(two_span, objs, 12)
    assert isinstance(st, ReducedStructure) and st.n_dof == 14
    nl = objs[0].dofs
    a = condense(st, nl, hs, 450.0, derivative=True)
    h = 1e-3
    ap, am = condense(st, nl, hs, 450.0 + h), condense(st, nl, hs, 450.0 - h)
    assert _rel((ap.Zc - am.Zc) / (2 * h), a.dZc) < 1e-6
    assert _rel((ap.Q_lin_nl - am.Q_lin_nl) / (2 * h), a.dQ_lin_nl) < 1e-6
    p = problem_for(two_span, objs, hs, n_modes=12)
    sol = p.solve(450.0)
    assert p.reduced_model.Mr.shape == (14, 14)  # the Floquet model is the HB model
    assert sol.stability.kind == "stable"
    fd = (p.residual(sol.z, 450.0 + h, False)[0] - p.residual(sol.z, 450.0 - h, False)[0]) / (2 * h)
    assert _rel(p.residual_dspeed(sol.z, 450.0), fd) < 1e-5


def test_interface_mapping_errors(two_span):
    _, objs = resolve_faults(two_span, ["rub"])
    st = linear_structure(two_span, objs, 5)
    assert st.positions(objs[0].dofs).tolist() == [5, 6]
    assert st.dof_names[5:] == [two_span.dof_names[d] for d in objs[0].dofs]
    with pytest.raises(ValueError, match="not interface DOFs"):
        st.positions([0])
    with pytest.raises(ValueError, match="n_modes"):
        linear_structure(two_span, objs, 1000)
    with pytest.raises(ValueError, match="integer"):
        linear_structure(two_span, objs, 2.5)


def test_compiled_small_solve_matches_lapack():
    """Against numpy's LU, including a matrix with a zero leading diagonal entry
    (needs the row exchange)."""
    rng = np.random.default_rng(3)
    n = 9
    K, M, D = (rng.normal(size=(n, n)) for _ in range(3))
    K[0, 0] = M[0, 0] = D[0, 0] = 0.0
    nu = np.array([0.0, 0.7, 3.1])
    rhs = rng.normal(size=(3, n, 2)) + 1j * rng.normal(size=(3, n, 2))
    Z = K[None] - (nu**2)[:, None, None] * M[None] + 1j * nu[:, None, None] * D[None]
    assert _rel(solve_dynamic(K, M, D, nu, rhs), np.linalg.solve(Z, rhs)) < 1e-11
    with pytest.raises(np.linalg.LinAlgError):
        solve_dynamic(np.zeros((n, n)), M, D, np.array([0.0]), rhs[:1])


def test_compiled_small_inverse_matches_lapack():
    """Batched small inverses (the condensed dynamic stiffness Z_c = H_NN⁻¹)
    against numpy, with a block that needs pivoting; a singular block is refused."""
    from rotor_twin.dense_solve import inverse_small

    rng = np.random.default_rng(4)
    A = rng.normal(size=(5, 3, 3)) + 1j * rng.normal(size=(5, 3, 3))
    A[2, 0, 0] = 0.0
    assert _rel(inverse_small(A), np.linalg.inv(A)) < 1e-12
    A[1] = 0.0
    with pytest.raises(np.linalg.LinAlgError, match="block 1"):
        inverse_small(A)


def test_cli_steady_and_sweep_with_modes(two_span, tmp_path, capsys):
    """``--modes K``: the JSON says which condensation and holds the CB-K solution in
    physical DOFs; a K above the internal DOFs is a user error, not a traceback."""
    import json
    from pathlib import Path

    from rotor_twin.cli.main import main

    case = str(Path(__file__).resolve().parents[3] / "config" / "two_span.yaml")
    out = tmp_path / "s.json"
    assert main(["steady", case, "--speed", "450", "--fault", "rub", "--nodes", "24,10",
                 "--modes", "10", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["condensation"] == "craig_bampton 10"
    sol = steady_state(two_span, 450.0, ["rub"], harmonics=3, n_modes=10, stability=False)
    assert d["nodes"]["10"]["max_radius"] == pytest.approx(
        sol.max_radius(two_span.node_index(10)), rel=1e-9)
    assert main(["steady", case, "--speed", "450", "--fault", "rub", "--nodes", "24",
                 "--json", str(out)]) == 0
    assert json.loads(out.read_text())["condensation"] == "exact"
    assert main(["steady", case, "--speed", "450", "--fault", "rub", "--modes", "119"]) == 2
    assert "--modes must be 0..118" in capsys.readouterr().err
    assert main(["sweep", case, "--from", "440", "--to", "450", "--fault", "rub",
                 "--method", "run-up", "--points", "2", "--no-stability", "--modes", "10",
                 "--no-progress", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["condensation"] == "craig_bampton 10"
    assert d["branches"][0]["points"][-1]["amplitude_m"] == pytest.approx(
        sol.max_radius(two_span.node_index(24)), rel=1e-6)
