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

import numpy as np

from rotor_twin.reduction.craig_bampton import ReducedModel, craig_bampton
from rotor_twin.solvers.harmonic_balance.aft import evaluate_faults
from rotor_twin.solvers.harmonic_balance.condensation import LinearStructure, ReducedStructure
from rotor_twin.solvers.harmonic_balance.results import PeriodicSolution, Stability

UNIT_TOL = 1e-6


#: Fixed-interface modes of the Floquet model of a full (exactly condensed) structure.
FLOQUET_MODES = 16


def floquet_model(structure: LinearStructure, fault_dofs: np.ndarray) -> ReducedModel:
    """The Craig–Bampton model the monodromy steps: on a Craig–Bampton structure (HB on
    CMS-k) the structure's own model, i.e. exactly the model HB solved; on the full
    structure FLOQUET_MODES fixed-interface modes with the fault DOFs as interface
    (:func:`rotor_twin.reduction.craig_bampton.craig_bampton`, no unbalance needed)."""
    if isinstance(structure, ReducedStructure):
        return structure.reduced
    b = np.unique(structure.positions(fault_dofs))
    if structure.supports is not None:  # table bearings in the interface: exact per speed
        b = np.union1d(b, structure.support_positions)
    n_modes = min(FLOQUET_MODES, structure.n_dof - b.size)
    unbalance = np.zeros((len(structure.speed_ratios), structure.n_dof), dtype=complex)
    return craig_bampton(structure, b, n_modes, unbalance=unbalance)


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
    red = problem.reduced_model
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
    nr = red.n
    pos = red.positions(problem.layout.nl_dofs)  # fault DOFs in u, in the layout's order
    nb = pos.size
    spins = problem.structure.speed_ratios * sol.speed
    Kr, Cr = red.Kr, red.Cr
    blk = problem.structure.support_blocks(sol.speed)
    if blk is not None:  # the table bearings at this speed, on their interface coordinates
        _, dK, dC = blk
        ix = np.ix_(*(2 * (red.positions(problem.structure.supports.dofs),)))
        Kr, Cr = Kr.copy(), Cr.copy()
        Kr[ix] += dK
        Cr[ix] += dC
    Cg = Cr + np.tensordot(spins, red.Gr, axes=1)
    Minv = np.linalg.inv(red.Mr)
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
    U[nr:] = Minv[:, pos]
    sel = np.r_[pos, nr + pos]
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
