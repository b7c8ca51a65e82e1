"""``rotor-twin analyze BAG --out DIR``: an HTML report of a recorded run."""

from __future__ import annotations

import argparse

import numpy as np

from rotor_twin.cli.output import VerbOutput, make_output_folder, user_path
from rotor_twin.errors import UserError
from rotor_twin.io.bag_reader import BagError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "analyze",
        help="report of a recorded run: verdict, traces, orbits, spectra, waterfall, Bode",
        description="Read a recorded bag (this project's or another tool's, also cut-off "
        "ones up to their last readable chunk) and write one HTML page with PNG figures: "
        "the verdict (faults flagged, when, how sure, the evidence), a timeline, per "
        "measurement plane the time trace, orbit and spectrum (waterfall and Bode by "
        "order tracking over run-ups and coast-downs), predicted against measured.",
    )
    p.add_argument("bag", metavar="BAG", help="bag directory or .mcap file")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder for index.html and the PNGs (created if needed)")
    p.add_argument("--probe-topic", default=None, help="ProbeBlock topic (default: the first)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rotor_twin.analysis.recording import load_recording
    from rotor_twin.analysis.report import write_report
    from rotor_twin.io.reindex import repair_for_tools

    out = VerbOutput("analyze")
    folder = out.folder(args.out, "--out")
    repair_for_tools(args.bag, say=out.say)  # a bag cut off by a crash: indexed first
    try:
        rec = load_recording(args.bag, probe_topic=args.probe_topic, progress=True)
    except BagError as exc:
        raise UserError(str(exc)) from None
    make_output_folder(folder)
    with out.warnings_in_words():
        report = write_report(rec, folder, progress=True)
    for note in report.notes:
        out.warn(note)
    n_msgs = sum(c for _, c in rec.topics.values())
    p = rec.probes
    what = f"{n_msgs} messages on {len(rec.topics)} topics"
    if p is not None and p.t.size:
        what += (f", {p.t[-1] - p.t[0]:.2f} s simulated, speed "
                 f"{np.min(p.speed_rad_s):.0f}–{np.max(p.speed_rad_s):.0f} rad/s, "
                 f"{len(p.pairs())} measurement plane(s)")
    out.say(f"report of {user_path(args.bag)}: {what}")
    out.say(f"verdict: {report.verdict}")
    out.wrote(report.html_path, f"the report page ({len(report.figures)} figures)")
    for f in report.figures:
        out.wrote(f, "figure")
    return out.done()
