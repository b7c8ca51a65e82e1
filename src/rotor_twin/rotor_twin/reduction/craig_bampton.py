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
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from rotor_twin.model.assembly import RotorModel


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
        """Highest undamped frequency of the reduced model (rad/s)."""
        w2 = sla.eigh(self.Kr, self.Mr, eigvals_only=True)
        return float(np.sqrt(max(w2.max(), 0.0)))


def craig_bampton(model: RotorModel, interface_dofs: np.ndarray | list[int],
                  n_modes: int) -> ReducedModel:
    """Craig–Bampton reduction of ``model`` keeping ``interface_dofs`` physical
    and the ``n_modes`` lowest fixed-interface normal modes."""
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
    if n_modes > 0:
        w2, phi = sla.eigh(Kii, Mii, subset_by_index=[0, n_modes - 1])
    else:
        w2, phi = np.zeros(0), np.zeros((i.size, 0))
    constraint = -sla.cho_solve(sla.cho_factor(Kii), Kib) if b.size else np.zeros((i.size, 0))

    Psi = np.zeros((n, n_modes + b.size))
    Psi[np.ix_(i, np.arange(n_modes))] = phi
    Psi[np.ix_(i, n_modes + np.arange(b.size))] = constraint
    Psi[b, n_modes + np.arange(b.size)] = 1.0
    return _project(model, Psi, b, n_modes + np.arange(b.size), n_modes,
                    np.sqrt(np.maximum(w2, 0.0)), "craig_bampton")


def full_order(model: RotorModel, interface_dofs: np.ndarray | list[int] = ()) -> ReducedModel:
    """The full model in the same container (Ψ = I), so one stepping kernel
    serves both the full-order and the reduced runs."""
    b = np.unique(np.asarray(interface_dofs, dtype=int))
    return _project(model, np.eye(model.n_dof), b, b, 0, np.zeros(0), "full")


def _project(model: RotorModel, Psi: np.ndarray, b: np.ndarray, pos: np.ndarray, k: int,
             w: np.ndarray, method: str) -> ReducedModel:
    def proj(A: np.ndarray) -> np.ndarray:
        R = Psi.T @ A @ Psi
        return R

    # symmetric parts symmetrised against rounding; K's skew part (cross-coupled
    # bearings, kxy != kyx) projected as it is
    Ks, Ka = 0.5 * (model.K + model.K.T), 0.5 * (model.K - model.K.T)
    Mr, Kr = proj(model.M), proj(Ks)
    Mr, Kr = 0.5 * (Mr + Mr.T), 0.5 * (Kr + Kr.T) + (proj(Ka) if np.any(Ka) else 0.0)
    Gr = np.stack([proj(G) for G in model.G])
    Ur = model.unbalance_vectors() @ Psi
    return ReducedModel(Mr=Mr, Kr=Kr, Cr=proj(model.C), Gr=Gr, Psi=Psi,
                        interface_dofs=b, interface_positions=np.asarray(pos, dtype=int),
                        n_modes=k, speed_ratios=np.asarray(model.speed_ratios, dtype=float),
                        Ur=Ur, fixed_interface_frequencies=w, method=method)
