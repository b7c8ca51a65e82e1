"""Cost of one fault-kernel call (what the Newmark loop pays per step and
fault), of the array evaluation over one HB period, and of the compiled HB
fault-field pass (aft_compiled) for the dual rotor's partial rub with the
cell-averaged arc window over 256 AFT samples. Prints figures only."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from numba import njit
from rotor_twin.faults import build_faults, fault_eval
from rotor_twin.faults import kernels as _kernels_module
from rotor_twin.faults.kernels import RUB_CELL, RUB_DELTA
from rotor_twin.io.rotor_file import load_model
from rotor_twin.numba_cache import drop_stale
from rotor_twin.solvers.harmonic_balance.aft import fault_fields

CONFIG = Path(__file__).resolve().parents[1] / "config"


@njit(cache=True)
def _loop(kind, params, q, qd, speed, n, f, J, Jd):
    s = 0.0
    for k in range(n):
        q[0] += 1e-12  # keep the compiler from hoisting the call
        fault_eval(kind, params, q, qd, 0.001 * k, speed, f, J, Jd)
        s += f[0]
    return s


drop_stale(__file__, _loop, [_kernels_module.__file__])  # _loop inlines fault_eval


def bench(fault, q, qd, speed, n=2_000_000):
    f = np.zeros(fault.n_local)
    J = np.zeros((fault.n_local, fault.n_local))
    Jd = np.zeros_like(J)
    _loop(fault.kind_code, fault.params, q.copy(), qd, speed, 10, f, J, Jd)
    t = time.perf_counter()
    _loop(fault.kind_code, fault.params, q.copy(), qd, speed, n, f, J, Jd)
    per_call = (time.perf_counter() - t) / n
    Q = np.tile(q, (256, 1))
    Qd = np.tile(qd, (256, 1))
    fault.evaluate(Q, Qd, np.zeros(256), np.full(256, speed))
    t = time.perf_counter()
    for _ in range(200):
        fault.evaluate(Q, Qd, np.zeros(256), np.full(256, speed))
    per_period = (time.perf_counter() - t) / 200
    print(f"{fault.kind:12s} kernel call {per_call * 1e9:8.1f} ns   "
          f"evaluate(N=256) {per_period * 1e6:8.1f} us")


def bench_hb_cell(fault, speed, n_samples=256, repeats=3000):
    """``fault_fields`` (the compiled HB residual's fault pass) for one fault over
    one period of an elliptic forward orbit (0.6 to 1.6 times the clearance:
    in contact over part of the orbit, like the dual rotor's steady states),
    window averaged over each sample's cell (cell = period / n_samples)."""
    delta = fault.params[RUB_DELTA]
    t = 2 * np.pi * np.arange(n_samples) / n_samples
    a, b = 1.6 * delta, 0.6 * delta
    x = np.stack([a * np.cos(t), b * np.sin(t), -a * speed * np.sin(t),
                  b * speed * np.cos(t)], axis=1)
    params = fault.params.copy()[None, :]
    params[0, RUB_CELL] = 2 * np.pi / (speed * n_samples)
    args = (np.array([fault.kind_code]), params, np.array([[0, 1]]), np.array([2]),
            np.zeros((1, n_samples)), np.array([speed]), x, 2)
    out = fault_fields(*args)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fault_fields(*args)
        best = min(best, time.perf_counter() - t0)
    in_contact = np.mean(np.any(out != 0.0, axis=1))
    print(f"{fault.kind:12s} HB fault fields, cell-averaged window, N={n_samples}: "
          f"{best * 1e6:6.2f} us = {best / n_samples * 1e9:5.1f} ns/sample "
          f"(min of {repeats}; {in_contact:.0%} of the samples in contact)")


def main() -> None:
    two = load_model(CONFIG / "two_span.yaml")
    for fault in build_faults(two, overrides={n.name: {"active": True}
                                              for n in two.fault_specs}):
        n = fault.n_local
        q = np.full(n, 6e-5)
        qd = np.full(n, 1e-2)
        bench(fault, q, qd, 450.0)
    dual = load_model(CONFIG / "dual_rotor.yaml")
    pr, = build_faults(dual, overrides={"partial_rub": {"active": True}})
    bench(pr, np.array([2e-4, 1.5e-4]), np.array([1e-2, 1e-2]), 140.0)
    bench_hb_cell(pr, 140.0)


if __name__ == "__main__":
    main()
