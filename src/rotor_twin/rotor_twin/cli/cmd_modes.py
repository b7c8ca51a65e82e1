"""``rotor-twin modes``: complex modes at a speed (frequency, damping, whirl)."""

from __future__ import annotations

import argparse
import math

from rotor_twin.analysis.modes import ModalResults, complex_modes
from rotor_twin.cli.common import (
    add_case_argument,
    add_speed_arguments,
    headless_plots,
    load_case,
    speed_from_args,
    write_json,
)
from rotor_twin.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("modes", help="complex modes at a speed",
                       description="Natural frequencies, damping ratios, log decrements and "
                       "whirl directions at a reference speed (rad/s; each rotor at its ratio; "
                       "default 0, or the file's default speed with speed-dependent bearings).")
    add_case_argument(p)
    add_speed_arguments(p)
    p.add_argument("--count", type=int, default=8, metavar="N", help="modes to list (default 8)")
    p.add_argument("--undamped", action="store_true",
                   help="leave out damping C (gyroscopic modes only)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--plot", metavar="FILE.png", help="write the mode-shape plot")
    p.set_defaults(func=run)


def format_table(res: ModalResults, count: int) -> str:
    rpm = res.speed_rad_s * 30 / math.pi
    head = (f"{'#':>3} {'f (rad/s)':>11} {'f (Hz)':>9} {'f_d (rad/s)':>11} {'f_0 (rad/s)':>11} "
            f"{'zeta':>7} {'log dec':>8}  whirl")
    lines = [f"modes at {res.speed_rad_s:g} rad/s ({rpm:.1f} rpm)", head]
    d = res.to_dict(count)["modes"]
    for k, m in enumerate(d, 1):
        lines.append(f"{k:>3} {m['frequency_rad_s']:11.2f} {m['frequency_hz']:9.2f} "
                     f"{m['damped_frequency_rad_s']:11.2f} "
                     f"{m.get('undamped_frequency_rad_s', float('nan')):11.2f} "
                     f"{m['damping_ratio']:7.4f} {m['log_decrement']:8.4f}  {m['whirl']}")
    lines.append("f = natural frequency |λ|, f_d = damped Im λ, f_0 = same mode without damping")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    if args.count < 1:
        raise UserError(f"--count must be >= 1, got {args.count}")
    model = load_case(args.case)
    # at rest by default; a rotor on speed-dependent bearings at its default speed
    w = speed_from_args(args, model, default=None if model.speed_dependent else 0.0)
    res = complex_modes(model, w, damped=not args.undamped)
    if args.plot:
        headless_plots()
        res.plot_mode_shapes(count=min(args.count, 6), path=args.plot)
    if args.json:
        write_json(res.to_dict(args.count), None)
    else:
        print(format_table(res, args.count))
        if args.plot:
            print(f"wrote {args.plot}")
    return 0
