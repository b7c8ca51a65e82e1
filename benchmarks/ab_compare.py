"""A/B benchmark: two checkouts of rotor_twin timed interleaved in one run, with ratios.

Run:  .venv/bin/python benchmarks/ab_compare.py --a ../ab_main --b . [--rounds 9]

    (make the other checkout with ``git worktree add --detach ../ab_main main``)

Each checkout runs in a worker process of its own (``PYTHONPATH=<checkout>/src/rotor_twin``,
this interpreter and its packages), started once and kept; the workers load their
models and compile (or load) their kernels first, then take turns: every round runs
each benchmark once in A and once in B, A first in even rounds and B first in odd
ones, so that the load of the shared machine falls on both alike. Times are CPU
seconds of the worker (``time.process_time``: a descheduled worker is not charged)
with one BLAS thread. Prints the median (and min) per benchmark, the ratio of the
medians B / A and the median of the per-round ratios (each round's B over its A,
run back to back: robust to the load drifting over the run) and the ratio of the
minima (the least disturbed runs); > 1: B slower, flagged when the median and the
paired ratio both say B is more than 5 % slower.

Benchmarks (the same inputs in both):

- ``kernel healthy``, ``kernel rub``: the compiled Newmark kernel through
  ``NewmarkIntegrator.step_block`` on the two-span rotor, Craig–Bampton 10 modes,
  100 steps a revolution at 450 rad/s, blocks of 100 steps (the live twin's size),
  without a fault and with the rub at node 12 (µs per step);
- ``twin block``: ``TwinSimulation.step_block(100)`` at 10 kHz, 20 modes, with the
  rub injected (the integrator node's library core; µs per sample);
- ``HB point``: a cold harmonic-balance steady state of the dual rotor with the
  partial rub (25 terms, 256 AFT samples, CMS-10: condensation + compiled Newton,
  no stability; ms per point, speeds 100 to 320 rad/s);
- ``HB Newton``: the compiled Newton alone at those speeds, from the linear response
  (the condensation done before; µs per solve);
- ``comparator``: the model-based comparator over 3 s of noisy probe data of the
  two-span rotor with the rub (order tracker + ``Comparator.update``; CPU ms per
  second of data).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

WORKER = r'''
import json, sys, time
from pathlib import Path
import numpy as np
root = Path(sys.argv[1]).resolve()
data_path = sys.argv[2]
from rotor_twin.io.rotor_file import load_model
from rotor_twin.faults import build_faults
from rotor_twin.solvers.stepper import NewmarkIntegrator
from rotor_twin.solvers.time_response import reduce_model
from rotor_twin.solvers.twin_simulation import TwinSimulation
from rotor_twin.solvers.harmonic_balance.api import problem_for, resolve_faults
from rotor_twin.solvers.harmonic_balance.harmonics import box, collapse_to_one_frequency
from rotor_twin.diagnosis.candidates import measurement_planes
from rotor_twin.diagnosis.comparator import Comparator
from rotor_twin.diagnosis.tracker import OrderTracker

two_span = load_model(root / "config" / "two_span.yaml")
W = 450.0
dt = 2 * np.pi / W / 100

def integrator(fault):
    faults = build_faults(two_span, ["rub"]) if fault else []
    for f in faults:
        f.active = True
    rm = reduce_model(two_span, faults, 10)
    out = two_span.probe_matrix()
    ig = NewmarkIntegrator(rm, dt, speed=W, faults=faults, output_matrix=out)
    ig.step_block(3000)  # past the start, the rub in contact
    return ig

igs = {"kernel healthy": integrator(False), "kernel rub": integrator(True)}
sim = TwinSimulation(two_span, n_modes=20, sample_rate_hz=10_000.0, initial_speed_rad_s=W)
sim.command_fault("rub", "", "inject", {})
sim.step_block(2000)
dual = load_model(root / "config" / "dual_rotor.yaml")
_, objs = resolve_faults(dual, ["partial_rub"], {"partial_rub": {"contact_stiffness_n_per_m": 1e6}})
prob = problem_for(dual, objs, collapse_to_one_frequency(box((3, 3), (1.0, 1.4))), 10)
prob.solve(99.0, stability=False)
hb_k = [0]
from rotor_twin.solvers.harmonic_balance.solve import NewtonOptions
newton_opt = NewtonOptions()
newton_at = []  # (speed, condensed linear part, start) at 12 speeds
for i in range(12):
    ws = 100.0 + 20.0 * i + 1e-3
    prob.solve(ws, stability=False)
    lin = prob.cache.get(ws)
    newton_at.append((ws, lin, prob.pack(lin.Q_lin_nl)))
planes = measurement_planes(two_span)
record = np.load(data_path) if data_path != "-" else None

def run(name):
    c = time.process_time()
    if name.startswith("kernel"):
        ig = igs[name]
        for _ in range(30):
            ig.step_block(100)
        return (time.process_time() - c) / 3000 * 1e6
    if name == "twin block":
        for _ in range(30):
            sim.step_block(100)
        return (time.process_time() - c) / 3000 * 1e6
    if name == "HB point":
        for _ in range(5):  # 12 speeds (each a new one: cold), 5 times
            for i in range(12):
                hb_k[0] += 1
                prob.solve(100.0 + 20.0 * i + 1e-6 * hb_k[0], stability=False)
        return (time.process_time() - c) / 60 * 1e3
    if name == "HB Newton":
        for _ in range(5):
            for ws, lin, z0 in newton_at:
                prob.newton(z0, ws, lin, newton_opt)
        return (time.process_time() - c) / 60 * 1e6
    if name == "comparator":
        comp = Comparator(two_span, planes)
        tracker = OrderTracker(planes, n_revs=32, step_revs=16)
        fs = float(record["fs"])
        c = time.process_time()
        for p, a, t0 in zip(record["probes"], record["angle"], record["t0"]):
            t = t0 + np.arange(p.shape[1]) / fs
            for f in tracker.push(t, p, shaft_angle_rad=a):
                comp.update(f)
        data_s = record["probes"].shape[0] * record["probes"].shape[2] / fs
        return (time.process_time() - c) / data_s * 1e3
    raise ValueError(name)

def make_record(path):
    s = TwinSimulation(two_span, n_modes=20, sample_rate_hz=10_000.0, initial_speed_rad_s=W)
    rng = np.random.default_rng(0)
    probes, angle, t0 = [], [], []
    while s.time_s < 3.0:
        b = s.step_block(100)
        probes.append(b.probes + rng.normal(0, 0.5e-6, b.probes.shape))
        angle.append(b.shaft_angle_rad)
        t0.append(b.t0_s)
        if len(probes) == 100:  # the rub from 1 s on
            s.command_fault("rub", "", "inject", {})
    np.savez(path, probes=np.array(probes), angle=np.array(angle), t0=np.array(t0), fs=10_000.0)

import rotor_twin
print(json.dumps({"ready": True, "package": str(Path(rotor_twin.__file__).parent)}), flush=True)
for line in sys.stdin:
    cmd = json.loads(line)
    if cmd["do"] == "record":
        make_record(cmd["path"])
        print(json.dumps({"ok": True}), flush=True)
    elif cmd["do"] == "load":
        record = np.load(cmd["path"])
        print(json.dumps({"ok": True}), flush=True)
    else:
        print(json.dumps({"value": run(cmd["do"])}), flush=True)
'''

BENCHES = {"kernel healthy": "µs/step", "kernel rub": "µs/step", "twin block": "µs/sample",
           "HB point": "ms/point", "HB Newton": "µs/solve", "comparator": "ms per s of data"}


class Worker:
    """One checkout's worker process (JSON lines on stdin/stdout)."""

    def __init__(self, checkout: Path, label: str) -> None:
        env = dict(os.environ, PYTHONPATH=str(checkout / "src" / "rotor_twin"),
                   OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
                   ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        env.setdefault("ROS_DOMAIN_ID", "141")
        self.label = label
        self.proc = subprocess.Popen([sys.executable, "-c", WORKER, str(checkout), "-"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                                     env=env, cwd=str(checkout))
        self.package = self._read()["package"]

    def _read(self) -> dict:
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit(f"ab_compare: worker {self.label} stopped (see its stderr above)")
        return json.loads(line)

    def ask(self, **cmd) -> dict:
        self.proc.stdin.write(json.dumps(cmd) + "\n")
        self.proc.stdin.flush()
        return self._read()

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--a", type=Path, required=True, help="checkout A (e.g. main)")
    ap.add_argument("--b", type=Path, required=True, help="checkout B (e.g. this branch)")
    ap.add_argument("--rounds", type=int, default=9)
    ap.add_argument("--only", nargs="*", choices=list(BENCHES), help="some benchmarks only")
    args = ap.parse_args()
    names = args.only or list(BENCHES)
    a, b = args.a.resolve(), args.b.resolve()
    print(f"A = {a}\nB = {b}\nstarting workers (model set-up, kernels compiled or loaded) ...",
          flush=True)
    workers = {"A": Worker(a, "A"), "B": Worker(b, "B")}
    for k, w in workers.items():
        print(f"  {k} imports rotor_twin from {w.package}")
    try:
        with tempfile.TemporaryDirectory() as tmp:
            rec = str(Path(tmp) / "record.npz")
            workers["A"].ask(do="record", path=rec)  # one record, the same for both
            for w in workers.values():
                w.ask(do="load", path=rec)
            for w in workers.values():  # a first run of each (lazy set-up)
                for name in names:
                    w.ask(do=name)
            res = {k: {n: [] for n in names} for k in workers}
            for r in range(args.rounds):
                order = ("A", "B") if r % 2 == 0 else ("B", "A")
                for name in names:
                    for k in order:
                        res[k][name].append(workers[k].ask(do=name)["value"])
                print(f"  round {r + 1}/{args.rounds} done", flush=True)
    finally:
        for w in workers.values():
            w.close()
    print(f"\n{args.rounds} interleaved rounds, median (min) CPU time per unit")
    print(f"{'benchmark':<16}{'unit':<17}{'A':>16}{'B':>16}{'B/A':>8}{'paired':>8}"
          f"{'min':>8}")
    worst = 0.0
    for name in names:
        ta, tb = np.array(res["A"][name]), np.array(res["B"][name])
        ma, mb = np.median(ta), np.median(tb)
        ratio, paired = mb / ma, float(np.median(tb / ta))
        worst = max(worst, min(ratio, paired))
        flag = "  > 5 % slower" if min(ratio, paired) > 1.05 else ""
        print(f"{name:<16}{BENCHES[name]:<17}{ma:>8.2f} ({ta.min():5.2f})"
              f"{mb:>8.2f} ({tb.min():5.2f}){ratio:>8.3f}{paired:>8.3f}"
              f"{tb.min() / ta.min():>8.3f}{flag}")
    print(f"worst B/A: {worst:.3f}")


if __name__ == "__main__":
    main()
