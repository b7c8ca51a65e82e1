"""Alternating frequency–time (AFT) evaluation of fault forces with FFTs.

Signals on the r-dimensional torus grid (``hset.grid``) are synthesised from
the one-sided amplitudes ``Q_l`` (``q = Re Σ Q_l e^{i l·θ}``, ``Q_0`` real) by an
n-dimensional inverse FFT, the fault forces and their local Jacobians
``∂f/∂q``, ``∂f/∂q'`` are evaluated at every grid point, and forward FFTs give
the force amplitudes and the exact derivative of the discrete force
amplitudes (Toeplitz/Hankel structure):

    δF_k = c_k/2 [ (Ĵ_{k−l} + iν_l D̂_{k−l}) δQ_l + (Ĵ_{k+l} − iν_l D̂_{k+l}) conj(δQ_l) ]

with ``c_0 = 1``, ``c_k = 2`` otherwise and indices taken modulo the grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from rotor_twin.faults.kernels import fault_eval
from rotor_twin.solvers.harmonic_balance.harmonics import HarmonicSet


@dataclass
class FaultLayout:
    """Which columns of the nonlinear-DOF vector each fault acts on."""

    faults: list
    nl_dofs: np.ndarray  # sorted global DOFs that faults act on
    local: list[np.ndarray]  # per fault: positions in nl_dofs

    @classmethod
    def from_faults(cls, faults: list) -> FaultLayout:
        if not faults:
            raise ValueError("harmonic balance needs at least one fault (nonlinear element)")
        dofs = np.unique(np.concatenate([np.asarray(f.dofs, dtype=int) for f in faults]))
        local = [np.searchsorted(dofs, np.asarray(f.dofs, dtype=int)) for f in faults]
        return cls(list(faults), dofs, local)

    @property
    def n(self) -> int:
        return len(self.nl_dofs)


class AFT:
    """FFT machinery for one harmonic set."""

    def __init__(self, hset: HarmonicSet):
        self.hset = hset
        self.grid = tuple(int(g) for g in hset.grid)
        self.r = len(self.grid)
        self.n_samples = int(np.prod(self.grid))
        idx = hset.indices
        self.pos = np.ravel_multi_index(tuple((idx % self.grid).T), self.grid)
        self.neg = np.ravel_multi_index(tuple((-idx % self.grid).T), self.grid)
        d = idx[:, None, :] - idx[None, :, :]
        s = idx[:, None, :] + idx[None, :, :]
        self.diff = np.ravel_multi_index(tuple(np.moveaxis(d % self.grid, -1, 0)), self.grid)
        self.sum = np.ravel_multi_index(tuple(np.moveaxis(s % self.grid, -1, 0)), self.grid)
        flat = np.stack(np.unravel_index(np.arange(self.n_samples), self.grid), axis=1)
        self.negidx = np.ravel_multi_index(tuple((-flat % self.grid).T), self.grid)
        self.c = np.where(np.arange(len(idx)) == 0, 1.0, 2.0)
        axes = [2 * np.pi * np.arange(g) / g for g in self.grid]
        mesh = np.meshgrid(*axes, indexing="ij")
        self.theta = np.stack([m.ravel() for m in mesh], axis=1)  # (N, r)
        self._axes = tuple(range(self.r))

    # --- transforms -------------------------------------------------------
    def to_time(self, Q: np.ndarray) -> np.ndarray:
        """Samples ``Re Σ Q_l e^{i l·θ}`` on the grid; Q (n_h, m) -> (N, m)."""
        m = Q.shape[1]
        S = np.zeros((self.n_samples, m), dtype=complex)
        half = 0.5 * Q[1:]
        np.add.at(S, self.pos[1:], half)
        np.add.at(S, self.neg[1:], np.conj(half))
        S[0] += Q[0].real
        S = S.reshape(self.grid + (m,))
        x = np.fft.ifftn(S, axes=self._axes) * self.n_samples
        return x.real.reshape(self.n_samples, m)

    def to_freq(self, f: np.ndarray) -> np.ndarray:
        """One-sided amplitudes of grid samples; f (N, m) -> (n_h, m)."""
        m = f.shape[1]
        F = np.fft.fftn(f.reshape(self.grid + (m,)), axes=self._axes).reshape(self.n_samples, m)
        F = F[self.pos] / self.n_samples
        F[1:] *= 2.0
        F[0] = F[0].real
        return F

    def spectrum(self, field: np.ndarray) -> np.ndarray:
        """Two-sided FFT coefficients of grid samples (N, ...) -> (N, ...)."""
        shp = field.shape[1:]
        out = np.fft.fftn(field.reshape(self.grid + shp), axes=self._axes)
        return out.reshape((self.n_samples,) + shp) / self.n_samples

    def jacobian_blocks(self, J: np.ndarray, D: np.ndarray, nu: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
        """Blocks (A, B), each (n_h, n_h, a, b), with δF_k = Σ_l A_kl δQ_l + B_kl conj(δQ_l)."""
        inu = (1j * nu)[None, :, None, None]
        ck = 0.5 * self.c[:, None, None, None]
        if not D.any():  # no velocity dependence: one real field
            Jh = self.spectrum(J)
            return ck * Jh[self.diff], ck * Jh[self.sum]
        # both real fields in one complex FFT: C = Ĵ + i D̂, C(−k) = conj(Ĵ) + i conj(D̂)
        Cf = self.spectrum(J + 1j * D)
        Cn = np.conj(Cf[self.negidx])
        Jh = 0.5 * (Cf + Cn)
        Dh = -0.5j * (Cf - Cn)
        A = ck * (Jh[self.diff] + inu * Dh[self.diff])
        B = ck * (Jh[self.sum] - inu * Dh[self.sum])
        return A, B


@njit(cache=True)
def _kernel_into(kind, params, q, qd, loc, theta, spin, f, J, D, jacobian):
    """Compiled fault kernel on N instants, gathering the fault's local DOFs
    (``loc`` into the nonlinear-DOF columns) and accumulating f, ∂f/∂q, ∂f/∂q'
    in place: one pass, no per-instant array views."""
    n = loc.shape[0]
    a = np.empty(n)
    b = np.empty(n)
    c = np.empty(n)
    d = np.empty((n, n))
    e = np.empty((n, n))
    for k in range(q.shape[0]):
        for i in range(n):
            a[i] = q[k, loc[i]]
            b[i] = qd[k, loc[i]]
        fault_eval(kind, params, a, b, theta[k], spin, c, d, e)
        for i in range(n):
            f[k, loc[i]] += c[i]
            if jacobian:
                for j in range(n):
                    J[k, loc[i], loc[j]] += d[i, j]
                    D[k, loc[i], loc[j]] += e[i, j]


def evaluate_faults(layout: FaultLayout, hset: HarmonicSet, q: np.ndarray, qd: np.ndarray,
                    theta_base: np.ndarray, speed: float, jacobian: bool = True):
    """Fault forces (N, n_nl) and, if asked, Jacobians (N, n_nl, n_nl) at instants
    given by base-frequency angles ``theta_base`` (N, r) and reference speed.
    Faults with a compiled kernel (``kind_code``) run in one compiled pass;
    others (any object with ``evaluate``) through their ``evaluate``."""
    N = q.shape[0]
    n = layout.n
    f = np.zeros((N, n))
    J = np.zeros((N, n, n)) if jacobian else None
    Dm = np.zeros((N, n, n)) if jacobian else None
    qc, qdc = np.ascontiguousarray(q), np.ascontiguousarray(qd)
    for fault, loc in zip(layout.faults, layout.local, strict=True):
        if not getattr(fault, "active", True):
            continue
        rot = int(getattr(fault, "rotor", 0))
        theta = np.ascontiguousarray(theta_base @ hset.rotor_index[rot], dtype=float)
        spin = float(hset.rotor_index[rot] @ hset.base_ratios) * speed
        code = int(getattr(fault, "kind_code", 0) or 0)
        if code > 0 and isinstance(getattr(fault, "params", None), np.ndarray):
            dummy = np.empty((0, 0, 0))
            _kernel_into(code, fault.params, qc, qdc, np.asarray(loc, dtype=np.int64), theta,
                         spin, f, J if jacobian else dummy, Dm if jacobian else dummy,
                         jacobian)
            continue
        fl, dq, dqd = fault.evaluate(q[:, loc], qd[:, loc], theta, np.full(N, spin))
        f[:, loc] += fl
        if jacobian:
            J[:, loc[:, None], loc[None, :]] += dq
            Dm[:, loc[:, None], loc[None, :]] += dqd
    return f, J, Dm


def aliasing_error(layout: FaultLayout, hset: HarmonicSet, Q: np.ndarray, speed: float,
                   factor: int = 2) -> float:
    """Relative change of the retained force amplitudes when the AFT grid is
    refined ``factor`` times: max|F_fine − F| / max|F| (0 if no force)."""
    from rotor_twin.solvers.harmonic_balance.harmonics import HarmonicSet as HS

    fine = HS(hset.base_ratios, hset.indices, hset.rotor_index,
              tuple(int(g) * factor for g in hset.grid), hset.label)
    out = []
    for hs in (hset, fine):
        aft = AFT(hs)
        nu = hs.frequencies(speed)
        q = aft.to_time(Q)
        qd = aft.to_time(1j * nu[:, None] * Q)
        f, _, _ = evaluate_faults(layout, hs, q, qd, aft.theta, speed, jacobian=False)
        out.append(aft.to_freq(f))
    scale = np.abs(out[1]).max()
    return 0.0 if scale == 0 else float(np.abs(out[1] - out[0]).max() / scale)
