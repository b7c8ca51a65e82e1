"""``rotor-twin static``: deflection, bearing reactions, shear and bending moment under
gravity."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from rotor_twin.analysis.static import StaticResults, static_analysis
from rotor_twin.cli.common import (
    add_case_argument,
    add_speed_arguments,
    headless_plots,
    load_case,
    speed_from_args,
)
from rotor_twin.cli.output import VerbOutput, add_json_argument


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("static", help="static deflection and bearing reactions under gravity",
                       description="Deflection under gravity (the rotor file's gravity "
                       "section: magnitude and direction), bearing reactions, shear force "
                       "and bending moment along the shaft. Speed-dependent bearings take "
                       "their coefficients at --speed (default: the file's default speed).")
    add_case_argument(p)
    add_speed_arguments(p)
    add_json_argument(p)
    p.add_argument("--plot", nargs="?", const="", metavar="FILE.png",
                   help="write the deflection / shear / moment plot (default "
                   "<case>_static.png; the folder must exist)")
    p.set_defaults(func=run)


def format_table(st: StaticResults) -> str:
    g = math.hypot(*st.gravity_m_s2)
    gd = math.degrees(math.atan2(st.gravity_m_s2[1], st.gravity_m_s2[0])) % 360
    lines = [f"static analysis of {st.model_name} under gravity {g:g} m/s² at {gd:g}° "
             f"(bearings at {st.speed_rad_s:g} rad/s)",
             f"weight {math.hypot(*st.weight_n):.1f} N",
             f"{'bearing':<22} {'node':>6} {'Fx (N)':>12} {'Fy (N)':>12} {'|F| (N)':>12}"]
    for name, r in st.reactions.items():
        lines.append(f"{name:<22} {st.bearing_nodes[name]:>6} {r[0]:12.2f} {r[1]:12.2f} "
                     f"{math.hypot(*r):12.2f}")
    dmax, dnode = st.max_deflection
    mmax, mz = st.max_moment
    lines.append(f"largest deflection {dmax * 1e6:.2f} µm at node {dnode}; largest bending "
                 f"moment {mmax:.1f} N·m at z = {mz:.3f} m")
    lines.append("reactions: force each bearing exerts on the shaft")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    out = VerbOutput("static", args.json)
    plot = (out.file(args.plot or f"{Path(args.case).stem}_static.png", "--plot",
                     kind="figure") if args.plot is not None else None)
    model = load_case(args.case)
    w = speed_from_args(args, model)
    st = static_analysis(model, w)
    out.say(format_table(st))
    if plot:
        headless_plots()
        st.plot(path=str(plot))
        out.wrote(plot, "deflection, shear force and bending moment along the shaft")
    out.json(st.to_dict())
    return out.done()
