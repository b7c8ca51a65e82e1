"""``rotor-twin campbell``: Campbell diagram and critical speeds over a speed range."""

from __future__ import annotations

import argparse
import math

from rotor_twin.analysis.campbell import campbell
from rotor_twin.cli.common import (
    add_case_argument,
    check_speed,
    headless_plots,
    load_case,
    parse_range,
)
from rotor_twin.cli.output import VerbOutput, add_json_argument, add_plot_argument
from rotor_twin.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("campbell", help="Campbell diagram and critical speeds",
                       description="Modes tracked over reference speeds A..B (each rotor at its "
                       "ratio); critical speeds where they meet the order lines.")
    add_case_argument(p)
    p.add_argument("--speeds", required=True, metavar="A:B:N",
                   help="reference speeds, N points from A to B (rad/s, or rpm with --rpm)")
    p.add_argument("--rpm", action="store_true", help="--speeds are in rev/min")
    p.add_argument("--count", type=int, default=8, metavar="N", help="modes to track (default 8)")
    p.add_argument("--orders", default=None, metavar="R1,R2",
                   help="excitation orders (× reference speed); default: each rotor's ratio")
    p.add_argument("--damped", action="store_true",
                   help="include damping C (default: undamped gyroscopic modes)")
    add_plot_argument(p, "the Campbell diagram (critical speeds tabled beside it)")
    add_json_argument(p)
    p.set_defaults(func=run)


def parse_orders(text: str | None, model) -> tuple[float, ...]:
    if not text:
        return tuple(sorted({float(r) for r in abs(model.speed_ratios)}))
    try:
        out = tuple(float(t) for t in text.split(","))
    except ValueError:
        raise UserError(f"--orders {text!r} must be numbers separated by commas") from None
    if any(o <= 0 for o in out):
        raise UserError(f"--orders {text!r}: orders must be > 0")
    return out


def run(args: argparse.Namespace) -> int:
    out = VerbOutput("campbell", args.json)
    plot = out.file(args.plot, "--plot", kind="figure")
    model = load_case(args.case)
    speeds = parse_range(args.speeds, rpm=args.rpm)
    check_speed(speeds[-1], model)
    if args.count < 1:
        raise UserError(f"--count must be >= 1, got {args.count}")
    try:
        res = campbell(model, speeds, args.count, damped=args.damped,
                       orders=parse_orders(args.orders, model), progress=True)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    out.say(f"Campbell diagram of {model.name}: {len(speeds)} speeds "
            f"{speeds[0]:g}..{speeds[-1]:g} rad/s, {args.count} modes "
            f"({'damped' if args.damped else 'undamped'}), orders "
            + ", ".join(f"{o:g}×" for o in res.orders))
    out.say(f"natural frequencies at {speeds[0]:g} rad/s (rad/s): "
            + ", ".join(f"{w:.2f}" for w in res.natural_frequency_rad_s[0]))
    if res.critical_speeds:
        out.say("critical speeds:")
        for c in res.critical_speeds:
            rpm = c.speed_rad_s * 30 / math.pi
            out.say(f"  {c.speed_rad_s:10.2f} rad/s ({rpm:8.1f} rpm)  mode {c.mode + 1} "
                    f"{c.whirl:8s} order {c.order:g}×")
    else:
        out.say("no critical speed in the range")
    if plot:
        headless_plots()
        res.plot(path=str(plot), title=f"Campbell diagram: {model.name}")
        out.wrote(plot, "Campbell diagram")
    out.json(res.to_dict())
    return out.done()
