"""Compiled Newmark-β stepping kernel (numba) for linear models with local faults.

The model (reduced, or full with Ψ = I) is ``M u'' + (C + Ω G_s) u' + K u +
Pᵀ f(P u, P u', θ, Ω) = F(θ, θ', θ'')`` with ``G_s = Σ_j r_j G_j``, P selecting
the m interface (fault) coordinates. Per step the Newmark relations
``u' = ũ' + a1 u``, ``u'' = ũ'' + a0 u`` turn it into

    S u = b − Pᵀ f,   S = a0 M + a1 (C + Ω_f G_s) + K,

with S inverted once for a speed Ω_f (Woodbury / Schur complement on the
interface). Then ``u = u0 − Y f`` with ``u0 = S⁻¹ b``, ``Y = S⁻¹ Pᵀ``, and the
interface unknowns z = P u solve the small system

    g(z) = z − P u0 + W f(z, P ũ' + a1 z) = 0,   W = P S⁻¹ Pᵀ  (m × m),

by Newton–Raphson with the faults' analytic Jacobians: the fault force is
consistent inside the loop, not lagged. A speed Ω ≠ Ω_f (run-up) adds
``(Ω − Ω_f) G_s u'`` to the residual, iterated to convergence; S is
refactored when |Ω − Ω_f| exceeds a tolerance. A step whose Newton loop
fails is retried with 4 and then 16 substeps before giving up.

Two compiled loops run this scheme: ``run_block`` (``step`` per step, the
original layout) and ``run_block_fast`` (the default; the step written out in
the loop, transposed axpy mat-vecs, a Newton restart from z_n before
substepping) — equal to round-off, ~3x faster on CMS-20 (see
benchmarks/bench_time_domain.py).

Fault forces come from ``rotor_twin.faults.kernels.fault_eval(kind_code,
params, q, qd, theta, speed, f, J, Jd)`` (the same compiled function the
faults' ``evaluate`` wraps), bound at import time.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rotor_twin.numba_cache import drop_stale


@njit(cache=True)
def no_faults(kind_code, params, q, qd, theta, speed, f, J, Jd):
    """Zero fault force: stands in for the dispatcher when no faults module exists."""
    f[:] = 0.0
    J[:, :] = 0.0
    Jd[:, :] = 0.0


try:
    from rotor_twin.faults import kernels as _fk
    fault_eval = _fk.fault_eval
except (ImportError, AttributeError):
    fault_eval = no_faults
HAVE_FAULTS = fault_eval is not no_faults


# numba's on-disk cache keys on this file only; the fault dispatcher is compiled
# into it: drop the cache when ``faults/kernels.py`` changes
drop_stale(__file__, no_faults, [_fk.__file__] if HAVE_FAULTS else [])

STATUS_OK = 0
STATUS_NEWTON = 1
STATUS_SPEED = 2


def newmark_coefficients(dt: float, beta: float = 0.25, gamma: float = 0.5) -> np.ndarray:
    """Paper Eq. (3): a0..a5 for step ``dt`` (average acceleration by default)."""
    return np.array([1.0 / (beta * dt * dt), gamma / (beta * dt), 1.0 / (beta * dt),
                     1.0 / (2.0 * beta) - 1.0, gamma / beta - 1.0,
                     0.5 * dt * (gamma / beta - 2.0)])


@njit(cache=True)
def prepare(M, C, Gs, K, omega, a0, a1, pos, A, B,
            Sinv, SinvM, SinvC, H, W, Y, SinvA, SinvB):
    """Invert S at speed ``omega`` and form the products used per step (in place)."""
    Ceff = C + omega * Gs
    S = a0 * M + a1 * Ceff + K
    Si = np.linalg.inv(S)
    Sinv[:, :] = Si
    SinvM[:, :] = Si @ M
    SinvC[:, :] = Si @ Ceff
    H[:, :] = Si @ Gs
    m = pos.size
    for i in range(m):
        for j in range(m):
            W[i, j] = Si[pos[i], pos[j]]
        for r in range(Si.shape[0]):
            Y[r, i] = Si[r, pos[i]]
    for j in range(A.shape[0]):
        SinvA[j, :] = Si @ A[j]
        SinvB[j, :] = Si @ B[j]


@njit(cache=True)
def _solve_small(A, b, m):
    """Solve A x = b (m × m, Gaussian elimination with partial pivoting), in place
    in b; returns False if singular."""
    for k in range(m):
        p = k
        amax = abs(A[k, k])
        for i in range(k + 1, m):
            if abs(A[i, k]) > amax:
                amax = abs(A[i, k])
                p = i
        if amax == 0.0:
            return False
        if p != k:
            for j in range(m):
                A[k, j], A[p, j] = A[p, j], A[k, j]
            b[k], b[p] = b[p], b[k]
        for i in range(k + 1, m):
            fac = A[i, k] / A[k, k]
            for j in range(k, m):
                A[i, j] -= fac * A[k, j]
            b[i] -= fac * b[k]
    for k in range(m - 1, -1, -1):
        s = b[k]
        for j in range(k + 1, m):
            s -= A[k, j] * b[j]
        b[k] = s / A[k, k]
    return True


@njit(cache=True)
def _fault_forces(z, zd, theta_ref, omega_ref, ratios, kinds, par, par_off, loc, loc_off,
                  frotor, active, a1, F, Jz, contact, ql, qdl, fl, Jl, Jdl):
    """Total fault force F (m) and Jacobian dF/dz (with u' = ũ' + a1 u) on z."""
    m = z.size
    for i in range(m):
        F[i] = 0.0
        for j in range(m):
            Jz[i, j] = 0.0
    for k in range(kinds.size):
        contact[k] = 0
        if not active[k]:
            continue
        l0, l1 = loc_off[k], loc_off[k + 1]
        nl = l1 - l0
        for a in range(nl):
            ql[a] = z[loc[l0 + a]]
            qdl[a] = zd[loc[l0 + a]]
        r = ratios[frotor[k]]
        fault_eval(kinds[k], par[par_off[k]:par_off[k + 1]], ql[:nl], qdl[:nl],
                   r * theta_ref, r * omega_ref, fl[:nl], Jl[:nl, :nl], Jdl[:nl, :nl])
        for a in range(nl):
            ia = loc[l0 + a]
            F[ia] += fl[a]
            if fl[a] != 0.0:
                contact[k] = 1
            for c in range(nl):
                Jz[ia, loc[l0 + c]] += Jl[a, c] + a1 * Jdl[a, c]


@njit(cache=True)
def _matvec_add(A, x, y, alpha):
    """y += alpha * A @ x (no temporaries)."""
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        y[i] += alpha * s


@njit(cache=True)
def step(coef, q, qd, qdd, omega1, theta1, alpha1, omega_f,
         Sinv, SinvM, SinvC, H, W, Y, SinvA, SinvB, pos, ratios,
         kinds, par, par_off, loc, loc_off, frotor, active, Fprev,
         rtol, max_iter, q1, qd1, qdd1, contact, diag, work, mw, mm, lw, lj):
    """One Newmark step from (q, qd, qdd) to (q1, qd1, qdd1) at reference speed
    ``omega1``, angle ``theta1`` and acceleration ``alpha1``. Returns a status.
    ``work``, ``mw``, ``mm``, ``lw``, ``lj`` are scratch arrays (no allocation here)."""
    a0, a1, a2, a3, a4, a5 = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5]
    n = q.size
    m = pos.size
    qdt, qddt, u0, ub, qprev = work[0], work[1], work[2], work[3], work[4]
    z, zd, zdt, g, F = mw[0], mw[1], mw[2], mw[3], mw[4]
    Jz, Jg = mm[0], mm[1]
    for i in range(n):
        qdt[i] = -a1 * q[i] - a4 * qd[i] - a5 * qdd[i]
        qddt[i] = -a0 * q[i] - a2 * qd[i] - a3 * qdd[i]
    # linear predictor u0 = S⁻¹ (F − M ũ'' − (C + Ω_f G) ũ')
    for i in range(n):
        s = 0.0
        for j in range(n):
            s -= SinvM[i, j] * qddt[j] + SinvC[i, j] * qdt[j]
        u0[i] = s
    for j in range(ratios.size):
        w = ratios[j] * omega1
        al = ratios[j] * alpha1
        th = ratios[j] * theta1
        c, s = np.cos(th), np.sin(th)
        ca = w * w * c + al * s
        cb = w * w * s - al * c
        for i in range(n):
            u0[i] += ca * SinvA[j, i] + cb * SinvB[j, i]
    dw = omega1 - omega_f
    any_active = False
    for k in range(kinds.size):
        if active[k]:
            any_active = True
    for i in range(m):
        zdt[i] = qdt[pos[i]]
    for i in range(n):
        q1[i] = u0[i]
    n_outer = 1 if dw == 0.0 else 50
    for it_o in range(n_outer):
        for i in range(n):
            ub[i] = u0[i]
        if dw != 0.0:
            for i in range(n):
                qd1[i] = qdt[i] + a1 * q1[i]
            _matvec_add(H, qd1, ub, -dw)
        for i in range(n):
            qprev[i] = q1[i]
        if m > 0 and any_active:
            # Newton on the interface: g(z) = z − P ub + W F(z) = 0
            for i in range(m):
                s = ub[pos[i]]
                for j in range(m):
                    s -= W[i, j] * Fprev[j]
                z[i] = s
            converged = False
            for _it in range(max_iter):
                for i in range(m):
                    zd[i] = zdt[i] + a1 * z[i]
                _fault_forces(z[:m], zd[:m], theta1, omega1, ratios, kinds, par, par_off,
                              loc, loc_off, frotor, active, a1, F[:m], Jz, contact,
                              lw[0], lw[1], lw[2], lj[0], lj[1])
                zmax = 0.0
                gmax = 0.0
                for i in range(m):
                    s = z[i] - ub[pos[i]]
                    for j in range(m):
                        s += W[i, j] * F[j]
                    g[i] = -s
                    gmax = max(gmax, abs(s))
                    zmax = max(zmax, abs(z[i]), abs(ub[pos[i]]))
                    for j in range(m):
                        acc = 0.0
                        for c2 in range(m):
                            acc += W[i, c2] * Jz[c2, j]
                        Jg[i, j] = acc + (1.0 if i == j else 0.0)
                diag[0] = gmax
                if gmax <= rtol * zmax + 1e-300:
                    converged = True
                    break
                if not _solve_small(Jg, g, m):
                    break
                for i in range(m):
                    z[i] += g[i]
            if not converged:
                for i in range(m):
                    diag[1 + i] = z[i]
                    diag[1 + m + i] = zdt[i] + a1 * z[i]
                return STATUS_NEWTON
            for i in range(m):
                Fprev[i] = F[i]
            for i in range(n):
                s = ub[i]
                for j in range(m):
                    s -= Y[i, j] * F[j]
                q1[i] = s
        else:
            for k in range(kinds.size):
                contact[k] = 0
            for i in range(m):
                Fprev[i] = 0.0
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
            return STATUS_SPEED
    for i in range(n):
        qd1[i] = qdt[i] + a1 * q1[i]
        qdd1[i] = qddt[i] + a0 * q1[i]
    return STATUS_OK


@njit(cache=True)
def _scratch(n, m):
    work = np.empty((6, n))
    mw = np.zeros((6, max(m, 1)))
    mm = np.zeros((2, m, m))
    lw = np.zeros((5, 8))
    lj = np.zeros((2, 8, 8))
    return work, mw, mm, lw, lj


@njit(cache=True)
def run_block(n_steps, dt, beta, gamma, omega, theta, alpha, state, q, qd, qdd,
              M, C, Gs, K, A, B, ratios, pos, prep_omega,
              Sinv, SinvM, SinvC, H, W, Y, SinvA, SinvB,
              kinds, par, par_off, loc, loc_off, frotor, active, Fprev,
              R, rec_every, out, contact_out, rtol, max_iter, speed_tol, diag):
    """Advance ``n_steps`` steps of size ``dt`` with the reference speed, angle and
    angular acceleration at the end of each step given in ``omega``, ``theta``,
    ``alpha``. Writes every ``rec_every``-th ``R @ q`` into ``out`` and the
    fault contact flags into ``contact_out``. State (q, qd, qdd, Fprev, the
    prepared matrices and ``prep_omega[0]``) is updated in place.

    ``state`` = [t, omega, theta] at entry, updated. Returns (status, step).
    """
    n = q.size
    coef = np.empty(6)
    coef[0] = 1.0 / (beta * dt * dt)
    coef[1] = gamma / (beta * dt)
    coef[2] = 1.0 / (beta * dt)
    coef[3] = 1.0 / (2.0 * beta) - 1.0
    coef[4] = gamma / beta - 1.0
    coef[5] = 0.5 * dt * (gamma / beta - 2.0)
    q1 = np.empty(n)
    qd1 = np.empty(n)
    qdd1 = np.empty(n)
    work, mw, mm, lw, lj = _scratch(n, pos.size)
    contact = np.zeros(kinds.size, dtype=np.uint8)
    irec = 0
    for k in range(n_steps):
        w1 = omega[k]
        pw = prep_omega[0]
        if np.isnan(pw) or abs(w1 - pw) > speed_tol * max(abs(pw), 1.0):
            prep_omega[0] = w1
            prepare(M, C, Gs, K, w1, coef[0], coef[1], pos, A, B,
                    Sinv, SinvM, SinvC, H, W, Y, SinvA, SinvB)
        st = step(coef, q, qd, qdd, w1, theta[k], alpha[k], prep_omega[0],
                  Sinv, SinvM, SinvC, H, W, Y, SinvA, SinvB, pos, ratios,
                  kinds, par, par_off, loc, loc_off, frotor, active, Fprev,
                  rtol, max_iter, q1, qd1, qdd1, contact, diag, work, mw, mm, lw, lj)
        if st != STATUS_OK:
            st = _substeps(dt, beta, gamma, state[1], state[2], w1, theta[k], q, qd, qdd,
                           M, C, Gs, K, A, B, ratios, pos, kinds, par, par_off, loc, loc_off,
                           frotor, active, Fprev, rtol, max_iter, q1, qd1, qdd1, contact,
                           diag, work, mw, mm, lw, lj)
            if st != STATUS_OK:
                return st, k
        for i in range(n):
            q[i] = q1[i]
            qd[i] = qd1[i]
            qdd[i] = qdd1[i]
        state[0] += dt
        state[1] = w1
        state[2] = theta[k]
        if (k + 1) % rec_every == 0:
            for r in range(R.shape[0]):
                acc = 0.0
                for i in range(n):
                    acc += R[r, i] * q[i]
                out[irec, r] = acc
            for f in range(kinds.size):
                contact_out[irec, f] = contact[f]
            irec += 1
    return STATUS_OK, n_steps


@njit(cache=True)
def _substeps(dt, beta, gamma, w0, th0, w1, th1, q, qd, qdd, M, C, Gs, K, A, B, ratios,
              pos, kinds, par, par_off, loc, loc_off, frotor, active, Fprev, rtol, max_iter,
              q1, qd1, qdd1, contact, diag, work, mw, mm, lw, lj):
    """Retry one step as 4, then 16 substeps (speed linear, angle quadratic in
    time). On success (q1, qd1, qdd1) hold the state at the end of the step."""
    n = q.size
    m = pos.size
    nr = A.shape[0]
    alpha = (w1 - w0) / dt
    st = STATUS_NEWTON
    for nsub in (4, 16):
        h = dt / nsub
        coef = np.empty(6)
        coef[0] = 1.0 / (beta * h * h)
        coef[1] = gamma / (beta * h)
        coef[2] = 1.0 / (beta * h)
        coef[3] = 1.0 / (2.0 * beta) - 1.0
        coef[4] = gamma / beta - 1.0
        coef[5] = 0.5 * h * (gamma / beta - 2.0)
        Sinv = np.empty((n, n))
        SinvM = np.empty((n, n))
        SinvC = np.empty((n, n))
        H = np.empty((n, n))
        W = np.empty((m, m))
        Y = np.empty((n, m))
        SinvA = np.empty((nr, n))
        SinvB = np.empty((nr, n))
        prepare(M, C, Gs, K, w1, coef[0], coef[1], pos, A, B,
                Sinv, SinvM, SinvC, H, W, Y, SinvA, SinvB)
        qa, qda, qdda = q.copy(), qd.copy(), qdd.copy()
        Fp = Fprev.copy()
        st = STATUS_OK
        for s in range(nsub):
            tau = (s + 1) * h
            if s == nsub - 1:
                ws, ths = w1, th1
            else:
                ws = w0 + alpha * tau
                ths = th0 + w0 * tau + 0.5 * alpha * tau * tau
            st = step(coef, qa, qda, qdda, ws, ths, alpha, w1, Sinv, SinvM, SinvC, H, W,
                      Y, SinvA, SinvB, pos, ratios, kinds, par, par_off, loc, loc_off, frotor,
                      active, Fp, rtol, max_iter, q1, qd1, qdd1, contact, diag, work, mw, mm,
                      lw, lj)
            if st != STATUS_OK:
                break
            qa[:] = q1
            qda[:] = qd1
            qdda[:] = qdd1
        if st == STATUS_OK:
            Fprev[:] = Fp
            return STATUS_OK
    return st


# --- fast path ----------------------------------------------------------------
# Same scheme as ``step``/``run_block``, arranged for speed (see docs in
# ``run_block_fast``): the matrices are stored transposed so every mat-vec is a
# sequence of contiguous axpy updates (independent lanes, SIMD without
# reassociation), the Newmark predictor reads (q, q', q'') in one pass, fault
# Jacobians go to fixed 8×8 scratch (no strided views), and no branch depends on
# the step except contact / speed change.


@njit(cache=True)
def prepare_fast(Sinv, SinvM, SinvC, H, Y, T2, HT, YT):
    """Transposed products for ``step_fast`` from those of :func:`prepare`:
    ``T2 = [SinvMᵀ; SinvCᵀ]`` (2n × n), ``HT = Hᵀ``, ``YT = Yᵀ`` (m × n)."""
    n = Sinv.shape[0]
    for i in range(n):
        for j in range(n):
            T2[j, i] = SinvM[i, j]
            T2[n + j, i] = SinvC[i, j]
            HT[j, i] = H[i, j]
        for j in range(Y.shape[1]):
            YT[j, i] = Y[i, j]


@njit(cache=True)
def run_block_fast(n_steps, dt, beta, gamma, omega, theta, alpha, state, q, qd, qdd,
                   M, C, Gs, K, A, B, ratios, pos, prep_omega,
                   Sinv, SinvM, SinvC, H, W, Y, SinvA, SinvB, T2, HT, YT,
                   kinds, par, par_off, loc, loc_off, frotor, active, Fprev,
                   RT, rec_every, out, contact_out, rtol, max_iter, speed_tol, diag, stats):
    """:func:`run_block` on the fast path; ``RT = Rᵀ`` (n × n_out).

    Same equations and results (to round-off) as ``step``; the step is written
    out in this loop (a numba call with ~40 array arguments costs about as
    much as the arithmetic of a 22-DOF step), matrices are stored transposed
    (``prepare_fast``) so every mat-vec is contiguous axpy updates, and
    ``u0 = S⁻¹M (a0 q + a2 q' + a3 q'') + S⁻¹C_f (a1 q + a4 q' + a5 q'') + S⁻¹F_u``
    is one pass over ``T2``. ``stats`` += [Newton iterations, steps, substep
    retries, refactorisations of S]."""
    n = q.size
    m = pos.size
    a0 = 1.0 / (beta * dt * dt)
    a1 = gamma / (beta * dt)
    a2 = 1.0 / (beta * dt)
    a3 = 1.0 / (2.0 * beta) - 1.0
    a4 = gamma / beta - 1.0
    a5 = 0.5 * dt * (gamma / beta - 2.0)
    q1 = np.empty(n)
    x2 = np.empty(2 * n)
    u0 = np.empty(n)
    ub = np.empty(n)
    qprev = np.empty(n)
    qd1 = np.empty(n)
    qdd1 = np.empty(n)
    work, mw, mm, lw, lj = _scratch(n, m)
    z, zd, zdt, g, F = mw[0], mw[1], mw[2], mw[3], mw[4]
    Jz, Jg = mm[0], mm[1]
    ql = np.zeros(8)
    qdl = np.zeros(8)
    fl = np.zeros(8)
    Jl = np.zeros((8, 8))
    Jdl = np.zeros((8, 8))
    n_out = RT.shape[1]
    nf = kinds.size
    contact = np.zeros(nf, dtype=np.uint8)
    any_active = False
    for k in range(nf):
        if active[k]:
            any_active = True
    use_newton = m > 0 and any_active
    nl0 = loc_off[1] - loc_off[0] if nf > 0 else 0
    par0 = par[par_off[0]:par_off[1]] if nf > 0 else par[0:0]
    ql0 = ql[:nl0]
    qdl0 = qdl[:nl0]
    fl0 = fl[:nl0]
    n_rot = ratios.size
    irec = 0
    for k in range(n_steps):
        w1 = omega[k]
        theta1 = theta[k]
        alpha1 = alpha[k]
        pw = prep_omega[0]
        if np.isnan(pw) or abs(w1 - pw) > speed_tol * max(abs(pw), 1.0):
            prep_omega[0] = w1
            prepare(M, C, Gs, K, w1, a0, a1, pos, A, B,
                    Sinv, SinvM, SinvC, H, W, Y, SinvA, SinvB)
            prepare_fast(Sinv, SinvM, SinvC, H, Y, T2, HT, YT)
            stats[3] += 1
        # ---- linear predictor
        for i in range(n):
            x2[i] = a0 * q[i] + a2 * qd[i] + a3 * qdd[i]  # −ũ''
            x2[n + i] = a1 * q[i] + a4 * qd[i] + a5 * qdd[i]  # −ũ'
            u0[i] = 0.0
        for j in range(n_rot):
            w = ratios[j] * w1
            al = ratios[j] * alpha1
            th = ratios[j] * theta1
            c, sn = math.cos(th), math.sin(th)
            ca = w * w * c + al * sn
            cb = w * w * sn - al * c
            for i in range(n):
                u0[i] += ca * SinvA[j, i] + cb * SinvB[j, i]
        for j in range(2 * n):
            xj = x2[j]
            for i in range(n):
                u0[i] += T2[j, i] * xj
        dw = w1 - prep_omega[0]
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
                        ub[i] += HT[j, i] * vj
                for i in range(n):
                    qprev[i] = q1[i]
            if use_newton:
                # ---- interface Newton: g(z) = z − P ub + W F(z) = 0, started from
                # the lagged-force predictor, else (as the full Newton) from z_n
                converged = False
                for start in range(2):
                    if converged:
                        break
                    for i in range(m):
                        if start == 0:
                            sacc = ub[pos[i]]
                            for j in range(m):
                                sacc -= W[i, j] * Fprev[j]
                            z[i] = sacc
                        else:
                            z[i] = q[pos[i]]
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
                            if kf == 0:  # views made once per block (slicing costs)
                                fault_eval(kinds[0], par0, ql0, qdl0, r * theta1, r * w1, fl0,
                                           Jl, Jdl)
                            else:
                                fault_eval(kinds[kf], par[par_off[kf]:par_off[kf + 1]],
                                           ql[:nl], qdl[:nl], r * theta1, r * w1, fl[:nl], Jl,
                                           Jdl)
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
                                sacc += W[i, j] * F[j]
                            g[i] = -sacc
                            gmax = max(gmax, abs(sacc))
                            zmax = max(zmax, abs(z[i]), abs(ub[pos[i]]))
                            for j in range(m):
                                acc = 0.0
                                for l2 in range(m):
                                    acc += W[i, l2] * Jz[l2, j]
                                Jg[i, j] = acc
                            Jg[i, i] += 1.0
                        diag[0] = gmax
                        if gmax <= rtol * zmax + 1e-300:
                            converged = True
                            break
                        if not _solve_small(Jg, g, m):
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
                    Fprev[j] = fj
                    if fj != 0.0:
                        for i in range(n):
                            q1[i] -= YT[j, i] * fj
            else:
                for kf in range(nf):
                    contact[kf] = 0
                for i in range(m):
                    Fprev[i] = 0.0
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
        if st == STATUS_OK:
            for i in range(n):
                qd1[i] = a1 * q1[i] - x2[n + i]
                qdd1[i] = a0 * q1[i] - x2[i]
        else:
            stats[2] += 1
            st = _substeps(dt, beta, gamma, state[1], state[2], w1, theta1, q, qd, qdd,
                           M, C, Gs, K, A, B, ratios, pos, kinds, par, par_off, loc, loc_off,
                           frotor, active, Fprev, rtol, max_iter, q1, qd1, qdd1, contact,
                           diag, work, mw, mm, lw, lj)
            if st != STATUS_OK:
                return st, k
        stats[1] += 1
        for i in range(n):
            q[i] = q1[i]
            qd[i] = qd1[i]
            qdd[i] = qdd1[i]
        state[0] += dt
        state[1] = w1
        state[2] = theta1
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
