"""``rotor-twin analyze BAG --out DIR``: an HTML report of a recorded run."""

from __future__ import annotations

import argparse

from rotor_twin.errors import UserError
from rotor_twin.io.bag_reader import BagError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "analyze",
        help="report of a recorded run: traces, orbits, spectra, waterfall, Bode, diagnostics",
        description="Read a recorded bag (this project's or another tool's, also cut-off "
        "ones up to their last readable chunk) and write an HTML report with PNG figures.",
    )
    p.add_argument("bag", metavar="BAG", help="bag directory or .mcap file")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for index.html and PNGs")
    p.add_argument("--probe-topic", default=None, help="ProbeBlock topic (default: the first)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rotor_twin.analysis.recording import load_recording
    from rotor_twin.analysis.report import write_report
    from rotor_twin.io.reindex import repair_for_tools

    repair_for_tools(args.bag)  # a bag cut off by a crash: indexed first (rotor-twin reindex)
    try:
        rec = load_recording(args.bag, probe_topic=args.probe_topic, progress=True)
    except BagError as exc:
        raise UserError(str(exc)) from None
    report = write_report(rec, args.out, progress=True)
    for note in report.notes:
        print(f"note: {note}")
    n = rec.probes.t.size if rec.probes is not None else 0
    print(f"read {sum(c for _, c in rec.topics.values())} messages ({n} samples per probe); "
          f"wrote {report.html_path} with {len(report.figures)} figures")
    return 0
