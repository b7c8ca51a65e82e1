"""Fixed-interface component mode synthesis (Craig–Bampton), paper Eq. (9)–(14).

The DOFs that faults act on are the interface (boundary) set b; all others
are internal, i. The basis

    Ψ = [[Φ_k, −K_ii⁻¹ K_ib], [0, I]]     (rows: i then b)

holds ``k`` fixed-interface normal modes Φ_k (eigenvectors of (K_ii, M_ii),
mass-normalised, lowest first) and one constraint mode per interface DOF.
Reduced coordinates are ``u = [η (k modal), q_b (interface, physical)]``, so
the fault forces act directly on ``u`` and the static response to interface
loads is exact. M, K, C and each rotor's G are projected separately
(``Gr[j] = Ψᵀ G_j Ψ``), so each rotor's gyroscopics scale with its own speed.

This is the one home of reduced models: Newmark CMS-k, harmonic balance on CMS-k and
Floquet stability all take their model from :func:`reduce_model` / :func:`craig_bampton`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import scipy.linalg as sla


class LinearModel(Protocol):
    """What a reduction needs of a model: ``M q'' + (C + Σ_j Ω_j G_j) q' + K q = f``
    (a :class:`~rotor_twin.model.assembly.RotorModel`, or the linear structure harmonic
    balance condenses). ``K`` may be non-symmetric (cross-coupled bearings)."""

    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    G: np.ndarray  # [n_rotors, n, n] per unit speed of each rotor
    speed_ratios: np.ndarray

    @property
    def n_dof(self) -> int: ...


@dataclass
class ReducedModel:
    """A linear model in coordinates ``u`` with ``q = Ψ u``.

    ``interface_positions[i]`` is the index in ``u`` of ``interface_dofs[i]``
    (a physical DOF of the full model). ``Ur[j] = Ψᵀ U_j`` is rotor j's
    complex unbalance shape (steady force ``Re(Ω_j² Ur[j] e^{iΩ_j t})``).
    """

    Mr: np.ndarray
    Kr: np.ndarray
    Cr: np.ndarray
    Gr: np.ndarray  # [n_rotors, n, n]
    Psi: np.ndarray = field(repr=False)  # [n_full, n]
    interface_dofs: np.ndarray
    interface_positions: np.ndarray
    n_modes: int
    speed_ratios: np.ndarray
    Ur: np.ndarray = field(repr=False)  # [n_rotors, n] complex
    fixed_interface_frequencies: np.ndarray  # rad/s of the kept normal modes
    method: str = "craig_bampton"

    @property
    def n(self) -> int:
        return self.Mr.shape[0]

    @property
    def n_rotors(self) -> int:
        return self.Gr.shape[0]

    def gyroscopic(self, speed_ref: float) -> np.ndarray:
        return np.tensordot(self.speed_ratios * speed_ref, self.Gr, axes=1)

    def recover(self, u: np.ndarray) -> np.ndarray:
        """Physical displacements ``q = Ψ u``; ``u`` is ``[n]`` or ``[N, n]``."""
        return u @ self.Psi.T

    def positions(self, dofs: Sequence[int] | np.ndarray) -> np.ndarray:
        """Indices in ``u`` of physical DOFs: of the full model any DOF (``u = q``); of a
        Craig–Bampton model the interface DOFs only (ValueError for any other)."""
        d = np.asarray(dofs, dtype=int)
        if self.method == "full":
            if d.size and (d.min() < 0 or d.max() >= self.n):
                raise ValueError(f"DOFs must lie in 0..{self.n - 1}, got {d.tolist()}")
            return d.copy()
        where = {int(g): int(p) for g, p in zip(self.interface_dofs, self.interface_positions,
                                                 strict=True)}
        missing = [int(v) for v in d.ravel() if int(v) not in where]
        if missing:
            raise ValueError(f"DOFs {missing} are not interface DOFs of the Craig–Bampton "
                             f"model (interface: {self.interface_dofs.tolist()}); build it "
                             "with the faults' DOFs as interface")
        return np.array([where[int(v)] for v in d.ravel()], dtype=int).reshape(d.shape)

    def recovery_rows(self, dofs: np.ndarray) -> np.ndarray:
        """Rows of Ψ for some physical DOFs: ``q[dofs] = R u``."""
        return self.Psi[np.asarray(dofs, dtype=int)]

    def project_force(self, f: np.ndarray) -> np.ndarray:
        """Generalised force ``Ψᵀ f`` of a physical force (n_full,) or [N, n_full]."""
        return f @ self.Psi

    def natural_frequencies(self, speed_ref: float = 0.0, n: int | None = None) -> np.ndarray:
        """Damped natural frequencies (rad/s, ascending, positive imaginary parts)."""
        nr = self.n
        D = self.Cr + self.gyroscopic(speed_ref)
        A = np.block([[np.zeros((nr, nr)), np.eye(nr)],
                      [-np.linalg.solve(self.Mr, self.Kr), -np.linalg.solve(self.Mr, D)]])
        lam = np.linalg.eigvals(A)
        w = np.sort(np.abs(lam.imag[lam.imag > 1e-9]))
        return w if n is None else w[:n]

    def max_frequency(self) -> float:
        """Highest undamped frequency of the reduced model (rad/s; of the symmetric part
        of ``Kr``)."""
        w2 = sla.eigh(_symmetric_part(self.Kr), self.Mr, eigvals_only=True)
        return float(np.sqrt(max(w2.max(), 0.0)))


def craig_bampton(model: LinearModel, interface_dofs: Sequence[int] | np.ndarray,
                  n_modes: int, unbalance: np.ndarray | None = None) -> ReducedModel:
    """Craig–Bampton reduction of ``model`` keeping ``interface_dofs`` physical
    and the ``n_modes`` lowest fixed-interface normal modes.

    ``unbalance``: the complex unbalance shapes ``[n_rotors, n]`` to project (default:
    ``model.unbalance_vectors()`` of a rotor model). The normal modes are those of the
    symmetric part of ``K_ii``; the constraint modes use ``K`` as it is, so a
    non-symmetric stiffness (cross-coupled bearings) is reduced exactly too."""
    n = model.n_dof
    b = np.unique(np.asarray(interface_dofs, dtype=int))
    if b.size and (b.min() < 0 or b.max() >= n):
        raise ValueError(f"interface DOFs must lie in 0..{n - 1}, got {b.tolist()}")
    i = np.setdiff1d(np.arange(n), b)
    if not 0 <= n_modes <= i.size:
        raise ValueError(f"n_modes must be between 0 and {i.size} (internal DOFs), got {n_modes}")
    M, K = model.M, model.K
    Kii, Kib = K[np.ix_(i, i)], K[np.ix_(i, b)]
    Mii = M[np.ix_(i, i)]
    symmetric = np.array_equal(Kii, Kii.T)
    if n_modes > 0:
        w2, phi = sla.eigh(Kii if symmetric else _symmetric_part(Kii), Mii,
                           subset_by_index=[0, n_modes - 1])
    else:
        w2, phi = np.zeros(0), np.zeros((i.size, 0))
    if not b.size:
        constraint = np.zeros((i.size, 0))
    elif symmetric:
        constraint = -sla.cho_solve(sla.cho_factor(Kii), Kib)
    else:
        constraint = -np.linalg.solve(Kii, Kib)

    Psi = np.zeros((n, n_modes + b.size))
    Psi[np.ix_(i, np.arange(n_modes))] = phi
    Psi[np.ix_(i, n_modes + np.arange(b.size))] = constraint
    Psi[b, n_modes + np.arange(b.size)] = 1.0
    return _project(model, Psi, b, n_modes + np.arange(b.size), n_modes,
                    np.sqrt(np.maximum(w2, 0.0)), "craig_bampton", unbalance)


def full_order(model: LinearModel, interface_dofs: Sequence[int] | np.ndarray = (),
               unbalance: np.ndarray | None = None) -> ReducedModel:
    """The full model in the same container (Ψ = I), so one stepping kernel
    serves both the full-order and the reduced runs."""
    b = np.unique(np.asarray(interface_dofs, dtype=int))
    return _project(model, np.eye(model.n_dof), b, b, 0, np.zeros(0), "full", unbalance)


def fault_interface(faults: Sequence) -> np.ndarray:
    """The physical DOFs the faults act on (sorted, each once): the interface."""
    dofs = [np.asarray(f.dofs, dtype=int) for f in faults]
    return np.unique(np.concatenate(dofs)) if dofs else np.zeros(0, dtype=int)


def reduce_model(model: LinearModel, faults: Sequence, n_modes: int | None,
                 unbalance: np.ndarray | None = None) -> ReducedModel:
    """The model a solver runs with the ``faults``: Craig–Bampton with the fault DOFs as
    interface and ``n_modes`` fixed-interface modes, or the full model (``n_modes``
    None). Newmark CMS-k, harmonic balance on CMS-k and Floquet all take this one.
    Speed-dependent bearings' DOFs (``model.supports``) join the interface: their
    coefficients then enter the reduced matrices exactly, in the interface block only."""
    iface = fault_interface(faults)
    sup = getattr(model, "supports", None)
    if sup is not None:
        iface = np.union1d(iface, np.asarray(sup.dofs, dtype=int))
    if n_modes is None:
        return full_order(model, iface, unbalance)
    return craig_bampton(model, iface, int(n_modes), unbalance)


def _symmetric_part(A: np.ndarray) -> np.ndarray:
    return 0.5 * (A + A.T)


def _project(model: LinearModel, Psi: np.ndarray, b: np.ndarray, pos: np.ndarray, k: int,
             w: np.ndarray, method: str, unbalance: np.ndarray | None) -> ReducedModel:
    def proj(A: np.ndarray) -> np.ndarray:
        return Psi.T @ A @ Psi

    Mr, Kr = _symmetric_part(proj(model.M)), proj(model.K)
    if np.array_equal(model.K, model.K.T):
        Kr = _symmetric_part(Kr)  # exactly symmetric, as K
    Gr = np.stack([proj(G) for G in model.G])
    U = model.unbalance_vectors() if unbalance is None else np.asarray(unbalance)
    return ReducedModel(Mr=Mr, Kr=Kr, Cr=proj(model.C), Gr=Gr, Psi=Psi,
                        interface_dofs=b, interface_positions=np.asarray(pos, dtype=int),
                        n_modes=k, speed_ratios=np.asarray(model.speed_ratios, dtype=float),
                        Ur=U @ Psi, fixed_interface_frequencies=w, method=method)
