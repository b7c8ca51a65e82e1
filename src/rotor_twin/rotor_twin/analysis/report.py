"""Report of a recorded twin run: one HTML page with PNG figures.

Per x/y probe pair: time trace with speed, orbit of the last revolutions,
amplitude spectrum of the last window; over a run-up or coast-down: order
waterfall and Bode plot of 1× and 2× (order tracking); predicted against
measured harmonic amplitudes; a timeline of diagnostics and fault reports.
Order tracking and spectra come from :mod:`rotor_twin.signals` — the same
code the comparator node uses.
"""

from __future__ import annotations

import html
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rotor_twin.analysis.recording import ProbeSeries, Recording  # noqa: E402
from rotor_twin.signals.order_tracking import (  # noqa: E402
    order_amplitudes,
    track_orders,
    waterfall,
)
from rotor_twin.signals.spectrum import amplitude_spectrum, leading_lines  # noqa: E402

TWO_PI = 2.0 * np.pi
UM = 1e6


@dataclass
class Report:
    """What :func:`write_report` produced."""

    html_path: Path
    figures: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    bode_peaks: dict[str, list[float]] = field(default_factory=dict)  # pair -> 1× peak speeds


def _save(fig, out: Path, name: str, figures: list[Path]) -> str:
    path = out / name
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    figures.append(path)
    return name


def is_run_up(speed: np.ndarray) -> bool:
    """True when the speed changes by more than 10 % of its maximum over the run."""
    if speed.size == 0 or np.max(speed) <= 0:
        return False
    return float(np.ptp(speed)) > 0.1 * float(np.max(speed))


def _steady_tail(p: ProbeSeries, revs: int = 16) -> slice:
    """The last ``revs`` revolutions of the record (or its last quarter)."""
    ang = np.unwrap(p.shaft_angle_rad)
    if ang.size and ang[-1] - ang[0] > TWO_PI * revs:
        k = int(np.searchsorted(ang, ang[-1] - TWO_PI * revs))
        return slice(k, None)
    return slice(int(0.75 * p.t.size), None)


def _fig_trace(p: ProbeSeries, label: str, ix: int, iy: int):
    fig, ax = plt.subplots(figsize=(8, 3.6))
    step = max(1, p.t.size // 20000)
    ax.plot(p.t[::step], p.data[ix, ::step] * UM, lw=0.6, label=f"{p.names[ix]} (x)")
    ax.plot(p.t[::step], p.data[iy, ::step] * UM, lw=0.6, label=f"{p.names[iy]} (y)")
    ax.set_xlabel("simulated time (s)")
    ax.set_ylabel("displacement (µm)")
    ax2 = ax.twinx()
    ax2.plot(p.t[::step], p.speed_rad_s[::step], color="k", lw=1.0, ls="--", label="speed")
    ax2.set_ylabel("speed (rad/s)")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = ax2.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", fontsize=8)
    ax.set_title(f"Time trace at {label}")
    return fig


def _fig_orbit(p: ProbeSeries, label: str, ix: int, iy: int):
    sl = _steady_tail(p, revs=8)
    fig, ax = plt.subplots(figsize=(4.6, 4.6))
    x, y = p.data[ix, sl] * UM, p.data[iy, sl] * UM
    ax.plot(x, y, lw=0.8, label="last 8 revolutions")
    ax.plot(x[-1:], y[-1:], "o", color="C3", label="last sample")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (µm)")
    ax.set_ylabel("y (µm)")
    ax.axhline(0, color="0.7", lw=0.5)
    ax.axvline(0, color="0.7", lw=0.5)
    ax.legend(fontsize=8)
    ax.set_title(f"Orbit at {label}")
    return fig


def _fig_spectrum(p: ProbeSeries, label: str, ix: int, iy: int):
    sl = _steady_tail(p, revs=32)
    spec = amplitude_spectrum(p.data[[ix, iy], sl], p.sample_rate_hz, window="hann",
                              detrend=True)
    run_hz = float(np.mean(p.speed_rad_s[sl])) / TWO_PI
    fig, ax = plt.subplots(figsize=(8, 3.6))
    f = spec.frequency_hz
    fmax = min(f[-1], max(6 * run_hz, 10.0))
    sel = f <= fmax
    ax.plot(f[sel], spec.amplitude[0, sel] * UM, lw=0.9, label=f"{p.names[ix]} (x)")
    ax.plot(f[sel], spec.amplitude[1, sel] * UM, lw=0.9, label=f"{p.names[iy]} (y)")
    for k in (0.5, 1, 2, 3):
        if k * run_hz < fmax:
            ax.axvline(k * run_hz, color="0.6", ls=":", lw=0.8)
            ax.text(k * run_hz, ax.get_ylim()[1] * 0.95, f"{k:g}×", ha="center", fontsize=7)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("amplitude 0-pk (µm)")
    ax.legend(fontsize=8)
    ax.set_title(f"Spectrum at {label}, last 32 revolutions "
                 f"(running speed {run_hz * TWO_PI:.1f} rad/s)")
    lines = leading_lines(spec, n_lines=4, channel=0)
    return fig, lines


def bode_peak_speeds(wf, channel: int = 0, order: float = 1.0, rel: float = 0.5) -> list[float]:
    """Speeds (rad/s) of the local maxima of an order's Bode amplitude that stand
    above ``rel`` times its largest value (parabolic refinement between windows)."""
    w, a, _ = wf.bode(order, channel)
    out = []
    for k in range(1, a.size - 1):
        if a[k] >= a[k - 1] and a[k] > a[k + 1] and a[k] >= rel * a.max():
            d = a[k - 1] - 2 * a[k] + a[k + 1]
            delta = 0.5 * (a[k - 1] - a[k + 1]) / d if d != 0 else 0.0
            out.append(float(w[k] + delta * (w[k + 1] - w[k - 1]) / 2))
    return out


def _measured_vs_predicted(rec: Recording, out: Path, figures: list[Path]) -> str:
    p = rec.probes
    if p is None or not rec.predictions:
        return "<p>No steady-state predictions in this recording.</p>"
    rows = []
    pairs = []
    for pred in rec.predictions:
        if not pred.converged or pred.speeds_rad_s.size == 0:
            continue
        w = float(pred.speeds_rad_s[0])
        steady = np.abs(p.speed_rad_s - w) <= 1e-3 * max(w, 1.0)
        later = p.t >= pred.stamp_s
        idx = np.flatnonzero(steady & later)
        if idx.size < 16 * p.sample_rate_hz * TWO_PI / max(w, 1e-9):
            continue
        # use the last 16 revolutions of that steady stretch
        stretch = idx[np.r_[True, np.diff(idx) > 1].cumsum() == 1]
        sl = slice(stretch[0], stretch[-1] + 1)
        try:
            win = track_orders(p.data[:, sl], p.sample_rate_hz,
                               shaft_angle_rad=np.unwrap(p.shaft_angle_rad[sl]), n_revs=16)
        except ValueError:
            continue
        if win.samples.shape[0] == 0:
            continue
        orders = [k for k in (1.0, 2.0, 3.0)
                  if np.any(np.isclose(pred.harmonic_frequencies_rad_s, k * w, rtol=1e-6))]
        if not orders:
            continue
        meas = order_amplitudes(win, orders)[-1]  # [n_ch, n_orders]
        for name, amp in zip(pred.probe_names, pred.amplitudes, strict=True):
            if name not in p.names:
                continue
            c = p.names.index(name)
            for j, k in enumerate(orders):
                h = int(np.argmin(np.abs(pred.harmonic_frequencies_rad_s - k * w)))
                a_pred, a_meas = abs(amp[h]), abs(meas[c, j])
                rows.append((w, name, k, a_pred, a_meas))
                pairs.append((f"{name} {k:g}× @{w:.0f}", a_pred, a_meas))
    if not rows:
        return "<p>No steady stretch of the run matched a prediction's speed.</p>"
    # leave out harmonics that are negligible both predicted and measured
    top = max(max(a, b) for *_, a, b in rows)
    keep = [i for i, (*_, a, b) in enumerate(rows) if max(a, b) >= 0.01 * top]
    rows = [rows[i] for i in keep]
    pairs = [pairs[i] for i in keep]
    fig, ax = plt.subplots(figsize=(max(6, 0.5 * len(pairs)), 4))
    xs = np.arange(len(pairs))
    ax.bar(xs - 0.2, [a * UM for _, a, _ in pairs], 0.4, label="predicted (steady-state node)")
    ax.bar(xs + 0.2, [b * UM for _, _, b in pairs], 0.4, label="measured (order tracking)")
    ax.set_xticks(xs, [n for n, _, _ in pairs], rotation=60, ha="right", fontsize=7)
    ax.set_ylabel("amplitude 0-pk (µm)")
    ax.set_title("Predicted against measured harmonic amplitudes")
    ax.legend(fontsize=8)
    name = _save(fig, out, "predicted_vs_measured.png", figures)
    table = "".join(
        f"<tr><td>{w:.1f}</td><td>{html.escape(n)}</td><td>{k:g}×</td><td>{a * UM:.3f}</td>"
        f"<td>{b * UM:.3f}</td><td>{(b - a) / a * 100 if a else float('nan'):+.1f} %</td></tr>"
        for w, n, k, a, b in rows)
    return (f'<img src="{name}" alt="predicted vs measured">'
            "<table><tr><th>speed (rad/s)</th><th>probe</th><th>order</th>"
            "<th>predicted (µm)</th><th>measured (µm)</th><th>difference</th></tr>"
            f"{table}</table>")


def _timeline(rec: Recording, out: Path, figures: list[Path]) -> str:
    if not rec.diagnostics and not rec.faults:
        return "<p>No diagnostics or fault reports recorded.</p>"
    names = sorted({d.name for d in rec.diagnostics})
    fig, ax = plt.subplots(figsize=(9, 0.45 * max(len(names), 2) + 1.8))
    colors = {0: "tab:green", 1: "tab:orange", 2: "tab:red", 3: "tab:gray"}
    for i, n in enumerate(names):
        ev = [d for d in rec.diagnostics if d.name == n]
        ax.scatter([d.time_s for d in ev], [i] * len(ev), c=[colors.get(d.level, "k") for d in ev],
                   s=12, marker="s")
    for f in rec.faults:
        t = f.onset_s if f.active else f.stamp_s
        ax.axvline(t, color="tab:red" if f.active else "tab:blue", ls="--", lw=0.8)
        ax.text(t, len(names) - 0.4,
                f"{f.kind} {'raised' if f.active else 'cleared'}", rotation=90, fontsize=7,
                va="top")
    ax.set_yticks(range(len(names)), names, fontsize=7)
    ax.set_xlabel("time (s)")
    ax.set_title("Diagnostics (green OK, orange WARN, red ERROR) and fault reports")
    name = _save(fig, out, "timeline.png", figures)
    frows = "".join(
        f"<tr><td>{f.stamp_s:.2f}</td><td>{html.escape(f.kind)}</td><td>{f.confidence:.2f}</td>"
        f"<td>{'raised' if f.active else 'cleared'}</td><td>{f.onset_s:.2f}</td>"
        f"<td>{html.escape(', '.join(f'{k}={v}' for k, v in f.evidence.items()))}</td></tr>"
        for f in rec.faults)
    ftable = ("<table><tr><th>time (s)</th><th>kind</th><th>confidence</th><th>state</th>"
              f"<th>onset (s)</th><th>evidence</th></tr>{frows}</table>" if frows else "")
    return f'<img src="{name}" alt="timeline">{ftable}'


def write_report(rec: Recording, out_dir: str | Path, *, progress: bool = False) -> Report:
    """Write ``index.html`` and its figures for a recording into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures: list[Path] = []
    report = Report(out / "index.html", figures)
    parts = [f"<h1>rotor_twin run report</h1><p>Bag: <code>{html.escape(str(rec.path))}</code>"
             "</p>"]
    if rec.truncated:
        report.notes.append(f"bag was cut off: {rec.truncation_message}")
    if rec.unknown_topics:
        report.notes.append("topics not analysed (types this report does not know): "
                            + ", ".join(rec.unknown_topics))
    p = rec.probes
    if p is not None and p.missing_blocks:
        report.notes.append(f"{len(p.missing_blocks)} gap(s) in the probe-block sequence: "
                            + ", ".join(f"{a}→{b}" for a, b in p.missing_blocks[:10]))
    if report.notes:
        parts.append("<ul class='notes'>" + "".join(f"<li>{html.escape(n)}</li>"
                                                   for n in report.notes) + "</ul>")
    trows = "".join(f"<tr><td>{html.escape(k)}</td><td>{html.escape(t)}</td><td>{c}</td></tr>"
                    for k, (t, c) in sorted(rec.topics.items()))
    parts.append("<h2>Topics</h2><table><tr><th>topic</th><th>type</th><th>messages</th></tr>"
                 f"{trows}</table>")

    if p is None:
        parts.append("<p>No probe blocks in this recording.</p>")
    else:
        pairs = p.pairs()
        steps = [(lab, ix, iy) for lab, ix, iy in pairs]
        it = steps
        if progress:
            from tqdm import tqdm

            it = tqdm(steps, desc="report", unit="probe pair", leave=False)
        run_up = is_run_up(p.speed_rad_s)
        for label, nx, ny in it:
            ix, iy = p.names.index(nx), p.names.index(ny)
            parts.append(f"<h2>Probes at {html.escape(label)}</h2>")
            tag = label.replace("/", "_")
            n1 = _save(_fig_trace(p, label, ix, iy), out, f"trace_{tag}.png", figures)
            n2 = _save(_fig_orbit(p, label, ix, iy), out, f"orbit_{tag}.png", figures)
            fig, lines = _fig_spectrum(p, label, ix, iy)
            n3 = _save(fig, out, f"spectrum_{tag}.png", figures)
            parts.append(f'<img src="{n1}" alt="trace"><img src="{n2}" alt="orbit">'
                         f'<img src="{n3}" alt="spectrum">')
            if lines:
                parts.append("<p>Leading lines (x): " + ", ".join(
                    f"{ln.frequency_hz:.2f} Hz ({ln.frequency_rad_s:.1f} rad/s): "
                    f"{ln.amplitude * UM:.2f} µm" for ln in lines) + "</p>")
            if run_up:
                try:
                    wf = waterfall(p.data[[ix, iy]], p.sample_rate_hz,
                                   shaft_angle_rad=np.unwrap(p.shaft_angle_rad), t0=p.t[0],
                                   n_revs=8, orders=(0.5, 1.0, 2.0, 3.0),
                                   channel_names=[nx, ny])
                except ValueError as exc:
                    report.notes.append(f"{label}: no order tracking ({exc})")
                    continue
                if wf.speed_rad_s.size >= 3:
                    n4 = _save(wf.plot_waterfall(channel=0), out, f"waterfall_{tag}.png", figures)
                    n5 = _save(wf.plot_bode(orders=(1.0, 2.0), channel=0), out,
                               f"bode_{tag}.png", figures)
                    peaks = bode_peak_speeds(wf, channel=0)
                    report.bode_peaks[label] = peaks
                    parts.append(f'<img src="{n4}" alt="waterfall"><img src="{n5}" alt="bode">'
                                 "<p>1× peaks (x) at " + ", ".join(f"{s:.1f}" for s in peaks)
                                 + " rad/s</p>")
        if not pairs:
            report.notes.append("no x/y probe pairs (names <label>_x/<label>_y) to analyse")

    parts.append("<h2>Predicted against measured</h2>")
    parts.append(_measured_vs_predicted(rec, out, figures))
    parts.append("<h2>Diagnostics and fault reports</h2>")
    parts.append(_timeline(rec, out, figures))
    style = ("<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
             "img{max-width:100%;margin:4px}table{border-collapse:collapse;font-size:13px}"
             "td,th{border:1px solid #bbb;padding:2px 6px}.notes{color:#a40}</style>")
    report.html_path.write_text(
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>rotor_twin report</title>"
        f"{style}</head><body>{''.join(parts)}</body></html>\n")
    return report
