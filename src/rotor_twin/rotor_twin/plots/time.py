"""Plots of a time response: orbit, time trace and spectrum of one node."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from rotor_twin.solvers.results import TimeResponse


def plot_time_response(r: TimeResponse, node: str | int, path: str | None = None,
                       title: str | None = None, steady_revs: float | None = None):
    """Three panels for ``node``: orbit (steady part), x/y time traces (whole
    run) and the amplitude spectrum (steady part). Saves to ``path`` if given."""
    ss = r.steady_state(steady_revs)
    x, y = r.orbit(node)
    xs, ys = ss.orbit(node)
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    um = 1e6
    ax[0].plot(xs * um, ys * um, lw=0.8, label="steady state")
    ax[0].set_aspect("equal", adjustable="datalim")
    ax[0].set_xlabel("x (µm)")
    ax[0].set_ylabel("y (µm)")
    ax[0].set_title(f"orbit, node {node}")
    ax[0].legend(loc="upper right")
    ax[1].plot(r.t, x * um, lw=0.6, label="x")
    ax[1].plot(r.t, y * um, lw=0.6, label="y")
    if r.contact.size and r.contact.any():
        c = r.contact.any(axis=1)
        ax[1].fill_between(r.t, 0, 1, where=c, transform=ax[1].get_xaxis_transform(),
                           color="tab:red", alpha=0.12, label="fault force on")
    ax[1].set_xlabel("time (s)")
    ax[1].set_ylabel("displacement (µm)")
    ax[1].set_title("time trace")
    ax[1].legend(loc="upper right")
    s = ss.spectrum([f"{node}:x", f"{node}:y"])
    w = s.frequency_rad_s
    wmax = 6 * float(np.max(r.speed) * np.max(r.speed_ratios))
    keep = w <= max(wmax, w[1])
    ax[2].semilogy(w[keep], s.amplitude[0, keep] * um, lw=0.8, label="x")
    ax[2].semilogy(w[keep], s.amplitude[1, keep] * um, lw=0.8, label="y")
    ax[2].set_xlabel("frequency (rad/s)")
    ax[2].set_ylabel("amplitude, 0-peak (µm)")
    ax[2].set_title("spectrum (steady state)")
    ax[2].legend(loc="upper right")
    fig.suptitle(title or f"{r.model_name}: {r.method}, {r.speed[-1]:.4g} rad/s")
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig
