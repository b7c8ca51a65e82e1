"""``rotor-twin simulate``: Newmark time response (full or Craig–Bampton)."""

from __future__ import annotations

import argparse
import math

from rotor_twin.cli.common import (
    add_case_argument,
    add_speed_arguments,
    check_speed,
    fault_clearance,
    load_case,
    parse_nodes,
    speed_from_args,
)
from rotor_twin.cli.output import VerbOutput, add_json_argument, add_plot_argument
from rotor_twin.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate", help="Newmark time response (optionally with faults and a run-up)",
        description="Newmark-β time response from rest at a speed, optionally with faults "
        "and a speed ramp. dt = 2π/(steps-per-rev · Ω_max) of the reference rotor.")
    add_case_argument(p)
    add_speed_arguments(p)
    p.add_argument("--duration", type=float, default=1.0, metavar="T",
                   help="simulated time in s (default 1)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--modes", type=int, default=20, metavar="K",
                   help="Craig–Bampton with K fixed-interface modes (default 20)")
    g.add_argument("--full", action="store_true", help="full-order model (no reduction)")
    p.add_argument("--steps-per-rev", type=float, default=100, metavar="N",
                   help="time steps per revolution of the reference rotor (default 100)")
    p.add_argument("--fault", action="append", default=[], metavar="NAME",
                   help="switch on a fault of the rotor file (repeatable)")
    p.add_argument("--nodes", default=None, metavar="LIST",
                   help="comma-separated user nodes to record (default: probe nodes)")
    p.add_argument("--ramp-to", type=float, default=None, metavar="W2",
                   help="ramp the speed to W2 rad/s after the start")
    p.add_argument("--ramp-rate", type=float, default=None, metavar="R",
                   help="ramp rate in rad/s^2")
    p.add_argument("--start-from-steady", action="store_true",
                   help="start from the harmonic-balance steady state at --speed (with the "
                   "same faults) instead of from rest, to compare both methods on one orbit")
    p.add_argument("--harmonics", type=int, default=5, metavar="H",
                   help="harmonics of that steady state (default 5)")
    p.add_argument("--steady-revs", type=float, default=None, metavar="N",
                   help="revolutions at the end used for spectrum and max radius "
                   "(default: >= 10, whole base periods)")
    add_json_argument(p)
    add_plot_argument(p, "orbit, time trace (envelope and last revolutions) and spectrum "
                      "of the first node")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rotor_twin.errors import TimeStepWarning
    from rotor_twin.solvers.time_response import simulate

    out = VerbOutput("simulate", args.json)
    plot = out.file(args.plot, "--plot", kind="figure")
    model = load_case(args.case)
    speed = speed_from_args(args, model)
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise UserError(f"--duration must be a positive number of seconds, got {args.duration}")
    if not (math.isfinite(args.steps_per_rev) and args.steps_per_rev >= 4):
        raise UserError(f"--steps-per-rev must be >= 4, got {args.steps_per_rev}")
    if args.ramp_to is not None:
        check_speed(args.ramp_to, model)
        if not args.ramp_rate or args.ramp_rate <= 0 or not math.isfinite(args.ramp_rate):
            raise UserError("--ramp-to needs --ramp-rate R > 0 (rad/s^2)")
    if max(speed, args.ramp_to or 0.0) <= 0:
        raise UserError("give a speed > 0 (or --ramp-to) to set the time step")
    from rotor_twin.io.limits import over_limit

    steps = args.duration * max(speed, args.ramp_to or 0.0) / (2 * math.pi) * args.steps_per_rev
    too_many = over_limit("time_steps", math.ceil(steps))
    if too_many:
        raise UserError(f"--duration {args.duration:g} s at {args.steps_per_rev:g} steps per "
                        f"revolution: {too_many}")
    names = [f.name for f in model.fault_specs]
    for f in args.fault:
        if f not in names:
            raise UserError(f"no fault {f!r} in {args.case} (faults: {', '.join(names) or 'none'})")
    n_modes = None if args.full else args.modes
    if n_modes is not None and n_modes < 0:
        raise UserError(f"--modes must be >= 0, got {n_modes}")
    nodes = parse_nodes(args.nodes, model)

    q0 = qd0 = None
    if args.start_from_steady:
        q0, qd0 = _steady_start(model, speed, args.fault, args.harmonics)
    with out.warnings_in_words(TimeStepWarning):
        try:
            r = simulate(model, speed, args.duration, faults=args.fault, n_modes=n_modes,
                         steps_per_rev=args.steps_per_rev, ramp_to=args.ramp_to,
                         ramp_rate=args.ramp_rate, nodes=nodes,
                         progress=not args.no_progress,
                         initial_displacement=q0, initial_velocity=qd0)
        except ValueError as exc:
            raise UserError(str(exc)) from None

    ss = r.steady_state(args.steady_revs)
    steady = ss.at_constant_speed()
    revs = float((ss.theta[-1, 0] - ss.theta[0, 0]) / (2 * math.pi))
    res = {
        "speed": float(r.speed[-1]),
        "speed_start": speed,
        "nodes": ss.summary(nodes),
        "wall_time_s": r.wall_time_s,
        "stepping_time_s": r.stepping_time_s,
        "method": r.method,
        "modes": n_modes,
        "faults": args.fault,
        "start": "steady_state" if args.start_from_steady else "rest",
        "steps": r.n_steps,
        "dt_s": r.dt,
        "steps_per_rev": args.steps_per_rev,
        "duration_s": r.duration_s,
        "us_per_step": r.us_per_step,
        "real_time_factor": r.real_time_factor,
        "steady_state_revolutions": revs,
        "steady_state": steady,
        "contact_fraction": {n: float(ss.contact[:, i].mean())
                             for i, n in enumerate(r.fault_names)},
    }
    method = ("full model" if n_modes is None else f"Craig–Bampton, {n_modes} modes")
    what = (f"{speed:g} rad/s" if args.ramp_to is None else
            f"ramp {speed:g} -> {float(r.speed[-1]):.4g} rad/s at {args.ramp_rate:g} rad/s²")
    out.say(f"Newmark time response of {model.name} ({method}), {what}, "
            f"faults: {', '.join(args.fault) or 'none'}, from "
            f"{'the harmonic-balance steady state' if args.start_from_steady else 'rest'}")
    tail = "steady state" if steady else "not steady (speed still changing)"
    out.say(f"last {revs:.0f} revolutions at {float(ss.speed.mean()):.4g} rad/s ({tail}):")
    for nd, v in res["nodes"].items():
        lines = ", ".join(f"{ln['frequency_rad_s']:.1f} rad/s: x {1e6 * ln['x_amplitude']:.2f}"
                          f" / y {1e6 * ln['y_amplitude']:.2f} µm"
                          for ln in v["spectrum"][:4])
        out.say(f"  node {nd}: max radius {1e6 * v['max_radius']:.2f} µm; lines {lines}")
    for name, frac in res["contact_fraction"].items():
        out.say(f"  fault {name}: force on {100 * frac:.0f} % of the time")
    out.say(f"{r.n_steps} steps of {r.dt * 1e6:.1f} µs = {r.duration_s:.3g} s simulated in "
            f"{r.wall_time_s:.3f} s wall ({r.us_per_step:.2f} µs/step, "
            f"{r.real_time_factor:.1f}× real time)")
    if plot:
        fault = f", {'+'.join(args.fault)}" if args.fault else ", healthy"
        r.plot(nodes[0], path=str(plot),
               title=f"{model.name}: node {nodes[0]}{fault}, {what} ({method})",
               clearance_m=fault_clearance(model, nodes[0], list(r.fault_names)))
        out.wrote(plot, f"orbit, time trace and spectrum at node {nodes[0]}")
    out.json(res)
    return out.done()


def _steady_start(model, speed: float, faults: list[str], harmonics: int):
    """Full-DOF state at t = 0 (shaft angle 0) of the harmonic-balance steady state."""
    from rotor_twin.errors import HarmonicBalanceConvergenceError
    from rotor_twin.solvers.harmonic_balance import periodic_state, steady_state

    if not faults:
        raise UserError("--start-from-steady needs a fault (--fault NAME): the healthy "
                        "steady state is the unbalance response")
    try:
        sol = steady_state(model, speed, faults=faults, harmonics=harmonics, stability=False)
    except HarmonicBalanceConvergenceError as exc:
        raise UserError(f"no steady state to start from: {exc}") from None
    return periodic_state(sol, 0.0)

