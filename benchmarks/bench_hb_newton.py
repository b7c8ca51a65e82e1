"""Compiled Newton loop against the Python loop: cold HB steady states of the dual rotor.

Run:  PYTHONPATH=src/rotor_twin python benchmarks/bench_hb_newton.py [n]
The dual rotor's partial rub (kc = 1e6 N/m), 25 terms on the 1-D base ω1/5
(98 real unknowns, 256 AFT samples), HB on the Craig–Bampton model (10 modes).
Per speed: best and median of ``n`` (200) cold solves (condensation at a new
speed + Newton, no stability) and of Newton alone from the linear response,
with ``HarmonicBalanceProblem.compiled_newton`` on and off, interleaved so that
the load of the shared machine hits both alike (each path also runs with the
other's data in the caches: back to back alone, both are a little faster); and
the largest relative difference of the two solutions at one speed.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from rotor_twin.io.rotor_file import load_model
from rotor_twin.solvers.harmonic_balance.api import problem_for, resolve_faults
from rotor_twin.solvers.harmonic_balance.harmonics import box, collapse_to_one_frequency
from rotor_twin.solvers.harmonic_balance.solve import NewtonOptions

ROOT = Path(__file__).resolve().parents[1]


def main(n: int = 200) -> None:
    model = load_model(ROOT / "config" / "dual_rotor.yaml")
    _, objs = resolve_faults(model, ["partial_rub"],
                             {"partial_rub": {"contact_stiffness_n_per_m": 1e6}})
    hset = collapse_to_one_frequency(box((3, 3), (1.0, 1.4)))
    prob = problem_for(model, objs, hset, 10)
    opt = NewtonOptions()
    print(f"dual rotor, {hset.n_harmonics} terms, {prob.n_unknowns} unknowns, "
          f"{hset.n_samples} samples, CMS-10; best / median of {n} (µs)")
    print(f"{'speed':>7s} {'cold solve: Python':>19s} {'compiled':>15s} {'ratio':>6s} "
          f"{'Newton: Python':>17s} {'compiled':>15s} {'ratio':>6s} {'its':>4s} {'rel diff':>9s}")
    for w in (100.0, 200.0, 320.0):
        for flag in (True, False):  # compile / warm both paths
            prob.compiled_newton = flag
            prob.solve(w * 0.999, stability=False)
        cold = {True: [], False: []}
        newton = {True: [], False: []}
        sols = {}
        for k in range(n):
            ws = w * (1 + 1e-7 * (k + 1))
            for flag in (True, False):
                prob.compiled_newton = flag
                t0 = time.perf_counter()
                sols[flag] = prob.solve(ws * (1 + 1e-9 * flag), stability=False)
                cold[flag].append(time.perf_counter() - t0)
                lin = prob.cache.get(ws * (1 + 1e-9 * flag))
                z0 = prob.pack(lin.Q_lin_nl)
                t0 = time.perf_counter()
                prob.newton(z0, ws, lin, opt)
                newton[flag].append(time.perf_counter() - t0)
        for flag in (True, False):  # the same speed for the comparison
            prob.compiled_newton = flag
            sols[flag] = prob.solve(w * 1.0001, stability=False)
        prob.compiled_newton = True
        a, b = sols[True].Q_nl, sols[False].Q_nl
        diff = np.abs(a - b).max() / np.abs(b).max()

        def fmt(t):
            return f"{min(t) * 1e6:7.1f} /{np.median(t) * 1e6:6.1f}"

        print(f"{w:7.0f} {fmt(cold[False]):>19s} {fmt(cold[True]):>15s} "
              f"{min(cold[False]) / min(cold[True]):6.2f} {fmt(newton[False]):>17s} "
              f"{fmt(newton[True]):>15s} {min(newton[False]) / min(newton[True]):6.2f} "
              f"{sols[True].iterations:4d} {diff:9.1e}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200)
