"""Cost of one fault-kernel call (what the Newmark loop pays per step and
fault) and of the array evaluation over one HB period. Prints figures only."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from numba import njit
from rotor_twin.faults import build_faults, fault_eval
from rotor_twin.model.assembly import load_model

CONFIG = Path(__file__).resolve().parents[1] / "config"


@njit(cache=True)
def _loop(kind, params, q, qd, speed, n, f, J, Jd):
    s = 0.0
    for k in range(n):
        q[0] += 1e-12  # keep the compiler from hoisting the call
        fault_eval(kind, params, q, qd, 0.001 * k, speed, f, J, Jd)
        s += f[0]
    return s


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


if __name__ == "__main__":
    main()
