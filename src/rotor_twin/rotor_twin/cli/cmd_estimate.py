"""``rotor-twin estimate BAG --fault rub|crack|unbalance``: fault severity with intervals.

Reads the probe blocks of a recording (a bag of the twin, or probe data in the same message
type from another source), estimates the order vectors (1×, 2×, 3×, ½×) at its steady
speeds with their noise, and fits the fault's parameters by least squares on harmonic-balance
predictions (unbalance: on the model's influence coefficients). Prints each parameter with
its 95 % interval.
"""

from __future__ import annotations

import argparse

from rotor_twin.cli.common import load_case, write_json
from rotor_twin.errors import UserError
from rotor_twin.paths import default_case


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("estimate", help="estimate a fault's severity from a recording",
                       description="Least-squares fit of harmonic-balance predictions to the "
                       "recording's order vectors at its steady speeds; 95 % intervals from "
                       "the Jacobian and the noise of the order estimates.")
    p.add_argument("bag", metavar="BAG", help="bag directory or .mcap file")
    p.add_argument("--fault", required=True, choices=("rub", "crack", "unbalance"),
                   help="the fault kind flagged")
    p.add_argument("--case", metavar="CASE.yaml",
                   help="rotor file of the recorded machine (default: the two-span rotor)")
    p.add_argument("--name", metavar="NAME",
                   help="the rotor file's fault to fit (default: the first of that kind)")
    p.add_argument("--fit", metavar="K1,K2",
                   help="parameters to fit (rub: clearance_m, contact_stiffness_n_per_m, "
                        "friction; crack: depth_ratio)")
    p.add_argument("--planes", metavar="N1,N2",
                   help="unbalance: the planes (default: the rotor file's unbalance nodes)")
    p.add_argument("--probe-topic", default=None, help="ProbeBlock topic (default: the first)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rotor_twin.analysis.recording import load_recording
    from rotor_twin.estimation import estimate_fault, estimate_unbalance, order_vectors

    model = load_case(args.case or str(default_case()))
    rec = load_recording(args.bag, probe_topic=args.probe_topic)
    ps = rec.probes
    if ps is None or ps.data.size == 0:
        raise UserError(f"{args.bag}: no probe blocks to estimate from")
    orders = (1.0,) if args.fault == "unbalance" else (1.0, 2.0, 3.0, 0.5)
    try:
        ov = order_vectors(ps.t, ps.shaft_angle_rad, ps.speed_rad_s, ps.data, ps.names,
                           orders)
    except ValueError as exc:
        raise UserError(f"{args.bag}: {exc}") from None
    if args.fault == "unbalance":
        planes = ([t.strip() for t in args.planes.split(",")] if args.planes else
                  list(dict.fromkeys(model.node_labels[int(r[0])] for r in model.unbalance)))
        if not planes:
            raise UserError("give --planes (the rotor file declares no unbalance)")
        est = estimate_unbalance(model, ov, planes)
    else:
        name = args.name or next((s.name for s in model.fault_specs
                                  if s.kind == args.fault
                                  or (args.fault == "rub" and s.kind == "partial_rub")), None)
        if name is None:
            raise UserError(f"{model.source} declares no {args.fault} fault")
        fit = [t.strip() for t in args.fit.split(",")] if args.fit else None
        est = estimate_fault(model, ov, name, kind=args.fault, fit=fit)
    if args.json:
        write_json({**est.to_dict(), "speeds_rad_s": ov.speeds_rad_s,
                    "probes": ov.probes}, None)
        return 0
    print(f"estimate {args.fault} from {args.bag}: {len(ov.speeds_rad_s)} steady speeds "
          f"({', '.join(f'{w:.0f}' for w in ov.speeds_rad_s)} rad/s), {len(ov.probes)} probes; "
          f"fit chi2/dof {est.chi2_reduced:.2f}{'' if est.converged else ' (NOT converged)'}")
    for p in est.parameters:
        print(f"  {p.name:<28} {p.value:12.5g}   95 % [{p.low:.5g}, {p.high:.5g}]")
    return 0
