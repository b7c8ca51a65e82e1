"""Compiled Newmark-β stepping kernel (numba) for linear models with local faults.

The model (reduced, or full with Ψ = I) is ``M u'' + (C + Ω G_s) u' + K u +
Pᵀ f(P u, P u', θ, Ω) = F(θ, θ', θ'')`` with ``G_s = Σ_j r_j G_j``, P selecting
the m interface (fault) coordinates. Per step the Newmark relations
``u' = ũ' + a1 u``, ``u'' = ũ'' + a0 u`` turn it into

    S u = b − Pᵀ f,   S = a0 M + a1 (C + Ω_f G_s) + K,

with S factored once for a speed Ω_f (Woodbury / Schur complement on the
interface). Then ``u = u0 − Y f`` with ``u0 = S⁻¹ b``, ``Y = S⁻¹ Pᵀ``, and the
interface unknowns z = P u solve the small system

    g(z) = z − P u0 + W f(z, P ũ' + a1 z) = 0,   W = P S⁻¹ Pᵀ  (m × m),

by Newton–Raphson with the faults' analytic Jacobians: the fault force is
consistent inside the loop, not lagged. A speed Ω ≠ Ω_f (run-up) adds
``(Ω − Ω_f) G_s u'`` to the residual, iterated to convergence; S is
refactored when |Ω − Ω_f| exceeds a tolerance. A step whose Newton loop
fails is retried with 4 and then 16 substeps before giving up.

One compiled loop, :func:`run_block`, runs this scheme; the step is written
out once in it and serves both the steps and the substeps of a retry. It is
checked against the readable full-order reference ``solvers/newmark.py``.

Its arguments are tuples of arrays grouped by meaning, laid out as the named
tuples :class:`Schedule` (speed, angle, acceleration per step), :class:`Matrices`
(the reduced model), :class:`Prepared` (the step matrices for one speed),
:class:`StepState`, :class:`FaultData` (the faults packed), :class:`Outputs`
(recording buffers and counters) and :class:`Options` (scalars); the compiled
loop unpacks them into these names. Callers pass them as plain tuples
(``tuple(named)``, or built in that order): numba's dispatcher types a plain tuple
of arrays in C but a named tuple in Python: a call with plain tuples measured
4.2-4.5 µs, with named ones 7.2 µs, with the 44 positional arrays this replaced
3.5 µs, against some 75 µs for a 100-step block of the healthy 12-coordinate model
(``solvers.stepper`` keeps the plain forms of the groups that do not change between
blocks; docs/architecture.md, benchmarks/ab_compare.py).

Fault forces come from ``rotor_twin.faults.kernels.fault_eval(kind_code,
params, q, qd, theta, speed, f, J, Jd)`` (the same compiled function the
faults' ``evaluate`` wraps), inlined by LLVM.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from rotor_twin import dense_solve as _dense
from rotor_twin.dense_solve import lu_solve_columns, solve_small
from rotor_twin.faults import kernels as _fk
from rotor_twin.faults.kernels import fault_eval
from rotor_twin.numba_cache import drop_stale

STATUS_OK = 0
STATUS_NEWTON = 1
STATUS_SPEED = 2

SUBSTEPS = (4, 16)  # retries of a failed step


def newmark_coefficients(dt: float, beta: float = 0.25, gamma: float = 0.5) -> np.ndarray:
    """Paper Eq. (3): a0..a5 for step ``dt`` (average acceleration by default)."""
    return np.array([1.0 / (beta * dt * dt), gamma / (beta * dt), 1.0 / (beta * dt),
                     1.0 / (2.0 * beta) - 1.0, gamma / beta - 1.0,
                     0.5 * dt * (gamma / beta - 2.0)])


class Schedule(NamedTuple):
    """Reference speed (rad/s), angle (rad) and angular acceleration (rad/s²) at the
    end of each step of a block."""

    omega: np.ndarray
    theta: np.ndarray
    alpha: np.ndarray


class Matrices(NamedTuple):
    """The (reduced) model: ``M, C, G_s = Σ r_j G_j, K`` (n × n), the unbalance
    shapes ``A = Re U``, ``B = −Im U`` (one row per rotor), the rotors' speed
    ratios and the interface coordinates' positions ``pos`` (P u = u[pos])."""

    M: np.ndarray
    C: np.ndarray
    Gs: np.ndarray
    K: np.ndarray
    A: np.ndarray
    B: np.ndarray
    ratios: np.ndarray
    pos: np.ndarray


class Prepared(NamedTuple):
    """The step matrices of :func:`prepare` for the speed ``speed[0]`` (NaN: none)."""

    T2: np.ndarray  # [(S⁻¹M)ᵀ; (S⁻¹C_f)ᵀ]  (2n × n)
    HT: np.ndarray  # (S⁻¹G_s)ᵀ  (n × n)
    W: np.ndarray  # P S⁻¹ Pᵀ  (m × m)
    YT: np.ndarray  # (S⁻¹Pᵀ)ᵀ  (m × n)
    SinvA: np.ndarray  # (S⁻¹A_j)_j  (n_rotors × n)
    SinvB: np.ndarray
    speed: np.ndarray  # [1]


class StepState(NamedTuple):
    """What a step advances: ``clock = [t, Ω, θ]``, u, u', u'' and the interface
    fault force of the last step (the next step's Newton predictor)."""

    clock: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    fault_force: np.ndarray


class FaultData(NamedTuple):
    """The faults packed: kind codes, parameters (fault k's are
    ``params[par_off[k]:par_off[k + 1]]``), local DOFs as indices into the interface
    coordinates (``loc[loc_off[k]:loc_off[k + 1]]``), driving rotor, active flags."""

    kinds: np.ndarray
    params: np.ndarray
    par_off: np.ndarray
    loc: np.ndarray
    loc_off: np.ndarray
    rotor: np.ndarray
    active: np.ndarray


class Outputs(NamedTuple):
    """Recording: ``RT`` (n × n_out) maps u to the outputs written into ``out``
    (one row per recorded step), the fault contact flags into ``contact``; ``diag``
    the state of a failed step; ``stats`` += [Newton iterations, steps, substep
    retries, refactorisations of S]."""

    RT: np.ndarray
    out: np.ndarray
    contact: np.ndarray
    diag: np.ndarray
    stats: np.ndarray


class Options(NamedTuple):
    """Step size (s), Newmark β and γ, Newton tolerance and iterations, the relative
    speed change that refactors S, record every n-th step."""

    dt: float
    beta: float
    gamma: float
    rtol: float
    max_iter: int
    speed_tol: float
    record_every: int


def empty_prepared(n: int, m: int, n_rotors: int) -> Prepared:
    """Buffers for the step matrices of an n-coordinate model with m interface
    coordinates, prepared for no speed yet."""
    return Prepared(np.empty((2 * n, n)), np.empty((n, n)), np.empty((m, m)), np.empty((m, n)),
                    np.empty((n_rotors, n)), np.empty((n_rotors, n)), np.array([np.nan]))


@njit(cache=True)
def prepare(matrices, omega, a0, a1, prepared):
    """Factor S at speed ``omega`` (rad/s) with the Newmark coefficients
    ``a0 = 1/(β h²)``, ``a1 = γ/(β h)`` and form the products a step uses, in place,
    stored transposed so that every mat-vec of the step is contiguous axpy
    updates: ``T2 = [(S⁻¹M)ᵀ; (S⁻¹C_f)ᵀ]`` (2n × n), ``HT = (S⁻¹G_s)ᵀ``,
    ``W = P S⁻¹ Pᵀ``, ``YT = (S⁻¹Pᵀ)ᵀ`` (m × n), ``SinvA = (S⁻¹ A_j)_j``, ``SinvB``:
    one LU factorisation and one solve with all these right-hand sides
    (:func:`rotor_twin.dense_solve.lu_solve_columns`: LAPACK, whose Fortran order holds
    exactly these transposes). Raises LinAlgError if S
    is singular or not finite. ``matrices``, ``prepared``: :class:`Matrices`,
    :class:`Prepared` as plain tuples; ``prepared.speed`` is left as it is (the
    caller sets it once the matrices are made)."""
    M, C, Gs, K, A, B, _ratios, pos = matrices
    T2, HT, W, YT, SinvA, SinvB, _speed = prepared
    n = M.shape[0]
    m = pos.size
    nr = A.shape[0]
    ST = np.empty((n, n))  # Sᵀ in C order = S in Fortran order
    X = np.zeros((3 * n + m + 2 * nr, n))  # right-hand sides, one per row
    for i in range(n):
        for j in range(n):
            c = C[i, j] + omega * Gs[i, j]
            v = a0 * M[i, j] + a1 * c + K[i, j]
            if not np.isfinite(v):
                raise np.linalg.LinAlgError("Newmark matrix S is not finite")
            ST[j, i] = v
            X[j, i] = M[i, j]
            X[n + j, i] = c
            X[2 * n + j, i] = Gs[i, j]
    for k in range(m):
        X[3 * n + k, pos[k]] = 1.0
    for j in range(nr):
        for i in range(n):
            X[3 * n + m + j, i] = A[j, i]
            X[3 * n + m + nr + j, i] = B[j, i]
    if lu_solve_columns(ST, X) != 0:
        raise np.linalg.LinAlgError("Newmark matrix S is singular")
    for j in range(n):
        for i in range(n):
            T2[j, i] = X[j, i]
            T2[n + j, i] = X[n + j, i]
            HT[j, i] = X[2 * n + j, i]
    for k in range(m):
        for i in range(n):
            YT[k, i] = X[3 * n + k, i]
        for i in range(m):
            W[i, k] = X[3 * n + k, pos[i]]
    for j in range(nr):
        for i in range(n):
            SinvA[j, i] = X[3 * n + m + j, i]
            SinvB[j, i] = X[3 * n + m + nr + j, i]


@njit(cache=True)
def run_block(n_steps, schedule, matrices, prepared, state, faults, outputs, options):
    """Advance ``n_steps`` steps of size ``options.dt`` with the reference speed,
    angle and angular acceleration at the end of each step given in ``schedule``.
    Writes every ``record_every``-th output ``u @ RT`` into ``outputs.out`` and the
    fault contact flags into ``outputs.contact``. ``state`` and ``prepared`` are
    updated in place (``state.clock`` = [t, Ω, θ]); ``outputs.stats`` += [Newton
    iterations, steps, substep retries, refactorisations of S]. Returns (status, step):
    :data:`STATUS_OK` and ``n_steps``, or the failure and the failed step (the state
    is then that at its start, ``outputs.diag`` the residual and interface state).
    The groups are plain tuples laid out as :class:`Schedule`, :class:`Matrices`,
    :class:`Prepared`, :class:`StepState`, :class:`FaultData`, :class:`Outputs`,
    :class:`Options`.

    ``u0 = S⁻¹M (a0 q + a2 q' + a3 q'') + S⁻¹C_f (a1 q + a4 q' + a5 q'') + S⁻¹F_u``
    is one pass over ``T2``; the interface Newton starts from the lagged-force
    predictor and, should that fail, once more from z_n. A failed step is retried
    as 4, then 16 substeps (speed linear, angle quadratic in time, S prepared at
    the step's end speed) by the same step code on substep matrices.
    """
    omega, theta, alpha = schedule
    M, C, Gs, K, A, B, ratios, pos = matrices
    T2, HT, W, YT, SinvA, SinvB, prep_omega = prepared
    clock, q, qd, qdd, Fprev = state
    kinds, par, par_off, loc, loc_off, frotor, active = faults
    RT, out, contact_out, diag, stats = outputs
    dt, beta, gamma, rtol, max_iter, speed_tol, rec_every = options
    n = q.size
    m = pos.size
    nr = ratios.size
    nf = kinds.size
    q1 = np.empty(n)
    x2 = np.empty(2 * n)
    u0 = np.empty(n)
    ub = np.empty(n)
    qprev = np.empty(n)
    qd1 = np.empty(n)
    qdd1 = np.empty(n)
    mw = np.zeros((5, max(m, 1)))
    z, zd, zdt, g, F = mw[0], mw[1], mw[2], mw[3], mw[4]
    Jz = np.zeros((m, m))
    Jg = np.zeros((m, m))
    ql = np.zeros(8)
    qdl = np.zeros(8)
    fl = np.zeros(8)
    Jl = np.zeros((8, 8))
    Jdl = np.zeros((8, 8))
    n_out = RT.shape[1]
    contact = np.zeros(nf, dtype=np.uint8)
    any_active = False
    for k in range(nf):
        if active[k]:
            any_active = True
    use_newton = m > 0 and any_active
    # substep retries: their own matrices and state (allocated at the first retry)
    sT2 = np.empty((0, 0))
    sHT = np.empty((0, 0))
    sW = np.empty((0, 0))
    sYT = np.empty((0, 0))
    sA = np.empty((0, 0))
    sB = np.empty((0, 0))
    qa = np.empty(n)
    qda = np.empty(n)
    qdda = np.empty(n)
    Fp = np.empty(Fprev.size)
    irec = 0
    for k in range(n_steps):
        w1 = omega[k]
        theta1 = theta[k]
        pw = prep_omega[0]
        if np.isnan(pw) or abs(w1 - pw) > speed_tol * max(abs(pw), 1.0):
            prepare(matrices, w1, 1.0 / (beta * dt * dt), gamma / (beta * dt), prepared)
            prep_omega[0] = w1  # after: a failed prepare leaves no speed for its matrices
            stats[3] += 1
        st = STATUS_OK
        for level in range(1 + len(SUBSTEPS)):  # the step, then its substep retries
            if level == 0:
                nsub = 1
                omega_f = prep_omega[0]
                mT2, mHT, mW, mYT, mA, mB = T2, HT, W, YT, SinvA, SinvB
                qc, qdc, qddc, Fl = q, qd, qdd, Fprev
            else:
                nsub = SUBSTEPS[level - 1]
                if level == 1:
                    stats[2] += 1
                if sT2.shape[0] != 2 * n:
                    sT2 = np.empty((2 * n, n))
                    sHT = np.empty((n, n))
                    sW = np.empty((m, m))
                    sYT = np.empty((m, n))
                    sA = np.empty((nr, n))
                    sB = np.empty((nr, n))
                hs = dt / nsub
                omega_f = w1
                prepare(matrices, w1, 1.0 / (beta * hs * hs), gamma / (beta * hs),
                        (sT2, sHT, sW, sYT, sA, sB, prep_omega))
                mT2, mHT, mW, mYT, mA, mB = sT2, sHT, sW, sYT, sA, sB
                qa[:] = q
                qda[:] = qd
                qdda[:] = qdd
                Fp[:] = Fprev
                qc, qdc, qddc, Fl = qa, qda, qdda, Fp
            h = dt / nsub
            a0 = 1.0 / (beta * h * h)
            a1 = gamma / (beta * h)
            a2 = 1.0 / (beta * h)
            a3 = 1.0 / (2.0 * beta) - 1.0
            a4 = gamma / beta - 1.0
            a5 = 0.5 * h * (gamma / beta - 2.0)
            w0 = clock[1]
            th0 = clock[2]
            alpha_s = (w1 - w0) / dt
            for s in range(nsub):
                if nsub == 1:
                    ws, ths, als = w1, theta1, alpha[k]
                elif s == nsub - 1:
                    ws, ths, als = w1, theta1, alpha_s
                else:
                    tau = (s + 1) * h
                    ws = w0 + alpha_s * tau
                    ths = th0 + w0 * tau + 0.5 * alpha_s * tau * tau
                    als = alpha_s
                # ---- linear predictor
                for i in range(n):
                    x2[i] = a0 * qc[i] + a2 * qdc[i] + a3 * qddc[i]  # −ũ''
                    x2[n + i] = a1 * qc[i] + a4 * qdc[i] + a5 * qddc[i]  # −ũ'
                    u0[i] = 0.0
                for j in range(nr):
                    w = ratios[j] * ws
                    al = ratios[j] * als
                    th = ratios[j] * ths
                    c, sn = math.cos(th), math.sin(th)
                    ca = w * w * c + al * sn
                    cb = w * w * sn - al * c
                    for i in range(n):
                        u0[i] += ca * mA[j, i] + cb * mB[j, i]
                for j in range(2 * n):
                    xj = x2[j]
                    for i in range(n):
                        u0[i] += mT2[j, i] * xj
                dw = ws - omega_f
                for i in range(m):
                    zdt[i] = -x2[n + pos[i]]
                for i in range(n):
                    q1[i] = u0[i]
                st = STATUS_OK
                n_outer = 1 if dw == 0.0 else 50
                for it_o in range(n_outer):
                    for i in range(n):
                        ub[i] = u0[i]
                    if dw != 0.0:
                        for j in range(n):
                            vj = -dw * (a1 * q1[j] - x2[n + j])
                            for i in range(n):
                                ub[i] += mHT[j, i] * vj
                        for i in range(n):
                            qprev[i] = q1[i]
                    if use_newton:
                        # ---- interface Newton: g(z) = z − P ub + W F(z) = 0, started
                        # from the lagged-force predictor, else (as the full Newton) from z_n
                        converged = False
                        for start in range(2):
                            if converged:
                                break
                            for i in range(m):
                                if start == 0:
                                    sacc = ub[pos[i]]
                                    for j in range(m):
                                        sacc -= mW[i, j] * Fl[j]
                                    z[i] = sacc
                                else:
                                    z[i] = qc[pos[i]]
                            for _it in range(max_iter):
                                stats[0] += 1
                                for i in range(m):
                                    zd[i] = zdt[i] + a1 * z[i]
                                    F[i] = 0.0
                                    for j in range(m):
                                        Jz[i, j] = 0.0
                                for kf in range(nf):
                                    contact[kf] = 0
                                    if not active[kf]:
                                        continue
                                    l0 = loc_off[kf]
                                    nl = loc_off[kf + 1] - l0
                                    for a in range(nl):
                                        ql[a] = z[loc[l0 + a]]
                                        qdl[a] = zd[loc[l0 + a]]
                                    r = ratios[frotor[kf]]
                                    fault_eval(kinds[kf], par[par_off[kf]:par_off[kf + 1]],
                                               ql[:nl], qdl[:nl], r * ths, r * ws, fl[:nl],
                                               Jl, Jdl)
                                    for a in range(nl):
                                        ia = loc[l0 + a]
                                        F[ia] += fl[a]
                                        if fl[a] != 0.0:
                                            contact[kf] = 1
                                        for c2 in range(nl):
                                            Jz[ia, loc[l0 + c2]] += Jl[a, c2] + a1 * Jdl[a, c2]
                                zmax = 0.0
                                gmax = 0.0
                                for i in range(m):
                                    sacc = z[i] - ub[pos[i]]
                                    for j in range(m):
                                        sacc += mW[i, j] * F[j]
                                    g[i] = -sacc
                                    gmax = max(gmax, abs(sacc))
                                    zmax = max(zmax, abs(z[i]), abs(ub[pos[i]]))
                                    for j in range(m):
                                        acc = 0.0
                                        for l2 in range(m):
                                            acc += mW[i, l2] * Jz[l2, j]
                                        Jg[i, j] = acc
                                    Jg[i, i] += 1.0
                                diag[0] = gmax
                                if gmax <= rtol * zmax + 1e-300:
                                    converged = True
                                    break
                                if not solve_small(Jg, g, m):
                                    break
                                for i in range(m):
                                    z[i] += g[i]
                        if not converged:
                            for i in range(m):
                                diag[1 + i] = z[i]
                                diag[1 + m + i] = zdt[i] + a1 * z[i]
                            st = STATUS_NEWTON
                            break
                        for i in range(n):
                            q1[i] = ub[i]
                        for j in range(m):
                            fj = F[j]
                            Fl[j] = fj
                            if fj != 0.0:
                                for i in range(n):
                                    q1[i] -= mYT[j, i] * fj
                    else:
                        for kf in range(nf):
                            contact[kf] = 0
                        for i in range(m):
                            Fl[i] = 0.0
                        for i in range(n):
                            q1[i] = ub[i]
                    if dw == 0.0:
                        break
                    dmax = 0.0
                    qmax = 0.0
                    for i in range(n):
                        dmax = max(dmax, abs(q1[i] - qprev[i]))
                        qmax = max(qmax, abs(q1[i]))
                    if dmax <= rtol * qmax + 1e-300:
                        break
                    if it_o == n_outer - 1:
                        diag[0] = dmax
                        st = STATUS_SPEED
                if st != STATUS_OK:
                    break
                for i in range(n):
                    qd1[i] = a1 * q1[i] - x2[n + i]
                    qdd1[i] = a0 * q1[i] - x2[i]
                if nsub > 1 and s < nsub - 1:
                    for i in range(n):
                        qa[i] = q1[i]
                        qda[i] = qd1[i]
                        qdda[i] = qdd1[i]
            if st == STATUS_OK:
                if level > 0:
                    Fprev[:] = Fp
                break
        if st != STATUS_OK:
            return st, k
        stats[1] += 1
        for i in range(n):
            q[i] = q1[i]
            qd[i] = qd1[i]
            qdd[i] = qdd1[i]
        clock[0] += dt
        clock[1] = w1
        clock[2] = theta1
        if (k + 1) % rec_every == 0:
            for r in range(n_out):
                out[irec, r] = 0.0
            for i in range(n):
                qi = q[i]
                for r in range(n_out):
                    out[irec, r] += RT[i, r] * qi
            for f in range(nf):
                contact_out[irec, f] = contact[f]
            irec += 1
    return STATUS_OK, n_steps


# numba's on-disk cache keys on this file only; the fault kernels and the LU
# solve are compiled into it: drop the cache when those files change
drop_stale(__file__, run_block, [_fk.__file__, _dense.__file__])
