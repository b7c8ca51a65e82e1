"""Newton (incremental harmonic balance) on the fault DOFs only.

Unknowns: the one-sided complex amplitudes ``Q_l`` of the fault DOFs, packed
as real numbers ``[Re Q (all l), Im Q (l ≠ 0)]``. Residual per harmonic
(paper Eq. (31)): ``R_l = Z_c,l (Q_l − Q_L,l) + F_l(Q)``; the Jacobian is
analytic (condensed stiffness plus the AFT Toeplitz/Hankel blocks).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.linalg as sla
from numba import njit

from rotor_twin.errors import HarmonicBalanceConvergenceError
from rotor_twin.reduction.craig_bampton import ReducedModel
from rotor_twin.solvers.harmonic_balance.aft import (
    AFT,
    FaultLayout,
    evaluate_faults,
    real_jacobian_1d,
)
from rotor_twin.solvers.harmonic_balance.condensation import (
    CondensationCache,
    CondensedLinearPart,
    LinearStructure,
)
from rotor_twin.solvers.harmonic_balance.harmonics import HarmonicSet
from rotor_twin.solvers.harmonic_balance.results import PeriodicSolution

_getrf, _getrs = sla.get_lapack_funcs(("getrf", "getrs"), dtype=float)


def _lu_factor(J: np.ndarray, speed: float, res: float, it: int):
    """LU factors of the real Jacobian (LAPACK getrf, no Python-level checks)."""
    lu, piv, info = _getrf(J)
    if info != 0:
        raise HarmonicBalanceConvergenceError(speed, res, it, "singular Jacobian")
    return lu, piv


def _lu_solve(lu, r: np.ndarray) -> np.ndarray:
    x, _ = _getrs(lu[0], lu[1], r)
    return x


@njit(cache=True)
def _norms(r):
    """(r·r, max |r_i|) in one pass; a NaN entry makes both NaN (so a non-finite
    residual never passes a convergence test)."""
    ss = 0.0
    mx = 0.0
    for v in r:
        ss += v * v
        a = abs(v)
        if a > mx:
            mx = a
        elif a != a:
            return np.nan, np.nan
    return ss, mx


@njit(cache=True)
def _dot(a, b):
    """a·b in index order."""
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * b[i]
    return s


@njit(cache=True)
def _step_size(lam, dz, z):
    """Relative Newton step max|λ dz| / max|z|."""
    a = 0.0
    b = 0.0
    for i in range(z.shape[0]):
        a = max(a, abs(lam * dz[i]))
        b = max(b, abs(z[i]))
    return a / max(b, 1e-300)


@njit(cache=True)
def _broyden_direction(d0, steps, ns):
    """Broyden's ("good") step from the kept inverse's step ``d0 = −J₀⁻¹ r`` and
    the ``ns`` full steps ``steps[:ns]`` = s_0..s_{n−1} taken since J₀ was
    factorised (s_0 its Newton step), the inverse updated implicitly (Kelley
    1995, Alg. brsol): z = d0 + Σ_j s_{j+1} (s_jᵀ z)/|s_j|²,
    step = z / (1 − s_{n−1}ᵀ z/|s_{n−1}|²). Shared by both Newton loops."""
    z = d0.copy()
    for j in range(ns - 1):
        a = steps[j]
        b = steps[j + 1]
        c = _dot(a, z) / _dot(a, a)
        for i in range(z.shape[0]):
            z[i] += b[i] * c
    last = steps[ns - 1]
    den = 1.0 - _dot(last, z) / _dot(last, last)
    if abs(den) > 1e-3:
        for i in range(z.shape[0]):
            z[i] /= den
        return z
    return d0


@dataclass
class NewtonOptions:
    tol: float = 1e-9  # relative residual (to the force scale)
    step_tol: float = 1e-10  # relative Newton step
    max_iter: int = 40
    line_search: bool = True
    # keep the factorised Jacobian while each step cuts ||r|| at least this much
    # (0: a fresh Jacobian every step, plain Newton)
    reuse_ratio: float = 0.1
    broyden: bool = True  # secant updates on the kept Jacobian (else chord steps)


class HarmonicBalanceProblem:
    """A linear structure, its faults and a harmonic set: residual, Jacobian, solve."""

    def __init__(self, structure: LinearStructure, faults: list, hset: HarmonicSet,
                 cache_size: int = 64):
        self.structure, self.hset = structure, hset
        self.layout = FaultLayout.from_faults(list(faults))
        self.aft = AFT(hset)
        self.cache = CondensationCache(structure, self.layout.nl_dofs, hset, cache_size)
        nh, m = hset.n_harmonics, self.layout.n
        self.n_h, self.m = nh, m
        full = np.arange(2 * nh * m)
        self.keep = np.setdiff1d(full, nh * m + np.arange(m))  # drop Im of the mean
        self.n_unknowns = len(self.keep)
        self.force_factor = 1.0  # homotopy parameter on the fault forces (1 = physical)
        # Newton in one compiled call where it applies (:mod:`newton_compiled`);
        # False: the Python loop everywhere (the reference)
        self.compiled_newton = True
        # the compiled residual for the faults' on/off key, and the compiled Newton on it
        self._compiled, self._compiled_key = None, None
        self._newton_for: tuple | None = None

    @cached_property
    def reduced_model(self) -> ReducedModel:
        """The Craig–Bampton model Floquet stability steps (built once; see
        :func:`~rotor_twin.solvers.harmonic_balance.stability.floquet_model`)."""
        from rotor_twin.solvers.harmonic_balance.stability import floquet_model

        return floquet_model(self.structure, self.layout.nl_dofs)

    # --- packing ------------------------------------------------------------
    def pack(self, Q: np.ndarray) -> np.ndarray:
        """``[Re Q (all terms), Im Q (terms ≥ 1)]``: the unknowns ``keep`` selects."""
        Q = np.reshape(Q, (self.n_h, self.m))
        return np.concatenate((Q.real.ravel(), Q.imag[1:].ravel()))

    def unpack(self, z: np.ndarray) -> np.ndarray:
        w = np.zeros(2 * self.n_h * self.m)
        w[self.keep] = z
        h = self.n_h * self.m
        return (w[:h] + 1j * w[h:]).reshape(self.n_h, self.m)

    def _real_jacobian(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """Real Jacobian of (Re R, Im R) w.r.t. (Re Q, Im Q) from complex blocks
        δR = A δQ + B conj(δQ); A, B (n_h, n_h, m, m)."""
        n = self.n_h * self.m
        S = (A + B).transpose(0, 2, 1, 3).reshape(n, n)
        Df = (A - B).transpose(0, 2, 1, 3).reshape(n, n)
        J = np.empty((2 * n, 2 * n))
        J[:n, :n] = S.real
        J[:n, n:] = -Df.imag
        J[n:, :n] = S.imag
        J[n:, n:] = Df.real
        k = self.keep
        return J[k][:, k]

    # --- force evaluation -----------------------------------------------------
    def nonlinear_forces(self, Q: np.ndarray, speed: float, jacobian: bool = True):
        """Force amplitudes F (n_h, m) and (A, B) blocks of ∂F/∂Q by AFT."""
        F, J, D, nu = self._force_fields(Q, speed, jacobian)
        if not jacobian:
            return F, None, None
        A, B = self.aft.jacobian_blocks(J, D, nu)
        return F, A * self.force_factor, B * self.force_factor

    def _force_fields(self, Q: np.ndarray, speed: float, jacobian: bool):
        """Force amplitudes F and the sampled local Jacobians J, D (AFT)."""
        nu = self.hset.frequencies(speed)
        both = self.aft.to_time(np.concatenate([Q, 1j * nu[:, None] * Q], axis=1))
        q, qd = both[:, : self.m], both[:, self.m:]
        f, J, D = evaluate_faults(self.layout, self.hset, q, qd, self.aft.theta, speed,
                                  jacobian, self.aft.cell_time(speed))
        return self.aft.to_freq(f) * self.force_factor, J, D, nu

    def residual(self, z: np.ndarray, speed: float, jacobian: bool = True,
                 lin: CondensedLinearPart | None = None):
        """Real residual r(z) (force units) and its analytic Jacobian dr/dz."""
        r, jac, F = self.residual_lazy(z, speed, jacobian, lin)
        return r, (jac() if jacobian else None), F

    def residual_lazy(self, z: np.ndarray, speed: float, jacobian: bool = True,
                      lin: CondensedLinearPart | None = None):
        """``residual`` with the Jacobian as a function that assembles it from
        the sampled local Jacobians on demand (Newton skips it once converged)."""
        lin = lin or self.cache.get(speed)
        compiled = self._compiled_residual()
        if compiled is not None:
            return compiled(np.ascontiguousarray(z, dtype=float), speed, lin,
                            float(self.force_factor), jacobian)
        Q = self.unpack(z)
        F, J, D, nu = self._force_fields(Q, speed, jacobian)
        r = self.pack(np.einsum("hij,hj->hi", lin.Zc, Q - lin.Q_lin_nl) + F)
        if not jacobian:
            return r, None, F
        ff = float(self.force_factor)
        if self.aft.real_fft:  # one base frequency: compiled real-Jacobian assembly
            def jac():
                X = self.aft.jacobian_spectrum_1d(J, D)
                return real_jacobian_1d(X, self.aft._n1, nu, lin.Zc, ff, self.aft.n_samples)
        else:
            def jac():
                A, B = self.aft.jacobian_blocks(J, D, nu)
                A = A * ff
                idx = np.arange(self.n_h)
                A[idx, idx] += lin.Zc
                return self._real_jacobian(A, B * ff)
        return r, jac, F

    def _compiled_residual(self):
        """The compiled one-base-frequency residual (:mod:`aft_compiled`) when it
        applies (1-D set on the real-FFT path, compiled fault kernels), rebuilt
        if faults were switched on or off; else None (the generic path)."""
        if not self.aft.real_fft:
            return None
        key = tuple(bool(getattr(f, "active", True)) for f in self.layout.faults)
        if self._compiled_key != key:
            from rotor_twin.solvers.harmonic_balance.aft_compiled import CompiledResidual

            self._compiled = (CompiledResidual(self) if CompiledResidual.applicable(self)
                              else None)
            self._compiled_key = key
        return self._compiled

    def _compiled_newton(self):
        """The compiled Newton loop (:mod:`newton_compiled`) on the compiled
        residual when both apply (see ``_compiled_residual``; a power-of-two
        grid), else None."""
        if not self.compiled_newton:
            return None
        compiled = self._compiled_residual()
        if compiled is None:
            return None
        hit = self._newton_for
        if hit is None or hit[0] is not compiled:
            from rotor_twin.solvers.harmonic_balance.newton_compiled import CompiledNewton

            hit = (compiled, CompiledNewton(compiled) if CompiledNewton.applicable(compiled)
                   else None)
            self._newton_for = hit
        return hit[1]

    def residual_dspeed(self, z: np.ndarray, speed: float, rel_step: float = 1e-6) -> np.ndarray:
        """∂r/∂Ω_ref: linear part analytic (∂Z_c, ∂Q_L); the explicit speed
        dependence of the fault forces (velocities ν ∝ Ω, spin speed) by a
        central difference of the AFT forces at fixed Q."""
        lin = self.cache.get(speed, derivative=True)
        Q = self.unpack(z)
        dR = (np.einsum("hij,hj->hi", lin.dZc, Q - lin.Q_lin_nl)
              - np.einsum("hij,hj->hi", lin.Zc, lin.dQ_lin_nl))
        h = rel_step * max(abs(speed), 1.0)
        Fp, _, _ = self.nonlinear_forces(Q, speed + h, jacobian=False)
        Fm, _, _ = self.nonlinear_forces(Q, speed - h, jacobian=False)
        return self.pack(dR + (Fp - Fm) / (2 * h))

    def force_scale(self, lin: CondensedLinearPart, F: np.ndarray | None = None) -> float:
        """Force scale of the relative residual: the largest linear (unbalance)
        force on the fault DOFs, or the largest fault force."""
        s = lin.linear_force_max
        if F is not None:
            s = max(s, np.abs(F).max())
        return float(s) if s > 0 else 1.0

    # --- Newton ----------------------------------------------------------------
    def solve(self, speed: float, z0: np.ndarray | None = None,
              options: NewtonOptions | None = None, stability: bool = True,
              robust: bool = True) -> PeriodicSolution:
        """Periodic (or quasi-periodic) steady state at ``speed``; raises
        :class:`~rotor_twin.errors.HarmonicBalanceConvergenceError` with the speed and
        residual if Newton fails.
        ``robust=False``: Newton from ``z0`` (or the linear response) only, no
        scaled restarts or force homotopy (cheap probes, e.g. past a gap)."""
        opt = options or NewtonOptions()
        t0 = time.perf_counter()
        lin = self.cache.get(speed)
        if z0 is not None or not robust:
            start = self.pack(lin.Q_lin_nl) if z0 is None else np.array(z0, float)
            z, it, res, F = self.newton(start, speed, lin, opt)
        else:
            z, it, res, F = self.robust_newton(speed, lin, opt)
        sol = self.make_solution(z, speed, lin, F, it, res, time.perf_counter() - t0)
        if stability:
            from rotor_twin.solvers.harmonic_balance.stability import floquet_stability

            sol.stability = floquet_stability(self, sol)
        return sol

    def robust_newton(self, speed: float, lin: CondensedLinearPart, opt: NewtonOptions):
        """Newton from the linear response; if that fails (contact kinks can trap
        it), from scaled linear guesses, then by homotopy on the fault forces."""
        zl = self.pack(lin.Q_lin_nl)
        err: HarmonicBalanceConvergenceError | None = None
        for s in (1.0, 0.85, 0.6):
            try:
                return self.newton(s * zl, speed, lin, opt)
            except HarmonicBalanceConvergenceError as exc:
                err = exc
        z, total = zl, 0
        try:
            for eps in np.linspace(0.1, 1.0, 10):
                self.force_factor = float(eps)
                z, it, res, F = self.newton(z, speed, lin, opt)
                total += it
        except HarmonicBalanceConvergenceError as exc:
            raise HarmonicBalanceConvergenceError(speed, err.residual, err.iterations + total,
                                                  "also failed by force homotopy") from exc
        finally:
            self.force_factor = 1.0
        return z, total, res, F

    def newton(self, z: np.ndarray, speed: float, lin: CondensedLinearPart,
               opt: NewtonOptions):
        """Damped Newton with Jacobian reuse.

        After a full Newton step that cut ||r|| by at least ``opt.reuse_ratio``
        the factorised Jacobian is kept, and the next steps are Broyden
        (``opt.broyden``; rank-one secant updates of the kept inverse, stored as
        the steps taken since the factorisation) or chord steps; such a step is
        taken only if it, too, cuts ||r|| by that ratio, else the Jacobian is
        refreshed at the current point and a Newton step taken instead. Newton
        steps backtrack (Armijo) while they do not reduce ||r||₂. Near the
        solution this saves most factorisations (measured on the dual rotor:
        2 instead of 4 per solve).

        On a one-base-frequency problem with compiled fault kernels the loop runs
        in one compiled call (:mod:`newton_compiled`, same algorithm and rules);
        the loop below is the generic path and the reference."""
        fast = self._compiled_newton()
        if fast is not None:
            return fast(z, speed, lin, opt, float(self.force_factor), self.force_scale(lin))
        compiled = self._compiled_residual()
        if compiled is not None:  # bind once: the loop below runs at µs scale
            ff = float(self.force_factor)

            def residual(zz):
                return compiled(zz, speed, lin, ff, True)
        else:
            def residual(zz):
                return self.residual_lazy(zz, speed, True, lin)

        z = np.ascontiguousarray(z, dtype=float)
        r, jac_here, F = residual(z)
        scale = self.force_scale(lin, F)
        n0, rmax = _norms(r)
        res = rmax / scale
        if res < opt.tol:
            return z, 0, res, F
        lu, fresh = None, False
        keep2 = opt.reuse_ratio**2
        steps = np.empty((opt.max_iter + 1, len(z)))  # steps since the factorisation
        ns = 0
        for it in range(1, opt.max_iter + 1):
            if lu is not None and not fresh:  # try the kept Jacobian
                dz = -_lu_solve(lu, r)
                if opt.broyden and ns:
                    dz = _broyden_direction(dz, steps, ns)
                zn = z + dz
                rn, jac_n, Fn = residual(zn)
                nn, rmax = _norms(rn)  # NaN if any entry is not finite: fails the test
                if nn <= keep2 * n0:
                    steps[ns] = dz
                    ns += 1
                    z, r, F, jac_here, n0 = zn, rn, Fn, jac_n, nn
                    res = rmax / scale
                    if res < opt.tol or (res < 1e3 * opt.tol
                                         and _step_size(1.0, dz, z) < opt.step_tol):
                        return z, it, res, F
                    continue
            lu = _lu_factor(jac_here(), speed, res, it)
            fresh = True
            dz = -_lu_solve(lu, r)
            steps[0] = dz
            ns = 1
            if not np.isfinite(float(dz @ dz)):
                raise HarmonicBalanceConvergenceError(speed, res, it, "non-finite Newton step")
            lam = 1.0
            while True:
                zn = z + lam * dz if lam != 1.0 else z + dz
                rn, jac_n, Fn = residual(zn)
                nn, rmax = _norms(rn)
                if not opt.line_search or nn <= (1 - 1e-4 * lam) * n0 or lam < 1e-6:
                    break
                lam *= 0.5
            if not np.isfinite(nn):
                raise HarmonicBalanceConvergenceError(speed, res, it, "fault forces not finite")
            fresh = not (lam == 1.0 and opt.reuse_ratio > 0 and nn <= keep2 * n0)
            z, r, F, jac_here, n0 = zn, rn, Fn, jac_n, nn
            res = rmax / scale
            if res < opt.tol or (res < 1e3 * opt.tol
                                 and _step_size(lam, dz, z) < opt.step_tol):
                return z, it, res, F  # converged: the Jacobian at z is not needed
            if fresh:  # the kept factors are of the previous point: refresh next step
                lu = None
        raise HarmonicBalanceConvergenceError(speed, res, opt.max_iter)

    def make_solution(self, z, speed, lin, F, iterations, residual, solve_time
                      ) -> PeriodicSolution:
        return PeriodicSolution(
            speed=float(speed), hset=self.hset, nl_dofs=self.layout.nl_dofs,
            Q_nl=self.unpack(z), F_nl=F, linear=lin, z=np.array(z),
            converged=True, residual=float(residual), iterations=int(iterations),
            solve_time_s=float(solve_time), dof_names=self.structure.recovered_dof_names,
        )
