"""Batched small complex solves ``Z(ν_h) X_h = B_h``, ``Z(ν) = K − ν²M + iνD``.

For reduced (Craig–Bampton) models of a few tens of coordinates, one LAPACK
call per harmonic costs more in call overhead than in arithmetic; this
compiled loop assembles each ``Z(ν_h)`` from the real K, M and
``D = C + Σ_j Ω_j G_j`` and solves it by Gaussian elimination with partial
pivoting, all harmonics in one call.
"""

from __future__ import annotations

import numpy as np
from numba import njit

import rotor_twin.numba_cache  # noqa: F401  (one cache directory; before any @njit)


@njit(cache=True)
def _solve_all(K, M, D, nu, rhs, out):  # pragma: no cover - compiled
    # real and imaginary parts in separate rows so the row updates vectorise
    n_h, n, r = rhs.shape
    m = n + r  # augmented [Z | B]
    Ar = np.empty((n, m))
    Ai = np.empty((n, m))
    for h in range(n_h):
        w = nu[h]
        w2 = w * w
        for i in range(n):
            for j in range(n):
                Ar[i, j] = K[i, j] - w2 * M[i, j]
                Ai[i, j] = w * D[i, j]
            for k in range(r):
                Ar[i, n + k] = rhs[h, i, k].real
                Ai[i, n + k] = rhs[h, i, k].imag
        for col in range(n):  # forward elimination, partial pivoting
            p, best = col, abs(Ar[col, col]) + abs(Ai[col, col])  # as LAPACK's izamax
            for i in range(col + 1, n):
                v = abs(Ar[i, col]) + abs(Ai[i, col])
                if v > best:
                    p, best = i, v
            if best == 0.0:
                return h
            if p != col:
                for j in range(col, m):
                    t = Ar[col, j]
                    Ar[col, j] = Ar[p, j]
                    Ar[p, j] = t
                    t = Ai[col, j]
                    Ai[col, j] = Ai[p, j]
                    Ai[p, j] = t
            pr, pi = Ar[col, col], Ai[col, col]
            d = pr * pr + pi * pi
            ir, ii = pr / d, -pi / d  # 1 / pivot
            for i in range(col + 1, n):
                ar, ai = Ar[i, col], Ai[i, col]
                fr = ar * ir - ai * ii
                fi = ar * ii + ai * ir
                if fr != 0.0 or fi != 0.0:
                    for j in range(col + 1, m):
                        xr, xi = Ar[col, j], Ai[col, j]
                        Ar[i, j] -= fr * xr - fi * xi
                        Ai[i, j] -= fr * xi + fi * xr
        for i in range(n - 1, -1, -1):  # back substitution
            pr, pi = Ar[i, i], Ai[i, i]
            d = pr * pr + pi * pi
            ir, ii = pr / d, -pi / d
            for k in range(r):
                sr, si = Ar[i, n + k], Ai[i, n + k]
                for j in range(i + 1, n):
                    xr, xi = out[h, j, k].real, out[h, j, k].imag
                    sr -= Ar[i, j] * xr - Ai[i, j] * xi
                    si -= Ar[i, j] * xi + Ai[i, j] * xr
                out[h, i, k] = complex(sr * ir - si * ii, sr * ii + si * ir)
    return -1


def solve_dynamic(K: np.ndarray, M: np.ndarray, D: np.ndarray, nu: np.ndarray,
                  rhs: np.ndarray) -> np.ndarray:
    """Solve ``(K − ν_h² M + iν_h D) X_h = rhs[h]`` for every h.
    K, M, D (n, n) real; nu (n_h,); rhs (n_h, n, r) complex -> X (n_h, n, r).
    Raises LinAlgError if a Z(ν_h) is singular."""
    rhs = np.ascontiguousarray(rhs, dtype=np.complex128)
    out = np.empty(rhs.shape, dtype=np.complex128)
    bad = _solve_all(np.ascontiguousarray(K, dtype=float), np.ascontiguousarray(M, dtype=float),
                     np.ascontiguousarray(D, dtype=float), np.ascontiguousarray(nu, dtype=float),
                     rhs, out)
    if bad >= 0:
        raise np.linalg.LinAlgError(f"dynamic stiffness singular at ν = {nu[bad]:g}")
    return out


@njit(cache=True)
def _inverse_all(A, out):  # pragma: no cover - compiled
    """Gauss–Jordan with partial pivoting on each (m, m) block; -1 or the bad block."""
    n_h, m, _ = A.shape
    W = np.empty((m, 2 * m), dtype=np.complex128)
    for h in range(n_h):
        for i in range(m):
            for j in range(m):
                W[i, j] = A[h, i, j]
                W[i, m + j] = 1.0 if i == j else 0.0
        for col in range(m):
            p, best = col, abs(W[col, col])
            for i in range(col + 1, m):
                if abs(W[i, col]) > best:
                    p, best = i, abs(W[i, col])
            if best == 0.0:
                return h
            if p != col:
                for j in range(2 * m):
                    t = W[col, j]
                    W[col, j] = W[p, j]
                    W[p, j] = t
            inv = 1.0 / W[col, col]
            for j in range(2 * m):
                W[col, j] *= inv
            for i in range(m):
                if i != col:
                    f = W[i, col]
                    if f != 0.0:
                        for j in range(2 * m):
                            W[i, j] -= f * W[col, j]
        for i in range(m):
            for j in range(m):
                out[h, i, j] = W[i, m + j]
    return -1


def inverse_small(A: np.ndarray) -> np.ndarray:
    """Inverses of a batch of small complex matrices (n_h, m, m), one compiled
    call (numpy's batched inv costs more in call overhead for 25 blocks of 2x2).
    Raises LinAlgError if a block is singular."""
    A = np.ascontiguousarray(A, dtype=np.complex128)
    out = np.empty_like(A)
    bad = _inverse_all(A, out)
    if bad >= 0:
        raise np.linalg.LinAlgError(f"singular block {bad} (receptance at the fault DOFs)")
    return out
