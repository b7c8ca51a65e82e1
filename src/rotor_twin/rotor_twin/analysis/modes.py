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


#: A mode of a free rotor is a rigid-body mode when its strain-energy frequency
#: √(φᴴKφ / φᴴMφ) is below this fraction of the highest frequency of the model.
RIGID_BODY_RATIO = 1e-6


def state_space_modes(
    M: np.ndarray, D: np.ndarray, K: np.ndarray, *, overdamped_zeta: float = OVERDAMPED_ZETA,
    drop_rigid: bool = False,
) -> tuple[np.ndarray, np.ndarray]:
    """Underdamped eigenpairs of ``M q'' + D q' + K q = 0``.

    Returns (λ with Im λ > 0 sorted by |λ|, displacement eigenvectors [n, m]).
    ``drop_rigid`` (free rotors): leave out the modes without strain energy (the
    rigid-body modes at 0 rad/s, numerically a few mrad/s, and a spinning rigid body's
    gyroscopic precession).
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
    if drop_rigid and lam.size:
        num = np.real(np.einsum("ik,ij,jk->k", V.conj(), K, V))
        den = np.real(np.einsum("ik,ij,jk->k", V.conj(), M, V))
        w_max2 = float(np.max(np.abs(np.diag(MinvK)))) or 1.0
        flexible = num / den > RIGID_BODY_RATIO**2 * w_max2
        lam, V, wn = lam[flexible], V[:, flexible], wn[flexible]
    order = np.argsort(wn, kind="stable")
    return lam[order], V[:, order]


def pair_modes(shapes: np.ndarray, ref_lam: np.ndarray, ref_shapes: np.ndarray,
               rtol: float = 1e-6) -> np.ndarray:
    """For each mode in ``shapes`` the index of its partner among ``ref_shapes``
    (e.g. the same rotor without damping), by subspace correlation.

    Reference modes whose frequencies agree to ``rtol`` (the degenerate x/y pairs of an
    isotropic rotor at rest, where any two independent combinations are eigenvectors)
    form one cluster: a mode is compared with the cluster's whole subspace, not with one
    arbitrary basis vector of it, and a cluster of size s takes s partners. Returns −1
    where no partner is left."""
    n_ref = ref_shapes.shape[1]
    w = np.abs(ref_lam)
    clusters: list[list[int]] = []
    for k in np.argsort(w, kind="stable"):
        if clusters and abs(w[k] - w[clusters[-1][0]]) <= rtol * max(w[k], 1e-300):
            clusters[-1].append(int(k))
        else:
            clusters.append([int(k)])
    unit = shapes / np.maximum(np.linalg.norm(shapes, axis=0), 1e-300)[None, :]
    cols, owner = [], []
    for c in clusters:
        Q, _ = np.linalg.qr(ref_shapes[:, c])
        score = np.sum(np.abs(Q.conj().T @ unit) ** 2, axis=0)  # share of each mode in it
        for k in c:
            cols.append(1.0 - score)
            owner.append(k)
    out = np.full(shapes.shape[1], -1, dtype=int)
    if not cols or not n_ref:
        return out
    cost = np.stack(cols, axis=1)
    rows, picked = linear_sum_assignment(cost)
    # inside a cluster the members are interchangeable: hand them out in order
    taken: dict[int, list[int]] = {}
    for r, j in sorted(zip(rows, picked, strict=True)):
        taken.setdefault(next(i for i, c in enumerate(clusters) if owner[j] in c), []).append(r)
    for ci, rs in taken.items():
        for r, k in zip(rs, clusters[ci], strict=False):
            out[r] = k
    return out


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
    free: bool = False,
) -> ModalResults:
    """Modes of ``M q'' + (C + G) q' + K q = 0`` where ``G`` already includes speed.

    With ``damped=False`` C is left out (gyroscopic modes only). With
    ``with_undamped`` each damped mode is paired (:func:`pair_modes`, subspace
    correlation) with the mode of the C = 0 problem to report its undamped frequency.
    ``free``: a free-free rotor (rigid-body modes left out).
    """
    D = (C if damped else 0.0 * C) + G
    lam, shapes = state_space_modes(M, D, K, drop_rigid=free)
    shapes = normalise_shapes(shapes)
    wi = whirl_index(shapes)
    und = None
    if with_undamped:
        if damped and np.any(C):
            lam0, sh0 = state_space_modes(M, G, K, drop_rigid=free)
            und = np.full(lam.shape, np.nan)
            if lam0.size and lam.size:
                idx = pair_modes(shapes, lam0, sh0)
                und[idx >= 0] = np.abs(lam0[idx[idx >= 0]])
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

    Each rotor spins at ``speed_ratios[j] * speed_rad_s``; speed-dependent bearings
    take their coefficients at that speed. ``damped=False`` drops C (undamped
    gyroscopic modes). A free-free rotor (no bearings) gives its flexible modes, the
    rigid-body modes left out.
    """
    m = model.at_speed(speed_rad_s)
    return modes_from_matrices(
        m.M, m.C, m.K, m.gyroscopic(speed_rad_s), speed_rad_s,
        dof_names=m.dof_names, node_z=m.node_z, damped=damped,
        with_undamped=with_undamped, free=not m.held,
    )
