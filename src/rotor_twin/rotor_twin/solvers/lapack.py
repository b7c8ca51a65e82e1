"""LAPACK's LU factorisation and solve (scipy's) callable from compiled code.

Registered under symbol names of our own and called as external functions
(resolved at link time, so their callers stay cacheable, unlike through a ctypes
function pointer). A call compiles to one instruction, where numba's
``np.linalg.inv`` / ``solve`` and ``@`` compile generic implementations with
checks and copies (about 5 s of CPU in the Newmark kernel's ``prepare``).
Arguments are pointers (``array.ctypes``) as LAPACK takes them; matrices are in
Fortran order, i.e. a C-ordered array holds the transpose.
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
