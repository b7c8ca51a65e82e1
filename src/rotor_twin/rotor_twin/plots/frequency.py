"""Frequency-domain plots: amplitude–speed curves and 3-D spectra over a sweep."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

_STYLE = {"stable": "-", "unstable": "--", "unknown": ":"}


def plot_branches(branches: list, path: str | Path | None = None, *, title: str = "",
                  clearance_m: float | None = None, speed_label: str = "speed Ω",
                  failure_bands: list[list[tuple[float, float]]] | None = None,
                  markers: bool = False):
    """Amplitude–speed curves (the paper's Fig. 2(b)/4(b)): max orbit radius
    (0-peak) at the output node against the reference speed.

    Stable parts solid, unstable dashed, unknown stability dotted (all solid
    with "stability not computed" when no point has it). Folds are marked.
    Only converged points are drawn; lines never cross an unconverged gap.
    ``failure_bands`` (per branch, (from, to) speeds) are shaded; without it
    each failed speed gets a thin vertical line. ``markers`` dots every
    point (fixed-speed run-ups). Returns the figure.
    """
    fig, ax = plt.subplots(figsize=(9, 5))
    any_stab = any(p.stable is not None for b in branches for p in b.points if p.converged)
    shaded = False
    for k, br in enumerate(branches):
        color = f"C{k}"
        pts = [p for p in br.points if p.converged]
        w = np.array([p.speed for p in pts])
        a = np.array([p.amplitude for p in pts]) * 1e6
        st = [_kind(p) if any_stab else "stable" for p in pts]
        label = (f"kc = {br.contact_stiffness:.3g} N/m" if br.contact_stiffness
                 else f"node {br.node_label}")
        cuts = [0] + [i for i, p in enumerate(pts) if p.gap_before and i > 0] + [len(pts)]
        for i0, i1 in zip(cuts[:-1], cuts[1:], strict=True):  # gaps are not bridged
            _segments(ax, w[i0:i1], a[i0:i1], st[i0:i1], color)
        ax.plot([], [], "-", color=color, label=label)
        if markers:
            for kind, mk in (("stable", "o"), ("unstable", "o"), ("unknown", "s")):
                sel = np.array([s == kind for s in st], bool)
                if sel.any():
                    ax.plot(w[sel], a[sel], mk, ms=2.5, color=color,
                            mfc=color if kind == "stable" else "white", mew=0.8)
        bands = (failure_bands[k] if failure_bands is not None else None)
        if bands is not None:
            # each unconverged speed stands for the interval half-way to its neighbours
            half = 0.5 * float(np.median(np.diff(w))) if len(w) > 1 else 0.0
            for lo, hi in bands:
                ax.axvspan(lo - half, hi + half, color="0.6", alpha=0.25, lw=0,
                           label=None if shaded else "no periodic solution (unconverged)")
                shaded = True
        else:
            for f in br.failures:
                ax.axvline(f["speed"], color=color, lw=0.5, ls=":", alpha=0.6)
        for f in br.folds:
            ax.plot(f["speed"], f["amplitude"] * 1e6, "v" if f["kind"] == "jump_down" else "^",
                    color=color, ms=7)
    if clearance_m:
        ax.axhline(clearance_m * 1e6, color="grey", lw=0.8, ls="-.", label="clearance")
    if any_stab:
        for kind in ("stable", "unstable", "unknown"):
            if any(_kind(p) == kind for b in branches for p in b.points if p.converged):
                ax.plot([], [], "k" + _STYLE[kind], label=kind + (" (Floquet)"
                                                                  if kind != "unknown" else ""))
    else:
        ax.plot([], [], " ", label="stability not computed")
    if failure_bands is None and any(b.failures for b in branches):
        ax.plot([], [], "k:", lw=0.5, label="unconverged (gap)")
    ax.set_xlabel(f"{speed_label} (rad/s)")
    ax.set_ylabel("max orbit radius (µm, 0-peak)")
    node = branches[0].node_label if branches else ""
    ax.set_title(title or f"Amplitude–speed curve at node {node} (harmonic balance)")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=130)
    return fig


def _kind(point) -> str:
    return "unknown" if point.stable is None else "stable" if point.stable else "unstable"


def _segments(ax, w, a, kinds, color) -> None:
    """Draw runs of one stability kind as lines (a segment takes the worse of
    its ends: unstable over unknown over stable); a lone point as a dot."""
    if len(w) == 0:
        return
    if len(w) == 1:
        ax.plot(w, a, "o", ms=3, color=color)
        return
    rank = {"stable": 0, "unknown": 1, "unstable": 2}
    seg = [max(kinds[i], kinds[i + 1], key=rank.get) for i in range(len(w) - 1)]
    start = 0
    for i in range(1, len(seg) + 1):
        if i == len(seg) or seg[i] != seg[start]:
            ax.plot(w[start:i + 1], a[start:i + 1], _STYLE[seg[start]], color=color, lw=1.3)
            start = i


def harmonic_semi_axes(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Major semi-axis (m) of each harmonic's ellipse ``x = Re X e^{iνt}``,
    ``y = Re Y e^{iνt}``: forward plus backward whirl radius,
    ``(|X + iY| + |X − iY|) / 2`` (the offset radius for the mean term)."""
    return 0.5 * (np.abs(X + 1j * Y) + np.abs(X - 1j * Y))


def plot_waterfall(branch, node_index: int, path: str | Path | None = None, *,
                   title: str = "", component: str = "major", floor: float = 2e-3,
                   speed_label: str = "speed Ω", rotor_names: list[str] | None = None,
                   include_mean: bool = False, n_named: int = 4):
    """Three-dimensional spectrum over a sweep (the paper's Fig. 4(c)).

    For each converged point, a vertical line per harmonic term ``l·ω`` at
    (speed, frequency ν_l) with height the amplitude at ``node_index``:
    ``component`` "major" (major semi-axis of that harmonic's orbit ellipse,
    direction-free), "x" or "y" (|X_l|, |Y_l|). The 1× lines of each rotor
    (``l`` a unit vector of the rotor index) get their own colour; all other
    combination terms are black, the ``n_named`` strongest of them named at their
    peak ("ω2−ω1", "2ω1−ω2"). Terms are identified by their multi-frequency index
    (:attr:`HarmonicSet.multi_indices`), so a dual rotor solved on the torus or on
    the equivalent one-frequency set is labelled alike. Lines below ``floor`` ×
    the largest are left out; the mean (ν = 0) only with ``include_mean``. Returns
    the figure.
    """
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    if component not in ("major", "x", "y"):
        raise ValueError(f"component must be 'major', 'x' or 'y', got {component!r}")
    pts = [p for p in branch.points if p.converged and p.solution is not None]
    fig = plt.figure(figsize=(11, 7))
    ax = fig.add_subplot(111, projection="3d")
    if not pts:
        ax.set_title("no converged points")
        if path:
            fig.savefig(path, dpi=130)
        return fig
    hs = pts[0].solution.hset
    ones = hs.rotor_lines()
    term = hs.term_names()
    names = rotor_names or [f"rotor {j + 1}" for j in range(len(ones))]
    colors = ["C3", "C0", "C2", "C1"]
    groups: dict[int, list] = {-1: []}
    groups.update({j: [] for j in range(len(ones))})
    amax = 0.0
    rows = []
    for p in pts:
        s = p.solution
        X, Y = s.node_harmonics(node_index)
        A = {"major": harmonic_semi_axes(X, Y), "x": np.abs(X), "y": np.abs(Y)}[component]
        rows.append((s.speed, s.frequencies, A * 1e6))
        amax = max(amax, float(A[0 if include_mean else slice(1, None)].max()) * 1e6)
    peaks: dict[int, tuple[float, float, float]] = {}  # combination term -> (A, w, ν)
    for w, f, A in rows:
        for i in range(0 if include_mean else 1, len(f)):
            if A[i] <= floor * amax:
                continue
            g = ones.index(i) if i in ones else -1
            groups[g].append([(w, f[i], 0.0), (w, f[i], A[i])])
            if g == -1 and i > 0 and A[i] > peaks.get(i, (0.0,))[0]:
                peaks[i] = (float(A[i]), float(w), float(f[i]))
    ws = [r[0] for r in rows]
    drawn = [seg[0][1] for g in groups.values() for seg in g]
    fmax = 1.05 * max(drawn) if drawn else max(float(r[1].max()) for r in rows)
    # Order lines on the floor (ν = l·ω over the sweep), labelled at the high-speed edge
    # (the labels pushed apart along ν so none sits on another): the rotors' 1× and the
    # strongest combination terms.
    first, last = min(rows, key=lambda r: r[0]), max(rows, key=lambda r: r[0])
    lines = [(i, colors[j % 4], f"1× {names[j]}", 0.9) for j, i in enumerate(ones)]
    lines += [(i, "0.35", term[i], 0.7)
              for i, _ in sorted(peaks.items(), key=lambda kv: -kv[1][0])[:n_named]]
    labels = []
    for i, color, text, lw in lines:
        nu0, nu1 = float(first[1][i]), float(last[1][i])
        ax.plot([first[0], last[0]], [nu0, nu1], [0.0, 0.0], ls="--", color=color, lw=lw)
        labels.append((nu1, color, text))
    gap, at = 0.05 * fmax, -np.inf  # spread the labels apart along the frequency axis
    for nu, color, text in sorted(labels):
        at = max(nu, at + gap)
        ax.text(last[0], at, 0.0, text, fontsize=8, color=color, va="center")
    if groups[-1]:
        ax.add_collection3d(Line3DCollection(groups[-1], colors="k", linewidths=1.0,
                                             label=f"combination terms l·ω (> {floor:.1%} of max)"))
    for j in range(len(ones)):
        if groups[j]:
            ax.add_collection3d(Line3DCollection(groups[j], colors=colors[j % 4],
                                                 linewidths=1.2, label=f"1× {names[j]}"))
    ax.set_xlim(min(ws), max(ws))
    ax.set_ylim(0, fmax)
    ax.set_zlim(0, amax * 1.05)
    ax.set_xlabel(f"{speed_label} (rad/s)")
    ax.set_ylabel("frequency (rad/s)")
    ax.set_zlabel("amplitude (µm, 0-peak)")
    ax.set_box_aspect((1.7, 1.0, 0.8))
    ax.view_init(elev=25, azim=-55)
    what = {"major": "major semi-axis per harmonic", "x": "x", "y": "y"}[component]
    ax.set_title(title or f"Spectrum over the sweep, node {branch.node_label} ({what})")
    ax.plot([], [], ls="--", color="0.35", label="order lines ν = l·ω (floor)")
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=130)
        plt.close(fig)
    return fig
