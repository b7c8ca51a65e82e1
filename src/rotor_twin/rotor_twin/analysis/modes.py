"""Complex modes of the linear rotor at a speed (first-order state form).

``M q'' + D q' + K q = 0`` with ``D = C + Σ_j Ω_j G_j`` is written as
``z' = A z`` with ``z = [q, q']``; each underdamped eigenvalue
``λ = -ζ ω_n + i ω_d`` gives a mode. Real (overdamped) roots and the
conjugate halves are dropped; modes are sorted by natural frequency.
Whirl direction follows docs/conventions.md: rotation about +z from x
toward y is forward.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.optimize import linear_sum_assignment

from rotor_twin.model.assembly import RotorModel

#: A root counts as oscillatory when its damping ratio is below this.
OVERDAMPED_ZETA = 0.999


@dataclass
class ModalResults:
    """Modes of a rotor at one reference speed (all arrays over modes, sorted by ω_n).

    ``shapes[:, k]`` is the complex displacement eigenvector of mode k (n_dof),
    normalised so its largest translation is 1 (real, at phase 0).
    """

    speed_rad_s: float
    eigenvalues: np.ndarray  # complex λ (Im > 0)
    natural_frequency_rad_s: np.ndarray  # |λ|
    damped_frequency_rad_s: np.ndarray  # Im λ
    damping_ratio: np.ndarray  # -Re λ / |λ|
    whirl: list[str]  # "forward" / "backward"
    whirl_index: np.ndarray  # in [-1, 1]: +1 pure forward circular, -1 pure backward
    shapes: np.ndarray  # [n_dof, n_modes] complex
    dof_names: list[str]
    node_z: np.ndarray | None = None
    undamped_frequency_rad_s: np.ndarray | None = None  # same mode with C = 0 (gyroscopics kept)

    @property
    def n_modes(self) -> int:
        return len(self.eigenvalues)

    @property
    def frequency_hz(self) -> np.ndarray:
        return self.natural_frequency_rad_s / (2.0 * np.pi)

    @property
    def log_decrement(self) -> np.ndarray:
        """Logarithmic decrement 2π ζ / sqrt(1 - ζ²)."""
        z = self.damping_ratio
        return 2.0 * np.pi * z / np.sqrt(np.clip(1.0 - z * z, 1e-300, None))

    def to_dict(self, count: int | None = None) -> dict:
        """JSON-ready summary (the ``rotor-twin modes --json`` format)."""
        n = self.n_modes if count is None else min(count, self.n_modes)
        modes = []
        for k in range(n):
            m = {
                "frequency_rad_s": float(self.natural_frequency_rad_s[k]),
                "frequency_hz": float(self.frequency_hz[k]),
                "damping_ratio": float(self.damping_ratio[k]),
                "whirl": self.whirl[k],
                "log_decrement": float(self.log_decrement[k]),
                "damped_frequency_rad_s": float(self.damped_frequency_rad_s[k]),
            }
            if self.undamped_frequency_rad_s is not None:
                m["undamped_frequency_rad_s"] = float(self.undamped_frequency_rad_s[k])
            modes.append(m)
        return {"speed": float(self.speed_rad_s), "modes": modes}

    def plot_mode_shapes(self, count: int = 4, path: str | None = None):
        """2-D plot of the first ``count`` mode shapes along the shaft axis."""
        from rotor_twin.plots.linear import plot_mode_shapes

        return plot_mode_shapes(self, count=count, path=path)


def whirl_index(shapes: np.ndarray) -> np.ndarray:
    """Whirl measure of complex mode shapes ``[n_dof, n_modes]`` (4 DOF/node).

    Each node's orbit ``x = Re(X e^{iωt})``, ``y = Re(Y e^{iωt})`` splits into
    a forward circle ``|X + iY|/2`` and a backward one ``|X − iY|/2``. The
    index is (Σ forward² − Σ backward²)/(Σ forward² + Σ backward²): > 0 means
    the orbits turn from x toward y (forward, with the rotation).
    """
    X = shapes[0::4]
    Y = shapes[1::4]
    fw = np.abs(X + 1j * Y) ** 2
    bw = np.abs(X - 1j * Y) ** 2
    return (fw.sum(0) - bw.sum(0)) / np.maximum(fw.sum(0) + bw.sum(0), 1e-300)


def normalise_shapes(shapes: np.ndarray) -> np.ndarray:
    """Scale each column so its largest x/y translation is 1 (real)."""
    trans = np.zeros(shapes.shape[0], dtype=bool)
    trans[0::4] = True
    trans[1::4] = True
    idx = np.argmax(np.abs(shapes * trans[:, None]), axis=0)
    ref = shapes[idx, np.arange(shapes.shape[1])]
    return shapes / np.where(ref == 0, 1.0, ref)[None, :]


def state_space_modes(
    M: np.ndarray, D: np.ndarray, K: np.ndarray, *, overdamped_zeta: float = OVERDAMPED_ZETA
) -> tuple[np.ndarray, np.ndarray]:
    """Underdamped eigenpairs of ``M q'' + D q' + K q = 0``.

    Returns (λ with Im λ > 0 sorted by |λ|, displacement eigenvectors [n, m]).
    """
    n = M.shape[0]
    MinvK = sla.solve(M, K, assume_a="pos")
    MinvD = sla.solve(M, D, assume_a="pos")
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-MinvK, -MinvD]])
    lam, V = sla.eig(A, overwrite_a=True, check_finite=False)
    wn = np.abs(lam)
    zeta = -lam.real / np.maximum(wn, 1e-300)
    keep = (lam.imag > 0) & (zeta < overdamped_zeta) & (lam.imag > 1e-9 * (wn + 1.0))
    lam, V, wn = lam[keep], V[:n, keep], wn[keep]
    order = np.argsort(wn, kind="stable")
    return lam[order], V[:, order]


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between complex shape sets ``[n, p]`` and ``[n, q]``."""
    num = np.abs(a.conj().T @ b) ** 2
    den = np.outer(np.sum(np.abs(a) ** 2, 0), np.sum(np.abs(b) ** 2, 0))
    return num / np.maximum(den, 1e-300)


def modes_from_matrices(
    M: np.ndarray,
    C: np.ndarray,
    K: np.ndarray,
    G: np.ndarray,
    speed_rad_s: float,
    *,
    dof_names: list[str] | None = None,
    node_z: np.ndarray | None = None,
    damped: bool = True,
    with_undamped: bool = True,
) -> ModalResults:
    """Modes of ``M q'' + (C + G) q' + K q = 0`` where ``G`` already includes speed.

    With ``damped=False`` C is left out (gyroscopic modes only). With
    ``with_undamped`` each damped mode is paired (by MAC) with the mode of
    the C = 0 problem to report its undamped frequency.
    """
    D = (C if damped else 0.0 * C) + G
    lam, shapes = state_space_modes(M, D, K)
    shapes = normalise_shapes(shapes)
    wi = whirl_index(shapes)
    und = None
    if with_undamped:
        if damped and np.any(C):
            lam0, sh0 = state_space_modes(M, G, K)
            if lam0.size and lam.size:
                sh0 = normalise_shapes(sh0)
                same = np.sign(wi)[:, None] == np.sign(whirl_index(sh0))[None, :]
                cost = (1.0 - mac(shapes, sh0)) + 1.0 * ~same
                rows, cols = linear_sum_assignment(cost)
                und = np.full(lam.shape, np.nan)
                und[rows] = np.abs(lam0[cols])
            else:
                und = np.abs(lam)
        else:
            und = np.abs(lam)
    dirs = ("x", "y", "rx", "ry")
    names = dof_names or [f"{i // 4 + 1}:{dirs[i % 4]}" for i in range(M.shape[0])]
    return ModalResults(
        speed_rad_s=float(speed_rad_s),
        eigenvalues=lam,
        natural_frequency_rad_s=np.abs(lam),
        damped_frequency_rad_s=lam.imag,
        damping_ratio=-lam.real / np.maximum(np.abs(lam), 1e-300),
        whirl=["forward" if w > 0 else "backward" for w in wi],
        whirl_index=wi,
        shapes=shapes,
        dof_names=names,
        node_z=node_z,
        undamped_frequency_rad_s=und,
    )


def complex_modes(
    model: RotorModel, speed_rad_s: float = 0.0, *, damped: bool = True,
    with_undamped: bool = True,
) -> ModalResults:
    """Complex modes of a rotor model at reference speed ``speed_rad_s`` (rad/s).

    Each rotor spins at ``speed_ratios[j] * speed_rad_s``. ``damped=False``
    drops C (undamped gyroscopic modes).
    """
    return modes_from_matrices(
        model.M, model.C, model.K, model.gyroscopic(speed_rad_s), speed_rad_s,
        dof_names=model.dof_names, node_z=model.node_z, damped=damped,
        with_undamped=with_undamped,
    )
