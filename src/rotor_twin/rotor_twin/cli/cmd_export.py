"""``rotor-twin export``: the model's matrices to a NumPy .npz file."""

from __future__ import annotations

import argparse

import numpy as np

from rotor_twin.cli.common import (
    add_case_argument,
    add_speed_arguments,
    load_case,
    speed_from_args,
)
from rotor_twin.cli.output import VerbOutput
from rotor_twin.model.assembly import RotorModel


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="write M, K, C, G, DOF names and unbalances to .npz",
                       description="M q'' + (C + Σ_j Ω_j G_j) q' + K q = f with "
                       "Ω_j = speed_ratios[j]·Ω (SI units); speed-dependent bearings at "
                       "--speed/--rpm (default: the file's default speed).")
    add_case_argument(p)
    add_speed_arguments(p)
    p.add_argument("--out", required=True, metavar="FILE.npz",
                   help="output file (its folder must exist)")
    p.set_defaults(func=run)


def export_arrays(model: RotorModel, speed_ref: float | None = None) -> dict[str, np.ndarray]:
    """The arrays written by ``rotor-twin export`` (unbalance nodes are user numbers); K and
    C with the speed-dependent bearings at ``speed_ref`` (default: the file's default)."""
    w = model.default_speed_rad_s if speed_ref is None else float(speed_ref)
    model = model.at_speed(w)
    unb = model.unbalance.copy()
    if unb.size:
        unb[:, 0] = [float(model.node_labels[int(i)]) for i in unb[:, 0]]
    return {
        "M": model.M, "K": model.K, "C": model.C, "G": model.G,
        "speed_ratios": model.speed_ratios,
        "dofs": np.array(model.dof_names),
        "node_z": model.node_z,
        "unbalance": unb,
        "bearing_speed_rad_s": np.array(w),
    }


def run(args: argparse.Namespace) -> int:
    out = VerbOutput("export")
    if not args.out.endswith(".npz"):
        args.out += ".npz"  # what np.savez would do silently: say it in the summary
    path = out.file(args.out, "--out")
    model = load_case(args.case)
    speed = speed_from_args(args, model)
    arrays = export_arrays(model, speed)
    np.savez(path, **arrays)
    out.say(f"exported {model.name} at {speed:g} rad/s: {model.n_dof} DOF, "
            f"{model.n_rotors} rotor(s), {len(model.unbalance)} unbalance(s); arrays "
            + ", ".join(arrays))
    out.wrote(path, "matrices (NumPy .npz)")
    return out.done()
