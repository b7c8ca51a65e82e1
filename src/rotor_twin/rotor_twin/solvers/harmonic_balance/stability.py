"""Floquet stability of harmonic-balance solutions (monodromy matrix).

The linear rotor is reduced by Craig–Bampton onto the fault DOFs (kept as
physical boundary coordinates) plus the lowest fixed-interface modes; the
fault forces are linearised about the HB solution, ``∂f/∂q(t)``, ``∂f/∂q'(t)``
sampled along one period T. The variational equation

    M_r ÿ + (C_r + Σ Ω_j G_r,j + Bᵀ D(t) B) ẏ + (K_r + Bᵀ J(t) B) y = 0

is stepped over T with the Cayley (trapezoidal) map
``Φ_k = (I − hA_k/2)⁻¹ (I + hA_k/2)``, which maps the stable half-plane into
the unit disc exactly; the monodromy matrix is the product of the Φ_k
(tree-reduced). Since the faults change A_k only by a rank-n_N term, each Φ_k
is the constant Φ_0 plus a rank-n_N correction (Woodbury identity), so a
period costs one inverse and a few batched small products. Multipliers μ
outside the unit circle classify the loss of
stability: real μ > 1 fold (saddle-node), real μ < −1 period doubling, a
complex pair Neimark–Sacker. Quasi-periodic (incommensurate) responses have
no period: their stability is reported as unknown.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from rotor_twin.solvers.harmonic_balance.aft import evaluate_faults
from rotor_twin.solvers.harmonic_balance.results import PeriodicSolution, Stability

UNIT_TOL = 1e-6


@dataclass
class ReducedModel:
    """Craig–Bampton model with the fault DOFs as its last coordinates."""

    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    G: np.ndarray  # (n_rotors, n_r, n_r)
    n_boundary: int
    basis: np.ndarray  # (n, n_r) physical = basis @ reduced
    support_index: np.ndarray | None = None  # reduced coords of the table bearings' DOFs


def craig_bampton_reduction(structure, boundary: np.ndarray, n_modes: int = 16
                            ) -> ReducedModel:
    """Fixed-interface modes + constraint modes of ``structure`` at ``boundary``."""
    n = structure.n_dof
    b = np.asarray(boundary, dtype=int)
    i = np.setdiff1d(np.arange(n), b)
    K, M = structure.K, structure.M
    Kii = K[np.ix_(i, i)]
    Psi = -np.linalg.solve(Kii, K[np.ix_(i, b)])
    m = min(n_modes, len(i))
    T = np.zeros((n, m + len(b)))
    if m:
        Ks = 0.5 * (Kii + Kii.T)
        _, Phi = sla.eigh(Ks, M[np.ix_(i, i)], subset_by_index=[0, m - 1])
        T[np.ix_(i, np.arange(m))] = Phi
    T[np.ix_(i, m + np.arange(len(b)))] = Psi
    T[b, m + np.arange(len(b))] = 1.0

    def p(A):
        return T.T @ A @ T

    return ReducedModel(p(M), p(K), p(structure.C), np.stack([p(g) for g in structure.G]),
                        len(b), T)


def _reduced_model(problem) -> ReducedModel:
    """16 fixed-interface modes of the full model; on a Craig–Bampton structure
    (HB on CMS-k) all k of its modes, i.e. exactly the model HB solved."""
    red = getattr(problem, "_reduced", None)
    if red is None:
        st = problem.structure
        boundary = st.positions(problem.layout.nl_dofs)
        # speed-dependent bearings: their DOFs join the interface (ahead of the faults',
        # which stay last), so their block is added exactly at each speed
        sup = getattr(st, "support_positions", None)
        extra = ([] if sup is None else
                 [int(p) for p in sup if int(p) not in set(np.ravel(boundary).tolist())])
        full = np.r_[np.asarray(extra, dtype=int), boundary]
        n_modes = st.n_dof - len(full) if st.recovery_rows() is not None else 16
        red = craig_bampton_reduction(st, full, n_modes)
        if sup is not None:
            m = red.M.shape[0] - len(full)
            where = {int(b): m + k for k, b in enumerate(full)}
            red.support_index = np.array([where[int(p)] for p in sup], dtype=int)
            red.n_boundary = len(boundary)
        problem._reduced = red
    return red


def _product(P: np.ndarray) -> np.ndarray:
    """P[N−1] @ ... @ P[0] by pairwise (tree) reduction."""
    while len(P) > 1:
        if len(P) % 2:
            P = np.concatenate([P, np.eye(P.shape[1])[None]], axis=0)
        P = P[1::2] @ P[0::2]
    return P[0]


def monodromy(problem, sol: PeriodicSolution, n_steps: int | None = None) -> np.ndarray | None:
    """Monodromy matrix of the reduced linearised model over one period."""
    T = sol.period()
    if T is None:
        return None
    red = _reduced_model(problem)
    hs = sol.hset
    if n_steps is None:
        n_steps = _default_steps(sol)
    h = T / n_steps
    t = (np.arange(n_steps) + 0.5) * h
    nu = sol.frequencies
    E = np.exp(1j * np.outer(t, nu))
    q = (E @ sol.Q_nl).real
    qd = (E @ (1j * nu[:, None] * sol.Q_nl)).real
    theta = np.outer(t, hs.base_ratios * sol.speed)
    _, J, D = evaluate_faults(problem.layout, hs, q, qd, theta, sol.speed, True)
    nr, nb = red.M.shape[0], red.n_boundary
    spins = problem.structure.speed_ratios * sol.speed
    Kr, Cr = red.K, red.C
    if red.support_index is not None:  # table bearings at this speed
        _, dK, dC = problem.structure.support_blocks(sol.speed)
        Kr, Cr = Kr.copy(), Cr.copy()
        Kr[np.ix_(red.support_index, red.support_index)] += dK
        Cr[np.ix_(red.support_index, red.support_index)] += dC
    Cg = Cr + np.tensordot(spins, red.G, axes=1)
    Minv = np.linalg.inv(red.M)
    s = 2 * nr
    A0 = np.zeros((s, s))
    A0[:nr, nr:] = np.eye(nr)
    A0[nr:, :nr] = -Minv @ Kr
    A0[nr:, nr:] = -Minv @ Cg
    eye = np.eye(s)
    N0inv = np.linalg.inv(eye - 0.5 * h * A0)
    Phi0 = N0inv @ (eye + 0.5 * h * A0)
    if nb == 0:
        return np.linalg.matrix_power(Phi0, n_steps)
    # the faults change A only through U W_k Vᵀ (rank nb): Woodbury per step
    U = np.zeros((s, nb))
    U[nr:] = Minv[:, nr - nb:]
    sel = np.r_[nr - nb + np.arange(nb), s - nb + np.arange(nb)]
    W = -np.concatenate([J, D], axis=2)  # (N, nb, 2nb)
    a = N0inv @ U  # (s, nb)
    c = a[sel]  # Vᵀ a, (2nb, nb)
    bP = Phi0[sel]  # Vᵀ Φ0, (2nb, s)
    T = np.zeros((n_steps, nb, s))
    T[:, :, sel] = W
    Sk = np.linalg.inv(np.eye(nb)[None] - 0.5 * h * (W @ c))
    G = 0.5 * h * (T + Sk @ (W @ bP + 0.5 * h * (W @ c) @ T))
    steps = Phi0[None] + a[None] @ G
    return _product(steps)


def classify(mult: np.ndarray, tol: float = UNIT_TOL) -> tuple[bool, str]:
    """(stable, kind) from Floquet multipliers."""
    mod = np.abs(mult)
    out = mult[mod > 1.0 + tol]
    if not out.size:
        return True, "stable"
    mu = out[np.argmax(np.abs(out))]
    if abs(mu.imag) <= 1e-6 * abs(mu):
        return False, "fold" if mu.real > 0 else "period_doubling"
    return False, "neimark_sacker"


MAX_ADAPTIVE_STEPS = 8192


def floquet_stability(problem, sol: PeriodicSolution, n_steps: int | None = None) -> Stability:
    """Floquet multipliers and stability class of a converged solution.

    With ``n_steps`` None the step count per period is chosen adaptively: start at the
    monodromy default and double it until the largest multiplier modulus changes by
    less than 1 % (up to MAX_ADAPTIVE_STEPS). Too few steps across a fast contact event
    (the dual rotor's smoothed arc edges) give multipliers that are wrong by orders of
    magnitude, with a stability class that flips from speed to speed."""
    if sol.period() is None:
        return Stability(np.array([]), None, "unknown", float("nan"), float("nan"),
                         method="none (quasi-periodic)")
    if n_steps is not None:
        mult = np.linalg.eigvals(monodromy(problem, sol, n_steps))
    else:
        n = _default_steps(sol)
        mult = np.linalg.eigvals(monodromy(problem, sol, n))
        while n < MAX_ADAPTIVE_STEPS:
            n *= 2
            finer = np.linalg.eigvals(monodromy(problem, sol, n))
            rho, rho_f = np.abs(mult).max(), np.abs(finer).max()
            mult = finer
            if abs(rho_f - rho) <= 0.01 * max(1.0, rho_f):
                break
    stable, kind = classify(mult)
    return Stability(mult, stable, kind, float(np.abs(mult).max()), float(sol.period()))


def _default_steps(sol: PeriodicSolution) -> int:
    from rotor_twin.solvers.harmonic_balance.results import commensurate_or_ones

    nmax = int(np.abs(sol.hset.indices @ commensurate_or_ones(sol.hset)).max())
    return int(2 ** np.ceil(np.log2(max(128, 4 * nmax))))
