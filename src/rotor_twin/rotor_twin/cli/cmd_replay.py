"""``rotor-twin replay BAG``: republish a recorded run with its timing and /clock."""

from __future__ import annotations

import argparse

from rotor_twin.cli.output import VerbOutput, user_path
from rotor_twin.errors import UserError
from rotor_twin.io.bag_reader import BagError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "replay",
        help="republish a recorded bag on its topics (with /clock for use_sim_time)",
        description="Republish the messages of a recorded bag on their topics, with the "
        "original timing scaled by --rate, publishing /clock with the bag's log time so "
        "nodes started with use_sim_time:=true run against it as against the live twin. "
        "A twin bag's log time is the simulated time of publication: --start, --duration "
        "and --rate act on simulated seconds.",
    )
    p.add_argument("bag", metavar="BAG", help="bag directory or .mcap file")
    p.add_argument("--rate", type=float, default=1.0, help="time scale (2 = twice as fast)")
    p.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics")
    p.add_argument("--loop", action="store_true", help="start again at the end")
    p.add_argument("--start", type=float, default=0.0, metavar="T",
                   help="skip the first T seconds of the bag (of log time: simulated "
                   "seconds for a twin bag, which starts at 0)")
    p.add_argument("--duration", type=float, default=None, metavar="T",
                   help="replay T seconds of the bag (simulated seconds for a twin bag)")
    p.add_argument("--wait-for-subscribers", type=float, default=2.0, metavar="S",
                   help="wait up to S seconds for a subscriber before the first message "
                   "(default 2)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rotor_twin.io.reindex import repair_for_tools
    from rotor_twin.nodes.replay import replay

    out = VerbOutput("replay")
    repair_for_tools(args.bag, say=out.say)  # a bag cut off by a crash: indexed first
    try:
        n = replay(args.bag, rate=args.rate, topics=args.topics, loop=args.loop,
                   start_s=args.start, duration_s=args.duration,
                   wait_for_subscribers_s=args.wait_for_subscribers, args=[])
    except (BagError, ValueError) as exc:
        raise UserError(str(exc)) from None
    topics = f" on {', '.join(args.topics)}" if args.topics else ""
    out.say(f"replayed {n} messages{topics} from {user_path(args.bag)} at {args.rate:g}× "
            "the recorded rate, with /clock")
    return out.done()
