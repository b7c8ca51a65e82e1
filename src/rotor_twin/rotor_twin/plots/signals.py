"""Plots of order tracking over a run-up: Bode by order and the order waterfall."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from rotor_twin.signals.order_tracking import Waterfall


def plot_order_bode(wf: Waterfall, orders: tuple[float, ...] = (1.0, 2.0), channel: int = 0,
                    ax=None):
    """Bode plot (amplitude and phase vs speed) of the tracked orders."""
    if ax is None:
        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    else:
        fig = ax[0].figure
    for o in orders:
        w, a, p = wf.bode(o, channel)
        ax[0].semilogy(w, a * 1e6, label=f"{o:g}×")
        ax[1].plot(w, np.degrees(p), label=f"{o:g}×")
    ax[0].set_ylabel("amplitude 0-pk (µm)")
    ax[1].set_ylabel("phase re keyphasor (deg)")
    ax[1].set_xlabel("speed (rad/s)")
    ax[0].set_title(f"Bode by order tracking — {wf.channel_names[channel]}")
    ax[0].legend()
    ax[1].legend()
    return fig


def plot_order_waterfall(wf: Waterfall, channel: int = 0, max_order: float = 4.0, ax=None):
    """Order spectrum against speed (colour = amplitude, µm)."""
    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 5))
    else:
        fig = ax.figure
    sel = wf.spectrum_orders <= max_order
    mesh = ax.pcolormesh(wf.spectrum_orders[sel], wf.speed_rad_s,
                         wf.spectrum[:, channel, sel] * 1e6, shading="nearest")
    fig.colorbar(mesh, ax=ax, label="amplitude 0-pk (µm)")
    ax.set_xlabel("order (× running speed)")
    ax.set_ylabel("speed (rad/s)")
    ax.set_title(f"Order waterfall — {wf.channel_names[channel]}")
    return fig
