"""Severity estimation on recordings of the time-domain twin (docs/studies.md).

Each case is a recording of the integrator's own stepper (Craig–Bampton + Newmark,
:func:`rotor_twin.estimation.recording.twin_recording`) with fault parameters the estimator
is not told — the fault is injected with the case's values through the twin's fault
command, the estimator's model is the rotor file as it stands (rub 80 µm, 1e9 N/m, friction
0.15; crack a/D 0.4; unbalance of the file) — held at three steady speeds, with white
measurement noise on every probe sample. The estimator (harmonic balance of the full FE
model, least squares, :mod:`rotor_twin.estimation.severity`) reports each parameter with its
95 % interval; the table says whether the truth lies inside and the error of the estimate.

Usage: .venv/bin/python scripts/estimation_study.py [--jobs 2] [--only rub,crack,unbalance]
       [--json out.json] [--write]   (--write: the table into docs/studies.md)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "studies.md"
BEGIN, END = "<!-- estimation:begin -->", "<!-- estimation:end -->"
NOISE_M = 1.0e-6  # rms per probe sample at 10 kHz
HOLD_S = 2.0

#: (name, kind, truth, speeds rad/s); rub friction and unbalance phases in the truth too
CASES = [
    ("rub-1", "rub", {"clearance_m": 6.5e-5, "contact_stiffness_n_per_m": 1.6e9,
                      "friction": 0.10}, (420.0, 460.0, 500.0)),
    ("rub-2", "rub", {"clearance_m": 9.0e-5, "contact_stiffness_n_per_m": 6.0e8,
                      "friction": 0.20}, (420.0, 460.0, 500.0)),
    ("rub-3", "rub", {"clearance_m": 7.5e-5, "contact_stiffness_n_per_m": 1.2e9,
                      "friction": 0.25}, (420.0, 460.0, 500.0)),
    ("rub-4", "rub", {"clearance_m": 5.5e-5, "contact_stiffness_n_per_m": 2.5e9,
                      "friction": 0.12}, (420.0, 460.0, 500.0)),
    ("crack-1", "crack", {"depth_ratio": 0.2}, (300.0, 380.0, 450.0)),
    ("crack-2", "crack", {"depth_ratio": 0.3}, (300.0, 380.0, 450.0)),
    ("crack-3", "crack", {"depth_ratio": 0.45}, (300.0, 380.0, 450.0)),
    ("unbalance-1", "unbalance", {"8": (7.0e-3, 40.0), "24": (3.0e-2, -110.0)},
     (300.0, 450.0)),
    ("unbalance-2", "unbalance", {"8": (1.2e-2, 150.0), "24": (5.0e-2, 20.0)},
     (300.0, 450.0)),
    ("unbalance-3", "unbalance", {"8": (3.0e-3, -60.0), "24": (2.0e-2, 75.0)},
     (300.0, 450.0)),
]


def file_model():
    from rotor_twin.io.rotor_file import load_model
    from rotor_twin.paths import default_case

    return load_model(default_case("two_span.yaml"))


def machine_with_unbalance(planes: dict[str, tuple[float, float]]):
    """The rotor file with its unbalance replaced by ``planes`` (node: (m·r, phase deg))."""
    from rotor_twin.io.rotor_file import parse_rotor_dict, yaml_load
    from rotor_twin.model.assembly import build_model
    from rotor_twin.paths import default_case

    path = default_case("two_span.yaml")
    raw = yaml_load(Path(path).read_text())
    raw["unbalances"] = [{"node": int(n), "mr_kg_m": mr, "phase_deg": ph}
                         for n, (mr, ph) in planes.items()]
    return build_model(parse_rotor_dict(raw, f"{path} (machine)"))


def run_case(case: tuple, seed: int, noise_m: float = NOISE_M, hold_s: float = HOLD_S
             ) -> list[dict]:
    """Record, estimate, score: one row per estimated parameter."""
    from rotor_twin.estimation import estimate_fault, estimate_unbalance, order_vectors
    from rotor_twin.estimation.recording import twin_recording

    name, kind, truth, speeds = case
    model = file_model()
    t0 = time.perf_counter()
    if kind == "unbalance":
        rec = twin_recording(machine_with_unbalance(truth), speeds, hold_s=hold_s,
                             noise_m=noise_m, seed=seed)
    else:
        rec = twin_recording(model, speeds, fault=kind, values=truth, hold_s=hold_s,
                             noise_m=noise_m, seed=seed)
    t1 = time.perf_counter()
    orders = (1.0,) if kind == "unbalance" else (1.0, 2.0, 3.0)
    ov = order_vectors(rec.t, rec.shaft_angle_rad, rec.speed_rad_s, rec.data, rec.probes,
                       orders)
    if kind == "unbalance":
        est = estimate_unbalance(model, ov, list(truth))
        truths = {}
        for node, (mr, ph) in truth.items():
            truths[f"mr_kg_m@{node}"] = mr
            truths[f"phase_deg@{node}"] = ph
    else:
        est = estimate_fault(model, ov, kind)
        truths = dict(truth)
    t2 = time.perf_counter()
    rows = []
    for p in est.parameters:
        v = truths[p.name]
        if p.name.startswith("phase_deg"):
            d = (p.value - v + 180.0) % 360.0 - 180.0
            inside = abs(d) <= 0.5 * (p.high - p.low)
            err = f"{d:+.2f} deg"
        else:
            inside = p.contains(v)
            err = f"{100.0 * (p.value - v) / v:+.1f} %"
        rows.append({"case": name, "parameter": p.name, "truth": v, "estimate": p.value,
                     "low": p.low, "high": p.high, "inside": bool(inside), "error": err,
                     "start": _start(model, kind, p.name), "chi2": est.chi2_reduced,
                     "speeds": list(ov.speeds_rad_s), "record_s": t1 - t0,
                     "estimate_s": t2 - t1})
    return rows


def _start(model, kind: str, pname: str) -> float:
    """The rotor file's value the estimator starts from (it is told nothing else)."""
    if kind == "unbalance":
        return float("nan")
    spec = next(s for s in model.fault_specs if s.name == kind)
    return float(spec.params[pname])


def _fmt(x: float, name: str) -> str:
    if name.startswith("phase"):
        return f"{x:.1f}"
    return f"{x:.4g}"


def table(rows: list[dict]) -> str:
    out = ["| case | parameter | truth | file's value (start) | estimate | 95 % interval | "
           "error | truth inside | χ²/dof |", "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        n = r["parameter"]
        start = "–" if not np.isfinite(r["start"]) else _fmt(r["start"], n)
        out.append(f"| {r['case']} | {n} | {_fmt(r['truth'], n)} | {start} | "
                   f"{_fmt(r['estimate'], n)} | [{_fmt(r['low'], n)}, {_fmt(r['high'], n)}] | "
                   f"{r['error']} | {'yes' if r['inside'] else '**no**'} | {r['chi2']:.3g} |")
    k = sum(r["inside"] for r in rows)
    out.append("")
    out.append(f"Truth inside the 95 % interval: {k} of {len(rows)} parameters.")
    return "\n".join(out)


def write_doc(text: str) -> None:
    doc = DOC.read_text()
    block = f"{BEGIN}\n{text}\n{END}"
    if BEGIN in doc:
        a, rest = doc.split(BEGIN, 1)
        _, b = rest.split(END, 1)
        DOC.write_text(a + block + b)
    else:
        DOC.write_text(doc.rstrip("\n") + "\n\n### Estimation on recordings of the twin\n\n"
                       + block + "\n")


def _job(args: tuple) -> list[dict]:
    return run_case(*args)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", default="", help="comma list of kinds or case names")
    ap.add_argument("--json", type=Path)
    ap.add_argument("--write", action="store_true", help="write the table into docs/studies.md")
    args = ap.parse_args()
    only = {s for s in args.only.split(",") if s}
    cases = [c for c in CASES if not only or c[0] in only or c[1] in only]
    jobs = [(c, 100 + i) for i, c in enumerate(CASES) if c in cases]
    t0 = time.perf_counter()
    if args.jobs > 1:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(args.jobs) as ex:
            results = list(ex.map(_job, jobs))
    else:
        results = [_job(j) for j in jobs]
    rows = [r for rs in results for r in rs]
    wall = time.perf_counter() - t0
    text = table(rows)
    rec = sum(rs[0]["record_s"] for rs in results)
    est = sum(rs[0]["estimate_s"] for rs in results)
    text += (f" Measurement noise {NOISE_M * 1e6:g} µm rms per sample (10 kHz), "
             f"{HOLD_S:g} s held per speed; recording {rec:.0f} s and estimation {est:.0f} s "
             f"in all (wall, {len(jobs)} cases, {args.jobs} processes, {wall:.0f} s).")
    print(text)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1, default=float) + "\n")
    if args.write:
        write_doc(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
