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
from rotor_twin.numba_cache import drop_stale
from rotor_twin.solvers.harmonic_balance import aft as _aft_module
from rotor_twin.solvers.harmonic_balance.aft import (
    CompiledFaults,
    compiled_kernel,
    fault_fields,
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
        pairs = [(f, loc) for f, loc in zip(layout.faults, layout.local, strict=True)
                 if getattr(f, "active", True)]
        cf = CompiledFaults.pack(pairs, hset, aft.theta)
        self.faults = cf
        self.codes, self.params, self.locs, self.n_loc = cf.codes, cf.params, cf.locs, cf.n_loc
        self.thetas, self.spin_ratio = cf.thetas, cf.spin_ratio
        self._ratios = hset.frequency_ratios()  # ν_l / Ω_ref
        self.pair_rows, self.pair_signs = spectral_pair_tables(self.n1, self.n_samples)
        self._speed_state: tuple | None = None  # (speed, what _at_speed gives there)

    @staticmethod
    def applicable(problem) -> bool:
        """One base frequency and every active fault with a compiled kernel."""
        faults = [f for f in problem.layout.faults if getattr(f, "active", True)]
        return problem.aft.r == 1 and bool(faults) and all(compiled_kernel(f) for f in faults)

    def _at_speed(self, speed: float):
        """Harmonic frequencies, kernel parameters (cell duration) and spin speeds
        at ``speed``, kept for the last speed (Newton calls many times per speed)."""
        hit = self._speed_state
        if hit is not None and hit[0] == speed:
            return hit[1]
        nu = self._ratios * speed  # hset.frequencies(speed)
        params = self.faults.params_with_cell(self.aft.cell_time(speed))
        state = (nu, params, self.spin_ratio * speed)
        self._speed_state = (speed, state)
        return state

    def __call__(self, z: np.ndarray, speed: float, lin, factor: float, jacobian: bool):
        """``(r, jac, F)``: packed residual, a function giving its Jacobian, force amplitudes."""
        nu, params, spins = self._at_speed(speed)
        S = _half_spectra(z, self.n1, nu, self.m, self.n_half, self.n_samples)
        x = np.fft.irfft(S, n=self.n_samples, axis=0)
        fields = fault_fields(self.codes, params, self.locs, self.n_loc, self.thetas,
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
