"""Figures of parameter studies: response surface, scatter matrix, rub map.

Each takes the study's table as a mapping of column name to 1-D array (a pyarrow Table's
``to_pydict()`` or ``{c: t.column(c).to_numpy()}``) so plotting needs no Dask or Arrow.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def _label(col: str) -> str:
    name = col[2:] if col.startswith("p_") else col
    return name.replace("_", " ")


def _values(table: Mapping[str, Sequence], col: str) -> np.ndarray:
    if col not in table:
        raise KeyError(f"column {col!r} is not in the study table "
                       f"(columns: {', '.join(table)})")
    return np.asarray(table[col], dtype=float)


def plot_response_surface(table: Mapping[str, Sequence], x: str, y: str, z: str,
                          path: str | Path | None = None, *, title: str = "",
                          logx: bool = False, logy: bool = False):
    """``z`` over the (x, y) parameter plane: filled contours of the converged cases
    (triangulated, so grids and random samples alike), cases as dots, failed ones as x."""
    X, Y, Z = _values(table, x), _values(table, y), _values(table, z)
    ok = np.isfinite(Z) & np.asarray(table.get("converged", np.ones_like(Z)), dtype=bool)
    fig, ax = plt.subplots(figsize=(7.5, 5.5))
    if ok.sum() >= 3:
        u, v = (np.log10(X) if logx else X), (np.log10(Y) if logy else Y)
        cs = ax.tricontourf(u[ok], v[ok], Z[ok], levels=20, cmap="viridis")
        fig.colorbar(cs, ax=ax, label=_label(z))
        ax.plot(u[ok], v[ok], ".", color="k", ms=2, alpha=0.4)
        if (~ok).any():
            ax.plot(u[~ok], v[~ok], "x", color="r", ms=5, label="not converged")
            ax.legend(loc="best")
    ax.set_xlabel(("log10 " if logx else "") + _label(x))
    ax.set_ylabel(("log10 " if logy else "") + _label(y))
    ax.set_title(title or f"{_label(z)} over {_label(x)} x {_label(y)}")
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


def plot_scatter_matrix(table: Mapping[str, Sequence], columns: Sequence[str],
                        color: str | None = None, path: str | Path | None = None, *,
                        title: str = ""):
    """Pairwise scatter of ``columns`` (histograms on the diagonal), coloured by ``color``."""
    cols = list(columns)
    n = len(cols)
    data = [_values(table, c) for c in cols]
    cval = _values(table, color) if color else None
    fig, axes = plt.subplots(n, n, figsize=(2.2 * n + 1, 2.2 * n), squeeze=False)
    sc = None
    for i in range(n):
        for j in range(n):
            ax = axes[i, j]
            if i == j:
                d = data[i][np.isfinite(data[i])]
                ax.hist(d, bins=20, color="C0")
            else:
                sc = ax.scatter(data[j], data[i], c=cval, s=5, cmap="viridis")
            if i == n - 1:
                ax.set_xlabel(_label(cols[j]), fontsize=8)
            else:
                ax.set_xticklabels([])
            if j == 0:
                ax.set_ylabel(_label(cols[i]), fontsize=8)
            ax.tick_params(labelsize=7)
    if cval is not None and sc is not None:
        fig.colorbar(sc, ax=axes, label=_label(color), shrink=0.8)
    fig.suptitle(title or "study scatter matrix")
    if path:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig


def plot_rub_map(table: Mapping[str, Sequence], speed: str, clearance: str,
                 path: str | Path | None = None, *, contact: str = "contact_fraction",
                 title: str = ""):
    """The rub map: contact fraction over speed x clearance, with the contact-onset line
    (the smallest clearance without contact at each speed)."""
    S, Cl, F = _values(table, speed), _values(table, clearance), _values(table, contact)
    ok = np.isfinite(F)
    fig, ax = plt.subplots(figsize=(8, 5.5))
    if ok.sum() >= 3:
        # the top level just above 1: full contact (fraction 1) is filled, not left blank
        levels = np.r_[np.linspace(0.0, 0.9, 10), 1.0 + 1e-9]
        cs = ax.tricontourf(S[ok], Cl[ok] * 1e6, F[ok], levels=levels, cmap="magma_r")
        fig.colorbar(cs, ax=ax, label="contact fraction of the period")
    ax.plot(S[ok & (F > 0)], Cl[ok & (F > 0)] * 1e6, "o", ms=2, color="w", alpha=0.5)
    onset_s, onset_c = [], []
    for s in np.unique(S[ok]):
        here = ok & (S == s)
        free = Cl[here & (F == 0)]
        rub = Cl[here & (F > 0)]
        if free.size and rub.size and free.min() > rub.max():
            onset_s.append(s)
            onset_c.append(0.5 * (free.min() + rub.max()))
    if onset_s:
        ax.plot(onset_s, np.array(onset_c) * 1e6, "c-", lw=2, label="contact onset")
        ax.legend(loc="best")
    if (~ok).any():
        ax.plot(S[~ok], Cl[~ok] * 1e6, "x", color="r", ms=5)
    ax.set_xlabel("speed (rad/s)")
    ax.set_ylabel("clearance (µm)")
    ax.set_title(title or "rub map: contact over speed x clearance")
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig
