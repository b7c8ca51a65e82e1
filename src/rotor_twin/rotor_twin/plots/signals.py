"""Plots of order tracking: Bode by order per sweep direction, and the order waterfall.

A recorded run may go up, dwell and come down: the Bode plot draws each run-up and
coast-down as its own branch (a coast-down is not a run-up backwards: the phase lags
differ), unwraps the phase within a branch only, and masks points whose amplitude is
below the noise (their phase is noise). The waterfall is drawn against time, which
always increases, with the speed beside it, so no speed has to be monotonic.
"""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np

from rotor_twin.signals.order_tracking import Waterfall

UM = 1e6
#: A point of an order counts when it stands this many times above the noise estimate.
NOISE_FACTOR = 3.0
#: ... and no more than this far below the largest tracked line (dB).
FLOOR_DB = 60.0
#: Waterfall colour range (dB below its largest amplitude).
WATERFALL_RANGE_DB = 60.0


@dataclass
class SweepBranch:
    """Windows ``idx`` of a waterfall that form one run-up ("up") or coast-down ("down")."""

    direction: str
    idx: np.ndarray

    def label(self, speed: np.ndarray) -> str:
        w0, w1 = speed[self.idx[0]], speed[self.idx[-1]]
        name = "run-up" if self.direction == "up" else "coast-down"
        return f"{name} {w0:.0f}→{w1:.0f} rad/s"


def sweep_branches(speed: np.ndarray, rel_tol: float = 2e-3, min_windows: int = 3
                   ) -> list[SweepBranch]:
    """Split window speeds into run-ups and coast-downs (dwells at constant speed, where
    the speed changes by less than ``rel_tol`` of its maximum per window, are left out)."""
    if speed.size < 2:
        return []
    tol = rel_tol * max(float(np.max(np.abs(speed))), 1e-9)
    d = np.diff(speed)
    cls = np.where(d > tol, 1, np.where(d < -tol, -1, 0))
    out: list[SweepBranch] = []
    k = 0
    while k < cls.size:
        j = k
        while j + 1 < cls.size and cls[j + 1] == cls[k]:
            j += 1
        if cls[k] != 0 and j - k + 2 >= min_windows:
            out.append(SweepBranch("up" if cls[k] > 0 else "down", np.arange(k, j + 2)))
        k = j + 1
    return out


def noise_level(wf: Waterfall, channel: int = 0) -> np.ndarray:
    """Per window: the median amplitude of the order spectrum away from the integer and
    half orders (m), an estimate of what is not a tracked line."""
    so = wf.spectrum_orders
    frac = np.abs(so * 2 - np.round(so * 2)) / 2
    sel = (frac > 0.1) & (so > 0.25)
    if not sel.any():
        return np.zeros(wf.speed_rad_s.size)
    return np.median(wf.spectrum[:, channel, sel], axis=1)


def masked_phase_deg(a: np.ndarray, phase: np.ndarray, ok: np.ndarray) -> np.ndarray:
    """Phase (deg) unwrapped over the valid points only, NaN where masked."""
    out = np.full(a.shape, np.nan)
    if ok.any():
        out[ok] = np.degrees(np.unwrap(phase[ok]))
        # start the branch near 0..-360 so branches compare at a glance
        out[ok] -= 360.0 * np.floor((out[ok][0] + 180.0) / 360.0)
    return out


def plot_order_bode(wf: Waterfall, orders: tuple[float, ...] = (1.0, 2.0), channel: int = 0,
                    ax=None, title: str | None = None):
    """Bode plot of the tracked orders per sweep direction: amplitude (µm, log, down to
    the noise) and phase relative to the keyphasor (deg, unwrapped per branch, masked
    below NOISE_FACTOR × noise). Run-ups solid, coast-downs dashed."""
    if ax is None:
        fig, ax = plt.subplots(2, 1, sharex=True, figsize=(8, 6.4),
                               gridspec_kw={"height_ratios": (1.5, 1.0)})
    else:
        fig = ax[0].figure
    speed = wf.speed_rad_s
    branches = sweep_branches(speed) or [SweepBranch("up", np.arange(speed.size))]
    noise = noise_level(wf, channel)
    cols = [int(np.argmin(np.abs(wf.orders - o))) for o in orders]
    top = float(np.abs(wf.amplitudes[:, channel, cols]).max()) if speed.size else 0.0
    # below the noise, or more than FLOOR_DB under the largest line: phase is meaningless
    floor = np.maximum(NOISE_FACTOR * noise, top * 10 ** (-FLOOR_DB / 20))
    for oi, (o, j) in enumerate(zip(orders, cols, strict=True)):
        z = wf.amplitudes[:, channel, j]
        a = np.abs(z)
        for b in branches:
            idx = b.idx
            ok = a[idx] > floor[idx]
            ls = "-" if b.direction == "up" else "--"
            lab = f"{o:g}×, {b.label(speed)}" + ("" if ok.any() else " (below the floor)")
            amp = np.where(ok, a[idx], np.nan)
            ax[0].semilogy(speed[idx], amp * UM, ls, color=f"C{oi}", lw=1.2, label=lab)
            ax[1].plot(speed[idx], masked_phase_deg(a[idx], np.angle(z[idx]), ok), ls,
                       color=f"C{oi}", lw=1.2)
    if top > 0:
        ax[0].semilogy(speed, floor * UM, ":", color="0.5", lw=0.8,
                       label=f"floor: {NOISE_FACTOR:g} × noise or −{FLOOR_DB:g} dB "
                             "(below: masked)")
        ax[0].set_ylim(float(floor.min()) * UM / 2, top * UM * 2)
    ax[0].set_ylabel("amplitude, 0-peak (µm)")
    ax[1].set_ylabel("phase re keyphasor (deg)")
    ax[1].set_xlabel("speed (rad/s)")
    ax[0].set_title(title or f"Bode by order tracking, {wf.channel_names[channel]}",
                    fontsize=10)
    ax[0].grid(alpha=0.3, which="both")
    ax[1].grid(alpha=0.3)
    ax[0].legend(fontsize=7, loc="lower right")
    return fig


def plot_order_waterfall(wf: Waterfall, channel: int = 0, max_order: float = 4.0, ax=None,
                         title: str | None = None,
                         order_lines: tuple[float, ...] = (0.5, 1.0, 2.0, 3.0)):
    """Order spectrum against time (colour: dB below the largest amplitude, floor
    WATERFALL_RANGE_DB) with labelled order lines, and the speed against the same time
    beside it: readable for run-ups, dwells and coast-downs alike."""
    if ax is None:
        fig, (ax, axs) = plt.subplots(1, 2, sharey=True, figsize=(9, 5.5), layout="constrained",
                                      gridspec_kw={"width_ratios": (4.0, 1.0)})
    else:
        fig, axs = ax.figure, None
    sel = wf.spectrum_orders <= max_order
    a = wf.spectrum[:, channel, sel]
    top = float(a.max()) if a.size else 0.0
    db = 20 * np.log10(np.maximum(a, top * 10 ** (-WATERFALL_RANGE_DB / 20) + 1e-300)
                       / max(top, 1e-300))
    mesh = ax.pcolormesh(wf.spectrum_orders[sel], wf.t_s, db, shading="nearest",
                         vmin=-WATERFALL_RANGE_DB, vmax=0.0, cmap="viridis")
    fig.colorbar(mesh, ax=[ax] + ([axs] if axs is not None else []),
                 label=f"dB re {top * UM:.3g} µm (0-peak)")
    for o in order_lines:
        if o <= max_order:
            ax.axvline(o, color="w", lw=0.7, ls="--", alpha=0.8)
            ax.text(o, 1.01, f"{o:g}×", transform=ax.get_xaxis_transform(), ha="center",
                    va="bottom", fontsize=8)
    ax.set_xlabel("order (× running speed)")
    ax.set_ylabel("time (s)")
    ax.set_title(title or f"Order waterfall, {wf.channel_names[channel]}", fontsize=10,
                 pad=16)
    if axs is not None:
        axs.plot(wf.speed_rad_s, wf.t_s, color="k", lw=1.2)
        axs.set_xlabel("speed (rad/s)")
        axs.grid(alpha=0.3)
    return fig
