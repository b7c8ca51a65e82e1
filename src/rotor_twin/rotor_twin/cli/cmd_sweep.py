"""``rotor-twin sweep``: amplitude–speed curves by arc-length continuation."""

from __future__ import annotations

import sys

from rotor_twin.cli.cmd_steady import (
    add_hb_arguments,
    fault_names_from_args,
    harmonic_set_from_args,
)
from rotor_twin.cli.common import add_case_argument, check_speed, load_case, parse_nodes, write_json
from rotor_twin.cli.main import UserError


def register(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="amplitude-speed curves (harmonic balance)",
                              description="Pseudo-arclength continuation of the harmonic-"
                              "balance steady state in speed, through turning points, with "
                              "stability; folds (jump speeds) are reported.")
    add_case_argument(p)
    p.add_argument("--from", dest="speed_from", type=float, required=True, metavar="A",
                   help="start speed (rad/s)")
    p.add_argument("--to", dest="speed_to", type=float, required=True, metavar="B",
                   help="end speed (rad/s)")
    p.add_argument("--contact-stiffness", default=None, metavar="K1,K2,...",
                   help="contact stiffnesses (N/m) for rub faults, one curve each")
    p.add_argument("--nodes", default=None, help="output node (first of the list; "
                   "default: the fault node)")
    add_hb_arguments(p)
    p.add_argument("--json", default=None, metavar="OUT", help="write JSON here")
    p.add_argument("--plot", default=None, metavar="OUT.png", help="amplitude-speed plot")
    p.add_argument("--waterfall", default=None, metavar="OUT.png",
                   help="three-dimensional spectrum over the sweep")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def _stiffnesses(text: str | None) -> list[float | None]:
    if not text:
        return [None]
    out = []
    for tok in text.split(","):
        try:
            v = float(tok)
        except ValueError:
            raise UserError(f"--contact-stiffness: {tok!r} is not a number") from None
        if not v > 0:
            raise UserError(f"--contact-stiffness must be > 0 N/m, got {tok}")
        out.append(v)
    return out


def run(args) -> int:
    from rotor_twin.solvers.harmonic_balance.api import sweep

    model = load_case(args.case)
    for w in (args.speed_from, args.speed_to):
        check_speed(w, model)
    if args.speed_from == args.speed_to:
        raise UserError("--from and --to must differ")
    hset = harmonic_set_from_args(args, model)
    names = fault_names_from_args(args, model)
    node = parse_nodes(args.nodes, model)[0] if args.nodes else None
    kinds = {s.name: s.kind for s in model.fault_specs}
    branches = []
    for kc in _stiffnesses(args.contact_stiffness):
        over = ({n: {"contact_stiffness_n_per_m": kc} for n in names
                 if kinds[n] in ("rub", "partial_rub")} if kc else None)
        if kc and not over:
            raise UserError("--contact-stiffness needs a rub or partial_rub fault")
        br = sweep(model, args.speed_from, args.speed_to, names, node=node, hset=hset,
                   overrides=over, progress=not args.no_progress,
                   label=f"kc={kc:.3g}" if kc else "sweep")
        br.contact_stiffness = kc
        branches.append(br)
        for f in br.failures:
            print(f"rotor-twin sweep: unconverged at {f['speed']:.4g} rad/s "
                  f"(residual {f['residual']:.2e}); curve ends there", file=sys.stderr)
        for f in br.folds:
            print(f"fold ({f['kind'].replace('_', '-')}) at {f['speed']:.2f} rad/s, "
                  f"amplitude {f['amplitude'] * 1e6:.2f} µm"
                  + (f" [kc = {kc:.3g} N/m]" if kc else ""), file=sys.stderr)
    out = {"case": model.name, "faults": names, "from": args.speed_from, "to": args.speed_to,
           "harmonics": [[int(v) for v in li] for li in hset.indices],
           "branches": [b.to_dict() for b in branches]}
    if args.json or not (args.plot or args.waterfall):
        write_json(out, args.json)
    if args.plot:
        from rotor_twin.plots.frequency import plot_branches

        clr = next((s.params.get("clearance_m") for s in model.fault_specs
                    if s.name in names and "clearance_m" in s.params), None)
        plot_branches(branches, args.plot, clearance_m=clr,
                      title=f"{model.name}: amplitude–speed curve at node "
                            f"{branches[0].node_label}")
    if args.waterfall:
        from rotor_twin.plots.frequency import plot_waterfall

        br = branches[0]
        plot_waterfall(br, model.node_index(br.node_label), args.waterfall)
    return 0
