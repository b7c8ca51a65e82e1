"""``rotor-twin unbalance``: unbalance response (Bode) over a speed range."""

from __future__ import annotations

import argparse

from rotor_twin.analysis.unbalance import UnbalanceResults, unbalance_response
from rotor_twin.cli.common import (
    add_case_argument,
    check_speed,
    headless_plots,
    load_case,
    parse_nodes,
    parse_range,
)
from rotor_twin.cli.output import VerbOutput, add_json_argument, add_plot_argument
from rotor_twin.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("unbalance", help="unbalance response (Bode) over a speed range",
                       description="Steady response to the rotor file's unbalances; each rotor's "
                       "unbalance turns at its own speed and its component is reported apart.")
    add_case_argument(p)
    p.add_argument("--speeds", required=True, metavar="A:B:N",
                   help="reference speeds, N points from A to B (rad/s, or rpm with --rpm)")
    p.add_argument("--rpm", action="store_true", help="--speeds are in rev/min")
    p.add_argument("--nodes", metavar="N1,N2", help="user node numbers (default: probe nodes)")
    p.add_argument("--method", choices=("auto", "modal", "direct"), default="auto",
                   help="solver (default auto: modal pencil, checked against direct solves)")
    add_json_argument(p)
    add_plot_argument(p, "the Bode plot (amplitude and phase per node)")
    p.set_defaults(func=run)


def summary(res: UnbalanceResults, nodes: list[str]) -> str:
    lines = []
    for n in nodes:
        lines.append(f"node {n}:")
        for j, name in enumerate(res.rotor_names):
            pk = res.peaks(n, rotor=j)
            tag = f"  {name} (at {res.speed_ratios[j]:g}×Ω)" if res.n_rotors > 1 else "  "
            if not pk:
                lines.append(f"{tag} no peak in the range")
            for s, a in pk:
                lines.append(f"{tag} peak {a:.4e} m (major semi-axis) at {s:.2f} rad/s")
        if res.n_rotors > 1:
            for s, a in res.peaks(n):
                lines.append(f"  combined peak {a:.4e} m at {s:.2f} rad/s")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    out = VerbOutput("unbalance", args.json)
    plot = out.file(args.plot, "--plot", kind="figure")
    model = load_case(args.case)
    speeds = parse_range(args.speeds, rpm=args.rpm)
    check_speed(speeds[-1], model)
    if model.unbalance.size == 0:
        raise UserError(f"{model.source}: unbalances: the rotor file declares no unbalance")
    nodes = parse_nodes(args.nodes, model)
    res = unbalance_response(model, speeds, method=args.method)
    out.say(f"unbalance response of {model.name}: {len(speeds)} speeds "
            f"{speeds[0]:g}..{speeds[-1]:g} rad/s ({res.method} solve), "
            f"node{'s' if len(nodes) > 1 else ''} {', '.join(nodes)}")
    out.say(summary(res, nodes))
    if plot:
        headless_plots()
        where = f"node{'s' if len(nodes) > 1 else ''} {', '.join(nodes)}"
        res.plot_bode(nodes, path=str(plot), title=f"Unbalance response: {model.name}, {where}")
        out.wrote(plot, "Bode plot")
    out.json(res.to_dict(nodes))
    return out.done()
