"""Exact condensation of the linear rotor onto the fault DOFs (receptance).

Per harmonic frequency ν the linear dynamic stiffness is
``Z(ν) = K − ν²M + iν(C + Σ_j Ω_j G_j)``. With ``H = Z⁻¹`` (receptance) and
the unbalance force ``f_l`` on harmonic l, the full response is

    Q_l = H f_l − H[:, N] F_l        (paper Eq. (26), written with receptances)

so on the fault DOFs N: ``Z_c (Q_N − Q_L,N) + F = 0`` with the condensed
dynamic stiffness (Schur complement) ``Z_c = (H_NN)⁻¹`` and the linear
(particular) response ``Q_L = H f``. One batched LU per speed gives every
harmonic; the results are cached per speed. The FE matrices are banded
(after a reverse Cuthill–McKee ordering), so each harmonic costs one complex
banded LU (LAPACK gbsv), O(n·b²), instead of a dense O(n³) factorisation.

The structure may also be a Craig–Bampton model (:class:`ReducedStructure`,
``q = Ψ u``, fault DOFs kept as physical interface coordinates): then the
same condensation runs on the few reduced coordinates (a batched dense LU)
and the recovery maps back to every physical DOF, ``Q = Ψ Q_u`` — the model
Newmark CMS-k integrates, solved in the frequency domain.

Speed-dependent bearings (:class:`rotor_twin.model.bearings.SpeedDependentSupports`):
the structure's K, C hold the table bearings at a reference speed and, on their few
coordinates, ``K(Ω) = K + ΔK(Ω)``, ``C(Ω) = C + ΔC(Ω)``; every condensation at a speed
adds that speed's block to the dynamic stiffness before its LU (banded or dense, the
same factorisation as without tables), and ∂Z/∂Ω takes the coefficients' slope. On a
Craig–Bampton structure the table bearings' DOFs are interface DOFs, so the block enters
the reduced matrices exactly, in the interface rows and columns only.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from numba import njit
from scipy.sparse.csgraph import reverse_cuthill_mckee

from rotor_twin.dense_solve import inverse_small, solve_dynamic
from rotor_twin.reduction.craig_bampton import ReducedModel
from rotor_twin.solvers.harmonic_balance.harmonics import HarmonicSet


@dataclass(frozen=True)
class Excitation:
    """Harmonic force ``Re(Ω_ref^p · vector · e^{iΩ_j t})`` turning with rotor j."""

    rotor: int
    vector: np.ndarray  # (n,) complex
    speed_power: float = 2.0


@dataclass
class LinearStructure:
    """``M q'' + (C + Σ_j Ω_j G_j) q' + K q = Σ excitations`` (any linear model)."""

    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    G: np.ndarray  # (n_rotors, n, n) per unit speed
    speed_ratios: np.ndarray
    excitations: list[Excitation] = field(default_factory=list)
    dof_names: list[str] | None = None
    supports: object | None = None  # SpeedDependentSupports (table bearings) or None
    support_positions: np.ndarray | None = None  # their DOFs' coordinates here
    _excitation_rows_cache: dict = field(default_factory=dict, init=False, repr=False,
                                         compare=False)
    _blocks_cache: OrderedDict = field(default_factory=OrderedDict, init=False, repr=False,
                                       compare=False)

    condensation = "exact"  # label in results: the full model, condensed exactly

    def support_blocks(self, speed: float):
        """(coordinates, ΔK, ΔC) of the table bearings at ``speed``, or None (the last
        few speeds cached: a condensation asks for it more than once)."""
        if self.supports is None:
            return None
        cache = self._blocks_cache
        key = float(speed)
        hit = cache.get(key)
        if hit is None:
            dK, dC = self.supports.blocks(key)
            hit = cache[key] = (self.support_positions, dK, dC)
            if len(cache) > 8:
                cache.popitem(last=False)
        return hit

    def support_blocks_dspeed(self, speed: float):
        """(coordinates, ∂ΔK/∂Ω, ∂ΔC/∂Ω) at ``speed``, or None."""
        if self.supports is None:
            return None
        dK, dC = self.supports.blocks_dspeed(float(speed))
        return self.support_positions, dK, dC

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def recovered_dof_names(self) -> list[str] | None:
        """Names of the DOFs that :meth:`CondensedLinearPart.recover` returns."""
        return self.dof_names

    def positions(self, dofs) -> np.ndarray:
        """Coordinates in this structure of physical DOFs (the identity here)."""
        d = np.asarray(dofs, dtype=int)
        if d.size and (d.min() < 0 or d.max() >= self.n_dof):
            raise ValueError(f"DOFs must lie in 0..{self.n_dof - 1}, got {d.tolist()}")
        return d

    def recovery_rows(self, dofs=None) -> np.ndarray | None:
        """Rows R with ``q[dofs] = R u`` (None: the coordinates are the DOFs)."""
        return None

    @cached_property
    def _sparse(self) -> tuple:
        return (sp.csr_matrix(self.M), sp.csr_matrix(self.C), [sp.csr_matrix(g) for g in self.G])

    def sparse_parts(self, speed: float):
        """CSR M, C + Σ Ω_j G_j and Σ ratio_j G_j (for ∂Z/∂Ω products)."""
        M, C, G = self._sparse
        blk = self.support_blocks(speed)
        if blk is not None:
            p, _, dC = blk
            C = C + sp.csr_matrix((dC.ravel(), (np.repeat(p, len(p)), np.tile(p, len(p)))),
                                  shape=C.shape)
        Cg = C + sum(r * speed * g for r, g in zip(self.speed_ratios, G, strict=True))
        Gs = sum(r * g for r, g in zip(self.speed_ratios, G, strict=True))
        return M, Cg, Gs

    @cached_property
    def pencil(self) -> BandedPencil:
        """Banded K, M, C, G (built once)."""
        return BandedPencil(self)

    @classmethod
    def from_rotor_model(cls, model) -> LinearStructure:
        """The rotor model with its unbalances (force ratio_j² Ω² U_j at Ω_j)."""
        U = model.unbalance_vectors()
        ratios = np.asarray(model.speed_ratios, float)
        exc = [Excitation(j, U[j] * ratios[j] ** 2, 2.0) for j in range(len(ratios))
               if np.any(U[j])]
        sup = model.supports
        return cls(model.M, model.K, model.C, model.G, ratios, exc, list(model.dof_names),
                   sup, None if sup is None else np.asarray(sup.dofs, dtype=int))

    def matrices_at(self, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """K and C at ``speed`` (the table bearings' block added)."""
        blk = self.support_blocks(speed)
        if blk is None:
            return self.K, self.C
        p, dK, dC = blk
        K, C = self.K.copy(), self.C.copy()
        K[np.ix_(p, p)] += dK
        C[np.ix_(p, p)] += dC
        return K, C

    def dynamic_stiffness(self, hset: HarmonicSet, speed: float) -> np.ndarray:
        """Z for every harmonic, (n_h, n, n) complex."""
        nu = hset.frequencies(speed)
        K, C = self.matrices_at(speed)
        Cg = C + np.tensordot(self.speed_ratios * speed, self.G, axes=1)
        return (K[None] - (nu**2)[:, None, None] * self.M[None]
                + 1j * nu[:, None, None] * Cg[None])

    def dynamic_stiffness_dspeed(self, hset: HarmonicSet, speed: float) -> np.ndarray:
        """∂Z/∂Ω_ref for every harmonic (ν = a Ω_ref, Ω_j = ratio_j Ω_ref)."""
        a = hset.frequency_ratios()
        _, C = self.matrices_at(speed)
        Cg = C + np.tensordot(self.speed_ratios * speed, self.G, axes=1)
        Gs = np.tensordot(self.speed_ratios, self.G, axes=1)
        out = (-2.0 * (a**2 * speed)[:, None, None] * self.M[None]
               + 1j * a[:, None, None] * Cg[None]
               + 1j * (a * speed)[:, None, None] * Gs[None])
        blk = self.support_blocks_dspeed(speed)
        if blk is not None:
            p, ddK, ddC = blk
            nu = a * speed
            out[:, p[:, None], p[None, :]] += ddK[None] + 1j * nu[:, None, None] * ddC[None]
        return out

    def forces(self, hset: HarmonicSet, speed: float, derivative: bool = False) -> np.ndarray:
        """Excitation amplitudes per harmonic (n_h, n) (or their ∂/∂Ω_ref)."""
        f = np.zeros((hset.n_harmonics, self.n_dof), dtype=complex)
        rows = self._excitation_rows(hset)
        for e, h in zip(self.excitations, rows, strict=True):
            p = e.speed_power
            scale = (p * speed ** (p - 1) if p else 0.0) if derivative else speed**p
            f[h] += scale * e.vector
        return f

    def _excitation_rows(self, hset: HarmonicSet) -> list[int]:
        """Harmonic position of each excitation (cached per harmonic set)."""
        cache = self._excitation_rows_cache
        key = (hset._key, len(self.excitations))
        if key not in cache:
            cache[key] = [hset.position(hset.rotor_index[e.rotor]) for e in self.excitations]
        return cache[key]


@dataclass
class ReducedStructure(LinearStructure):
    """A Craig–Bampton model as a linear structure: coordinates ``u`` with
    ``q = Ψ u`` (``reduced``, a :class:`rotor_twin.reduction.craig_bampton.ReducedModel`).

    Fault DOFs (physical, global) map to their interface positions in ``u``
    (:meth:`positions`); recovery returns physical DOFs of the full model."""

    reduced: ReducedModel | None = None
    physical_dof_names: list[str] | None = None
    _positions_cache: dict = field(default_factory=dict, init=False, repr=False,
                                   compare=False)

    @classmethod
    def from_reduced_model(cls, reduced: ReducedModel,
                           physical_dof_names: list[str] | None = None,
                           supports=None) -> ReducedStructure:
        """``Mr, Kr, Cr, Gr`` with the unbalances ``Ur`` (force ratio_j² Ω² Ur_j at
        Ω_j, the convention of :meth:`LinearStructure.from_rotor_model`). ``supports``:
        the full model's table bearings; their DOFs must be interface DOFs of
        ``reduced`` (then their block is the same in the reduced coordinates)."""
        ratios = np.asarray(reduced.speed_ratios, float)
        exc = [Excitation(j, reduced.Ur[j] * ratios[j] ** 2, 2.0)
               for j in range(len(ratios)) if np.any(reduced.Ur[j])]
        k = int(reduced.n_modes)
        # Craig–Bampton order: the k modal coordinates first, then the interface
        names = [f"mode{i + 1}" if i < k else f"u{i}" for i in range(reduced.n)]
        for d, i in zip(reduced.interface_dofs, reduced.interface_positions, strict=True):
            names[i] = f"dof{d}" if physical_dof_names is None else physical_dof_names[d]
        sup_pos = None
        if supports is not None:
            try:
                sup_pos = reduced.positions(np.asarray(supports.dofs, dtype=int))
            except ValueError:
                raise ValueError("the speed-dependent bearings' DOFs must be interface DOFs "
                                 "of the Craig–Bampton model (reduce_model puts them "
                                 "there)") from None
        return cls(reduced.Mr, reduced.Kr, reduced.Cr, reduced.Gr, ratios, exc, names,
                   supports, sup_pos,
                   reduced=reduced, physical_dof_names=physical_dof_names)

    @property
    def n_modes(self) -> int:
        return self.reduced.n_modes

    @property
    def interface_dofs(self) -> np.ndarray:
        return self.reduced.interface_dofs

    @property
    def condensation(self) -> str:  # type: ignore[override]
        return f"craig_bampton {self.n_modes}"

    @property
    def recovered_dof_names(self) -> list[str] | None:
        return self.physical_dof_names

    def positions(self, dofs) -> np.ndarray:
        """Indices in ``u`` of physical interface DOFs; a DOF that is not an
        interface DOF of this model has no coordinate of its own: error."""
        key = tuple(np.ravel(dofs).tolist())
        hit = self._positions_cache.get(key)
        if hit is None:
            hit = self.reduced.positions(dofs)
            hit.setflags(write=False)
            self._positions_cache[key] = hit
        return hit

    def recovery_rows(self, dofs=None) -> np.ndarray:
        Psi = self.reduced.Psi
        return Psi if dofs is None else Psi[np.asarray(dofs, dtype=int)]


class BandedPencil:
    """Band storage of K, M, C and G_j in a bandwidth-reducing ordering, so that
    ``Z(ν) = K − ν²M + iν(C + Σ Ω_j G_j)`` (and Zᵀ) are assembled per harmonic
    in band form and solved with LAPACK gbsv."""

    def __init__(self, structure: LinearStructure):
        mats = [structure.K, structure.M, structure.C, *structure.G]
        pat = sum(np.abs(a) for a in mats) > 0
        sp_pos = structure.support_positions
        if sp_pos is not None:  # the table bearings' block lies inside the band
            pat[np.ix_(sp_pos, sp_pos)] = True
        pattern = sp.csr_matrix(pat)
        perm = reverse_cuthill_mckee(pattern + pattern.T, symmetric_mode=True)
        self.perm = np.asarray(perm)
        self.inv = np.argsort(self.perm)
        P = [a[np.ix_(self.perm, self.perm)] for a in mats]
        rows, cols = np.nonzero(pat[np.ix_(self.perm, self.perm)])
        self.lower = int(max(0, (rows - cols).max()))
        self.upper = int(max(0, (cols - rows).max()))
        self.n = structure.n_dof
        self.bands = np.stack([self._band(a, self.lower, self.upper) for a in P])
        self.bands_T = np.stack([self._band(a.T, self.upper, self.lower) for a in P])
        self.dense_mats = ((structure.K, structure.M, structure.C, np.asarray(structure.G))
                           if self.n <= DENSE_MAX_DOF else None)
        self.support_positions = sp_pos
        if sp_pos is not None:  # band coordinates of the block entries, Z and Zᵀ
            pi = self.inv[sp_pos]
            ii, jj = np.meshgrid(pi, pi, indexing="ij")
            self._blk = (self.upper + ii - jj, jj)
            self._blk_T = (self.lower + jj - ii, ii)

    @staticmethod
    def _band(a: np.ndarray, lower: int, upper: int) -> np.ndarray:
        n = a.shape[0]
        ab = np.zeros((lower + upper + 1, n))
        for k in range(-lower, upper + 1):  # k = j − i
            d = np.diagonal(a, offset=k)
            if k >= 0:
                ab[upper - k, k:] = d
            else:
                ab[upper - k, : n + k] = d
        return ab

    @staticmethod
    def coefficients(nu: np.ndarray, rotor_speeds: np.ndarray) -> np.ndarray:
        """Coefficients of K, M, C, G_j in Z(ν) for every ν, (n_h, 3 + n_rotors)."""
        coef = np.empty((len(nu), 3 + len(rotor_speeds)), dtype=complex)
        coef[:, 0] = 1.0
        coef[:, 1] = -(nu**2)
        coef[:, 2] = 1j * nu
        coef[:, 3:] = 1j * nu[:, None] * np.asarray(rotor_speeds, float)[None, :]
        return coef

    def assemble(self, nu: np.ndarray, rotor_speeds: np.ndarray, transpose: bool = False
                 ) -> np.ndarray:
        """Band storage of Z (or Zᵀ) for every ν, (n_h, l+u+1, n) complex."""
        b = self.bands_T if transpose else self.bands
        # one (n_h, k) @ (k, bands) product: coefficients of K, M, C, G_j per ν
        coef = self.coefficients(nu, rotor_speeds)
        return (coef @ b.reshape(b.shape[0], -1)).reshape((len(nu),) + b.shape[1:])

    def solve(self, nu: np.ndarray, rotor_speeds: np.ndarray, rhs: np.ndarray,
              transpose: bool = False, block=None) -> np.ndarray:
        """Solve Z(ν_h) X_h = rhs_h for all h (rhs in the original DOF order).
        ``block``: (ΔK, ΔC) of the table bearings at this speed, added on their
        coordinates. Small systems (reduced models): one compiled call assembling and
        solving every harmonic; larger: LAPACK zgbsv per harmonic."""
        if self.n <= DENSE_MAX_DOF:
            K, M, C, G = self.dense_mats
            if block is not None:
                p = self.support_positions
                K, C = K.copy(), C.copy()
                K[np.ix_(p, p)] += block[0]
                C[np.ix_(p, p)] += block[1]
            D = C.copy()
            for w, g in zip(np.asarray(rotor_speeds, float), G, strict=True):
                D += w * g
            if transpose:
                K, M, D = K.T, M.T, D.T
            if self.n <= COMPILED_MAX_DOF:
                return solve_dynamic(K, M, D, nu, rhs)
            Z = K[None] - (nu**2)[:, None, None] * M[None] + 1j * nu[:, None, None] * D[None]
            return np.linalg.solve(Z, rhs)
        ab = self.assemble(nu, rotor_speeds, transpose)
        if block is not None:
            r_, c_ = self._blk_T if transpose else self._blk
            ab[:, r_, c_] += block[0][None] + 1j * nu[:, None, None] * block[1][None]
        kl, ku = (self.upper, self.lower) if transpose else (self.lower, self.upper)
        rp = rhs[:, self.perm, :]
        out = np.empty_like(rp)
        work = np.zeros((2 * kl + ku + 1, self.n), dtype=complex, order="F")
        for h in range(len(nu)):
            work[kl:] = ab[h]
            _, _, x, info = _zgbsv(kl, ku, work, rp[h], overwrite_ab=0, overwrite_b=0)
            if info != 0:
                raise np.linalg.LinAlgError(f"dynamic stiffness singular at ν = {nu[h]:g}")
            out[h] = x
        return out[:, self.inv, :]


# Reduced models: dense solves. Up to COMPILED_MAX_DOF one compiled call for all
# harmonics (LAPACK's per-call overhead dominates there); above, batched LAPACK.
DENSE_MAX_DOF = 48
COMPILED_MAX_DOF = 24
_zgbsv = sla.get_lapack_funcs("gbsv", dtype=complex)


@dataclass
class CondensedLinearPart:
    """The linear rotor at one speed, condensed onto the fault DOFs."""

    speed: float
    nl_dofs: np.ndarray
    H_cols: np.ndarray  # (n_h, n, n_N): receptance columns H[:, N]
    Zc: np.ndarray  # (n_h, n_N, n_N) condensed dynamic stiffness
    Q_lin: np.ndarray  # (n_h, n) linear (no-fault) response
    dZc: np.ndarray | None = None  # ∂Zc/∂Ω_ref
    dQ_lin_nl: np.ndarray | None = None  # ∂Q_lin[N]/∂Ω_ref
    structure: LinearStructure | None = field(default=None, repr=False)
    condensation: str = "exact"

    @cached_property
    def Q_lin_nl(self) -> np.ndarray:
        """Linear response at the fault DOFs (n_h, n_N), computed once."""
        return np.ascontiguousarray(self.Q_lin[:, self.nl_dofs])

    @cached_property
    def linear_force_max(self) -> float:
        """The largest linear force on the fault DOFs, ``max |Z_c Q_L|`` (N): the force
        scale of the harmonic-balance residual."""
        return float(_linear_force_max(self.Zc, self.Q_lin_nl))

    def recover(self, F_nl: np.ndarray, dofs: np.ndarray | None = None) -> np.ndarray:
        """Full-DOF harmonics ``Q = Q_L − H[:, N] F`` (paper Eq. (26)); (n_h, n_dofs).
        On a reduced structure ``Q = Ψ Q_u`` (physical DOFs of the full model)."""
        Q = self.Q_lin - np.einsum("hij,hj->hi", self.H_cols, F_nl)
        R = None if self.structure is None else self.structure.recovery_rows(dofs)
        if R is not None:
            return Q @ R.T
        return Q if dofs is None else Q[:, dofs]


@njit(cache=True)
def _linear_force_max(Zc, Q):
    """max_{h,i} |Σ_j Zc[h, i, j] Q[h, j]|: the largest linear force on the fault DOFs."""
    mx = 0.0
    for h in range(Zc.shape[0]):
        for i in range(Zc.shape[1]):
            acc = 0j
            for j in range(Zc.shape[2]):
                acc += Zc[h, i, j] * Q[h, j]
            mx = max(mx, abs(acc))
    return mx


def condense(structure: LinearStructure, nl_dofs: np.ndarray, hset: HarmonicSet,
             speed: float, derivative: bool = False) -> CondensedLinearPart:
    """Condense the linear part at ``speed`` (one batched LU for all harmonics).
    ``nl_dofs``: physical DOFs (mapped to the structure's coordinates)."""
    nl = structure.positions(nl_dofs)
    n, m = structure.n_dof, len(nl)
    pencil = structure.pencil
    nu = hset.frequencies(speed)
    spins = structure.speed_ratios * speed
    f = structure.forces(hset, speed)
    rhs = np.zeros((hset.n_harmonics, n, m + 1), dtype=complex)
    rhs[:, nl, np.arange(m)] = 1.0
    rhs[:, :, m] = f
    blk = structure.support_blocks(speed)
    block = None if blk is None else blk[1:]
    X = pencil.solve(nu, spins, rhs, block=block)
    H_cols, Q_lin = X[:, :, :m], X[:, :, m]
    Zc = inverse_small(H_cols[:, nl, :])
    out = CondensedLinearPart(float(speed), nl, H_cols, Zc, Q_lin, structure=structure,
                              condensation=structure.condensation)
    if derivative:
        # rows H[N, :] from the transposed system; dH = −H dZ H
        H_rows = np.swapaxes(pencil.solve(nu, spins, rhs[:, :, :m], transpose=True,
                                          block=block), 1, 2)
        a = hset.frequency_ratios()
        cM = -2.0 * a**2 * speed
        cC = 1j * a
        cG = 1j * a * speed
        if n <= DENSE_MAX_DOF:  # reduced model: ∂Z/∂Ω as dense (n_h, n, n)
            dZ = structure.dynamic_stiffness_dspeed(hset, speed)

            def dZ_times(X: np.ndarray) -> np.ndarray:
                return dZ @ X
        else:
            Msp, Csp, Gsp = structure.sparse_parts(speed)

            dblk = structure.support_blocks_dspeed(speed)

            def dZ_times(X: np.ndarray) -> np.ndarray:  # X (n_h, n, k) -> ∂Z/∂Ω X
                k = X.shape[2]
                Xf = np.moveaxis(X, 0, 1).reshape(n, -1)
                parts = [np.moveaxis((A @ Xf).reshape(n, -1, k), 1, 0)
                         for A in (Msp, Csp, Gsp)]
                out = (cM[:, None, None] * parts[0] + cC[:, None, None] * parts[1]
                       + cG[:, None, None] * parts[2])
                if dblk is not None:  # the bearing coefficients' slope
                    p, ddK, ddC = dblk
                    B = ddK[None] + 1j * (a * speed)[:, None, None] * ddC[None]
                    out[:, p, :] += B @ X[:, p, :]
                return out

        dHnn = -H_rows @ dZ_times(H_cols)
        out.dZc = -Zc @ dHnn @ Zc
        df = structure.forces(hset, speed, derivative=True)
        rhs2 = df - dZ_times(Q_lin[:, :, None])[:, :, 0]
        out.dQ_lin_nl = np.einsum("hij,hj->hi", H_rows, rhs2)
    return out


class CondensationCache:
    """Small LRU cache of condensed linear parts keyed by speed."""

    def __init__(self, structure: LinearStructure, nl_dofs: np.ndarray, hset: HarmonicSet,
                 size: int = 64):
        self.structure, self.nl_dofs, self.hset, self.size = structure, nl_dofs, hset, size
        self._data: OrderedDict[tuple[float, bool], CondensedLinearPart] = OrderedDict()

    def get(self, speed: float, derivative: bool = False) -> CondensedLinearPart:
        key = (float(speed), derivative)
        hit = self._data.get(key) or (self._data.get((float(speed), True)) if not derivative
                                      else None)
        if hit is not None:
            return hit
        out = condense(self.structure, self.nl_dofs, self.hset, speed, derivative)
        self._data[key] = out
        if len(self._data) > self.size:
            self._data.popitem(last=False)
        return out
