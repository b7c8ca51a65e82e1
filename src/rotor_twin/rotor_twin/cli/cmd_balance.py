"""``rotor-twin balance``: correction masses and angles at chosen balance planes.

From measured 1× vectors (``--measured FILE.yaml``) or from 1× vectors measured in the Newmark
simulation of the rotor file's unbalance (``--simulate``), by least squares with the model's
influence coefficients; with trial-weight runs (in the file, or simulated with ``--simulate``)
also by the classical influence-coefficient method, side by side.

Measurement file (amplitudes in m 0-peak, phases in degrees, ``x = A cos(Ωt + φ)``)::

    initial:
      - {speed_rad_s: 300, probe: n24_x, amplitude_m: 4.1e-5, phase_deg: 12}
      - ...
    trials:                      # optional: one run per plane with a trial weight added
      - plane: 9
        mr_kg_m: 0.02
        phase_deg: 0
        readings: [{speed_rad_s: 300, probe: n24_x, amplitude_m: ..., phase_deg: ...}, ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from rotor_twin.analysis.balancing import (
    Correction,
    OneX,
    measure_one_x,
    model_correction,
    solve_correction,
    trial_influence,
    weight_row,
    with_unbalance,
)
from rotor_twin.cli.common import add_case_argument, check_speed, load_case, write_json
from rotor_twin.errors import UserError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("balance", help="balance weights from measured 1x vectors",
                       description="Correction masses and angles at the chosen planes that "
                       "minimise the 1x response over the probes and speeds (least squares). "
                       "Angles in the rotor file's unbalance convention (phase_deg).")
    add_case_argument(p)
    p.add_argument("--planes", required=True, metavar="N1,N2",
                   help="balance planes (user node numbers)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--measured", metavar="FILE.yaml",
                     help="measured 1x vectors (initial run, optional trial runs)")
    src.add_argument("--simulate", action="store_true",
                     help="measure the 1x vectors in the Newmark simulation of the rotor "
                          "file's unbalance (initial and one trial run per plane), then "
                          "check the correction in the simulation")
    p.add_argument("--speeds", metavar="W1,W2",
                   help="with --simulate: the speeds (rad/s) to measure at "
                        "(default: the rotor file's default speed)")
    p.add_argument("--probes", metavar="P1,P2", help="probes to use (default: all)")
    p.add_argument("--trial-mr", type=float, default=None, metavar="KG_M",
                   help="with --simulate: trial weight m*r (kg m; default: 50 %% of the "
                        "file's largest unbalance)")
    p.add_argument("--radius", type=float, metavar="M",
                   help="balance radius (m): also print the correction masses (kg)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=run)


def _vector_table(rows: list, where: str) -> tuple[list[float], list[str], dict]:
    if not isinstance(rows, list) or not rows:
        raise UserError(f"{where}: must be a non-empty list of readings")
    got = {}
    for k, r in enumerate(rows):
        w = f"{where}[{k}]"
        if not isinstance(r, dict):
            raise UserError(f"{w}: a reading is a mapping (speed_rad_s, probe, amplitude_m, "
                            f"phase_deg)")
        try:
            s, pr = float(r["speed_rad_s"]), str(r["probe"])
            a, ph = float(r["amplitude_m"]), float(r.get("phase_deg", 0.0))
        except (KeyError, TypeError, ValueError) as exc:
            raise UserError(f"{w}: needs speed_rad_s, probe, amplitude_m, phase_deg "
                            f"({exc})") from None
        if not (np.isfinite(a) and np.isfinite(ph) and np.isfinite(s) and a >= 0 and s > 0):
            raise UserError(f"{w}: amplitude must be >= 0, speed > 0, all finite")
        if (s, pr) in got:
            raise UserError(f"{w}: probe {pr} at {s:g} rad/s is given twice")
        got[(s, pr)] = a * np.exp(1j * np.radians(ph))
    speeds = sorted({s for s, _ in got})
    probes = list(dict.fromkeys(p for _, p in got))
    return speeds, probes, got


def _one_x(rows: list, where: str, speeds=None, probes=None) -> OneX:
    s, p, got = _vector_table(rows, where)
    speeds, probes = speeds or s, probes or p
    V = np.zeros((len(speeds), len(probes)), dtype=complex)
    for i, w in enumerate(speeds):
        for j, pr in enumerate(probes):
            if (w, pr) not in got:
                raise UserError(f"{where}: no reading of probe {pr} at {w:g} rad/s "
                                f"(every probe at every speed is needed)")
            V[i, j] = got[(w, pr)]
    return OneX(np.array(speeds), probes, V)


def read_measurements(path: str) -> tuple[OneX, list[tuple[str, complex, OneX]]]:
    from rotor_twin.io.rotor_file import yaml_load

    p = Path(path)
    if not p.is_file():
        raise UserError(f"measurement file {path!r} does not exist")
    data = yaml_load(p.read_text())
    if not isinstance(data, dict) or "initial" not in data:
        raise UserError(f"{path}: needs initial: (a list of 1x readings)")
    initial = _one_x(data["initial"], f"{path}: initial")
    trials = []
    for k, t in enumerate(data.get("trials") or []):
        w = f"{path}: trials[{k}]"
        if not isinstance(t, dict) or "plane" not in t or "mr_kg_m" not in t:
            raise UserError(f"{w}: needs plane, mr_kg_m, phase_deg and readings")
        T = float(t["mr_kg_m"]) * np.exp(1j * np.radians(float(t.get("phase_deg", 0.0))))
        run = _one_x(t.get("readings"), f"{w}.readings", list(initial.speeds_rad_s),
                     initial.probes)
        trials.append((str(t["plane"]), T, run))
    return initial, trials


def _table(c: Correction, radius: float | None) -> str:
    lines = [f"  {'plane':>6} {'m*r (kg m)':>12} {'angle (deg)':>12}"
             + (f" {'mass (kg)':>10}" if radius else "")]
    for k, n in enumerate(c.planes):
        line = f"  {n:>6} {c.mr_kg_m[k]:12.4e} {c.angle_deg[k]:12.1f}"
        if radius:
            line += f" {c.mass_kg(radius)[k]:10.4f}"
        lines.append(line)
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    model = load_case(args.case)
    planes = [t.strip() for t in args.planes.split(",") if t.strip()]
    for n in planes:
        weight_row(model, n, 1.0, 0.0)  # names a bad node
    probes = [t.strip() for t in args.probes.split(",")] if args.probes else None
    if args.radius is not None and not args.radius > 0:
        raise UserError(f"--radius must be > 0 m, got {args.radius}")
    check = None
    if args.simulate:
        speeds = ([float(t) for t in args.speeds.split(",")] if args.speeds
                  else [model.default_speed_rad_s])
        for w in speeds:
            check_speed(w, model)
            if w <= 0:
                raise UserError("--speeds must be > 0 rad/s")
        if model.unbalance.size == 0:
            raise UserError(f"{model.source}: --simulate needs unbalances in the rotor file")
        initial = measure_one_x(model, speeds, probes)
        mr = args.trial_mr or 0.5 * float(np.max(model.unbalance[:, 1]))
        trials = []
        for k, n in enumerate(planes):
            ph = 90.0 * k
            run_k = measure_one_x(with_unbalance(model, weight_row(model, n, mr, ph)),
                                  speeds, initial.probes)
            trials.append((n, mr * np.exp(1j * np.radians(ph)), run_k))
    else:
        if args.speeds or args.trial_mr:
            raise UserError("--speeds and --trial-mr go with --simulate")
        initial, trials = read_measurements(args.measured)
        if probes:
            keep = [initial.probes.index(p) for p in probes if p in initial.probes]
            initial = OneX(initial.speeds_rad_s, [initial.probes[i] for i in keep],
                           initial.vectors[:, keep])
            trials = [(n, T, OneX(r.speeds_rad_s, initial.probes, r.vectors[:, keep]))
                      for n, T, r in trials]
    corr = model_correction(model, initial, planes)
    ic = None
    if trials:
        got = [n for n, _, _ in trials]
        if sorted(got) != sorted(planes):
            raise UserError(f"the trial runs are in planes {got}; --planes is {planes}")
        order = [got.index(n) for n in planes]
        A = trial_influence(initial, [(trials[i][1], trials[i][2]) for i in order])
        ic = solve_correction(A, initial, planes, "influence_coefficients")
    if args.simulate:
        after = measure_one_x(with_unbalance(model, corr.unbalance_rows(model)),
                              initial.speeds_rad_s, initial.probes)
        check = after.rms_per_speed() / initial.rms_per_speed()
    if args.json:
        out = {"speeds_rad_s": initial.speeds_rad_s, "probes": initial.probes,
               "initial_rms_m": initial.rms(), "model": corr.to_dict(args.radius)}
        if ic is not None:
            out["influence_coefficients"] = ic.to_dict(args.radius)
        if check is not None:
            out["simulated_residual_ratio_per_speed"] = check
        write_json(out, None)
        return 0
    print(f"balance {model.name}: planes {', '.join(planes)}; {len(initial.probes)} probes "
          f"x {len(initial.speeds_rad_s)} speeds "
          f"({', '.join(f'{w:g}' for w in initial.speeds_rad_s)} rad/s); initial 1x RMS "
          f"{initial.rms() * 1e6:.2f} um")
    print(f"model-based correction (influence matrix condition {corr.condition:.3g}):")
    print(_table(corr, args.radius))
    pr = np.sqrt(np.mean(np.abs(corr.predicted_residual) ** 2))
    print(f"  predicted residual 1x RMS {pr * 1e6:.2f} um ({100 * pr / initial.rms():.1f} %)")
    if ic is not None:
        print("influence-coefficient correction (trial-weight runs):")
        print(_table(ic, args.radius))
        diff = np.abs(ic.weights - corr.weights) / np.abs(corr.weights).max()
        print(f"  difference to the model-based weights: {100 * diff.max():.1f} % of the "
              f"largest")
    if check is not None:
        print("correction applied in the simulation: residual 1x / initial = "
              + ", ".join(f"{100 * r:.1f} % at {w:g} rad/s"
                          for r, w in zip(check, initial.speeds_rad_s, strict=True)))
    return 0
