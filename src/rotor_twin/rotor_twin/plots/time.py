"""Plots of a time response: envelope and zoom of the traces, orbit, spectrum.

The drawing pieces (:func:`draw_trace`, :func:`draw_zoom`, :func:`draw_orbit`,
:func:`draw_spectrum`) take plain arrays, so the run report draws recorded probes
with the same code as ``rotor-twin simulate --plot`` draws a simulation.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rotor_twin.solvers.results import TimeResponse  # noqa: E402

UM = 1e6
TWO_PI = 2.0 * np.pi
#: Revolutions above which a trace is drawn as its envelope (one band per revolution).
ENVELOPE_ABOVE_REVS = 40
#: Spectrum floor below its largest line (dB): round-off and window leakage stay out.
SPECTRUM_FLOOR_DB = 70.0


def revolution_envelope(t: np.ndarray, x: np.ndarray, theta: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per shaft revolution: mid time, minimum and maximum of ``x`` (the envelope)."""
    rev = np.floor((theta - theta[0]) / TWO_PI).astype(int)
    starts = np.flatnonzero(np.r_[True, np.diff(rev) != 0])
    lo = np.minimum.reduceat(x, starts)
    hi = np.maximum.reduceat(x, starts)
    tm = np.add.reduceat(t, starts) / np.diff(np.r_[starts, t.size])
    return tm, lo, hi


def draw_trace(ax, t: np.ndarray, channels: list[tuple[np.ndarray, str]], theta: np.ndarray,
               speed: np.ndarray | None = None, fault_on: np.ndarray | None = None) -> None:
    """Whole record of the channels (µm against s): the raw trace when short, the
    per-revolution envelope (min–max band) when longer than ENVELOPE_ABOVE_REVS
    revolutions; the speed on a second axis when it changes, fault force shaded."""
    revs = (theta[-1] - theta[0]) / TWO_PI if theta.size else 0.0
    envelope = revs > ENVELOPE_ABOVE_REVS
    for i, (x, name) in enumerate(channels):
        if envelope:  # the first channel's band filled, the others' edges drawn over it
            tm, lo, hi = revolution_envelope(t, x, theta)
            if i == 0:
                ax.fill_between(tm, lo * UM, hi * UM, color=f"C{i}", alpha=0.45, lw=0,
                                label=f"{name}, min–max per revolution")
            else:
                ax.plot(tm, hi * UM, color=f"C{i}", lw=1.0,
                        label=f"{name}, min–max per revolution")
                ax.plot(tm, lo * UM, color=f"C{i}", lw=1.0)
        else:
            ax.plot(t, x * UM, lw=0.7, color=f"C{i}", label=name)
    if fault_on is not None and fault_on.any():
        ax.fill_between(t, 0, 1, where=fault_on, transform=ax.get_xaxis_transform(),
                        color="tab:red", alpha=0.10, label="fault force on")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("displacement (µm)")
    ax.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    if speed is not None and speed.size and np.ptp(speed) > 1e-3 * max(np.max(speed), 1e-9):
        ax2 = ax.twinx()
        ax2.plot(t, speed, color="k", lw=1.0, ls="--")
        ax2.set_ylabel("speed (rad/s)")
        handles += [plt.Line2D([], [], color="k", ls="--")]
        labels += ["speed"]
    ax.legend(handles, labels, loc="lower left", bbox_to_anchor=(0.0, 1.0), fontsize=7,
              ncol=4, frameon=False, borderaxespad=0.2)


def draw_zoom(ax, t: np.ndarray, channels: list[tuple[np.ndarray, str]], theta: np.ndarray,
              n_revs: int = 5) -> None:
    """The last ``n_revs`` revolutions sample by sample, keyphasor marks (θ = 0 mod 2π)
    as vertical lines."""
    keep = theta >= theta[-1] - TWO_PI * n_revs
    for i, (x, name) in enumerate(channels):
        ax.plot(t[keep], x[keep] * UM, lw=0.9, color=f"C{i}", label=name)
    th = theta[keep]
    k = np.flatnonzero(np.diff(np.floor(th / TWO_PI)) > 0) + 1
    for j, tk in enumerate(t[keep][k]):
        ax.axvline(tk, color="0.5", lw=0.6, ls=":",
                   label="keyphasor (θ = 0)" if j == 0 else None)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("displacement (µm)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), fontsize=7, ncol=2, frameon=False,
              title=f"last {n_revs} revolutions", title_fontsize=8, borderaxespad=0.2)


def whirl_direction(x: np.ndarray, y: np.ndarray) -> str:
    """'forward' when the orbit turns counter-clockwise (with the shaft, +θ from x to y),
    'backward' otherwise: the sign of the enclosed signed area."""
    area = 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))
    return "forward" if area >= 0 else "backward"


def draw_orbit(ax, x: np.ndarray, y: np.ndarray, theta: np.ndarray,
               clearance_m: float | None = None, label: str = "orbit") -> str:
    """Orbit (µm) with the keyphasor dots (where θ passes 0 mod 2π), an arrow and a
    word for the whirl direction, and the clearance circle when one is known.
    Returns the whirl direction."""
    xu, yu = x * UM, y * UM
    ax.plot(xu, yu, lw=0.8, color="C0", label=label)
    k = np.flatnonzero(np.diff(np.floor(theta / TWO_PI)) > 0) + 1
    if k.size:
        ax.plot(xu[k], yu[k], "o", color="C3", ms=4, label="keyphasor (θ = 0)")
    whirl = whirl_direction(x, y)
    if xu.size > 8:
        i = xu.size // 2
        step = max(1, xu.size // 200)
        ax.annotate("", xy=(xu[i + step], yu[i + step]), xytext=(xu[i], yu[i]),
                    arrowprops={"arrowstyle": "-|>", "color": "C0", "lw": 1.2,
                                "mutation_scale": 14})
    if clearance_m:
        c = clearance_m * UM
        phi = np.linspace(0, TWO_PI, 361)
        ax.plot(c * np.cos(phi), c * np.sin(phi), color="0.3", lw=1.0, ls="--",
                label=f"clearance {c:.0f} µm")
    ax.axhline(0, color="0.75", lw=0.5)
    ax.axvline(0, color="0.75", lw=0.5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (µm)")
    ax.set_ylabel("y (µm)")
    ax.text(0.02, 0.02, f"whirl: {whirl}", transform=ax.transAxes, fontsize=8,
            va="bottom")
    ax.legend(loc="upper right", fontsize=7)
    return whirl


def draw_spectrum(ax, freq: np.ndarray, amps: list[tuple[np.ndarray, str]],
                  running: float | None = None, unit: str = "rad/s",
                  floor_db: float = SPECTRUM_FLOOR_DB, n_labels: int = 4) -> None:
    """Amplitude spectra (µm, log) on a floor ``floor_db`` below the largest line; the
    largest lines labelled with frequency and, with ``running`` given, their order."""
    top = max(float(np.max(a)) for a, _ in amps) if amps else 0.0
    if top <= 0:
        ax.text(0.5, 0.5, "no vibration", transform=ax.transAxes, ha="center")
        return
    floor = top * 10 ** (-floor_db / 20)
    for i, (a, name) in enumerate(amps):
        ax.semilogy(freq, np.maximum(a, floor) * UM, lw=0.8, color=f"C{i}", label=name)
    ax.set_ylim(floor * UM, top * UM * 4)
    ax.set_xlim(freq[0], freq[-1])
    # label the largest local maxima of the summed spectrum, well apart
    s = np.sum([a for a, _ in amps], axis=0)
    peaks = np.flatnonzero((s[1:-1] >= s[:-2]) & (s[1:-1] > s[2:])) + 1
    peaks = peaks[np.argsort(-s[peaks])]
    chosen: list[int] = []
    span = freq[-1] - freq[0]
    for p in peaks:
        if s[p] < top * 1e-3 or len(chosen) >= n_labels:
            break
        if all(abs(freq[p] - freq[q]) > 0.04 * span for q in chosen):
            chosen.append(p)
    for p in chosen:
        txt = f"{freq[p]:.1f}"
        if running and running > 0:
            txt += f"\n{freq[p] / running:.2f}×"
        a = max(float(a[p]) for a, _ in amps)
        ax.annotate(txt, (freq[p], a * UM), textcoords="offset points", xytext=(0, 4),
                    ha="center", fontsize=7)
    ax.set_xlabel(f"frequency ({unit})")
    ax.set_ylabel("amplitude, 0-peak (µm)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(loc="upper right", fontsize=7)


def plot_time_response(r: TimeResponse, node: str | int, path: str | None = None,
                       title: str | None = None, steady_revs: float | None = None,
                       clearance_m: float | None = None):
    """One figure for ``node``: the whole x/y trace (envelope when long) with the speed,
    a zoom of the last revolutions, the orbit of the analysed tail (clearance circle,
    keyphasor, whirl) and its spectrum. Saves to ``path`` if given (folder must exist)."""
    ss = r.steady_state(steady_revs)
    steady = ss.at_constant_speed()
    x, y = r.orbit(node)
    xs, ys = ss.orbit(node)
    th = r.theta[:, 0]
    revs = (ss.theta[-1, 0] - ss.theta[0, 0]) / TWO_PI
    tail = (f"last {revs:.0f} revolutions, steady state" if steady else
            f"last {revs:.0f} revolutions, speed still changing")
    fig = plt.figure(figsize=(14, 8))
    gs = fig.add_gridspec(2, 3, height_ratios=(1.0, 1.15))
    a_tr = fig.add_subplot(gs[0, :2])
    a_zm = fig.add_subplot(gs[0, 2])
    a_or = fig.add_subplot(gs[1, 0])
    a_sp = fig.add_subplot(gs[1, 1:])
    fault_on = r.contact.any(axis=1) if r.contact.size else None
    chans = [(x, f"node {node} x"), (y, f"node {node} y")]
    draw_trace(a_tr, r.t, chans, th, r.speed, fault_on)
    a_tr.set_xlabel(f"time (s); whole run, {(th[-1] - th[0]) / TWO_PI:.0f} revolutions")
    draw_zoom(a_zm, r.t, chans, th, n_revs=min(5, max(1, int(revs))))
    draw_orbit(a_or, xs, ys, ss.theta[:, 0], clearance_m, label=tail.split(",")[0])
    a_or.set_title(f"orbit, {tail}", fontsize=9)
    s = ss.spectrum([f"{node}:x", f"{node}:y"])
    w = s.frequency_rad_s
    run = float(np.mean(ss.speed))
    wmax = 6 * float(np.max(r.speed) * np.max(r.speed_ratios))
    keep = w <= max(wmax, w[min(1, w.size - 1)])
    draw_spectrum(a_sp, w[keep], [(s.amplitude[0, keep], "x"), (s.amplitude[1, keep], "y")],
                  running=run)
    a_sp.set_title(f"spectrum, {tail} (mean speed {run:.1f} rad/s; labels: rad/s and "
                   "order of the speed)", fontsize=9)
    fig.suptitle(title or f"{r.model_name}: node {node}, {r.method}, "
                 f"{r.speed[-1]:.4g} rad/s", fontsize=11)
    fig.tight_layout()
    if path:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig
