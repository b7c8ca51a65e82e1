"""The harmonic-balance residual for one base frequency in a few compiled passes.

Same equations as :class:`aft.AFT` + ``HarmonicBalanceProblem.residual`` (real
FFTs, half spectra), without the Python-level glue that dominates small
problems (the dual rotor: 25 terms on 2 fault DOFs, 256 AFT samples): per
residual one compiled packing of the unknowns into the half spectra of q and
q', one inverse real FFT, one compiled pass of all fault kernels writing
``[f, ∂f/∂q, ∂f/∂q']`` as columns of one array, one forward real FFT of all
columns and one compiled residual. The Jacobian is assembled from the same
spectra on demand (:func:`aft.real_jacobian_from_spectra`, reading the
Jacobian columns of the fields' spectrum in place).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from rotor_twin.faults import kernels as _kernels_module
from rotor_twin.faults.kernels import (
    KIND_PARTIAL_RUB,
    KIND_RUB,
    RUB_CELL,
    fault_eval,
    partial_rub_force,
    rub_force,
    rub_params,
)
from rotor_twin.numba_cache import drop_stale
from rotor_twin.solvers.harmonic_balance import aft as _aft_module
from rotor_twin.solvers.harmonic_balance.aft import (
    real_jacobian_from_spectra,
    spectral_pair_tables,
)


@njit(cache=True)
def _half_spectra(z, n1, nu, m, n_half, n_samples):
    """Half spectra (scaled by N for irfft) of q and q' from the packed unknowns
    ``z = [Re Q (all terms), Im Q (terms ≥ 1)]``: (n_half, 2m) complex."""
    nh = n1.shape[0]
    hm = nh * m
    S = np.zeros((n_half, 2 * m), dtype=np.complex128)
    for i in range(m):
        S[0, i] = z[i] * n_samples
    for h in range(1, nh):
        k = n1[h]
        for i in range(m):
            qh = complex(z[h * m + i], z[hm + (h - 1) * m + i])
            S[k, i] = 0.5 * n_samples * qh
            S[k, m + i] = 0.5 * n_samples * 1j * nu[h] * qh
    return S


@njit(cache=True, inline="always")
def _rub_fields(partial, p, ix, iy, spin, x, m, out):
    """Rub or partial rub (``partial``) on nonlinear DOFs ``ix, iy`` at all
    samples, through the scalar kernels (no per-sample arrays), added to ``out``."""
    pt = rub_params(p)
    mm = m * m
    cj = (m + ix * m + ix, m + ix * m + iy, m + iy * m + ix, m + iy * m + iy)
    for k in range(x.shape[0]):
        if partial:
            o = partial_rub_force(pt, x[k, ix], x[k, iy], x[k, m + ix], x[k, m + iy], spin)
        else:
            o = rub_force(pt, x[k, ix], x[k, iy], x[k, m + ix], x[k, m + iy], spin)
        out[k, ix] += o[0]
        out[k, iy] += o[1]
        for c in range(4):
            out[k, cj[c]] += o[2 + c]
            out[k, mm + cj[c]] += o[6 + c]


@njit(cache=True)
def _fault_fields(codes, params, locs, n_loc, thetas, spins, x, m):
    """All faults at all samples: columns ``[f (m), ∂f/∂q (m·m), ∂f/∂q' (m·m)]``
    (row-major blocks), from displacement/velocity samples ``x = [q, q']``.
    Rubs run through their scalar kernels (3.5x faster than through
    ``fault_eval`` and per-sample arrays); other faults through ``fault_eval``."""
    N = x.shape[0]
    out = np.zeros((N, m + 2 * m * m))
    mm = m * m
    for fi in range(codes.shape[0]):
        code = codes[fi]
        n = n_loc[fi]
        p = params[fi]
        if code == KIND_PARTIAL_RUB and n == 2:
            _rub_fields(True, p, locs[fi, 0], locs[fi, 1], spins[fi], x, m, out)
            continue
        if code == KIND_RUB and n == 2:
            _rub_fields(False, p, locs[fi, 0], locs[fi, 1], spins[fi], x, m, out)
            continue
        a = np.empty(n)
        b = np.empty(n)
        c = np.empty(n)
        d = np.empty((n, n))
        e = np.empty((n, n))
        for k in range(N):
            for i in range(n):
                a[i] = x[k, locs[fi, i]]
                b[i] = x[k, m + locs[fi, i]]
            fault_eval(code, p, a, b, thetas[fi, k], spins[fi], c, d, e)
            for i in range(n):
                li = locs[fi, i]
                out[k, li] += c[i]
                for j in range(n):
                    lj = locs[fi, j]
                    out[k, m + li * m + lj] += d[i, j]
                    out[k, m + mm + li * m + lj] += e[i, j]
    return out


@njit(cache=True)
def _residual(z, spec, n1, Zc, Qlin, factor, m, n_samples):
    """Packed residual ``Z_c (Q − Q_L) + ε F`` and the force amplitudes F from
    the forward half spectra ``spec`` (unscaled rfft) of the fault fields."""
    nh = n1.shape[0]
    hm = nh * m
    F = np.empty((nh, m), dtype=np.complex128)
    for i in range(m):
        F[0, i] = spec[0, i].real / n_samples * factor
    for h in range(1, nh):
        for i in range(m):
            F[h, i] = spec[n1[h], i] * (2.0 / n_samples) * factor
    r = np.empty(2 * hm - m)
    for h in range(nh):
        for i in range(m):
            acc = F[h, i]
            for j in range(m):
                if h == 0:
                    qj = complex(z[j], 0.0)
                else:
                    qj = complex(z[h * m + j], z[hm + (h - 1) * m + j])
                acc += Zc[h, i, j] * (qj - Qlin[h, j])
            r[h * m + i] = acc.real
            if h > 0:
                r[hm + (h - 1) * m + i] = acc.imag
    return r, F


class CompiledResidual:
    """Residual and lazy Jacobian of a one-base-frequency problem whose faults
    all have compiled kernels; built once per problem (grid angles, packed
    parameters), the speed enters per call."""

    def __init__(self, problem):
        hset, layout, aft = problem.hset, problem.layout, problem.aft
        self.aft = aft
        self.m = layout.n
        self.n1 = np.ascontiguousarray(aft._n1, dtype=np.int64)
        self.n_samples = aft.n_samples
        self.n_half = self.n_samples // 2 + 1
        faults = [f for f in layout.faults if getattr(f, "active", True)]
        locs = [loc for f, loc in zip(layout.faults, layout.local, strict=True)
                if getattr(f, "active", True)]
        nmax = max([len(loc) for loc in locs] + [1])
        npar = max([len(f.params) for f in faults] + [1])
        self.codes = np.array([int(f.kind_code) for f in faults], dtype=np.int64)
        self.params = np.zeros((len(faults), npar))
        for i, f in enumerate(faults):
            self.params[i, : len(f.params)] = f.params
        self.locs = np.zeros((len(faults), nmax), dtype=np.int64)
        self.n_loc = np.array([len(loc) for loc in locs], dtype=np.int64)
        for i, loc in enumerate(locs):
            self.locs[i, : len(loc)] = loc
        rot = [int(getattr(f, "rotor", 0)) for f in faults]
        self.thetas = np.ascontiguousarray(
            np.stack([aft.theta @ hset.rotor_index[j] for j in rot]) if faults
            else np.zeros((0, self.n_samples)))
        self.spin_ratio = np.array([float(hset.rotor_index[j] @ hset.base_ratios) for j in rot])
        self.cell = np.array([f.kind_code == KIND_PARTIAL_RUB for f in faults])
        self._cell_rows = np.flatnonzero(self.cell)
        self._ratios = hset.frequency_ratios()  # ν_l / Ω_ref
        self.pair_rows, self.pair_signs = spectral_pair_tables(self.n1, self.n_samples)

    @staticmethod
    def applicable(problem) -> bool:
        """One base frequency and every active fault with a compiled kernel."""
        faults = [f for f in problem.layout.faults if getattr(f, "active", True)]
        return problem.aft.r == 1 and bool(faults) and all(
            int(getattr(f, "kind_code", 0) or 0) > 0
            and isinstance(getattr(f, "params", None), np.ndarray) for f in faults)

    def _at_speed(self, speed: float):
        """Harmonic frequencies, kernel parameters (cell duration) and spin speeds
        at ``speed``, kept for the last speed (Newton calls many times per speed)."""
        hit = getattr(self, "_speed_state", None)
        if hit is not None and hit[0] == speed:
            return hit[1]
        nu = self._ratios * speed  # hset.frequencies(speed)
        params = self.params
        cell_dt = self.aft.cell_time(speed)
        if cell_dt > 0.0 and self._cell_rows.size:
            params = params.copy()
            params[self._cell_rows, RUB_CELL] = cell_dt
        state = (nu, params, self.spin_ratio * speed)
        self._speed_state = (speed, state)
        return state

    def __call__(self, z: np.ndarray, speed: float, lin, factor: float, jacobian: bool):
        """``(r, jac, F)``: packed residual, a function giving its Jacobian, force amplitudes."""
        nu, params, spins = self._at_speed(speed)
        S = _half_spectra(z, self.n1, nu, self.m, self.n_half, self.n_samples)
        x = np.fft.irfft(S, n=self.n_samples, axis=0)
        fields = _fault_fields(self.codes, params, self.locs, self.n_loc, self.thetas,
                               spins, x, self.m)
        spec = np.fft.rfft(fields, axis=0)
        r, F = _residual(z, spec, self.n1, lin.Zc, lin.Q_lin_nl, factor, self.m,
                         self.n_samples)
        if not jacobian:
            return r, None, F

        def jac():
            return real_jacobian_from_spectra(spec, self.m, 1.0 / self.n_samples,
                                              self.pair_rows, self.pair_signs, nu, lin.Zc,
                                              factor)

        return r, jac, F


# the fault kernels and aft's Jacobian assembly are compiled into this module
drop_stale(__file__, _residual, [_kernels_module.__file__, _aft_module.__file__])
