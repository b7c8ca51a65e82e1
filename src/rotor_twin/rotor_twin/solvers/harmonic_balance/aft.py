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
    partial_rub_cell_force,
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


@njit(cache=True, forceinline=True)
def _rub_fields(partial, p, ix, iy, spin, x, m, out):
    """Rub or partial rub (``partial``) on nonlinear DOFs ``ix, iy`` at all
    samples, through the scalar kernels (no per-sample arrays), added to ``out``."""
    pt = rub_params(p)
    cell = pt[RUB_CELL] > 0.0
    mm = m * m
    cj = (m + ix * m + ix, m + ix * m + iy, m + iy * m + ix, m + iy * m + iy)
    for k in range(x.shape[0]):
        if partial and cell:
            o = partial_rub_cell_force(pt, x[k, ix], x[k, iy], x[k, m + ix], x[k, m + iy],
                                       spin)
        elif partial:
            o = partial_rub_force(pt, x[k, ix], x[k, iy], x[k, m + ix], x[k, m + iy], spin)
        else:
            o = rub_force(pt, x[k, ix], x[k, iy], x[k, m + ix], x[k, m + iy], spin)
        out[k, ix] += o[0]
        out[k, iy] += o[1]
        for c in range(4):
            out[k, cj[c]] += o[2 + c]
            out[k, mm + cj[c]] += o[6 + c]


@njit(cache=True)
def fault_fields(codes, params, locs, n_loc, thetas, spins, x, m):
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
        if (code == KIND_RUB or code == KIND_PARTIAL_RUB) and n == 2:
            _rub_fields(code == KIND_PARTIAL_RUB, p, locs[fi, 0], locs[fi, 1], spins[fi], x,
                        m, out)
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


@dataclass
class CompiledFaults:
    """Faults with compiled kernels packed for :func:`fault_fields`: kind codes,
    parameter rows, local-DOF columns, shaft angles at the grid instants and spin
    per unit reference speed. ``cell_rows``: the partial rubs (cell-averaged windows)."""

    codes: np.ndarray
    params: np.ndarray
    locs: np.ndarray
    n_loc: np.ndarray
    thetas: np.ndarray  # (n_faults, N)
    spin_ratio: np.ndarray
    cell_rows: np.ndarray

    @classmethod
    def pack(cls, pairs: list, hset: HarmonicSet, theta_base: np.ndarray) -> CompiledFaults:
        """From (fault, local DOFs) pairs and the base-frequency angles (N, r)."""
        k = len(pairs)
        npar = max([len(f.params) for f, _ in pairs] + [1])
        nloc = max([len(loc) for _, loc in pairs] + [1])
        params = np.zeros((k, npar))
        locs = np.zeros((k, nloc), dtype=np.int64)
        for i, (f, loc) in enumerate(pairs):
            params[i, : len(f.params)] = f.params
            locs[i, : len(loc)] = loc
        rot = [int(getattr(f, "rotor", 0)) for f, _ in pairs]
        thetas = (np.stack([theta_base @ hset.rotor_index[j] for j in rot]) if pairs
                  else np.zeros((0, theta_base.shape[0])))
        codes = np.array([int(f.kind_code) for f, _ in pairs], dtype=np.int64)
        return cls(codes, params, locs, np.array([len(loc) for _, loc in pairs], dtype=np.int64),
                   np.ascontiguousarray(thetas, dtype=float),
                   np.array([float(hset.rotor_index[j] @ hset.base_ratios) for j in rot]),
                   np.flatnonzero(codes == KIND_PARTIAL_RUB))

    def params_with_cell(self, cell_dt: float) -> np.ndarray:
        """Parameter rows with the partial rubs' cell duration (s) set."""
        if cell_dt <= 0.0 or not len(self.cell_rows):
            return self.params
        p = self.params.copy()
        p[self.cell_rows, RUB_CELL] = cell_dt
        return p


def compiled_kernel(fault) -> bool:
    """A fault evaluated by a compiled kernel (``kind_code`` > 0, array ``params``)."""
    return (int(getattr(fault, "kind_code", 0) or 0) > 0
            and isinstance(getattr(fault, "params", None), np.ndarray))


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
    active = [(f, loc) for f, loc in zip(layout.faults, layout.local, strict=True)
              if getattr(f, "active", True)]
    compiled = [(f, loc) for f, loc in active if compiled_kernel(f)]
    other = [(f, loc) for f, loc in active if not compiled_kernel(f)]
    if compiled:  # one compiled pass over all of them (the compiled residual's own)
        cf = CompiledFaults.pack(compiled, hset, theta_base)
        out = fault_fields(cf.codes, cf.params_with_cell(cell_dt), cf.locs, cf.n_loc,
                           cf.thetas, cf.spin_ratio * speed,
                           np.ascontiguousarray(np.concatenate([q, qd], axis=1)), n)
        f = out[:, :n].copy()
        J = out[:, n:n + n * n].reshape(N, n, n) if jacobian else None
        Dm = out[:, n + n * n:].reshape(N, n, n) if jacobian else None
    else:
        f = np.zeros((N, n))
        J = np.zeros((N, n, n)) if jacobian else None
        Dm = np.zeros((N, n, n)) if jacobian else None
    for fault, loc in other:
        rot = int(getattr(fault, "rotor", 0))
        theta = theta_base @ hset.rotor_index[rot]
        spin = float(hset.rotor_index[rot] @ hset.base_ratios) * speed
        fl, dq, dqd = fault.evaluate(q[:, loc], qd[:, loc], theta, np.full(N, spin))
        f[:, loc] += fl
        if jacobian:
            J[:, loc[:, None], loc[None, :]] += dq
            Dm[:, loc[:, None], loc[None, :]] += dqd
    return f, J, Dm


def aliasing_error(layout: FaultLayout, hset: HarmonicSet, Q: np.ndarray, speed: float,
                   factor: int = 2, cell_average: bool = True) -> float:
    """Relative change of the retained force amplitudes when the AFT grid is
    refined ``factor`` times: max|F_fine − F| / max|F| (0 if no force). Both grids
    use the solver's quadrature (cell-averaged arc windows on one base frequency;
    ``cell_average=False``: point samples)."""
    from rotor_twin.solvers.harmonic_balance.harmonics import HarmonicSet as HS

    fine = HS(hset.base_ratios, hset.indices, hset.rotor_index,
              tuple(int(g) * factor for g in hset.grid), hset.label)
    out = []
    for hs in (hset, fine):
        aft = AFT(hs)
        aft.cell_average = cell_average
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
