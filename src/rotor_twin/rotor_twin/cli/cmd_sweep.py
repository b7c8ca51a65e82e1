"""``rotor-twin sweep``: amplitude–speed curves by harmonic balance.

Two methods: pseudo-arclength continuation (through folds, one rotor speed)
and a fixed-speed run-up (warm-started speed to speed), the default when the
model has several rotor speeds, whose partial-rub branch has too many tiny
folds for arc-length continuation. Unconverged speeds are reported, never
plotted, and curves are not drawn across them.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from rotor_twin.cli.cmd_steady import (
    add_hb_arguments,
    add_modes_argument,
    condensation_label,
    fault_names_from_args,
    harmonic_set_from_args,
    modes_from_args,
)
from rotor_twin.cli.common import add_case_argument, check_speed, load_case, parse_nodes, write_json
from rotor_twin.errors import UserError

RUN_UP_STEP_RAD_S = 1.5  # default grid step of the run-up (201 speeds over 50-350 rad/s)


def register(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="amplitude-speed curves (harmonic balance)",
                              description="Amplitude-speed curves of the harmonic-balance "
                              "steady state: pseudo-arclength continuation through turning "
                              "points (folds reported), or a fixed-speed run-up (default for "
                              "several rotor speeds). Stability by Floquet multipliers.")
    add_case_argument(p)
    p.add_argument("--from", dest="speed_from", type=float, required=True, metavar="A",
                   help="start speed (rad/s; the reference rotor's speed ω1)")
    p.add_argument("--to", dest="speed_to", type=float, required=True, metavar="B",
                   help="end speed (rad/s)")
    p.add_argument("--method", choices=("auto", "arc-length", "run-up"), default="auto",
                   help="arc-length continuation, or steady states at fixed speeds from A "
                        "to B in order (run-up; run-down if B < A). auto: run-up when "
                        "the model has several rotor speeds (default)")
    p.add_argument("--points", type=int, default=None, metavar="N",
                   help=f"run-up: number of fixed speeds (default: one every "
                        f"{RUN_UP_STEP_RAD_S:g} rad/s)")
    p.add_argument("--no-stability", action="store_true",
                   help="run-up: skip the Floquet stability of each point")
    p.add_argument("--contact-stiffness", default=None, metavar="K1,K2,...",
                   help="contact stiffnesses (N/m) for rub faults, one curve each")
    p.add_argument("--nodes", default=None, help="output node (first of the list; "
                   "default: the fault node)")
    add_hb_arguments(p)
    add_modes_argument(p)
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


def run_up_speeds(a: float, b: float, points: int | None) -> np.ndarray:
    """The run-up grid: ``points`` speeds from a to b inclusive (in that order)."""
    n = points if points is not None else int(round(abs(b - a) / RUN_UP_STEP_RAD_S)) + 1
    if n < 2:
        raise UserError(f"--points must be >= 2, got {n}")
    return np.linspace(a, b, max(n, 2))


def failure_bands(branch) -> list[dict]:
    """Runs of consecutive unconverged grid speeds: [{"from", "to", "count"}]
    (consecutive: no converged point between them in sweep order)."""
    events = sorted([(p.speed, True) for p in branch.points if p.converged]
                    + [(f["speed"], False) for f in branch.failures],
                    key=lambda e: e[0])
    bands: list[dict] = []
    prev_ok = True
    for w, ok in events:
        if not ok:
            if prev_ok:
                bands.append({"from": w, "to": w, "count": 0})
            bands[-1]["to"] = w
            bands[-1]["count"] += 1
        prev_ok = ok
    return bands


def _choose_method(args, hset) -> str:
    if args.method != "auto":
        return args.method
    # several rotor speeds, on the torus or collapsed to one base frequency
    return "run-up" if len(hset.multi_base_ratios) > 1 else "arc-length"


def run(args) -> int:
    from rotor_twin.solvers.harmonic_balance.api import run_up, sweep
    from rotor_twin.solvers.harmonic_balance.results import harmonics_json

    model = load_case(args.case)
    for w in (args.speed_from, args.speed_to):
        check_speed(w, model)
    if args.speed_from == args.speed_to:
        raise UserError("--from and --to must differ")
    hset = harmonic_set_from_args(args, model)
    names = fault_names_from_args(args, model)
    node = parse_nodes(args.nodes, model)[0] if args.nodes else None
    method = _choose_method(args, hset)
    n_modes = modes_from_args(args, model, names)
    if method == "arc-length" and (args.points is not None or args.no_stability):
        raise UserError("--points and --no-stability apply to --method run-up only")
    speeds = (run_up_speeds(args.speed_from, args.speed_to, args.points)
              if method == "run-up" else None)
    periodic = _commensurate(hset)
    stability = method == "arc-length" or (not args.no_stability and periodic)
    kinds = {s.name: s.kind for s in model.fault_specs}
    branches, t0 = [], time.perf_counter()
    for kc in _stiffnesses(args.contact_stiffness):
        over = ({n: {"contact_stiffness_n_per_m": kc} for n in names
                 if kinds[n] in ("rub", "partial_rub")} if kc else None)
        if kc and not over:
            raise UserError("--contact-stiffness needs a rub or partial_rub fault")
        tag = f"kc={kc:.3g}" if kc else ""
        if method == "run-up":
            label = (f"run-up {args.speed_from:g}->{args.speed_to:g} rad/s, "
                     f"{len(speeds)} speeds {tag}").strip()
            br = run_up(model, speeds, names, node=node, hset=hset, overrides=over,
                        stability=stability, progress=not args.no_progress, label=label,
                        n_modes=n_modes)
        else:
            br = sweep(model, args.speed_from, args.speed_to, names, node=node, hset=hset,
                       overrides=over, progress=not args.no_progress, label=tag or "sweep",
                       n_modes=n_modes)
        br.contact_stiffness = kc
        branches.append(br)
        _report(br, method, kc, len(speeds) if speeds is not None else None)
    wall = time.perf_counter() - t0
    if method == "run-up" and not stability:
        print("rotor-twin sweep: stability not computed"
              + ("" if periodic else " (incommensurate rotor speeds: quasi-periodic)"),
              file=sys.stderr)
    out = {"case": model.name, "faults": names, "from": args.speed_from, "to": args.speed_to,
           "method": method, "amplitude": "max orbit radius over a period (m, 0-peak)",
           "condensation": condensation_label(n_modes),
           "stability_computed": stability, "wall_time_s": wall,
           "speed_ratios": [float(r) for r in model.speed_ratios],
           "harmonic_set": hset.label,
           "harmonics": harmonics_json(hset),
           "branches": [_branch_dict(b, method) for b in branches]}
    if args.json or not (args.plot or args.waterfall):
        write_json(out, args.json)
    speed_label = "ω1 (reference rotor speed)" if len(model.speed_ratios) > 1 else "speed Ω"
    if args.plot:
        from rotor_twin.plots.frequency import plot_branches

        out_node = branches[0].node_label  # the clearance line only at the fault's node
        clr = next((s.params.get("clearance_m") for s in model.fault_specs
                    if s.name in names and "clearance_m" in s.params
                    and str(s.params.get("node", out_node)) == str(out_node)), None)
        bands = ([[(d["from"], d["to"]) for d in failure_bands(b)] for b in branches]
                 if method == "run-up" else None)
        what = "run-up at fixed speeds" if method == "run-up" else "arc-length continuation"
        plot_branches(branches, args.plot, clearance_m=clr, speed_label=speed_label,
                      failure_bands=bands, markers=method == "run-up",
                      title=f"{model.name}: amplitude–speed curve at node "
                            f"{branches[0].node_label} (HB, {what}, "
                            f"{', '.join(names)})")
    if args.waterfall:
        from rotor_twin.plots.frequency import plot_waterfall

        br = branches[0]
        multi = len(model.speed_ratios) > 1
        rotors = [f"{n} rotor ({f'ω{j + 1}' if multi else 'Ω'})"
                  for j, n in enumerate(model.rotor_names)]
        plot_waterfall(br, model.node_index(br.node_label), args.waterfall,
                       speed_label=speed_label, rotor_names=rotors,
                       title=f"{model.name}: 3-D spectrum at node {br.node_label} "
                             f"(major semi-axis per harmonic term l·ω)")
    return 0


def _commensurate(hset) -> bool:
    from rotor_twin.solvers.harmonic_balance.harmonics import commensurate_base

    try:
        commensurate_base(hset.base_ratios)
    except ValueError:
        return False
    return True


def _report(br, method: str, kc, n_speeds: int | None) -> None:
    """stderr summary: failures (bands for a run-up) and folds."""
    tag = f" [kc = {kc:.3g} N/m]" if kc else ""
    if method == "run-up":
        n_ok = sum(p.converged for p in br.points)
        bands = failure_bands(br)
        txt = ", ".join((f"{b['from']:.5g}–{b['to']:.5g}" if b["count"] > 1
                         else f"{b['from']:.5g}") + f" rad/s ({b['count']})" for b in bands)
        print(f"rotor-twin sweep: {n_ok} of {n_speeds} speeds converged in {br.time_s:.1f} s"
              + tag + (f"; unconverged (not plotted): {txt}" if bands else ""),
              file=sys.stderr)
    else:
        for f in br.failures:
            print(f"rotor-twin sweep: unconverged at {f['speed']:.4g} rad/s "
                  f"(residual {f['residual']:.2e}); curve ends there" + tag, file=sys.stderr)
    for f in br.folds:
        at = f" (non-smooth: {f['at'].replace('_', ' ')})" if f.get("non_smooth") else ""
        print(f"fold ({f['kind'].replace('_', '-')}) at {f['speed']:.2f} rad/s, "
              f"amplitude {f['amplitude'] * 1e6:.2f} µm" + at + tag, file=sys.stderr)


def _branch_dict(br, method: str) -> dict:
    """Branch JSON with ``failures`` (and bands) and, per point, the complex
    harmonic amplitudes x, y ([re, im], m) at the output node."""
    d = br.to_dict()
    d["failures"] = d.pop("unconverged")
    if method == "run-up":
        d["failure_bands"] = failure_bands(br)
    model = getattr(br, "extra_model", None)
    if model is not None:
        i = model.node_index(br.node_label)
        pts = [p for p in br.points if p.converged]
        for pd, p in zip(d["points"], pts, strict=True):
            if p.solution is not None:
                X, Y = p.solution.node_harmonics(i)
                pd["x"] = [[float(v.real), float(v.imag)] for v in X]
                pd["y"] = [[float(v.real), float(v.imag)] for v in Y]
    return d
