"""``rotor-twin export``: the model's matrices to a NumPy .npz file."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rotor_twin.cli.common import (
    add_case_argument,
    add_speed_arguments,
    load_case,
    speed_from_args,
)
from rotor_twin.model.assembly import RotorModel


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="write M, K, C, G, DOF names and unbalances to .npz",
                       description="M q'' + (C + Σ_j Ω_j G_j) q' + K q = f with "
                       "Ω_j = speed_ratios[j]·Ω (SI units); speed-dependent bearings at "
                       "--speed/--rpm (default: the file's default speed).")
    add_case_argument(p)
    add_speed_arguments(p)
    p.add_argument("--out", required=True, metavar="FILE.npz", help="output file")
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
    model = load_case(args.case)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    np.savez(out, **export_arrays(model, speed_from_args(args, model)))
    print(f"wrote {out}: {model.n_dof} DOF, {model.n_rotors} rotor(s), "
          f"{len(model.unbalance)} unbalance(s)")
    return 0
