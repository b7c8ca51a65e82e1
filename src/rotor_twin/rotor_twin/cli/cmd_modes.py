"""``rotor-twin modes``: complex modes at a speed (frequency, damping, whirl)."""

from __future__ import annotations

import argparse
import math

from rotor_twin.analysis.conditioning import checked_modes
from rotor_twin.analysis.modes import ModalResults
from rotor_twin.cli.common import (
    add_case_argument,
    add_speed_arguments,
    headless_plots,
    load_case,
    speed_from_args,
)
from rotor_twin.cli.output import VerbOutput, add_json_argument, add_plot_argument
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
    add_json_argument(p, "the modes")
    add_plot_argument(p, "the mode shapes")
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
    out = VerbOutput("modes", args.json)
    plot = out.file(args.plot, "--plot", kind="figure")
    model = load_case(args.case)
    # at rest by default; a rotor on speed-dependent bearings at its default speed
    w = speed_from_args(args, model, default=None if model.speed_dependent else 0.0)
    res = checked_modes(model, w, damped=not args.undamped)
    out.say(f"{'undamped' if args.undamped else 'damped'} complex modes of {model.name}")
    out.say(format_table(res, args.count))
    if plot:
        headless_plots()
        from rotor_twin.plots.linear import plot_mode_shapes

        n = min(args.count, 6)
        plot_mode_shapes(res, count=n, path=str(plot), title=model.name)
        out.wrote(plot, f"mode shapes of the first {n} modes")
    out.json(res.to_dict(args.count))
    return out.done()
