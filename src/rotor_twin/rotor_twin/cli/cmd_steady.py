"""``rotor-twin steady``: harmonic-balance steady state at one speed."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from rotor_twin.cli.common import (
    add_case_argument,
    add_speed_arguments,
    load_case,
    parse_nodes,
    speed_from_args,
)
from rotor_twin.cli.output import VerbOutput, add_json_argument
from rotor_twin.errors import UserError


def add_hb_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--harmonics", type=int, default=3, metavar="H",
                   help="harmonics per base frequency (box limit R for several rotor "
                        "speeds; default 3)")
    p.add_argument("--subharmonic", type=int, default=1, metavar="S",
                   help="base frequency Ω/S for sub-harmonic solutions (default 1)")
    p.add_argument("--sum-limit", type=int, default=None, metavar="S",
                   help="multi-frequency: keep only Σ|l_i| <= S (diamond)")
    p.add_argument("--torus", action="store_true",
                   help="several rotor speeds: solve on the multi-frequency torus (l1, l2) "
                        "of the rotor speeds. Default for commensurate speed ratios "
                        "(ω2/ω1 = 7/5): the equivalent one-frequency set with base ω_b "
                        "(ω1/5), the same harmonics, cheaper; output is labelled (l1, l2) "
                        "either way")
    p.add_argument("--fault", action="append", metavar="NAME",
                   help="fault from the rotor file to switch on (repeatable; default: all)")


def harmonic_set_from_args(args, model):
    from rotor_twin.solvers.harmonic_balance.harmonics import for_model

    if args.harmonics < 1 or args.harmonics > 64:
        raise UserError(f"--harmonics must be 1..64, got {args.harmonics}")
    if args.subharmonic < 1 or args.subharmonic > 8:
        raise UserError(f"--subharmonic must be 1..8, got {args.subharmonic}")
    if args.torus and len(set(np.round(model.speed_ratios, 12))) < 2:
        raise UserError(f"--torus needs several rotor speeds; {model.source} has one "
                        "speed ratio (a one-frequency set)")
    try:
        return for_model(model.speed_ratios, args.harmonics, args.subharmonic,
                         sum_limit=args.sum_limit, torus=args.torus)
    except ValueError as exc:
        raise UserError(str(exc)) from None


def fault_names_from_args(args, model, out: VerbOutput | None = None) -> list[str]:
    known = [s.name for s in model.fault_specs]
    names = args.fault or [s.name for s in model.fault_specs if s.active]
    if not names and known:
        # No fault switched on in the file: take the first declared one (the paper's
        # cases declare their rub first) and say so.
        names = known[:1]
        text = (f"using fault {names[0]!r} (the first declared in {model.source}; "
                "choose with --fault)")
        if out is not None:
            out.note(text)
        else:
            print(f"note: {text}", file=sys.stderr)
    for n in names:
        if n not in known:
            raise UserError(f"no fault named {n!r} in {model.source} "
                            f"(faults: {', '.join(known) or 'none'})")
    if not names:
        raise UserError(f"{model.source} declares no faults; harmonic balance needs one")
    return names


def add_modes_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("--modes", type=int, default=None, metavar="K",
                   help="harmonic balance on the Craig–Bampton model with K fixed-interface "
                        "modes (the model Newmark --modes K integrates); default: exact "
                        "condensation of the full model")


def modes_from_args(args, model, fault_names: list[str]) -> int | None:
    """--modes K checked against the internal DOFs the faults' interface leaves."""
    k = getattr(args, "modes", None)
    if k is None:
        return None
    from rotor_twin.faults.resolve import resolve_faults

    model2, objs = resolve_faults(model, fault_names)
    n_iface = len({int(d) for f in objs for d in f.dofs})
    n_internal = model2.n_dof - n_iface
    if not 0 <= k <= n_internal:
        raise UserError(f"--modes must be 0..{n_internal} (internal DOFs of {model.source} "
                        f"with the fault DOFs as interface), got {k}")
    return k


def condensation_label(n_modes: int | None) -> str:
    """The "condensation" entry of the JSON output."""
    return "exact" if n_modes is None else f"craig_bampton {n_modes}"


def register(subparsers) -> None:
    p = subparsers.add_parser("steady", help="steady state by harmonic balance",
                              description="Periodic (or quasi-periodic) steady state by "
                              "harmonic balance on the fault DOFs, with Floquet stability.")
    add_case_argument(p)
    add_speed_arguments(p, required=True)
    add_hb_arguments(p)
    add_modes_argument(p)
    p.add_argument("--nodes", default=None, help="comma-separated nodes to report "
                   "(default: the probe nodes)")
    add_json_argument(p, "the harmonics at each node")
    p.set_defaults(func=run)


def run(args) -> int:
    from rotor_twin.errors import HarmonicBalanceConvergenceError
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    out = VerbOutput("steady", args.json)
    model = load_case(args.case)
    speed = speed_from_args(args, model)
    hset = harmonic_set_from_args(args, model)
    names = fault_names_from_args(args, model, out)
    nodes = parse_nodes(args.nodes, model)
    n_modes = modes_from_args(args, model, names)
    cond = ("exact condensation" if n_modes is None
            else f"Craig–Bampton condensation, {n_modes} modes")
    head = (f"harmonic-balance steady state of {model.name} at {speed:g} rad/s, "
            f"faults: {', '.join(names)} ({hset.n_harmonics} terms, {cond})")
    try:
        sol = steady_state(model, speed, names, hset=hset, n_modes=n_modes)
    except HarmonicBalanceConvergenceError as exc:
        out.say(head)
        out.say(f"NOT converged: {exc}")
        out.json({"speed": speed, "converged": False, "residual": exc.residual,
                  "iterations": exc.iterations, "condensation": condensation_label(n_modes)})
        return out.done(1)
    m = sol.extra.get("model", model)
    res = sol.to_dict(m, nodes)
    res["faults"] = names
    st = ("stable" if sol.stable else "unstable" if sol.stable is False else
          "stability unknown")
    if sol.stability is not None and sol.stable is not None:
        st += f" (Floquet max |multiplier| {sol.stability.max_modulus:.3f})"
    out.say(head)
    took = (f"{sol.solve_time_s * 1e3:.1f} ms" if sol.solve_time_s < 1
            else f"{sol.solve_time_s:.2f} s")
    out.say(f"converged in {sol.iterations} Newton iterations, {took}, "
            f"relative residual {sol.residual:.1e}; {st}")
    terms = sol.hset.term_names()
    freqs = sol.frequencies
    for n in nodes:
        i = m.node_index(n)
        X, Y = sol.node_harmonics(i)
        major = 0.5 * (np.abs(X + 1j * Y) + np.abs(X - 1j * Y))
        top = [h for h in np.argsort(-major) if major[h] > 0.01 * major.max()][:4]
        lines = ", ".join(f"{terms[h]} ({freqs[h]:.1f} rad/s) {major[h] * 1e6:.2f} µm"
                          for h in top)
        out.say(f"  node {n}: max radius {res['nodes'][n]['max_radius'] * 1e6:.2f} µm; "
                f"largest terms (major semi-axis): {lines}")
    out.json(res)
    return out.done()
