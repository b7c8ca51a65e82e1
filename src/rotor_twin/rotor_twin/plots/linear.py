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
    if path:
        from pathlib import Path

        Path(path).parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=120, bbox_inches="tight")
        import matplotlib.pyplot as plt

        plt.close(fig)
    return fig


def plot_campbell(cr: CampbellResults, path: str | None = None, title: str | None = None):
    """Tracked frequencies vs speed (forward solid, backward dashed), order lines, criticals;
    damped: the damping ratios below (a mode whose ratio turns negative is unstable)."""
    if cr.damped:
        fig, (ax, axz) = _figure(2, 1, figsize=(8, 8), sharex=True,
                                 gridspec_kw={"height_ratios": [2.2, 1]})
    else:
        fig, ax = _figure(figsize=(8, 5.5))
        axz = None
    s = cr.speeds_rad_s
    labelled = set()
    for k in range(cr.n_modes):
        fw = cr.whirl(k) == "forward"
        lab = "forward" if fw else "backward"
        ax.plot(s, cr.natural_frequency_rad_s[:, k], "-" if fw else "--",
                color="C0" if fw else "C3", lw=1.5, label=None if lab in labelled else lab)
        labelled.add(lab)
        if axz is not None:
            axz.plot(s, cr.damping_ratio[:, k], "-" if fw else "--",
                     color=f"C{k % 10}", lw=1.2)
    top = np.nanmax(cr.natural_frequency_rad_s)
    for i, order in enumerate(cr.orders):
        ax.plot(s, order * s, ":", color="k" if i == 0 else f"C{i + 4}", lw=1,
                label=f"{order:g}× speed")
    for i, c in enumerate(cr.critical_speeds):
        ax.plot(c.speed_rad_s, c.frequency_rad_s, "o", mfc="none", color="k", ms=7)
        ax.annotate(f"{c.speed_rad_s:.1f} ({c.whirl[0].upper()})",
                    (c.speed_rad_s, c.frequency_rad_s), textcoords="offset points",
                    xytext=(6, -13) if i % 2 else (-58, 6), fontsize=8)
    ax.set_ylim(0, 1.05 * top)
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
                           "Campbell diagram (undamped, gyroscopic)"))
    ax.grid(alpha=0.3)
    ax.plot([], [], "o", mfc="none", color="k", label="critical speed")
    ax.legend(loc="upper left", fontsize=8)
    return _save(fig, path)


def plot_bode(ur: UnbalanceResults, nodes: list[str], path: str | None = None,
              title: str | None = None):
    """Amplitude (x, y, major semi-axis) and phase vs speed at each node, per rotor."""
    fig, axes = _figure(2, 1, figsize=(9, 7), sharex=True)
    s = ur.speeds_rad_s
    styles = {"x": "-", "y": "--", "major": "-"}
    for n_i, node in enumerate(nodes):
        for j in range(ur.n_rotors):
            tag = f"node {node}" + (f", {ur.rotor_names[j]} @ {ur.speed_ratios[j]:g}Ω"
                                    if ur.n_rotors > 1 else "")
            color = f"C{(n_i * ur.n_rotors + j) % 10}"
            X, Y = ur.component(node, j)
            if not np.any(X) and not np.any(Y):
                continue
            axes[0].semilogy(s, np.abs(X), styles["x"], color=color, lw=1.0, label=f"{tag} x")
            axes[0].semilogy(s, np.abs(Y), styles["y"], color=color, lw=1.0, alpha=0.7,
                             label=f"{tag} y")
            axes[1].plot(s, np.degrees(np.unwrap(np.angle(X))), color=color, lw=1.0,
                         label=f"{tag} x")
        if ur.n_rotors > 1:
            axes[0].semilogy(s, ur.amplitude(node, "major"), "-", color="k", lw=1.6 - 0.3 * n_i,
                             label=f"node {node} combined major")
        else:
            axes[0].semilogy(s, ur.amplitude(node, "major"), ":", color=f"C{n_i}", lw=2,
                             label=f"node {node} major")
        for sp, a in ur.peaks(node):
            axes[0].plot(sp, a, "v", color="k", ms=5)
    lo, hi = axes[0].get_ylim()
    axes[0].set_ylim(max(lo, hi * 1e-4), hi)
    axes[0].set_ylabel("amplitude, 0-peak (m)")
    axes[0].set_title(title or "Unbalance response (Bode)")
    axes[0].grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7, ncol=2)
    axes[1].set_ylabel("phase of x (deg)")
    axes[1].set_xlabel("reference speed Ω (rad/s)")
    axes[1].grid(alpha=0.3)
    return _save(fig, path)


def plot_mode_shapes(mr: ModalResults, count: int = 4, path: str | None = None):
    """Deflected shape (x and y at phase 0, and the orbit major semi-axis) along z."""
    count = min(count, mr.n_modes)
    fig, axes = _figure(count, 1, figsize=(8, 2.0 * count + 0.8), sharex=True, squeeze=False)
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
    fig.suptitle(f"Mode shapes at {mr.speed_rad_s:g} rad/s", fontsize=10)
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
