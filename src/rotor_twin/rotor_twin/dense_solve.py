"""Small dense linear solves for compiled loops: the one home of LU factorisations.

Every compiled loop of the package solves its dense systems here:

- :func:`lu_factor` / :func:`lu_solve`: LU with partial pivoting by LAPACK ``dgetrf``
  and triangular solves by row dot products, for tens to hundreds of unknowns and
  one right-hand side per factorisation or several (the harmonic-balance Newton);
- :func:`lu_solve_columns`: ``dgetrf`` + ``dgetrs`` with many right-hand sides (the
  Newmark step matrices, :func:`rotor_twin.solvers.kernel.prepare`);
- :func:`solve_small`: allocation-free Gaussian elimination for a few unknowns inside
  a hot loop (the Newmark interface Newton);
- :func:`solve_dynamic`, :func:`inverse_small`: batches of small complex systems,
  ``(K − ν²M + iνD) X = B`` per ν and inverses of small blocks (the harmonic balance's
  condensation on reduced models), one compiled call for the batch.

LAPACK is scipy's, registered under symbol names of our own and called as external
functions (resolved at link time, so the callers stay cacheable, unlike through a
ctypes function pointer): one call instruction, where numba's ``np.linalg`` compiles
generic implementations with checks and copies. Its arguments are pointers
(``array.ctypes``); its matrices are in Fortran order, so a C-ordered array holds the
transpose. Callers compiled elsewhere carry this module's machine code: they list it in
their :func:`rotor_twin.numba_cache.drop_stale` dependencies.
"""

from __future__ import annotations

import numpy as np
from llvmlite import binding as _llvm
from numba import njit, types
from numba.extending import get_cython_function_address

import rotor_twin.numba_cache  # noqa: F401  (one cache directory; before any @njit)

for _name in ("dgetrf", "dgetrs"):
    _llvm.add_symbol(f"rotor_twin_{_name}",
                     get_cython_function_address("scipy.linalg.cython_lapack", _name))
_IP, _DP = types.CPointer(types.int32), types.CPointer(types.float64)
_CP = types.CPointer(types.uint8)
# dgetrf(m, n, a, lda, ipiv, info); dgetrs(trans, n, nrhs, a, lda, ipiv, b, ldb, info)
dgetrf = types.ExternalFunction("rotor_twin_dgetrf", types.void(_IP, _IP, _DP, _IP, _IP, _IP))
dgetrs = types.ExternalFunction("rotor_twin_dgetrs",
                                types.void(_CP, _IP, _IP, _DP, _IP, _IP, _DP, _IP, _IP))


@njit(cache=True)
def lu_solve_columns(AT, XT):
    """Solve ``A X = B`` in place for square ``A`` and many right-hand sides, given
    as C-ordered transposes: ``AT = Aᵀ`` (n × n, overwritten by its LU factors) and
    ``XT = Bᵀ`` (k × n, overwritten by ``Xᵀ``; row c is column c). Returns LAPACK's
    ``info``: 0, or > 0 when A is exactly singular (``XT`` then unchanged)."""
    n = np.array([AT.shape[0]], dtype=np.int32)
    k = np.array([XT.shape[0]], dtype=np.int32)
    piv = np.empty(max(AT.shape[0], 1), dtype=np.int32)
    info = np.zeros(1, dtype=np.int32)
    trans = np.array([ord("N")], dtype=np.uint8)
    dgetrf(n.ctypes, n.ctypes, AT.ctypes, n.ctypes, piv.ctypes, info.ctypes)
    if info[0] != 0:
        return info[0]
    dgetrs(trans.ctypes, n.ctypes, k.ctypes, AT.ctypes, n.ctypes, piv.ctypes, XT.ctypes,
           n.ctypes, info.ctypes)
    return info[0]


@njit(cache=True)
def lu_factor(J):
    """LU factors with partial pivoting of the C-ordered real matrix J, in place
    (LAPACK dgetrf on its memory, i.e. of Jᵀ in Fortran order: no transposed
    copy), and LAPACK's ``info`` (> 0: exactly singular)."""
    n = np.array([J.shape[0]], dtype=np.int32)
    piv = np.empty(J.shape[0], dtype=np.int32)
    info = np.zeros(1, dtype=np.int32)
    dgetrf(n.ctypes, n.ctypes, J.ctypes, n.ctypes, piv.ctypes, info.ctypes)
    return J, piv, info[0]


@njit(cache=True, fastmath={"reassoc", "contract"})  # vectorised dot products; NaN kept
def lu_solve(lu, piv, r):
    """Solution x of J x = r from :func:`lu_factor`'s factors ``P Jᵀ = L U``:
    ``Uᵀ y = r``, ``Lᵀ w = y``, ``x = Pᵀ w`` (dgetrs' transposed solve). In the
    C-ordered array the rows of Uᵀ and Lᵀ are contiguous: row dot products, faster
    than the LAPACK call for one right-hand side of 98."""
    n = lu.shape[0]
    x = r.copy()
    for i in range(n):  # Uᵀ y = r (U on and above the diagonal of the Fortran factors)
        row, xs = lu[i, :i], x[:i]
        s = 0.0
        for j in range(i):
            s += row[j] * xs[j]
        x[i] = (x[i] - s) / lu[i, i]
    for i in range(n - 1, -1, -1):  # Lᵀ w = y (unit diagonal)
        row, xs = lu[i, i + 1:], x[i + 1:]
        s = 0.0
        for j in range(n - 1 - i):
            s += row[j] * xs[j]
        x[i] -= s
    for k in range(n - 1, -1, -1):  # x = Pᵀ w: the interchanges in reverse
        p = piv[k] - 1
        if p != k:
            x[k], x[p] = x[p], x[k]
    return x


@njit(cache=True)
def solve_small(A, b, m):
    """Solve ``A x = b`` for the leading m × m block of A (real), in place in b
    (A overwritten), by Gaussian elimination with partial pivoting; False if A is
    singular. Allocates nothing: for the few-DOF Newton systems inside hot loops
    (the Newmark kernel's interface Newton, m <= 16), where a LAPACK call costs
    more than the arithmetic."""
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
