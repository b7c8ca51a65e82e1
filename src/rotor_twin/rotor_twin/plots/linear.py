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
    a table beside it (speed in rad/s and rpm, mode, whirl, order); legend outside.
    Damped: the damping ratios below (a mode whose ratio turns negative is unstable)."""
    import matplotlib.pyplot as plt

    crit = sorted(cr.critical_speeds, key=lambda c: c.speed_rad_s)
    fig = plt.figure(figsize=(12, 8.5 if cr.damped else 6))
    gs = fig.add_gridspec(2 if cr.damped else 1, 2, width_ratios=(2.3, 1.0), wspace=0.08,
                          height_ratios=(2.2, 1.0) if cr.damped else None)
    ax = fig.add_subplot(gs[0, 0])
    axz = fig.add_subplot(gs[1, 0], sharex=ax) if cr.damped else None
    tab = fig.add_subplot(gs[:, 1])
    s = cr.speeds_rad_s
    for k in range(cr.n_modes):
        fw = cr.whirl(k) == "forward"
        ax.plot(s, cr.natural_frequency_rad_s[:, k], "-" if fw else "--",
                color="C0" if fw else "C3", lw=1.4)
        if axz is not None:
            axz.plot(s, cr.damping_ratio[:, k], "-" if fw else "--",
                     color=f"C{k % 10}", lw=1.2)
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
    if axz is not None:
        axz.axhline(0.0, color="k", lw=0.8)
        axz.set_ylabel("damping ratio ζ")
        axz.set_xlabel("reference speed Ω (rad/s)")
        axz.grid(alpha=0.3)
        lo = float(np.nanmin(cr.damping_ratio))
        axz.set_ylim(min(lo * 1.1, -0.02), min(1.0, float(np.nanmax(cr.damping_ratio)) * 1.1))
    ax.set_xlabel("" if axz is not None else "reference speed Ω (rad/s)")
    ax.set_ylabel("natural frequency (rad/s)")
    ax.set_title(title or ("Campbell diagram (damped)" if cr.damped else
                           "Campbell diagram (undamped, gyroscopic)"), fontsize=10)
    ax.grid(alpha=0.3)
    handles = [plt.Line2D([], [], color="C0", lw=1.4, label="forward whirl"),
               plt.Line2D([], [], color="C3", lw=1.4, ls="--", label="backward whirl"),
               plt.Line2D([], [], color="k", lw=1.1, ls=":", label="excitation order × Ω"),
               plt.Line2D([], [], marker="o", mfc="white", mec="k", ls="", ms=9,
                          label="critical speed (numbered as in the table)")]
    (axz or ax).legend(handles=handles, loc="upper center",
                       bbox_to_anchor=(0.5, -0.1 if axz is None else -0.25), ncol=4,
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


def plot_static(st, path: str | None = None, title: str | None = None):
    """Deflection, shear force and bending moment along the shaft under gravity (in the
    plane of gravity; the component across it dashed when there is one)."""
    fig, axes = _figure(3, 1, figsize=(9, 8.5), sharex=True)
    g = np.asarray(st.gravity_m_s2, float)
    # the plane of gravity, measured against gravity ("up"): a beam sagging under its
    # weight has negative deflection and a positive (sagging) moment in its spans
    u = -g / np.linalg.norm(g) if np.any(g) else np.array([0.0, 1.0])
    v = np.array([-u[1], u[0]])
    z = st.z_m
    data = [(st.deflection_m * 1e6, "deflection (µm, up +)"),
            (st.shear_n * 1e-3, "shear force (kN)"),
            (st.moment_n_m * 1e-3, "bending moment (kN·m, sagging +)")]
    for ax, (arr, lab) in zip(axes, data, strict=True):
        along, across = arr @ u, arr @ v
        for s in np.unique(st.shaft):
            sel = st.shaft == s
            ax.plot(z[sel], along[sel], "-", color=f"C{s}", lw=1.5,
                    label="in the plane of gravity" if s == 0 else None)
            if np.abs(across).max() > 1e-3 * max(np.abs(along).max(), 1e-300):
                ax.plot(z[sel], across[sel], "--", color=f"C{s}", lw=1.0,
                        label="across it (+90°)" if s == 0 else None)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    # bearings and their reactions
    for i, (name, node) in enumerate(st.bearing_nodes.items()):
        zb = st.node_z[st.node_labels.index(node)]
        r = st.reactions[name]
        for ax in axes:
            ax.axvline(zb, color="0.6", lw=0.8, ls=":")
        axes[0].annotate(f"{name}: {np.hypot(*r) / 1e3:.2f} kN", (zb, 0.0), fontsize=7,
                         xycoords=("data", "axes fraction"), textcoords="offset points",
                         xytext=(3, 4 + 10 * (i % 3)))
    axes[0].legend(fontsize=8, loc="best")
    axes[-1].set_xlabel("axial position z (m)")
    w = np.hypot(*st.weight_n)
    axes[0].set_title(title or f"Static deflection under gravity: {st.model_name} "
                      f"(weight {w / 1e3:.2f} kN, at {st.speed_rad_s:g} rad/s)")
    return _save(fig, path)


def plot_critical_map(cm, path: str | None = None, title: str | None = None):
    """Undamped critical speed map: forward synchronous critical speeds against support
    stiffness (log-log), the bearings' stiffness over speed laid over it."""
    fig, ax = _figure(figsize=(8.5, 6))
    k = cm.stiffness_n_m
    for m in range(cm.n_modes):
        ax.loglog(k, cm.critical_speeds_rad_s[:, m], "-", color="C0", lw=1.6,
                  label="forward critical speeds" if m == 0 else None)
    top = np.nanmax(cm.critical_speeds_rad_s)
    bottom = np.nanmin(cm.critical_speeds_rad_s)
    for i, (name, c) in enumerate(cm.bearing_curves.items()):
        col = f"C{(i + 1) % 10}"
        if c["speed_dependent"]:
            ax.loglog(c["kxx"], c["speeds_rad_s"], "-", color=col, lw=1.2, label=f"{name} kxx")
            ax.loglog(c["kyy"], c["speeds_rad_s"], "--", color=col, lw=1.2, label=f"{name} kyy")
        else:
            for d, ls in (("kxx", ":"), ("kyy", "-.")):
                ax.axvline(c[d], color=col, ls=ls, lw=1.0,
                           label=f"{name} {d} = {c[d]:.3g} N/m" if d == "kxx" or
                           c["kyy"] != c["kxx"] else None)
    for x in cm.crossings:
        ax.plot(x["stiffness_n_m"], x["speed_rad_s"], "o", mfc="none", color="k", ms=6)
    if cm.crossings:
        ax.plot([], [], "o", mfc="none", color="k", label="crossing (critical speed on it)")
    ax.set_ylim(0.5 * bottom, 2 * top)
    ax.set_xlim(k[0], k[-1])
    ax.set_xlabel("support stiffness k (N/m)")
    ax.set_ylabel("critical speed (rad/s)")
    ax.set_title(title or f"Undamped critical speed map: {cm.model_name}\n"
                 f"(varied together: {', '.join(cm.bearings)})", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="upper left")
    return _save(fig, path)
