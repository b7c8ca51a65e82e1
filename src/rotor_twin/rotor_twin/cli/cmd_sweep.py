"""``rotor-twin sweep``: amplitude–speed curves by harmonic balance.

Two methods: pseudo-arclength continuation (through folds, one rotor speed)
and a fixed-speed run-up (warm-started speed to speed), the default when the
model has several rotor speeds, whose partial-rub branch has too many tiny
folds for arc-length continuation. Unconverged speeds are reported, never
plotted, and curves are not drawn across them.
"""

from __future__ import annotations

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
from rotor_twin.cli.common import (
    add_case_argument,
    check_speed,
    fault_clearance,
    load_case,
    parse_nodes,
)
from rotor_twin.cli.output import VerbOutput, add_json_argument, add_plot_argument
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
    add_json_argument(p, "the branches (every point's harmonics)")
    add_plot_argument(p, "the amplitude-speed curve")
    add_plot_argument(p, "the three-dimensional spectrum over the sweep (cascade)",
                      flag="--waterfall")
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

    out = VerbOutput("sweep", args.json)
    plot = out.file(args.plot, "--plot", kind="figure")
    wf_path = out.file(args.waterfall, "--waterfall", kind="figure")
    model = load_case(args.case)
    for w in (args.speed_from, args.speed_to):
        check_speed(w, model)
    if args.speed_from == args.speed_to:
        raise UserError("--from and --to must differ")
    hset = harmonic_set_from_args(args, model)
    names = fault_names_from_args(args, model, out)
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
    wall = time.perf_counter() - t0
    what = "run-up at fixed speeds" if method == "run-up" else "arc-length continuation"
    out.say(f"amplitude-speed curve{'s' if len(branches) > 1 else ''} of {model.name} by "
            f"harmonic balance ({what}), {args.speed_from:g} -> {args.speed_to:g} rad/s, "
            f"faults: {', '.join(names)}, node {branches[0].node_label}; {wall:.1f} s")
    for br in branches:
        _report(out, br, method, br.contact_stiffness,
                len(speeds) if speeds is not None else None)
    if method == "run-up" and not stability:
        out.say("stability not computed"
                + ("" if periodic else " (incommensurate rotor speeds: quasi-periodic)"))
    res = {"case": model.name, "faults": names, "from": args.speed_from, "to": args.speed_to,
           "method": method, "amplitude": "max orbit radius over a period (m, 0-peak)",
           "condensation": condensation_label(n_modes),
           "stability_computed": stability, "wall_time_s": wall,
           "speed_ratios": [float(r) for r in model.speed_ratios],
           "harmonic_set": hset.label,
           "harmonics": harmonics_json(hset),
           "branches": [_branch_dict(b, method) for b in branches]}
    speed_label = "ω1 (reference rotor speed)" if len(model.speed_ratios) > 1 else "speed Ω"
    if plot:
        from rotor_twin.plots.frequency import plot_branches

        out_node = branches[0].node_label  # the clearance line only at the fault's node
        clr = fault_clearance(model, out_node, names)
        bands = ([[(d["from"], d["to"]) for d in failure_bands(b)] for b in branches]
                 if method == "run-up" else None)
        plot_branches(branches, plot, clearance_m=clr, speed_label=speed_label,
                      failure_bands=bands, markers=method == "run-up",
                      title=f"{model.name}: amplitude–speed curve at node "
                            f"{branches[0].node_label} (HB, {what}, "
                            f"{', '.join(names)})")
        out.wrote(plot, "amplitude-speed curve")
    if wf_path:
        from rotor_twin.plots.frequency import plot_waterfall

        br = branches[0]
        multi = len(model.speed_ratios) > 1
        rotors = [f"{n} rotor ({f'ω{j + 1}' if multi else 'Ω'})"
                  for j, n in enumerate(model.rotor_names)]
        plot_waterfall(br, model.node_index(br.node_label), wf_path,
                       speed_label=speed_label, rotor_names=rotors,
                       title=f"{model.name}: spectrum over the sweep at node {br.node_label}, "
                             f"{', '.join(names)} (major semi-axis per harmonic term)")
        out.wrote(wf_path, "cascade (3-D spectrum over the sweep)")
    out.json(res)
    return out.done()


def _commensurate(hset) -> bool:
    from rotor_twin.solvers.harmonic_balance.harmonics import commensurate_base

    try:
        commensurate_base(hset.base_ratios)
    except ValueError:
        return False
    return True


def _report(out: VerbOutput, br, method: str, kc, n_speeds: int | None) -> None:
    """Summary lines of one branch: points, failures (bands for a run-up), folds."""
    tag = f"kc = {kc:.3g} N/m: " if kc else ""
    n_ok = sum(p.converged for p in br.points)
    amax = max((p.amplitude for p in br.points if p.converged), default=float("nan"))
    wmax = next((p.speed for p in br.points if p.converged and p.amplitude == amax), None)
    peak = (f"; largest {amax * 1e6:.2f} µm at {wmax:.2f} rad/s" if wmax is not None else "")
    if method == "run-up":
        bands = failure_bands(br)
        txt = ", ".join((f"{b['from']:.5g}–{b['to']:.5g}" if b["count"] > 1
                         else f"{b['from']:.5g}") + f" rad/s ({b['count']})" for b in bands)
        out.say(f"  {tag}{n_ok} of {n_speeds} speeds converged in {br.time_s:.1f} s{peak}"
                + (f"; unconverged (not plotted): {txt}" if bands else ""))
    else:
        out.say(f"  {tag}{n_ok} points in {br.time_s:.1f} s{peak}")
        for f in br.failures:
            out.say(f"  {tag}unconverged at {f['speed']:.4g} rad/s "
                    f"(residual {f['residual']:.2e}); curve ends there")
    for f in br.folds:
        at = f" (non-smooth: {f['at'].replace('_', ' ')})" if f.get("non_smooth") else ""
        out.say(f"  {tag}fold ({f['kind'].replace('_', '-')}) at {f['speed']:.2f} rad/s, "
                f"amplitude {f['amplitude'] * 1e6:.2f} µm{at}")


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
