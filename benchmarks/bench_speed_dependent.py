"""Benchmark: what speed-dependent bearings cost (not a test).

config/two_span_fluid_film.yaml (the two-span rotor, right rotor on two short-bearing
films tabled over speed) against the same rotor frozen at 450 rad/s (the tables replaced
by their constant coefficients there, ``model.at_speed(450)``), in one run, side by side:

- a Campbell diagram (51 speeds × 8 modes, undamped, critical speeds refined);
- a 1000-point unbalance sweep (modal pencil; with tables plus the exact low-rank
  correction per speed);
- a 200-point rub sweep by harmonic balance (fixed speeds 100–1000 rad/s, H = 3, exact
  condensation), and the same on the Craig–Bampton CMS-10 model (``n_modes=10``);
- the undamped critical-speed map (61 stiffnesses);
- the running twin's stepper through a 400 -> 500 rad/s ramp (1 s at 10 kHz), the table
  bearings taken anew every 0.5 % of speed (the real-time budget is 1 s).

    MPLBACKEND=Agg PYTHONPATH=$PWD/src/rotor_twin python benchmarks/bench_speed_dependent.py
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from rotor_twin.analysis.campbell import campbell  # noqa: E402
from rotor_twin.analysis.critical_map import critical_speed_map  # noqa: E402
from rotor_twin.analysis.unbalance import unbalance_response  # noqa: E402
from rotor_twin.io.rotor_file import load_model  # noqa: E402
from rotor_twin.solvers.harmonic_balance import api  # noqa: E402

CASE = Path(__file__).resolve().parents[1] / "config" / "two_span_fluid_film.yaml"


def best_of(fn, repeat: int = 2) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def rub_sweep(model, n_modes=None):
    api._PROBLEMS.clear()
    api._SOLUTIONS.clear()
    return api.run_up(model, np.linspace(100.0, 1000.0, 200), ["rub"], node=24,
                      n_modes=n_modes)


def twin_ramp(model):
    """The running twin's stepper (CMS-20 + compiled Newmark) through a 100 rad/s² ramp,
    in 10 blocks of 1000 samples: with tables the bearings are taken anew every 0.5 %."""
    from rotor_twin.solvers.twin_simulation import TwinSimulation

    sim = TwinSimulation(model, initial_speed_rad_s=400.0, sample_rate_hz=10_000.0)
    sim.command_speed(500.0, 100.0)
    t = time.perf_counter()
    blocks = [sim.step_block(1000) for _ in range(10)]
    sim.wall_s = time.perf_counter() - t
    sim.blocks = blocks
    return sim


def main() -> None:
    t_load = time.perf_counter()
    table = load_model(CASE)
    t_load = time.perf_counter() - t_load
    frozen = table.at_speed(450.0)
    rub_sweep(frozen)  # compiled HB kernels loaded before timing
    rows = []
    speeds = np.linspace(50.0, 1000.0, 51)
    for label, fn in [
        ("Campbell, 51 speeds x 8 modes", lambda m: campbell(m, speeds, 8)),
        ("unbalance sweep, 1000 speeds", lambda m: unbalance_response(
            m, np.linspace(50.0, 1000.0, 1000))),
        ("rub sweep, 200 fixed speeds (HB, exact)", rub_sweep),
        ("rub sweep, 200 fixed speeds (HB, CMS-10)", lambda m: rub_sweep(m, 10)),
        ("critical-speed map, 61 stiffnesses", lambda m: critical_speed_map(m)),
        ("twin integrator, 1 s at 10 kHz, ramp 400->500", twin_ramp),
    ]:
        t_const, r_const = best_of(lambda fn=fn: fn(frozen))
        t_tab, r_tab = best_of(lambda fn=fn: fn(table))
        rows.append((label, t_tab, t_const, _note(r_tab, r_const)))
    w = max(len(r[0]) for r in rows)
    print(f"model load with the film tables (2 x 39 speeds, static equilibria): "
          f"{t_load:.3f} s")
    print(f"{'task':<{w}}  {'tables':>9}  {'constant':>9}  {'ratio':>6}  result (tables | "
          "constant)")
    for name, a, b, note in rows:
        print(f"{name:<{w}}  {a:8.3f}s  {b:8.3f}s  {a / b:6.2f}  {note}")


def _note(a, b) -> str:
    if hasattr(a, "critical_speeds") and not hasattr(a, "crossings"):
        fa = [f"{c.speed_rad_s:.1f}" for c in a.critical_speeds[:4]]
        fb = [f"{c.speed_rad_s:.1f}" for c in b.critical_speeds[:4]]
        return f"criticals {', '.join(fa)} | {', '.join(fb)}"
    if hasattr(a, "peaks"):
        (sa, aa), *_ = a.peaks("24") or [(np.nan, np.nan)]
        (sb, ab), *_ = b.peaks("24") or [(np.nan, np.nan)]
        return f"node 24 peak {aa * 1e6:.1f} µm at {sa:.1f} | {ab * 1e6:.1f} µm at {sb:.1f}"
    if hasattr(a, "points"):
        na = sum(p.converged for p in a.points)
        nb = sum(p.converged for p in b.points)
        return (f"{na}/200 converged, max {a.amplitudes.max() * 1e6:.1f} µm | {nb}/200, "
                f"{b.amplitudes.max() * 1e6:.1f} µm")
    if hasattr(a, "blocks"):
        x = np.concatenate([blk.probes for blk in a.blocks], axis=1)
        y = np.concatenate([blk.probes for blk in b.blocks], axis=1)
        return (f"stepping {a.wall_s:.3f} | {b.wall_s:.3f} s per simulated second; "
                f"bearing speed at the end {a.stepper.bearing_speed:.1f} rad/s; "
                f"probe max {np.abs(x).max() * 1e6:.1f} | {np.abs(y).max() * 1e6:.1f} µm")
    if hasattr(a, "crossings"):
        xs = sorted(c["speed_rad_s"] for c in a.crossings)[:3]
        return f"crossings {', '.join(f'{x:.1f}' for x in xs)} rad/s"
    return ""


if __name__ == "__main__":
    main()
