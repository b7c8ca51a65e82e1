"""Plots of the linear analyses: Campbell diagram, Bode plot, mode shapes (matplotlib)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from rotor_twin.analysis.campbell import CampbellResults
    from rotor_twin.analysis.modes import ModalResults
    from rotor_twin.analysis.unbalance import UnbalanceResults


def _figure(nrows: int = 1, ncols: int = 1, **kw):
    import matplotlib.pyplot as plt

    return plt.subplots(nrows, ncols, **kw)


def _save(fig, path: str | None):
    """Save to ``path`` (its folder must exist: nothing is created the user did not ask
    for) and close the figure; without a path return it open."""
    if path:
        import matplotlib.pyplot as plt

        fig.savefig(path, dpi=120, bbox_inches="tight")
        plt.close(fig)
    return fig


def plot_campbell(cr: CampbellResults, path: str | None = None, title: str | None = None):
    """Tracked frequencies vs speed (forward solid blue, backward dashed red), excitation
    order lines labelled at their end, critical speeds numbered on the plot and listed in
    a table beside it (speed in rad/s and rpm, mode, whirl, order); legend outside."""
    import matplotlib.pyplot as plt

    crit = sorted(cr.critical_speeds, key=lambda c: c.speed_rad_s)
    fig = plt.figure(figsize=(12, 6))
    gs = fig.add_gridspec(1, 2, width_ratios=(2.3, 1.0), wspace=0.08)
    ax = fig.add_subplot(gs[0, 0])
    tab = fig.add_subplot(gs[0, 1])
    s = cr.speeds_rad_s
    for k in range(cr.n_modes):
        fw = cr.whirl(k) == "forward"
        ax.plot(s, cr.natural_frequency_rad_s[:, k], "-" if fw else "--",
                color="C0" if fw else "C3", lw=1.4)
    top = float(np.nanmax(cr.natural_frequency_rad_s)) * 1.05
    for i, order in enumerate(cr.orders):
        color = "k" if i == 0 else f"C{(i + 4) % 10}"
        ax.plot(s, order * s, ":", color=color, lw=1.1)
        # label the line where it leaves the plot (top edge or right edge)
        x_end = min(s[-1], top / order) if order > 0 else s[-1]
        ax.annotate(f"{order:g}×", (x_end, order * x_end), textcoords="offset points",
                    xytext=(-14, -12) if x_end < s[-1] else (-18, 3), fontsize=8, color=color)
    # critical speeds closer than 2 % of the axes apart share one marker ("1,2"): the
    # split forward/backward pairs of a nearly isotropic rotor would overprint otherwise
    groups: list[list[int]] = []
    for i, c in enumerate(crit):
        if groups and all(abs(c.speed_rad_s - crit[j].speed_rad_s) < 0.02 * (s[-1] - s[0])
                          and abs(c.frequency_rad_s - crit[j].frequency_rad_s) < 0.02 * top
                          for j in groups[-1]):
            groups[-1].append(i)
        else:
            groups.append([i])
    for g in groups:
        x = float(np.mean([crit[j].speed_rad_s for j in g]))
        y = float(np.mean([crit[j].frequency_rad_s for j in g]))
        ax.plot(x, y, "o", mfc="white", mec="k", ms=8, zorder=5)
        ax.annotate(",".join(str(j + 1) for j in g), (x, y), textcoords="offset points",
                    xytext=(-7, 7), ha="right", fontsize=8, zorder=6,
                    bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "0.6", "lw": 0.5})
    ax.set_ylim(0, top)
    ax.set_xlim(s[0], s[-1])
    ax.set_xlabel("reference speed Ω (rad/s)")
    ax.set_ylabel("natural frequency (rad/s)")
    ax.set_title(title or ("Campbell diagram (damped)" if cr.damped else
                           "Campbell diagram (undamped, gyroscopic)"), fontsize=10)
    ax.grid(alpha=0.3)
    handles = [plt.Line2D([], [], color="C0", lw=1.4, label="forward whirl"),
               plt.Line2D([], [], color="C3", lw=1.4, ls="--", label="backward whirl"),
               plt.Line2D([], [], color="k", lw=1.1, ls=":", label="excitation order × Ω"),
               plt.Line2D([], [], marker="o", mfc="white", mec="k", ls="", ms=9,
                          label="critical speed (numbered as in the table)")]
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=4,
              fontsize=8, frameon=False)
    tab.axis("off")
    if crit:
        rows = [[str(i), f"{c.speed_rad_s:.1f}", f"{c.speed_rad_s * 30 / np.pi:.0f}",
                 str(c.mode + 1), c.whirl, f"{c.order:g}×"]
                for i, c in enumerate(crit[:30], start=1)]
        t = tab.table(cellText=rows, colLabels=["#", "rad/s", "rpm", "mode", "whirl", "order"],
                      loc="upper center", cellLoc="center")
        t.auto_set_font_size(False)
        t.set_fontsize(8)
        t.auto_set_column_width(list(range(6)))
        t.scale(1.2, 1.35)
        more = f" (first 30 of {len(crit)})" if len(crit) > 30 else ""
        tab.set_title(f"critical speeds{more}", fontsize=10)
    else:
        tab.text(0.5, 0.9, "no critical speed\nin the range", ha="center", va="top",
                 fontsize=10, transform=tab.transAxes)
    return _save(fig, path)


def plot_bode(ur: UnbalanceResults, nodes: list[str], path: str | None = None,
              title: str | None = None):
    """Per node (one column each): amplitude of x, y and the orbit's major semi-axis
    (log scale, µm) and phase of x and y (unwrapped, deg) against speed, per rotor.

    x, y and major have their own colour and line style, and major is drawn wider and
    beneath, so none hides another; peaks of the major semi-axis are marked and labelled."""
    import matplotlib.pyplot as plt

    ncol = max(1, len(nodes))
    fig, axes = plt.subplots(2, ncol, figsize=(min(6.5 * ncol, 19), 7), sharex=True,
                             squeeze=False, gridspec_kw={"height_ratios": (1.6, 1.0)})
    s = ur.speeds_rad_s
    um = 1e6
    for c, node in enumerate(nodes):
        a_ax, p_ax = axes[0, c], axes[1, c]
        major = ur.amplitude(node, "major")
        a_ax.semilogy(s, major * um, "-", color="0.55", lw=3.2, alpha=0.6,
                      label="major semi-axis" + (" (all rotors)" if ur.n_rotors > 1 else ""),
                      zorder=1)
        for j in range(ur.n_rotors):
            X, Y = ur.component(node, j)
            if not np.any(X) and not np.any(Y):
                continue
            tag = (f" ({ur.rotor_names[j]}, {ur.speed_ratios[j]:g}Ω)" if ur.n_rotors > 1
                   else "")
            cx, cy = (f"C{2 * j}", f"C{2 * j + 1}")
            ax_, ay_ = np.abs(X), np.abs(Y)
            same = bool(np.allclose(ax_, ay_, rtol=0.01, atol=1e-3 * ay_.max()))
            a_ax.semilogy(s, ax_ * um, "-", color=cx, lw=1.3, label=f"x{tag}", zorder=2)
            a_ax.semilogy(s, ay_ * um, ls=(0, (4, 3)), color=cy, lw=1.1, zorder=3,
                          label=f"y{tag}" + (" (= x: circular orbit)" if same else ""))
            # phase only where there is a response to have one (not at standstill)
            for Z, c, ls, n in ((X, cx, "-", "x"), (Y, cy, (0, (4, 3)), "y")):
                ok = np.abs(Z) > 1e-4 * np.abs(Z).max()
                ph = np.full(s.shape, np.nan)
                ph[ok] = np.degrees(np.unwrap(np.angle(Z[ok])))
                p_ax.plot(s, ph, ls=ls, color=c, lw=1.1, label=f"{n}{tag}")
        for sp, a in ur.peaks(node):
            a_ax.plot(sp, a * um, "v", color="k", ms=6, zorder=4)
            a_ax.annotate(f"{sp:.0f} rad/s", (sp, a * um), textcoords="offset points",
                          xytext=(0, 7), ha="center", fontsize=7)
        lo, hi = a_ax.get_ylim()
        a_ax.set_ylim(max(lo, hi * 1e-4), hi * 2)
        a_ax.set_ylabel("amplitude, 0-peak (µm)")
        a_ax.set_title(f"node {node}", fontsize=10)
        a_ax.grid(alpha=0.3, which="both")
        a_ax.legend(fontsize=7, loc="lower right")
        p_ax.set_ylabel("phase (deg, unwrapped)")
        p_ax.set_xlabel("reference speed Ω (rad/s)")
        p_ax.grid(alpha=0.3)
    fig.suptitle(title or "Unbalance response (Bode)", fontsize=11)
    fig.tight_layout()
    return _save(fig, path)


def plot_mode_shapes(mr: ModalResults, count: int = 4, path: str | None = None,
                     title: str | None = None):
    """Deflected shape (x and y at phase 0, and the orbit major semi-axis) along z."""
    count = min(count, mr.n_modes)
    fig, axes = _figure(count, 1, figsize=(8, 2.0 * count + 0.8), sharex=True, squeeze=False,
                        layout="constrained")
    n_nodes = mr.shapes.shape[0] // 4
    z = mr.node_z if mr.node_z is not None else np.arange(n_nodes, dtype=float)
    order = np.argsort(z, kind="stable")
    for k in range(count):
        ax = axes[k, 0]
        X = mr.shapes[0::4, k]
        Y = mr.shapes[1::4, k]
        major = 0.5 * (np.abs(X + 1j * Y) + np.abs(X - 1j * Y))
        ax.plot(z[order], X.real[order], "-o", ms=2.5, lw=1, label="x (phase 0)")
        ax.plot(z[order], Y.real[order], "-s", ms=2.5, lw=1, label="y (phase 0)")
        ax.plot(z[order], major[order], ":", color="k", lw=1.2, label="major semi-axis")
        ax.axhline(0, color="0.7", lw=0.5)
        ax.set_ylabel("normalised")
        ax.set_title(f"mode {k + 1}: {mr.natural_frequency_rad_s[k]:.2f} rad/s "
                     f"({mr.frequency_hz[k]:.2f} Hz), ζ = {mr.damping_ratio[k]:.3f}, "
                     f"{mr.whirl[k]}", fontsize=9)
        ax.grid(alpha=0.3)
        if k == 0:
            ax.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("axial position z (m)")
    head = f"mode shapes at {mr.speed_rad_s:g} rad/s"
    fig.suptitle(f"{title}, {head}" if title else head.capitalize(), fontsize=10)
    return _save(fig, path)
