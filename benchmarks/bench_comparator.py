"""Benchmark of the comparator's cost (not a test): CPU per second of probe data and the
per-window latency, for the current comparator and the one before the model-based rewrite
(the ratio comparator of commit ``--before`` run from a ``git archive`` of it), on the same
probe data, side by side; and the integrator stepper's CPU per second of the same data
(the comparator keeps up with a free-running integrator while its cost is below that).

Data: the two-span rotor at 10 kHz, Craig–Bampton 20 modes (the integrator's stepper),
0.5 µm probe noise: 10 s steady at 450 rad/s, a run-up 450 → 700 rad/s at 25 rad/s², 5 s
steady, with the rub injected at 3 s and cleared at 6 s.

    .venv/bin/python benchmarks/bench_comparator.py [--before fded98d]
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BLOCK = 100


def make_data(path: Path) -> float:
    """Simulate the benchmark record into ``path`` (npz); the stepper's CPU seconds."""
    from rotor_twin.io.rotor_file import load_model
    from rotor_twin.solvers.twin_simulation import TwinSimulation

    model = load_model(ROOT / "config" / "two_span.yaml")
    sim = TwinSimulation(model, n_modes=20, sample_rate_hz=10_000.0, initial_speed_rad_s=450.0)
    rng = np.random.default_rng(0)
    events = [(3.0, "fault", ("rub", "", "inject", {})), (6.0, "fault", ("rub", "", "clear", {})),
              (10.0, "speed", (700.0, 25.0))]
    probes, angle, t0, step_s = [], [], [], []
    k = 0
    c = time.process_time()
    while sim.time_s < 25.0:
        while k < len(events) and events[k][0] <= sim.time_s + 1e-9:
            kind, args = events[k][1], events[k][2]
            (sim.command_fault if kind == "fault" else sim.command_speed)(*args)
            k += 1
        w = time.process_time()
        b = sim.step_block(BLOCK)
        step_s.append(time.process_time() - w)
        probes.append(b.probes + rng.normal(0, 0.5e-6, b.probes.shape))
        angle.append(b.shaft_angle_rad)
        t0.append(b.t0_s)
    cpu = time.process_time() - c  # (includes the noise generation, a small part)
    np.savez(path, probes=np.array(probes), angle=np.array(angle), t0=np.array(t0),
             fs=10_000.0, step_s=np.array(step_s))
    return cpu


def run_current(path: Path) -> dict:
    """The model-based comparator (this tree) over the record."""
    from rotor_twin.diagnosis.candidates import measurement_planes
    from rotor_twin.diagnosis.comparator import Comparator
    from rotor_twin.diagnosis.tracker import OrderTracker
    from rotor_twin.io.rotor_file import load_model

    d = np.load(path)
    model = load_model(ROOT / "config" / "two_span.yaml")
    planes = measurement_planes(model)
    c0 = time.process_time()
    comp = Comparator(model, planes)
    setup = time.process_time() - c0
    tracker = OrderTracker(planes, n_revs=32, step_revs=16)
    return _loop(d, tracker, lambda f: comp.update(f), setup)


def _loop(d, tracker, update, setup: float) -> dict:
    fs = float(d["fs"])
    lat, flags, windows = [], set(), 0
    c = time.process_time()
    for p, a, t0 in zip(d["probes"], d["angle"], d["t0"], strict=True):
        t = t0 + np.arange(p.shape[1]) / fs
        w = time.process_time()  # CPU, not wall: the machine is shared
        for f in tracker.push(t, p, shaft_angle_rad=a):
            windows += 1
            for fl in update(f):
                if fl.active:
                    flags.add((fl.kind, fl.plane))
        lat.append(time.process_time() - w)
    cpu = time.process_time() - c
    data_s = d["probes"].shape[0] * d["probes"].shape[2] / fs
    return {"cpu_s": cpu, "data_s": data_s, "setup_cpu_s": setup, "windows": windows,
            "block_latency_max_s": float(np.max(lat)),
            "block_latency_p99_s": float(np.quantile(lat, 0.99)), "flags": sorted(flags),
            "block_latency_s": [float(v) for v in lat]}


def lag(arrival_s: np.ndarray, latency_s: np.ndarray) -> np.ndarray:
    """How long after its arrival each block is done (a single-server queue: the comparator
    takes blocks in order, one at a time, on its own core)."""
    done = np.empty_like(arrival_s)
    free = -np.inf
    for i, (a, d) in enumerate(zip(arrival_s, latency_s, strict=True)):
        free = max(free, a) + d
        done[i] = free
    return done - arrival_s


_BEFORE = r'''
import json, sys, time
import numpy as np
sys.path.insert(0, sys.argv[1])
from rotor_twin.diagnosis.comparator import Comparator
from rotor_twin.diagnosis.features import SyncPrediction
from rotor_twin.diagnosis.tracker import OrderTracker, PlaneSpec
d = np.load(sys.argv[2])
pred = json.loads(sys.argv[3])  # speed -> [[x, y] per plane as re, im pairs]
planes = [PlaneSpec("node 24", 0, 1, 0.0, np.pi / 2, 8e-5), PlaneSpec("node 8", 2, 3)]
comps = {p.name: Comparator() for p in planes}
tracker = OrderTracker(planes, n_revs=32, step_revs=16)
speeds = np.array([float(s) for s in pred])
fs = float(d["fs"]); lat = []; flags = set(); windows = 0
c = time.process_time()
for p, a, t0 in zip(d["probes"], d["angle"], d["t0"]):
    t = t0 + np.arange(p.shape[1]) / fs
    w = time.process_time()
    for f in tracker.push(t, p, shaft_angle_rad=a):
        windows += 1
        s = list(pred)[int(np.argmin(np.abs(speeds - f.speed_rad_s)))]
        i = 0 if f.plane == "node 24" else 1
        (xr, xi), (yr, yi) = pred[s][i]
        sp = SyncPrediction(float(s), complex(xr, xi), complex(yr, yi))
        for fl in comps[f.plane].update(f, sp):
            if fl.active:
                flags.add((fl.kind, fl.plane))
    lat.append(time.process_time() - w)
cpu = time.process_time() - c
data_s = d["probes"].shape[0] * d["probes"].shape[2] / fs
print(json.dumps({"cpu_s": cpu, "data_s": data_s, "setup_cpu_s": 0.0, "windows": windows,
                  "block_latency_max_s": float(np.max(lat)),
                  "block_latency_p99_s": float(np.quantile(lat, 0.99)),
                  "flags": sorted(flags), "block_latency_s": lat}))
'''


def run_before(path: Path, commit: str) -> dict:
    """The ratio comparator of ``commit`` (its own tracker and features) over the record,
    with the steady-state node's predictions at the commanded speeds (450 and 700 rad/s),
    as that node set ran."""
    from rotor_twin.io.rotor_file import load_model

    model = load_model(ROOT / "config" / "two_span.yaml")
    U = model.unbalance_vectors()[0]
    pred = {}
    for s in (450.0, 700.0):
        X = np.linalg.solve(model.K - s * s * model.M + 1j * s * model.damping_with_gyroscopic(s),
                            s * s * U)
        pred[str(s)] = [[[X[model.dof_index(n, d)].real, X[model.dof_index(n, d)].imag]
                         for d in ("x", "y")] for n in (24, 8)]
    with tempfile.TemporaryDirectory() as tmp:
        arch = subprocess.run(["git", "-C", str(ROOT), "archive", commit, "src/rotor_twin"],
                              check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp], input=arch, check=True)
        src = str(Path(tmp) / "src" / "rotor_twin")
        out = subprocess.run([sys.executable, "-c", _BEFORE, src, str(path), json.dumps(pred)],
                             check=True, capture_output=True, text=True,
                             env={**os.environ, "PYTHONPATH": src})
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--before", default="fded98d",
                    help="commit with the ratio comparator (default: main before the "
                         "model-based rewrite)")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "record.npz"
        stepper = make_data(path)
        after = run_current(path)
        before = run_before(path, a.before)
        d = np.load(path)
        t_end = d["t0"] + d["probes"].shape[2] / float(d["fs"])
        step_s = d["step_s"]
    data = after["data_s"]
    print(f"record: {data:.0f} s of probe data (4 probes, 10 kHz); integrator stepper "
          f"{stepper / data * 1e3:.1f} ms CPU per s of data")
    print(f"{'':28s} {'before':>10s} {'after':>10s} {'after/before':>13s}")
    for key, label, scale in (("cpu_s", "CPU per s of data (ms)", 1e3 / data),
                              ("block_latency_p99_s", "block CPU p99 (ms)", 1e3),
                              ("block_latency_max_s", "block CPU max (ms)", 1e3),
                              ("setup_cpu_s", "setup CPU (s)", 1.0)):
        b, f = before[key] * scale, after[key] * scale
        ratio = f"{f / b:13.2f}" if b > 0 else f"{'–':>13s}"
        print(f"{label:28s} {b:10.1f} {f:10.1f} {ratio}")
    print(f"windows (all planes): before {before['windows']}, after {after['windows']}")
    print(f"comparator/integrator CPU: before {before['cpu_s'] / stepper:.2f}, "
          f"after {after['cpu_s'] / stepper:.2f} (> 1: a free-running integrator outpaces "
          "the comparator, which then lags by that factor)")
    # lag behind the integrator, from CPU times (each node on a core of its own): real time
    # (a block arrives when its last sample is simulated), and a free-running fast mode (a
    # block arrives as soon as it is stepped; in the node set the pacing then holds the
    # integrator two blocks ahead, so the twin runs at the comparator's pace instead)
    print("lag behind the integrator (time from a block's arrival to its end of processing,"
          " CPU times, each on its own core):")
    for name, arrival in (("real time", t_end - t_end[0]),
                          ("fast, free-running", np.cumsum(step_s))):
        lb = lag(arrival, np.asarray(before["block_latency_s"]))
        la = lag(arrival, np.asarray(after["block_latency_s"]))
        print(f"  {name:20s} max  {lb.max() * 1e3:9.1f} ms {la.max() * 1e3:9.1f} ms "
              f"{la.max() / lb.max():8.2f}")
        print(f"  {name:20s} end  {lb[-1] * 1e3:9.1f} ms {la[-1] * 1e3:9.1f} ms")
    print(f"flags: before {before['flags']}; after {after['flags']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
