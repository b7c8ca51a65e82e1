"""Steady unbalance response over a speed range (frequency-domain solves).

Rotor j's unbalance turns at its own speed ``Ω_j = r_j Ω`` and excites
``x(t) = Re(X_j e^{iΩ_j t})`` with (docs/conventions.md)

    Z_j(Ω) X_j = Ω_j² U_j,   Z_j = K − Ω_j² M + iΩ_j (C + Ω Σ_k r_k G_k).

Each rotor's synchronous component is kept separately. ``Z_j`` is a
quadratic polynomial in Ω, ``K + Ω C₁ + Ω² M₂`` with ``C₁ = i r_j C`` and
``M₂ = −r_j² M + i r_j Σ r_k G_k``, so the fast path ("modal") linearises it
once into a generalised eigenproblem ``(A − Ω B) z = b`` and evaluates every
speed as a diagonal solve; it is checked against direct solves at a few
speeds and falls back to batched LU ("direct") if they disagree.

Speed-dependent bearings (coefficient tables) make ``Z_j`` no longer a polynomial in Ω,
but they only touch the few DOFs of their nodes: ``Z_j(Ω) = Z_j,ref(Ω) + P B(Ω) Pᵀ``
with ``B = ΔK(Ω) + iΩ_j ΔC(Ω)`` the change of the bearing block from the model's
reference coefficients. The fast path solves the reference pencil for the unbalance and
the r bearing columns at once and adds the exact low-rank correction per speed (Woodbury:
``x = x_ref − Y (I + B Y_P)⁻¹ B x_ref,P``, an r×r solve); "direct" assembles and solves
the full ``Z_j(Ω)`` at every speed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from rotor_twin.model.assembly import RotorModel

_CHUNK = 64
_CHECK_RTOL = 1e-7


@dataclass
class UnbalanceResults:
    """Unbalance response: ``response[j, s, i, d]`` is the complex amplitude (m, 0-peak)
    of rotor j's synchronous component at speed s, node i (0-based), d = 0 (x) / 1 (y)."""

    speeds_rad_s: np.ndarray  # reference speeds [N]
    speed_ratios: np.ndarray  # [n_rotors]
    response: np.ndarray  # complex [n_rotors, N, n_nodes, 2]
    node_labels: list[str]
    rotor_names: list[str]
    probe_names: list[str]
    probe_nodes: np.ndarray  # 0-based
    probe_angles_rad: np.ndarray
    method: str

    @property
    def n_rotors(self) -> int:
        return len(self.speed_ratios)

    def _node(self, node: int | str) -> int:
        try:
            return self.node_labels.index(str(node))
        except ValueError:
            raise KeyError(f"node {node} does not exist") from None

    def component(self, node: int | str, rotor: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Complex (X, Y) amplitudes [N] of rotor ``rotor``'s component at a user node."""
        r = self.response[rotor, :, self._node(node)]
        return r[:, 0], r[:, 1]

    def amplitude(self, node: int | str, direction: str = "x",
                  rotor: int | None = None) -> np.ndarray:
        """0-peak amplitude (m) along x, y or 'major' (orbit major semi-axis).

        ``rotor=None`` combines the rotors: the sum of their component
        amplitudes, the peak reached when the phases line up."""
        rotors = range(self.n_rotors) if rotor is None else [rotor]
        total = np.zeros(self.speeds_rad_s.shape)
        for j in rotors:
            X, Y = self.component(node, j)
            if direction == "x":
                total += np.abs(X)
            elif direction == "y":
                total += np.abs(Y)
            elif direction == "major":
                total += major_semi_axis(X, Y)
            else:
                raise ValueError(f"direction must be x, y or major, got {direction!r}")
        return total

    def phase(self, node: int | str, direction: str = "x", rotor: int = 0) -> np.ndarray:
        """Phase (rad) of rotor ``rotor``'s component: ``x(t) = |X| cos(Ω_j t + phase)``."""
        X, Y = self.component(node, rotor)
        return np.angle(X if direction == "x" else Y)

    def probe(self, name: str, rotor: int = 0) -> np.ndarray:
        """Complex reading [N] of a probe for rotor ``rotor``'s component."""
        k = self.probe_names.index(name)
        r = self.response[rotor, :, self.probe_nodes[k]]
        a = self.probe_angles_rad[k]
        return np.cos(a) * r[:, 0] + np.sin(a) * r[:, 1]

    def peaks(self, node: int | str, direction: str = "major", rotor: int | None = None,
              min_prominence: float = 0.05) -> list[tuple[float, float]]:
        """Local maxima (speed rad/s, amplitude m) of an amplitude curve, refined by a
        parabola through the three grid points; small bumps (relative prominence
        below ``min_prominence`` of the curve's maximum) are skipped."""
        a = self.amplitude(node, direction, rotor)
        s = self.speeds_rad_s
        out = []
        for i in range(1, len(a) - 1):
            if a[i] >= a[i - 1] and a[i] > a[i + 1]:
                left = a[: i + 1].min() if i else a[i]
                right = a[i:].min()
                if a[i] - max(left, right) < min_prominence * a.max():
                    continue
                y0, y1, y2 = a[i - 1], a[i], a[i + 1]
                den = y0 - 2 * y1 + y2
                d = 0.5 * (y0 - y2) / den if den != 0 else 0.0
                h = s[i + 1] - s[i]
                out.append((float(s[i] + d * h), float(y1 - 0.25 * (y0 - y2) * d)))
        return out

    def to_dict(self, nodes: list[str]) -> dict:
        out = {"speeds_rad_s": self.speeds_rad_s, "method": self.method,
               "rotors": self.rotor_names, "speed_ratios": self.speed_ratios, "nodes": {}}
        for n in nodes:
            d = {"combined_major_m": self.amplitude(n, "major"),
                 "peaks": [{"speed_rad_s": s, "major_m": a} for s, a in self.peaks(n)],
                 "rotors": {}}
            for j, rn in enumerate(self.rotor_names):
                X, Y = self.component(n, j)
                d["rotors"][rn] = {
                    "x_m": np.abs(X), "y_m": np.abs(Y), "major_m": major_semi_axis(X, Y),
                    "x_phase_rad": np.angle(X), "y_phase_rad": np.angle(Y),
                    "peaks": [{"speed_rad_s": s, "major_m": a} for s, a in self.peaks(n, rotor=j)],
                }
            out["nodes"][str(n)] = d
        return out

    def plot_bode(self, nodes: list[str], path: str | None = None, title: str | None = None):
        from rotor_twin.plots.linear import plot_bode

        return plot_bode(self, nodes, path=path, title=title)


def major_semi_axis(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Major semi-axis of the ellipse ``(Re(X e^{iωt}), Re(Y e^{iωt}))``:
    forward circle |X + iY|/2 plus backward circle |X − iY|/2."""
    return 0.5 * (np.abs(X + 1j * Y) + np.abs(X - 1j * Y))


def _direct(K, C1, M2, f, speeds, block=None):
    """Batched LU solves of (K + Ω C₁ + Ω² M₂ [+ P B(Ω) Pᵀ]) x = Ω-independent f, chunked.
    ``block``: (dofs, B) with B (N, r, r) the speed-dependent bearing change per speed."""
    out = np.empty((len(speeds), K.shape[0]), dtype=complex)
    for a in range(0, len(speeds), _CHUNK):
        s = speeds[a : a + _CHUNK][:, None, None]
        Z = K[None] + s * C1[None] + s * s * M2[None]
        if block is not None:
            d, B = block
            Z[:, d[:, None], d[None, :]] += B[a : a + _CHUNK]
        out[a : a + _CHUNK] = np.linalg.solve(Z, np.broadcast_to(f, (len(s), len(f)))[..., None])[
            ..., 0]
    return out


def _modal(K, C1, M2, f, speeds, rows):
    """Same solves through the linearised pencil (A − s B) [x; s x] = [f; 0] in the
    scaled speed s = Ω/ω₀ (K scaled to unit size), for a well-balanced eigenproblem.
    ``f`` (n,) or several right-hand sides (n, m): returns (N, len(rows)) or (N, rows, m)."""
    n = K.shape[0]
    k0 = np.abs(K).max()
    w0 = max(float(np.abs(speeds).max()), 1.0)
    K, C1, M2, f, speeds = K / k0, C1 * (w0 / k0), M2 * (w0 * w0 / k0), f / k0, speeds / w0
    Z0 = np.zeros((n, n))
    eye = np.eye(n)
    A = np.block([[K, C1], [Z0, eye]]).astype(complex)
    B = np.block([[Z0, -M2], [eye, Z0]]).astype(complex)
    lam, V = sla.eig(A, B)
    F = f.reshape(n, -1)
    p = sla.solve(B @ V, np.r_[F, np.zeros((n, F.shape[1]))])  # (2n, m)
    Vo = V[rows]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / (lam[None, :] - speeds[:, None])
    inv[~np.isfinite(inv)] = 0.0
    if f.ndim == 1:
        return (inv * p[None, :, 0]) @ Vo.T
    return np.stack([(inv * p[None, :, m]) @ Vo.T for m in range(F.shape[1])], axis=-1)


def _bearing_blocks(model: RotorModel, speeds: np.ndarray, ratio: float) -> np.ndarray:
    """B(Ω) = ΔK(Ω) + iΩ_j ΔC(Ω) (N, r, r): the table bearings' change from the model's
    reference coefficients, for rotor j's synchronous excitation Ω_j = ratio Ω."""
    dK, dC = model.supports.blocks_many(speeds)
    return dK + 1j * (ratio * speeds)[:, None, None] * dC


def _modal_low_rank(K, C1, M2, f, speeds, rows, dofs, B):
    """The modal path for ``Z_ref + P B Pᵀ``: reference solves for f and the bearing
    columns, then the exact Woodbury correction per speed."""
    n, r = K.shape[0], len(dofs)
    E = np.zeros((n, r))
    E[dofs, np.arange(r)] = 1.0
    want = np.r_[rows, dofs]
    X = _modal(K, C1, M2, np.column_stack([f, E]), speeds, want)  # (N, rows+r, 1+r)
    x0, Y = X[:, :, 0], X[:, :, 1:]
    nr = len(rows)
    S = np.eye(r)[None] + B @ Y[:, nr:, :]
    corr = np.linalg.solve(S, (B @ x0[:, nr:, None]))[..., 0]
    return x0[:, :nr] - np.einsum("srk,sk->sr", Y[:, :nr, :], corr)


def unbalance_response(
    model: RotorModel,
    speeds_rad_s: np.ndarray,
    *,
    method: str = "auto",
    unbalance: np.ndarray | None = None,
) -> UnbalanceResults:
    """Synchronous unbalance response of every rotor over reference speeds (rad/s).

    ``method``: "auto" (modal, checked, direct on disagreement), "modal" or
    "direct". ``unbalance`` overrides the model's rows (node 0-based, m·r,
    phase, rotor). Returns x and y of every node. Speed-dependent bearings take their
    coefficients at each speed (raises :class:`SpeedOutOfRangeError` outside a table
    that refuses it); a free-free rotor is refused (:class:`FreeRotorError`).
    """
    if method not in ("auto", "modal", "direct"):
        raise ValueError(f"method must be auto, modal or direct, got {method!r}")
    speeds = np.asarray(speeds_rad_s, dtype=float)
    model.require_held("an unbalance response")
    model.check_speeds(speeds)
    if unbalance is not None:
        model = _with_unbalance(model, unbalance)
    U = model.unbalance_vectors()
    ratios = model.speed_ratios
    Gref = model.gyroscopic(1.0)
    n = model.n_dof
    rows = np.sort(np.r_[0:n:4, 1:n:4])
    resp = np.zeros((model.n_rotors, speeds.size, model.n_nodes, 2), dtype=complex)
    used = "direct" if method == "direct" else "modal"
    for j, r in enumerate(ratios):
        if not np.any(U[j]):
            continue
        C1 = 1j * r * model.C
        M2 = -(r * r) * model.M + 1j * r * Gref
        f = U[j]
        block = None
        if model.supports is not None:
            block = (model.supports.dofs, _bearing_blocks(model, speeds, r))
        if method == "direct":
            x = _direct(model.K, C1, M2, f, speeds, block)[:, rows]
        else:
            x = (_modal(model.K, C1, M2, f, speeds, rows) if block is None
                 else _modal_low_rank(model.K, C1, M2, f, speeds, rows, *block))
            if method == "auto":
                pick = np.unique(np.linspace(0, speeds.size - 1, 3).astype(int))
                bp = None if block is None else (block[0], block[1][pick])
                ref = _direct(model.K, C1, M2, f, speeds[pick], bp)[:, rows]
                err = (np.abs(ref - x[pick]).max(1)
                       / np.maximum(np.abs(ref).max(1), 1e-300)).max()
                if not np.isfinite(err) or err > _CHECK_RTOL:
                    x = _direct(model.K, C1, M2, f, speeds, block)[:, rows]
                    used = "direct"
        x = x * ((r * speeds) ** 2)[:, None]  # force Ω_j² U_j
        resp[j] = x.reshape(speeds.size, model.n_nodes, 2)
    return UnbalanceResults(
        speeds_rad_s=speeds,
        speed_ratios=np.asarray(ratios, dtype=float),
        response=resp,
        node_labels=list(model.node_labels),
        rotor_names=list(model.rotor_names),
        probe_names=[p.name for p in model.probes],
        probe_nodes=np.array([p.node for p in model.probes], dtype=int),
        probe_angles_rad=np.array([p.angle_rad for p in model.probes]),
        method=used,
    )


def _with_unbalance(model: RotorModel, unbalance: np.ndarray) -> RotorModel:
    import copy

    out = copy.copy(model)
    out.unbalance = np.asarray(unbalance, dtype=float).reshape(-1, 4)
    return out
