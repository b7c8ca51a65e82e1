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
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rotor_twin.analysis.recording import ProbeSeries, Recording, topic_role  # noqa: E402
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
    verdict: str = ""  # the page's opening line as plain text


def _save(fig, out: Path, name: str, figures: list[Path]) -> str:
    path = out / name
    if fig.get_layout_engine() is None:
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
    """Whole run (envelope per revolution when long, speed beside it) and a zoom of the
    last revolutions with the keyphasor marks."""
    from rotor_twin.plots.time import draw_trace, draw_zoom

    fig = plt.figure(figsize=(11, 3.8))
    gs = fig.add_gridspec(1, 3)
    a_tr, a_zm = fig.add_subplot(gs[0, :2]), fig.add_subplot(gs[0, 2])
    theta = np.unwrap(p.shaft_angle_rad)
    chans = [(p.data[ix], f"{p.names[ix]} (x)"), (p.data[iy], f"{p.names[iy]} (y)")]
    draw_trace(a_tr, p.t, chans, theta, p.speed_rad_s)
    draw_zoom(a_zm, p.t, chans, theta, n_revs=5)
    fig.suptitle(f"Time trace at {label}: whole run and last 5 revolutions", fontsize=10)
    return fig


def _fig_orbit(p: ProbeSeries, label: str, ix: int, iy: int):
    from rotor_twin.plots.time import draw_orbit

    sl = _steady_tail(p, revs=8)
    fig, ax = plt.subplots(figsize=(4.8, 4.8))
    theta = np.unwrap(p.shaft_angle_rad)[sl]
    whirl = draw_orbit(ax, p.data[ix, sl], p.data[iy, sl], theta, None,
                       label="last 8 revolutions")
    w = float(np.mean(p.speed_rad_s[sl]))
    ax.set_title(f"Orbit at {label}, {w:.0f} rad/s ({whirl} whirl)", fontsize=10)
    return fig


def _fig_spectrum(p: ProbeSeries, label: str, ix: int, iy: int):
    from rotor_twin.plots.time import draw_spectrum

    sl = _steady_tail(p, revs=32)
    spec = amplitude_spectrum(p.data[[ix, iy], sl], p.sample_rate_hz, window="hann",
                              detrend=True)
    run_hz = float(np.mean(p.speed_rad_s[sl])) / TWO_PI
    fig, ax = plt.subplots(figsize=(8, 3.8))
    f = spec.frequency_hz
    fmax = min(f[-1], max(6 * run_hz, 10.0))
    sel = f <= fmax
    draw_spectrum(ax, f[sel], [(spec.amplitude[0, sel], f"{p.names[ix]} (x)"),
                               (spec.amplitude[1, sel], f"{p.names[iy]} (y)")],
                  running=run_hz, unit="Hz")
    ax.set_title(f"Spectrum at {label}, last 32 revolutions (running speed "
                 f"{run_hz * TWO_PI:.1f} rad/s = {run_hz:.2f} Hz; labels: Hz and order)",
                 fontsize=10)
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
    ax.set_title("Predicted (steady_state node) against measured (order tracking) harmonic "
                 "amplitudes, per probe, order and speed", fontsize=10)
    ax.legend(fontsize=8)
    name = _save(fig, out, "predicted_vs_measured.png", figures)
    def diff(a: float, b: float) -> str:
        if not (np.isfinite(a) and a > 1e-3 * top):
            return "no prediction at this speed"
        return f"{(b - a) / a * 100:+.1f} %"

    def pred(a: float) -> str:
        return f"{a * UM:.3f}" if np.isfinite(a) and a > 1e-3 * top else "—"

    table = "".join(
        f"<tr><td>{w:.1f}</td><td>{html.escape(n)}</td><td>{k:g}×</td><td>{pred(a)}</td>"
        f"<td>{b * UM:.3f}</td><td>{diff(a, b)}</td></tr>"
        for w, n, k, a, b in rows)
    return (f'<img src="{name}" alt="predicted vs measured">'
            "<table><tr><th>speed (rad/s)</th><th>probe</th><th>order</th>"
            "<th>predicted (µm)</th><th>measured (µm)</th><th>difference</th></tr>"
            f"{table}</table>")


def _flag_spans(rec: Recording) -> list[dict]:
    """Each raised fault: kind, plane, onset, report time, time cleared (None: still
    raised at the end), largest confidence and the evidence when it was raised."""
    spans: list[dict] = []
    open_: dict[tuple[str, str], dict] = {}
    for f in sorted(rec.faults, key=lambda f: (f.stamp_s if np.isfinite(f.stamp_s)
                                               else f.onset_s)):
        key = (f.kind, f.plane)
        if f.active:
            if key in open_:
                open_[key]["confidence"] = max(open_[key]["confidence"], f.confidence)
                continue
            d = {"kind": f.kind, "plane": f.plane, "onset_s": f.onset_s,
                 "reported_s": f.stamp_s, "cleared_s": None, "confidence": f.confidence,
                 "evidence": dict(f.evidence)}
            spans.append(d)
            open_[key] = d
        elif key in open_:
            open_.pop(key)["cleared_s"] = f.stamp_s
    return spans


def _verdict(rec: Recording, spans: list[dict]) -> str:
    """The page's opening: which faults were flagged, when, how sure, and why."""
    p = rec.probes
    if p is not None and p.t.size:
        planes = ", ".join(lab for lab, _, _ in p.pairs())
        run = (f"{p.t[-1] - p.t[0]:.1f} s of simulated time, speed "
               f"{np.min(p.speed_rad_s):.0f}–{np.max(p.speed_rad_s):.0f} rad/s, "
               f"{len(p.pairs())} measurement plane(s) ({planes})")
    else:
        run = "no probe data"
    if not spans:
        head = ("<p class='verdict ok'><b>Verdict: no fault flagged.</b> "
                f"{'The comparator reported nothing' if not rec.faults else ''} "
                f"over {run}.</p>")
        return head
    names = ", ".join(
        f"<b>{html.escape(d['kind'])}</b> at {html.escape(d['plane'] or '?')} "
        f"({d['onset_s']:.1f}–" + ("end" if d["cleared_s"] is None else f"{d['cleared_s']:.1f}")
        + f" s, confidence {d['confidence']:.2f})" for d in spans)
    rows = []
    for d in spans:
        end = ("still raised at the end" if d["cleared_s"] is None
               else f"cleared at {d['cleared_s']:.2f} s")
        ev = "; ".join(f"{html.escape(k)} = {html.escape(v)}" for k, v in d["evidence"].items()
                       if k not in ("plane",))
        rows.append(f"<tr><td>{html.escape(d['kind'])}</td><td>{html.escape(d['plane'])}</td>"
                    f"<td>{d['onset_s']:.2f} s (reported {d['reported_s']:.2f} s)</td>"
                    f"<td>{end}</td><td>{d['confidence']:.2f}</td><td class='ev'>{ev}</td></tr>")
    return (f"<p class='verdict bad'><b>Verdict: {len(spans)} fault flag(s)</b>: {names}; "
            f"over {run}.</p>"
            "<table><tr><th>fault</th><th>plane</th><th>from (onset)</th><th>until</th>"
            "<th>confidence</th><th>evidence when raised</th></tr>" + "".join(rows)
            + "</table>")


def _timeline(rec: Recording, spans: list[dict], out: Path, figures: list[Path]) -> str:
    """Speed and speed commands over time above the fault flags (one row per fault and
    plane) and the diagnostics (one row per status name, colour = level)."""
    p = rec.probes
    if not rec.diagnostics and not spans and p is None:
        return "<p>No diagnostics or fault reports recorded.</p>"
    names = sorted({d.name for d in rec.diagnostics})
    flags = sorted({(d["kind"], d["plane"]) for d in spans})
    rows = [f"{k} @ {pl}" for k, pl in flags] + names
    t_end = max([p.t[-1] if p is not None and p.t.size else 0.0]
                + [d.time_s for d in rec.diagnostics] + [f.stamp_s for f in rec.faults
                                                         if np.isfinite(f.stamp_s)])
    fig, (a_sp, ax) = plt.subplots(2, 1, sharex=True, figsize=(10, 2.2 + 0.32 * len(rows)),
                                   gridspec_kw={"height_ratios": (1.0, max(1.0, 0.2 * len(rows)))})
    if p is not None and p.t.size:
        step = max(1, p.t.size // 5000)
        a_sp.plot(p.t[::step], p.speed_rad_s[::step], color="k", lw=1.0, label="speed")
    if rec.speed_commands:
        tc, wc = zip(*rec.speed_commands, strict=True)
        a_sp.plot(tc, wc, "v", color="C1", ms=6, label="speed command")
    a_sp.set_ylabel("speed (rad/s)")
    a_sp.grid(alpha=0.3)
    for i, (kind, plane) in enumerate(flags):
        for d in spans:
            if (d["kind"], d["plane"]) == (kind, plane):
                t1 = d["cleared_s"] if d["cleared_s"] is not None else t_end
                ax.barh(i, t1 - d["onset_s"], left=d["onset_s"], height=0.6, color="tab:red",
                        alpha=0.3 + 0.6 * d["confidence"])
    colors = {0: "tab:green", 1: "tab:orange", 2: "tab:red", 3: "tab:gray"}
    for i, n in enumerate(names, start=len(flags)):
        ev = [d for d in rec.diagnostics if d.name == n]
        ax.scatter([d.time_s for d in ev], [i] * len(ev), c=[colors.get(d.level, "k") for d in ev],
                   s=10, marker="s")
    ax.set_yticks(range(len(rows)), rows, fontsize=7)
    if rows:
        ax.set_ylim(len(rows) - 0.5, -0.5)
    else:
        ax.text(0.5, 0.5, "no fault flags or diagnostics recorded", ha="center",
                va="center", transform=ax.transAxes, fontsize=9)
    ax.set_xlabel("simulated time (s)")
    handles = [plt.Rectangle((0, 0), 1, 1, color="tab:red", alpha=0.7, label="fault flag raised")]
    handles += [plt.Line2D([], [], marker="s", ls="", color=c, label=lv)
                for lv, c in (("OK", "tab:green"), ("WARN", "tab:orange"), ("ERROR", "tab:red"))]
    h0, _ = a_sp.get_legend_handles_labels()
    a_sp.legend(handles=h0 + handles, fontsize=7, loc="lower left", bbox_to_anchor=(0.0, 1.0),
                ncol=6, frameon=False, borderaxespad=0.2)
    fig.suptitle("Timeline: speed, fault flags (shade = confidence) and diagnostics",
                 fontsize=10)
    name = _save(fig, out, "timeline.png", figures)
    return f'<img src="{name}" alt="timeline">'


def _topics_table(rec: Recording) -> str:
    rows = []
    for k, (t, c) in sorted(rec.topics.items()):
        role = topic_role(k, t) or "not one of the twin's topics (counted, not analysed)"
        rows.append(f"<tr><td>{html.escape(k)}</td><td>{html.escape(t)}</td><td>{c}</td>"
                    f"<td>{html.escape(role)}</td></tr>")
    return ("<table><tr><th>topic</th><th>type</th><th>messages</th><th>what it is</th></tr>"
            + "".join(rows) + "</table>")


def write_report(rec: Recording, out_dir: str | Path, *, progress: bool = False) -> Report:
    """Write ``index.html`` and its figures for a recording into ``out_dir`` (created
    if missing: the caller named it). The page opens with the verdict; Python warnings
    raised while drawing become notes on the page, not console noise."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures: list[Path] = []
    report = Report(out / "index.html", figures)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        body = _body(rec, out, report, progress)
    for w in caught:
        text = f"while drawing: {w.message}"
        if text not in report.notes:
            report.notes.append(text)
    notes = ("<h2>Notes</h2><ul class='notes'>" + "".join(
        f"<li>{html.escape(n)}</li>" for n in report.notes) + "</ul>") if report.notes else ""
    head = (f"<h1>rotor_twin run report</h1><p>Bag: <code>{html.escape(str(rec.path))}</code>"
            "</p>")
    style = ("<style>body{font-family:sans-serif;max-width:1150px;margin:auto;padding:0 8px}"
             "img{max-width:100%;margin:4px 0}table{border-collapse:collapse;font-size:13px;"
             "margin:6px 0}td,th{border:1px solid #bbb;padding:2px 6px;vertical-align:top}"
             ".notes{color:#a40}.verdict{font-size:17px;padding:8px;border-radius:4px}"
             ".ok{background:#e6f4e6}.bad{background:#fbe7e4}.ev{font-size:11px}</style>")
    report.html_path.write_text(
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>rotor_twin report</title>"
        f"{style}</head><body>{head}{body[0]}{notes}{body[1]}</body></html>\n")
    return report


def _body(rec: Recording, out: Path, report: Report, progress: bool) -> tuple[str, str]:
    """(verdict, the rest of the page); notes collected into ``report.notes``."""
    figures = report.figures
    if rec.truncated:
        report.notes.append(f"bag was cut off: {rec.truncation_message}")
    if rec.unknown_topics:
        report.notes.append("topics not analysed (not the twin's; counted in the topics "
                            "table): " + ", ".join(rec.unknown_topics))
    p = rec.probes
    if p is not None and p.missing_blocks:
        report.notes.append(f"{len(p.missing_blocks)} gap(s) in the probe-block sequence: "
                            + ", ".join(f"{a}→{b}" for a, b in p.missing_blocks[:10]))
    spans = _flag_spans(rec)
    verdict = _verdict(rec, spans)
    report.verdict = (
        "no fault flagged" if not spans else
        f"{len(spans)} fault flag(s): " + "; ".join(
            f"{d['kind']} at {d['plane'] or '?'} from {d['onset_s']:.2f} s "
            + ("(still raised at the end)" if d["cleared_s"] is None
               else f"to {d['cleared_s']:.2f} s") + f", confidence {d['confidence']:.2f}"
            for d in spans))
    parts = ["<h2>Timeline</h2>", _timeline(rec, spans, out, figures)]
    if p is None:
        parts.append("<p>No probe blocks in this recording.</p>")
    else:
        pairs = p.pairs()
        it = pairs
        if progress:
            from tqdm import tqdm

            it = tqdm(pairs, desc="report", unit="plane", leave=False)
        run_up = is_run_up(p.speed_rad_s)
        for label, nx, ny in it:
            ix, iy = p.names.index(nx), p.names.index(ny)
            flagged = [d["kind"] for d in spans if d["plane"].replace(" ", "") in
                       (label, label.lstrip("n"), f"node{label.lstrip('n')}")]
            parts.append(f"<h2>Plane {html.escape(label)}"
                         + (f" — flagged: {html.escape(', '.join(flagged))}" if flagged else "")
                         + "</h2>")
            tag = label.replace("/", "_")
            n1 = _save(_fig_trace(p, label, ix, iy), out, f"trace_{tag}.png", figures)
            n2 = _save(_fig_orbit(p, label, ix, iy), out, f"orbit_{tag}.png", figures)
            fig, lines = _fig_spectrum(p, label, ix, iy)
            n3 = _save(fig, out, f"spectrum_{tag}.png", figures)
            parts.append(f'<img src="{n1}" alt="time trace at {label}">'
                         f'<img src="{n2}" alt="orbit at {label}" style="max-width:42%">'
                         f'<img src="{n3}" alt="spectrum at {label}" style="max-width:57%">')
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
                    n4 = _save(wf.plot_waterfall(
                        channel=0, title=f"Order waterfall at {label} ({nx})"),
                        out, f"waterfall_{tag}.png", figures)
                    n5 = _save(wf.plot_bode(
                        orders=(1.0, 2.0), channel=0,
                        title=f"Bode by order tracking at {label} ({nx}), per sweep direction"),
                        out, f"bode_{tag}.png", figures)
                    peaks = bode_peak_speeds(wf, channel=0)
                    report.bode_peaks[label] = peaks
                    parts.append(f'<img src="{n4}" alt="waterfall at {label}" '
                                 f'style="max-width:49%"><img src="{n5}" alt="Bode at {label}" '
                                 'style="max-width:49%">'
                                 + ("<p>1× peaks (x) at " + ", ".join(f"{s:.1f}" for s in peaks)
                                    + " rad/s</p>" if peaks else ""))
        if not pairs:
            report.notes.append("no x/y probe pairs (names <label>_x/<label>_y) to analyse")

    parts.append("<h2>Predicted against measured</h2>")
    parts.append(_measured_vs_predicted(rec, out, figures))
    parts.append("<h2>Topics</h2>")
    parts.append(_topics_table(rec))
    return verdict, "".join(parts)
