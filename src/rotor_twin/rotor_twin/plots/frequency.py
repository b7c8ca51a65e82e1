"""Frequency-domain plots: amplitude–speed curves and 3-D spectra over a sweep."""

from __future__ import annotations

import itertools
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def plot_branches(branches: list, path: str | Path | None = None, *, title: str = "",
                  clearance_m: float | None = None):
    """Amplitude–speed curves: stable parts solid, unstable dashed, folds marked
    (the paper's Fig. 2(b)/4(b)). Returns the figure."""
    fig, ax = plt.subplots(figsize=(8, 5))
    for k, br in enumerate(branches):
        color = f"C{k}"
        w, a, st = br.speeds, br.amplitudes * 1e6, br.stable_mask
        label = (f"kc = {br.contact_stiffness:.3g} N/m" if br.contact_stiffness
                 else f"node {br.node_label}")
        cuts = [0] + list(np.flatnonzero(br.gap_mask)) + [len(w)]
        for i0, i1 in itertools.pairwise(cuts):  # unconverged gaps are not bridged
            _segments(ax, w[i0:i1], a[i0:i1], st[i0:i1], color, label if i0 == 0 else None)
        for f in br.failures:
            ax.axvline(f["speed"], color=color, lw=0.5, ls=":", alpha=0.6)
        for f in br.folds:
            ax.plot(f["speed"], f["amplitude"] * 1e6, "v" if f["kind"] == "jump_down" else "^",
                    color=color, ms=7)
    if clearance_m:
        ax.axhline(clearance_m * 1e6, color="grey", lw=0.8, ls=":", label="clearance")
    ax.plot([], [], "k-", label="stable")
    ax.plot([], [], "k--", label="unstable")
    if any(b.failures for b in branches):
        ax.plot([], [], "k:", lw=0.5, label="unconverged (gap)")
    ax.set_xlabel("speed Ω (rad/s)")
    ax.set_ylabel("orbit radius (µm, 0-peak)")
    node = branches[0].node_label if branches else ""
    ax.set_title(title or f"Amplitude–speed curve at node {node} (harmonic balance)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
    return fig


def _segments(ax, w, a, stable, color, label):
    """Draw runs of equal stability as separate lines (overlapping by one point)."""
    if len(w) == 0:
        return
    start, first = 0, True
    for i in range(1, len(w) + 1):
        if i == len(w) or stable[i] != stable[start]:
            sl = slice(start, min(i + 1, len(w)))
            ax.plot(w[sl], a[sl], "-" if stable[start] else "--", color=color,
                    label=label if first else None)
            first = False
            start = i


def plot_waterfall(branch, node_index: int, path: str | Path | None = None, *,
                   title: str = "", direction: int = 0, floor: float = 1e-3):
    """Three-dimensional spectrum over a sweep (the paper's Fig. 4(c)): for each
    point, the harmonic amplitudes of node ``node_index`` (x: direction 0)."""
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401

    fig = plt.figure(figsize=(9, 6))
    ax = fig.add_subplot(111, projection="3d")
    pts = [p for p in branch.points if p.converged and p.solution is not None]
    amax = 0.0
    rows = []
    for p in pts:
        s = p.solution
        X = np.abs(s.harmonics([4 * node_index + direction])[:, 0])
        rows.append((s.speed, s.frequencies, X))
        amax = max(amax, X.max())
    for w, f, X in rows:
        keep = X > floor * amax
        for fi, xi in zip(f[keep], X[keep]):
            ax.plot([fi, fi], [w, w], [0, xi * 1e6], color="C0", lw=0.8)
    ax.set_xlabel("frequency (rad/s)")
    ax.set_ylabel("speed Ω (rad/s)")
    ax.set_zlabel("amplitude (µm)")
    lab = "xy"[direction]
    ax.set_title(title or f"Spectrum over the sweep, node {branch.node_label} ({lab})")
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
    return fig
