"""``rotor-twin export``: the model's matrices to a NumPy .npz file."""

from __future__ import annotations

import argparse

import numpy as np

from rotor_twin.cli.common import add_case_argument, load_case
from rotor_twin.cli.output import VerbOutput
from rotor_twin.model.assembly import RotorModel


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export", help="write M, K, C, G, DOF names and unbalances to .npz",
                       description="M q'' + (C + Σ_j Ω_j G_j) q' + K q = f with "
                       "Ω_j = speed_ratios[j]·Ω (SI units).")
    add_case_argument(p)
    p.add_argument("--out", required=True, metavar="FILE.npz",
                   help="output file (its folder must exist)")
    p.set_defaults(func=run)


def export_arrays(model: RotorModel) -> dict[str, np.ndarray]:
    """The arrays written by ``rotor-twin export`` (unbalance nodes are user numbers)."""
    unb = model.unbalance.copy()
    if unb.size:
        unb[:, 0] = [float(model.node_labels[int(i)]) for i in unb[:, 0]]
    return {
        "M": model.M, "K": model.K, "C": model.C, "G": model.G,
        "speed_ratios": model.speed_ratios,
        "dofs": np.array(model.dof_names),
        "node_z": model.node_z,
        "unbalance": unb,
    }


def run(args: argparse.Namespace) -> int:
    out = VerbOutput("export")
    if not args.out.endswith(".npz"):
        args.out += ".npz"  # what np.savez would do silently: say it in the summary
    path = out.file(args.out, "--out")
    model = load_case(args.case)
    arrays = export_arrays(model)
    np.savez(path, **arrays)
    out.say(f"exported {model.name}: {model.n_dof} DOF, {model.n_rotors} rotor(s), "
            f"{len(model.unbalance)} unbalance(s); arrays " + ", ".join(arrays))
    out.wrote(path, "matrices (NumPy .npz)")
    return out.done()
