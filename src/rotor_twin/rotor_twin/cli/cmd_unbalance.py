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
    write_json,
)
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
    p.add_argument("--json", action="store_true", help="print JSON instead of a summary")
    p.add_argument("--plot", metavar="FILE.png", help="write the Bode plot")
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
    model = load_case(args.case)
    speeds = parse_range(args.speeds, rpm=args.rpm)
    check_speed(speeds[-1], model)
    if model.unbalance.size == 0:
        raise UserError(f"{model.source}: unbalances: the rotor file declares no unbalance")
    nodes = parse_nodes(args.nodes, model)
    res = unbalance_response(model, speeds, method=args.method)
    if args.plot:
        headless_plots()
        res.plot_bode(nodes, path=args.plot, title=f"Unbalance response: {model.name}")
    if args.json:
        write_json(res.to_dict(nodes), None)
    else:
        print(f"unbalance response {model.name}: {len(speeds)} speeds "
              f"{speeds[0]:g}..{speeds[-1]:g} rad/s ({res.method} solve)")
        print(summary(res, nodes))
        if args.plot:
            print(f"wrote {args.plot}")
    return 0
