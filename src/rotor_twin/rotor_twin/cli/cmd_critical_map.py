"""``rotor-twin critical-map``: undamped critical speeds against support stiffness."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from rotor_twin.analysis.critical_map import critical_speed_map
from rotor_twin.cli.common import add_case_argument, headless_plots, load_case
from rotor_twin.cli.output import VerbOutput, add_json_argument
from rotor_twin.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("critical-map", help="undamped critical speed map (log-log)",
                       description="Forward synchronous critical speeds with every bearing "
                       "to ground (or --bearings) replaced by an isotropic undamped spring k, "
                       "for k on a logarithmic grid; the bearings' own stiffness over speed "
                       "(tables) laid over it, and where they cross.")
    add_case_argument(p)
    p.add_argument("--stiffness", metavar="K1:K2:N", default=None,
                   help="N stiffnesses from K1 to K2 N/m, log-spaced (default: two decades "
                   "either side of the file's bearings, 61 values)")
    p.add_argument("--count", type=int, default=4, metavar="N",
                   help="critical speeds per stiffness (default 4)")
    p.add_argument("--bearings", metavar="A,B", default=None,
                   help="bearings to vary (default: every bearing to ground)")
    add_json_argument(p, "the map")
    p.add_argument("--plot", nargs="?", const="", metavar="FILE.png",
                   help="write the map (default <case>_critical_map.png; the folder must "
                   "exist)")
    p.set_defaults(func=run)


def parse_stiffness(text: str | None) -> np.ndarray | None:
    if text is None:
        return None
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise UserError(f"--stiffness {text!r} must look like K1:K2:N, e.g. 1e6:1e10:41"
                        ) from None
    if not (math.isfinite(a) and math.isfinite(b)) or a <= 0 or b <= a or n < 2:
        raise UserError(f"--stiffness {text!r}: need 0 < K1 < K2 and N >= 2")
    return np.logspace(math.log10(a), math.log10(b), n)


def run(args: argparse.Namespace) -> int:
    out = VerbOutput("critical-map", args.json)
    plot = (out.file(args.plot or f"{Path(args.case).stem}_critical_map.png", "--plot",
                     kind="figure") if args.plot is not None else None)
    model = load_case(args.case)
    names = None if not args.bearings else [s.strip() for s in args.bearings.split(",")]
    try:
        cm = critical_speed_map(model, parse_stiffness(args.stiffness), count=args.count,
                                bearings=names)
    except KeyError as exc:
        raise UserError(str(exc.args[0])) from None
    k = cm.stiffness_n_m
    out.say(f"critical speed map of {model.name}: {k.size} stiffnesses {k[0]:.3g}..{k[-1]:.3g}"
            f" N/m on {', '.join(cm.bearings)}")
    for i in np.unique(np.linspace(0, k.size - 1, 5).astype(int)):
        w = cm.critical_speeds_rad_s[i]
        out.say(f"  k = {k[i]:10.3g} N/m: " + ", ".join(f"{v:.1f}" for v in w
                                                        if np.isfinite(v)) + " rad/s")
    if cm.crossings:
        out.say("bearing curves cross the critical-speed lines at (rad/s):")
        for mode in sorted({x["mode"] for x in cm.crossings}):
            xs = sorted((x for x in cm.crossings if x["mode"] == mode),
                        key=lambda c: c["speed_rad_s"])
            out.say(f"  mode {mode}: " + ", ".join(
                f"{x['speed_rad_s']:.1f} ({x['bearing']} k{x['direction']}"
                f" {x['stiffness_n_m']:.3g} N/m)" for x in xs))
    if plot:
        headless_plots()
        cm.plot(path=str(plot))
        out.wrote(plot, "critical speed map")
    out.json(cm.to_dict())
    return out.done()
