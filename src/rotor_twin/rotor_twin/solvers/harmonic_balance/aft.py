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
        # one base frequency: real FFTs and half spectra (False: the generic n-D path)
        self.real_fft = self.r == 1
        self.cell_average = True  # 1-D: window averages over the sample cells
        if self.r == 1:
            n = idx[:, 0]
            self._n1 = n
            self._spec_idx = {}
            for name, k in (("diff", n[:, None] - n[None, :]), ("sum", n[:, None] + n[None, :])):
                k = (k + self.n_samples // 2) % self.n_samples - self.n_samples // 2
                self._spec_idx[name] = (np.abs(k), k < 0)

    def cell_time(self, speed: float) -> float:
        """Duration (s) of the quadrature cell around each sample: one base period
        over N for a single base frequency with ``cell_average`` on, else 0 (the
        torus grid is sampled pointwise)."""
        if not (self.cell_average and self.r == 1):
            return 0.0
        w = abs(float(self.hset.base_ratios[0]) * speed)
        return 2.0 * np.pi / (w * self.n_samples) if w > 0 else 0.0

    # --- transforms -------------------------------------------------------
    def to_time(self, Q: np.ndarray) -> np.ndarray:
        """Samples ``Re Σ Q_l e^{i l·θ}`` on the grid; Q (n_h, m) -> (N, m)."""
        m = Q.shape[1]
        if self.real_fft:
            S = np.zeros((self.n_samples // 2 + 1, m), dtype=complex)
            S[self._n1[1:]] = 0.5 * Q[1:]
            S[0] = Q[0].real
            return np.fft.irfft(S, n=self.n_samples, axis=0) * self.n_samples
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
        if self.real_fft:
            F = np.fft.rfft(f, axis=0)[self._n1] * (2.0 / self.n_samples)
            F[0] = 0.5 * F[0].real
            return F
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
        if self.real_fft:
            return self._jacobian_blocks_1d(J, D, nu, inu, ck)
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

    def jacobian_spectrum_1d(self, J: np.ndarray, D: np.ndarray) -> np.ndarray:
        """Half spectra of the local Jacobian fields (one base frequency), one
        real FFT of J and D stacked: (N/2 + 1, 2, a, b), [:, 0] = Ĵ, [:, 1] = D̂."""
        N, a, b = J.shape
        X = np.fft.rfft(np.concatenate([J.reshape(N, -1), D.reshape(N, -1)], axis=1),
                        axis=0) / N
        return X.reshape(X.shape[0], 2, a, b)

    def _jacobian_blocks_1d(self, J, D, nu, inu, ck):
        """``jacobian_blocks`` from the half spectra; negative frequencies as conjugates."""
        X = self.jacobian_spectrum_1d(J, D)

        def pick(name):
            k, neg = self._spec_idx[name]
            v = X[k]
            return np.where(neg[:, :, None, None, None], np.conj(v), v)

        Xd, Xs = pick("diff"), pick("sum")
        A = ck * (Xd[:, :, 0] + inu * Xd[:, :, 1])
        B = ck * (Xs[:, :, 0] - inu * Xs[:, :, 1])
        return A, B


@njit(cache=True)
def spectral_pair_tables(n, n_samples):
    """Where each harmonic pair's spectral coefficients sit in a half spectrum:
    ``rows[k, l, 0]``, ``rows[k, l, 1]`` the rows of the frequencies ``n_k − n_l``
    and ``n_k + n_l`` (modulo the grid), ``signs`` the factors of their
    imaginary parts (−1: a negative frequency, the conjugate of its mirror).
    Depend on the harmonic set and the grid only (built once per problem)."""
    nh = n.shape[0]
    half = n_samples // 2
    rows = np.empty((nh, nh, 2), dtype=np.int64)
    signs = np.empty((nh, nh, 2))
    for k in range(nh):
        for ll in range(nh):
            for w in range(2):
                t = (n[k] - n[ll] if w == 0 else n[k] + n[ll]) % n_samples
                if t <= half:
                    rows[k, ll, w] = t
                    signs[k, ll, w] = 1.0
                else:
                    rows[k, ll, w] = n_samples - t
                    signs[k, ll, w] = -1.0
    return rows, signs


@njit(cache=True)
def real_jacobian_from_spectra(S, c0, scale, rows, signs, nu, Zc, factor):
    """Real Jacobian of (Re R, Im R) w.r.t. (Re Q, Im Q), without the Im rows and
    columns of the mean, for one base frequency, straight from half spectra:
    ``scale · S[:, c0 + i m + j]`` is the half spectrum of ∂f_i/∂q_j and
    ``scale · S[:, c0 + m² + i m + j]`` that of ∂f_i/∂q'_j (``rows, signs`` from
    :func:`spectral_pair_tables`). Per harmonic pair
    A = c_k/2 (Ĵ_{k−l} + iν_l D̂_{k−l}) + δ_kl Z_c,k, B = c_k/2 (Ĵ_{k+l} − iν_l D̂_{k+l}),
    blocks [[Re(A+B), −Im(A−B)], [Im(A+B), Re(A−B)]], in real arithmetic with
    the spectral rows and conjugations looked up (no modulo, no complex products)."""
    nh = rows.shape[0]
    m = Zc.shape[1]
    mm = m * m
    hm = nh * m
    size = 2 * hm - m
    out = np.empty((size, size))
    for k in range(nh):
        ck = factor * (0.5 if k == 0 else 1.0) * scale
        rk = rows[k]
        sk = signs[k]
        for i in range(m):
            # the output rows as 1-D views (Re R_k,i and, k >= 1, Im R_k,i), their
            # columns w.r.t. Re Q at cj and w.r.t. Im Q at hm − m + cj: simpler
            # addressing than 2-D stores (about 10 % faster)
            ri = k * m + i
            re_row = out[ri]
            im_row = out[hm + ri - m] if k > 0 else out[ri]
            for ll in range(nh):
                nl = nu[ll]
                td = rk[ll, 0]
                sd = sk[ll, 0]
                ts = rk[ll, 1]
                ss = sk[ll, 1]
                Sd = S[td]
                Ss = S[ts]
                for j in range(m):
                    c = c0 + i * m + j
                    jd = Sd[c]
                    dd = Sd[c + mm]
                    js = Ss[c]
                    ds = Ss[c + mm]
                    ar = ck * (jd.real - nl * (sd * dd.imag))
                    ai = ck * (sd * jd.imag + nl * dd.real)
                    br = ck * (js.real + nl * (ss * ds.imag))
                    bi = ck * (ss * js.imag - nl * ds.real)
                    if k == ll:
                        z = Zc[k, i, j]
                        ar += z.real
                        ai += z.imag
                    cj = ll * m + j
                    ci = hm + cj - m
                    re_row[cj] = ar + br
                    if ll > 0:
                        re_row[ci] = -(ai - bi)
                    if k > 0:
                        im_row[cj] = ai + bi
                        if ll > 0:
                            im_row[ci] = ar - br
    return out


def real_jacobian_1d(X: np.ndarray, n: np.ndarray, nu: np.ndarray, Zc: np.ndarray,
                     factor: float, n_samples: int) -> np.ndarray:
    """:func:`real_jacobian_from_spectra` from the half spectra ``X`` (N/2 + 1, 2, a, b)
    of ∂f/∂q, ∂f/∂q' (:meth:`AFT.jacobian_spectrum_1d`), harmonic indices ``n``.
    One compiled pass instead of the complex blocks, their transposes and the
    keep-mask copy."""
    rows, signs = spectral_pair_tables(np.ascontiguousarray(n, dtype=np.int64), int(n_samples))
    S = np.ascontiguousarray(X).reshape(X.shape[0], -1)
    return real_jacobian_from_spectra(S, 0, 1.0, rows, signs, np.asarray(nu, dtype=float),
                                      Zc, float(factor))


@njit(cache=True)
def _kernel_into(kind, params, q, qd, loc, theta, spin, f, J, D, jacobian):
    """Compiled fault kernel on N instants, gathering the fault's local DOFs
    (``loc`` into the nonlinear-DOF columns) and accumulating f, ∂f/∂q, ∂f/∂q'
    in place: one pass, no per-instant array views. Rubs through their scalar
    kernels (no per-instant arrays at all)."""
    n = loc.shape[0]
    if (kind == KIND_RUB or kind == KIND_PARTIAL_RUB) and n == 2:
        p = rub_params(params)
        ix, iy = loc[0], loc[1]
        for k in range(q.shape[0]):
            if kind == KIND_PARTIAL_RUB:
                o = partial_rub_force(p, q[k, ix], q[k, iy], qd[k, ix], qd[k, iy], spin)
            else:
                o = rub_force(p, q[k, ix], q[k, iy], qd[k, ix], qd[k, iy], spin)
            f[k, ix] += o[0]
            f[k, iy] += o[1]
            if jacobian:
                J[k, ix, ix] += o[2]
                J[k, ix, iy] += o[3]
                J[k, iy, ix] += o[4]
                J[k, iy, iy] += o[5]
                D[k, ix, ix] += o[6]
                D[k, ix, iy] += o[7]
                D[k, iy, ix] += o[8]
                D[k, iy, iy] += o[9]
        return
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
                    theta_base: np.ndarray, speed: float, jacobian: bool = True,
                    cell_dt: float = 0.0):
    """Fault forces (N, n_nl) and, if asked, Jacobians (N, n_nl, n_nl) at instants
    given by base-frequency angles ``theta_base`` (N, r) and reference speed.
    Faults with a compiled kernel (``kind_code``) run in one compiled pass;
    others (any object with ``evaluate``) through their ``evaluate``.
    ``cell_dt`` > 0 (s): the partial rub's arc window is averaged over the AFT
    cell of that duration around each instant (:func:`kernels.arc_window_cell`)."""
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
            params = fault.params
            if cell_dt > 0.0 and code == KIND_PARTIAL_RUB:
                params = params.copy()
                params[RUB_CELL] = cell_dt
            _kernel_into(code, params, qc, qdc, np.asarray(loc, dtype=np.int64), theta,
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
    refined ``factor`` times: max|F_fine − F| / max|F| (0 if no force). Both grids
    use the solver's quadrature (cell-averaged arc windows on one base frequency)."""
    from rotor_twin.solvers.harmonic_balance.harmonics import HarmonicSet as HS

    fine = HS(hset.base_ratios, hset.indices, hset.rotor_index,
              tuple(int(g) * factor for g in hset.grid), hset.label)
    out = []
    for hs in (hset, fine):
        aft = AFT(hs)
        nu = hs.frequencies(speed)
        q = aft.to_time(Q)
        qd = aft.to_time(1j * nu[:, None] * Q)
        f, _, _ = evaluate_faults(layout, hs, q, qd, aft.theta, speed, jacobian=False,
                                  cell_dt=aft.cell_time(speed))
        out.append(aft.to_freq(f))
    scale = np.abs(out[1]).max()
    return 0.0 if scale == 0 else float(np.abs(out[1] - out[0]).max() / scale)


# the fault kernels are compiled into this module's loops: keep its cache in step
drop_stale(__file__, real_jacobian_from_spectra, [_kernels_module.__file__])
