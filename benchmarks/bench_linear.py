"""Benchmark of the linear analyses on the two-span rotor (not a test).

Times model assembly, modes at 450 rad/s, a 1000-point unbalance sweep
(modal pencil fast path and batched direct solves) and a 21-speed Campbell
diagram, and prints them beside ROSS 2.3.0's figures from the peer study.

    MPLBACKEND=Agg PYTHONPATH=$PWD/src/rotor_twin python benchmarks/bench_linear.py
"""

from __future__ import annotations

import os

# One BLAS thread: on the shared 2-core machine, threaded BLAS oversubscribes and the
# small (240x240) eigenproblems run 3-10x slower. Override by setting the variables.
for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from rotor_twin.analysis.campbell import campbell  # noqa: E402
from rotor_twin.analysis.modes import complex_modes  # noqa: E402
from rotor_twin.analysis.unbalance import unbalance_response  # noqa: E402
from rotor_twin.io.rotor_file import load_model  # noqa: E402

CASE = Path(__file__).resolve().parents[1] / "config" / "two_span.yaml"

# ROSS 2.3.0 on these machines (docs/peer-figures.md)
ROSS = {
    "modes at 450 rad/s": "0.16-0.33 s (run_modal, dense)",
    "unbalance sweep, 1000 speeds (modal pencil)": "6.3-12 s (1001 speeds)",
    "unbalance sweep, 1000 speeds (direct LU)": "6.3-12 s (1001 speeds)",
    "Campbell, 21 speeds": "4.8-6.6 s (21 speeds x 12 freq.)",
    "model assembly": "0.06-0.1 s (build)",
}


def best_of(fn, repeat: int = 3) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> None:
    load_model(CASE)  # warm imports and BLAS
    rows = []
    t, model = best_of(lambda: load_model(CASE))
    rows.append(("model assembly", t, f"{model.n_dof} DOF"))
    complex_modes(model, 450.0)
    t, m = best_of(lambda: complex_modes(model, 450.0))
    rows.append(("modes at 450 rad/s", t, f"first {m.natural_frequency_rad_s[0]:.2f} rad/s"))
    speeds = np.linspace(0.0, 1000.0, 1000)
    t, u = best_of(lambda: unbalance_response(model, speeds, method="modal"))
    (s, a), = u.peaks("24", "x")
    rows.append(("unbalance sweep, 1000 speeds (modal pencil)", t,
                 f"node 24 peak {a:.4e} m at {s:.2f} rad/s"))
    t, d = best_of(lambda: unbalance_response(model, speeds, method="direct"), repeat=2)
    err = np.abs(d.response - u.response).max() / np.abs(d.response).max()
    rows.append(("unbalance sweep, 1000 speeds (direct LU)", t, f"max rel. diff {err:.1e}"))
    t, c = best_of(lambda: campbell(model, np.linspace(0.0, 1000.0, 21), 12), repeat=1)
    crit = ", ".join(f"{x.speed_rad_s:.2f}" for x in c.critical_speeds)
    rows.append(("Campbell, 21 speeds", t, f"12 modes tracked; criticals {crit}"))

    w = max(len(r[0]) for r in rows)
    print(f"{'task':<{w}}  {'rotor_twin':>10}  {'ROSS 2.3.0 (peer study)':<34} result")
    for name, t, note in rows:
        print(f"{name:<{w}}  {t:9.3f}s  {ROSS.get(name, '-'):<34} {note}")


if __name__ == "__main__":
    main()
