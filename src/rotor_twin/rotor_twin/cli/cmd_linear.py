"""``rotor-twin linear``: the linear analyses of a rotor (default: the built-in two-span rotor).

Runs modes, a Campbell diagram and an unbalance sweep (0–1000 rad/s, nodes 24
and 8), writes campbell.png, unbalance_bode.png, mode_shapes.png and
summary.json into the output folder and prints a short summary.
"""

from __future__ import annotations

import argparse

import numpy as np

from rotor_twin.cli.common import headless_plots, load_case
from rotor_twin.cli.output import VerbOutput, make_output_folder, write_json_file
from rotor_twin.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("linear", help="linear analyses of a rotor with plots "
                       "(modes, Campbell, unbalance response, mode shapes)",
                       description="Modes, Campbell (0-1000 rad/s), unbalance response "
                       "(0-1000 rad/s, nodes 24 and 8) of config/two_span.yaml, with plots.")
    p.add_argument("--out", default="out/linear", metavar="DIR",
                   help="output folder, created if needed (default out/linear)")
    p.add_argument("--case", default=None, metavar="CASE.yaml",
                   help="rotor file (default: the built-in two_span.yaml)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rotor_twin.analysis.campbell import campbell
    from rotor_twin.analysis.modes import complex_modes
    from rotor_twin.analysis.unbalance import unbalance_response
    from rotor_twin.paths import default_case
    from rotor_twin.plots.linear import plot_mode_shapes

    out = VerbOutput("linear")
    folder = out.folder(args.out, "--out")
    headless_plots()

    if args.case is None:
        try:
            case = str(default_case())
        except FileNotFoundError as exc:
            raise UserError(str(exc)) from None
    else:
        case = args.case
    model = load_case(case)
    top = min(1000.0, model.max_speed_rad_s)
    nodes = [n for n in ("24", "8") if n in model.node_labels] or [model.node_labels[0]]

    modes0 = complex_modes(model, 0.0, damped=False)
    modes_op = complex_modes(model, model.default_speed_rad_s)
    cr = campbell(model, np.linspace(0.0, top, 51), 8, progress=True)
    ur = unbalance_response(model, np.linspace(0.0, top, 1001))

    make_output_folder(folder)
    files = {
        "campbell": folder / "campbell.png",
        "unbalance_bode": folder / "unbalance_bode.png",
        "mode_shapes": folder / "mode_shapes.png",
        "summary": folder / "summary.json",
    }
    cr.plot(path=str(files["campbell"]), title=f"Campbell diagram: {model.name}")
    ur.plot_bode(nodes, path=str(files["unbalance_bode"]),
                 title=f"Unbalance response: {model.name}, nodes {', '.join(nodes)}")
    plot_mode_shapes(modes_op, count=4, path=str(files["mode_shapes"]),
                     title=model.name)
    summary = {
        "case": case,
        "name": model.name,
        "n_dof": model.n_dof,
        "mass_kg": model.total_mass_kg,
        "modes_at_0_rad_s_undamped": modes0.to_dict(8),
        "modes_at_default_speed": modes_op.to_dict(8),
        "critical_speeds": [c.to_dict() for c in cr.critical_speeds],
        "unbalance_peaks": {n: [{"speed_rad_s": s, "major_m": a} for s, a in ur.peaks(n)]
                            for n in nodes},
        "files": {k: str(v) for k, v in files.items()},
    }
    write_json_file(summary, files["summary"])

    f0 = modes0.natural_frequency_rad_s[::2][:4]
    out.say(f"linear analyses of {model.name} ({model.n_dof} DOF, "
            f"{model.total_mass_kg:.1f} kg; {case})")
    out.say("natural frequencies at 0 rad/s (undamped, rad/s): "
            + ", ".join(f"{w:.2f}" for w in f0))
    out.say(f"damping ratios at {model.default_speed_rad_s:g} rad/s: "
            + ", ".join(f"{z:.3f}" for z in modes_op.damping_ratio[:4]))
    out.say("critical speeds (rad/s): " + ", ".join(
        f"{c.speed_rad_s:.2f} ({c.whirl[0].upper()})" for c in cr.critical_speeds))
    for n in nodes:
        out.say(f"unbalance peak at node {n}: " + ", ".join(
            f"{a:.4e} m at {s:.2f} rad/s" for s, a in ur.peaks(n)))
    for key, what in (("campbell", "Campbell diagram"), ("unbalance_bode", "Bode plot"),
                      ("mode_shapes", "mode shapes"), ("summary", "summary (JSON)")):
        out.wrote(files[key], what)
    return out.done()
