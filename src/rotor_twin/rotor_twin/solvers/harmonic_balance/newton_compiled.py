"""The whole harmonic-balance Newton loop of a one-base-frequency problem in one
compiled call.

Same algorithm, options and convergence rules as the Python loop of
``HarmonicBalanceProblem.newton`` (damped Newton, Jacobian reuse with Broyden
steps, Armijo backtracking), on the same compiled pieces as
:class:`aft_compiled.CompiledResidual` (half spectra, fault pass, residual,
real Jacobian from the fields' spectrum), with the numpy FFTs replaced by
:mod:`fft_compiled`, the LU by LAPACK ``dgetrf`` (scipy's, the one the Python
loop calls) reached from compiled code and the triangular solves by compiled
row dot products (both in :mod:`rotor_twin.dense_solve`). On small problems
(the dual rotor: 98 real unknowns, 256 samples) the Python loop spent about half
its time in glue between µs-scale kernels; here one call does the solve.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rotor_twin import dense_solve as _dense_module
from rotor_twin.dense_solve import lu_factor, lu_solve
from rotor_twin.errors import HarmonicBalanceConvergenceError
from rotor_twin.faults import kernels as _kernels_module
from rotor_twin.numba_cache import drop_stale
from rotor_twin.solvers.harmonic_balance import aft as _aft_module
from rotor_twin.solvers.harmonic_balance import aft_compiled as _aft_compiled_module
from rotor_twin.solvers.harmonic_balance import fft_compiled as _fft_module
from rotor_twin.solvers.harmonic_balance import solve as _solve_module
from rotor_twin.solvers.harmonic_balance.aft import fault_fields, real_jacobian_from_spectra
from rotor_twin.solvers.harmonic_balance.aft_compiled import _residual
from rotor_twin.solvers.harmonic_balance.fft_compiled import (
    fft_bit_reversed,
    fft_tables,
    rfft_two,
)
from rotor_twin.solvers.harmonic_balance.solve import (
    _broyden_direction,
    _dot,
    _norms,
    _step_size,
)

CONVERGED, SINGULAR, NONFINITE_STEP, NONFINITE_FORCES, MAX_ITER = range(5)
REASONS = {SINGULAR: "singular Jacobian", NONFINITE_STEP: "non-finite Newton step",
           NONFINITE_FORCES: "fault forces not finite", MAX_ITER: ""}


@njit(cache=True)
def _synthesis(z, n1, nu, m, tables, work):
    """Samples ``x = [q, q']`` (n, 2m) of the displacements and velocities from
    the packed unknowns ``z = [Re Q (all terms), Im Q (terms ≥ 1)]``: per fault
    DOF one inverse complex FFT of the spectrum of ``q + i q'`` (the convention of
    :func:`aft_compiled._half_spectra`: ``q = Q_0 + Re Σ_h Q_h e^{i n_h θ}``),
    scattered straight into bit-reversed order (the dual rotor: 49 of 256 lines
    nonzero)."""
    rev = tables[0]
    n = rev.shape[0]
    nh = n1.shape[0]
    hm = nh * m
    xr = work[0]
    xi = work[1]
    x = np.empty((n, 2 * m))
    for i in range(m):
        xr[:] = 0.0
        xi[:] = 0.0
        xr[0] = z[i]
        for h in range(1, nh):
            qr = 0.5 * z[h * m + i]
            qi = 0.5 * z[hm + (h - 1) * m + i]
            a = 1.0 - nu[h]
            b = 1.0 + nu[h]
            j = rev[n1[h]]  # A + iB = (1 − ν) Q/2 with A = Q/2, B = iν Q/2
            xr[j] = a * qr
            xi[j] = a * qi
            j = rev[n - n1[h]]  # conj(A) + i conj(B) = (1 + ν) conj(Q)/2
            xr[j] = b * qr
            xi[j] = -b * qi
        fft_bit_reversed(xr, xi, tables, 1.0)
        for t in range(n):
            x[t, i] = xr[t]
            x[t, m + i] = xi[t]
    return x


@njit(cache=True)
def _evaluate(z, n1, nu, m, tables, faults, Zc, Qlin, factor, work):
    """Residual r, force amplitudes F, the fault fields ``[f, ∂f/∂q, ∂f/∂q']``
    and their half spectra (force columns filled; the Jacobian columns on demand,
    :func:`_jacobian`) at the packed unknowns z."""
    codes, params, locs, n_loc, thetas, spins = faults
    n = tables[0].shape[0]
    x = _synthesis(z, n1, nu, m, tables, work)
    fields = fault_fields(codes, params, locs, n_loc, thetas, spins, x, m)
    spec = np.empty((n // 2 + 1, fields.shape[1]), dtype=np.complex128)
    for i in range(0, m - 1, 2):
        rfft_two(fields[:, i], fields[:, i + 1], tables, spec[:, i], spec[:, i + 1], work)
    if m % 2:  # the last force column alone (its partner: the first Jacobian column)
        rfft_two(fields[:, m - 1], fields[:, m], tables, spec[:, m - 1], spec[:, m], work)
    r, F = _residual(z, spec, n1, Zc, Qlin, factor, m, n)
    return r, F, fields, spec


@njit(cache=True)
def _jacobian(fields, spec, m, tables, pairs, nu, Zc, factor, work):
    """Real Jacobian dr/dz at the point of ``fields``: the half spectra of the
    Jacobian columns into ``spec``, then :func:`aft.real_jacobian_from_spectra`."""
    for c in range(m, fields.shape[1], 2):  # 2 m² columns: pairs
        rfft_two(fields[:, c], fields[:, c + 1], tables, spec[:, c], spec[:, c + 1], work)
    n = tables[0].shape[0]
    return real_jacobian_from_spectra(spec, m, 1.0 / n, pairs[0], pairs[1], nu, Zc, factor)


@njit(cache=True)
def newton_1d(z, n1, nu, tables, faults, pairs, Zc, Qlin, factor, scale_lin, options):
    """Damped Newton with Jacobian reuse on a one-base-frequency problem.

    ``z`` the packed start; ``n1, nu`` harmonic indices and frequencies;
    ``tables`` :func:`fft_compiled.fft_tables`; ``faults = (codes, params, locs, n_loc, thetas,
    spins)`` as :class:`aft_compiled.CompiledResidual` at this speed; ``pairs``
    :func:`aft.spectral_pair_tables`; ``Zc, Qlin`` the condensed linear part;
    ``factor`` the force homotopy factor; ``scale_lin`` the linear force scale;
    ``options = (tol, step_tol, max_iter, line_search, reuse_ratio, broyden)``.
    Returns ``(z, iterations, residual, F, status)``, status one of
    ``CONVERGED, SINGULAR, NONFINITE_STEP, NONFINITE_FORCES, MAX_ITER``."""
    tol, step_tol, max_iter, line_search, reuse_ratio, broyden = options
    m = Zc.shape[1]
    work = np.empty((2, tables[0].shape[0]))  # FFT scratch
    r, F, fields, spec = _evaluate(z, n1, nu, m, tables, faults, Zc, Qlin, factor, work)
    scale = scale_lin  # HarmonicBalanceProblem.force_scale(lin, F)
    fmax = np.abs(F).max()
    if fmax > scale:
        scale = fmax
    if not scale > 0:
        scale = 1.0
    n0, rmax = _norms(r)
    res = rmax / scale
    if res < tol:
        return z, 0, res, F, CONVERGED
    lu = np.empty((0, 0))
    piv = np.empty(0, dtype=np.int32)
    have_lu, fresh = False, False
    keep2 = reuse_ratio**2
    steps = np.empty((max_iter + 1, z.shape[0]))  # steps since the factorisation
    ns = np.int64(0)  # not the literal 0: one signature of _broyden_direction
    for it in range(1, max_iter + 1):
        if have_lu and not fresh:  # try the kept Jacobian
            dz = -lu_solve(lu, piv, r)
            if broyden and ns > 0:
                dz = _broyden_direction(dz, steps, ns)
            zn = z + dz
            rn, Fn, fn, sn = _evaluate(zn, n1, nu, m, tables, faults, Zc, Qlin, factor, work)
            nn, rmax = _norms(rn)  # NaN if any entry is not finite: fails the test
            if nn <= keep2 * n0:
                steps[ns] = dz
                ns += 1
                z, r, F, fields, spec, n0 = zn, rn, Fn, fn, sn, nn
                res = rmax / scale
                if res < tol or (res < 1e3 * tol and _step_size(1.0, dz, z) < step_tol):
                    return z, it, res, F, CONVERGED
                continue
        J = _jacobian(fields, spec, m, tables, pairs, nu, Zc, factor, work)
        lu, piv, info = lu_factor(J)
        if info != 0:
            return z, it, res, F, SINGULAR
        have_lu, fresh = True, True
        dz = -lu_solve(lu, piv, r)
        steps[0] = dz
        ns = 1
        if not np.isfinite(_dot(dz, dz)):
            return z, it, res, F, NONFINITE_STEP
        lam = 1.0
        while True:
            zn = z + lam * dz if lam != 1.0 else z + dz
            rn, Fn, fn, sn = _evaluate(zn, n1, nu, m, tables, faults, Zc, Qlin, factor, work)
            nn, rmax = _norms(rn)
            if not line_search or nn <= (1 - 1e-4 * lam) * n0 or lam < 1e-6:
                break
            lam *= 0.5
        if not np.isfinite(nn):
            return z, it, res, F, NONFINITE_FORCES
        fresh = not (lam == 1.0 and reuse_ratio > 0 and nn <= keep2 * n0)
        z, r, F, fields, spec, n0 = zn, rn, Fn, fn, sn, nn
        res = rmax / scale
        if res < tol or (res < 1e3 * tol and _step_size(lam, dz, z) < step_tol):
            return z, it, res, F, CONVERGED
        if fresh:  # the kept factors are of the previous point: refresh next step
            have_lu = False
    return z, max_iter, res, F, MAX_ITER


class CompiledNewton:
    """:func:`newton_1d` bound to a :class:`aft_compiled.CompiledResidual` (its
    packed faults, pair tables and per-speed state) and this grid's FFT tables."""

    def __init__(self, residual):
        self.residual = residual
        self.tables = fft_tables(int(residual.n_samples))

    @staticmethod
    def applicable(residual) -> bool:
        """A power-of-two AFT grid (the compiled FFT's); the default grids are."""
        n = int(residual.n_samples)
        return n >= 4 and n & (n - 1) == 0

    def __call__(self, z, speed: float, lin, opt, factor: float, scale_lin: float):
        """``(z, iterations, residual, F)`` as ``HarmonicBalanceProblem.newton``;
        raises :class:`~rotor_twin.errors.HarmonicBalanceConvergenceError` with the same reasons."""
        c = self.residual
        nu, params, spins = c._at_speed(speed)
        faults = (c.codes, params, c.locs, c.n_loc, c.thetas, spins)
        options = (float(opt.tol), float(opt.step_tol), int(opt.max_iter),
                   bool(opt.line_search), float(opt.reuse_ratio), bool(opt.broyden))
        z, it, res, F, status = newton_1d(
            np.array(z, dtype=float), c.n1, nu, self.tables, faults,
            (c.pair_rows, c.pair_signs), lin.Zc, lin.Q_lin_nl, float(factor),
            float(scale_lin), options)
        if status != CONVERGED:
            raise HarmonicBalanceConvergenceError(speed, res, it, REASONS[status])
        return z, it, res, F


# kernels, AFT pieces, FFT and the norms are compiled into this module
drop_stale(__file__, newton_1d, [_kernels_module.__file__, _aft_module.__file__,
                                 _aft_compiled_module.__file__, _fft_module.__file__,
                                 _solve_module.__file__, _dense_module.__file__])
