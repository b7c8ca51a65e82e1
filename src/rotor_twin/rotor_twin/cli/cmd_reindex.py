"""``rotor-twin reindex BAG``: make a bag cut off by a crash or a full disk whole again."""

from __future__ import annotations

import argparse

from rotor_twin.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reindex",
        help="repair a bag cut off by a crash or a full disk (summary, chunk index, "
        "metadata.yaml)",
        description="Rebuild the MCAP summary and chunk index of every file of a bag that "
        "ends without them (recorder killed, power loss, disk full) and rewrite its "
        "metadata.yaml, so that every reader (mcap, rosbags, rosbag2, Foxglove) opens it. "
        "Complete files are left as they are. Everything up to the last intact record is "
        "kept; the repaired file replaces the original atomically.",
    )
    p.add_argument("bag", metavar="BAG", help="bag directory or .mcap file")
    how = p.add_mutually_exclusive_group()
    how.add_argument("--keep-original", action="store_true",
                     help="keep each repaired file's original as <name>.orig (a hard link)")
    how.add_argument("--in-place", action="store_true",
                     help="repair the files themselves: cut the unreadable tail and append the "
                     "index (needs only the index's size in free space, for a full disk)")
    p.add_argument("--force", action="store_true",
                   help="repair a bag of another tool even if it changed in the last seconds "
                   "(it might still be being written)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rotor_twin.io.reindex import ReindexError, reindex_bag

    try:
        report = reindex_bag(args.bag, in_place=args.in_place, keep_original=args.keep_original,
                             quiet_s=0.0 if args.force else 5.0)
    except ReindexError as exc:
        raise UserError(str(exc)) from None
    from rotor_twin.cli.output import VerbOutput, user_path

    out = VerbOutput("reindex")
    out.say(f"bag {user_path(report.path)}:")
    out.say(report.describe())
    for f in report.repaired:
        out.wrote(f.path, "repaired (summary and chunk index appended)")
        if f.original is not None:
            out.wrote(f.original, "the original as it was")
    if report.metadata_written:
        out.wrote(user_path(report.path) / "metadata.yaml", "bag metadata")
    return out.done()
