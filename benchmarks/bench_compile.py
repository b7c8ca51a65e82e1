"""Compile time of the numba kernels, per group, from an empty cache (prints figures).

Run:  .venv/bin/python benchmarks/bench_compile.py [--groups a,b] [--tree PATH ...]

Each kernel group is a small workload that runs the code path the nodes and the
CLI run (the integrator node's stepper healthy and with each fault kind injected,
``simulate``, harmonic balance on the 1-D compiled Newton and on the torus,
Floquet, continuation). Per group and tree:

- ``cold``: the workload in a fresh process with an empty temporary
  NUMBA_CACHE_DIR (wall and CPU seconds, imports excluded): what the first run
  on a fresh machine waits for;
- ``warm``: the same workload in another fresh process on the cache ``cold``
  left: loading machine code from the cache plus the run itself;
- ``sigs``: compiled signatures (numba dispatchers of rotor_twin) after ``cold``,
  and the functions compiled for more than one signature.

Then all groups in sequence in one fresh process on an empty cache: each lap is
what that group adds to those before it, the total is what precompiling the
whole set costs. ``--tree`` runs the same groups on other checkouts (e.g. a
worktree at an older commit) with this interpreter, alternately, for a
before/after in one run; the default is this checkout. ``--jobs N`` runs N
measurements side by side (on a busy machine compare the CPU columns).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


# ---------------------------------------------------------------- workloads (child side)
def _model(name):
    from rotor_twin.io.rotor_file import load_model

    return load_model(Path.cwd() / "config" / name)


def _stepper(file, fault=None):
    """The integrator node's path: TwinSimulation (CMS-20, 10 kHz) healthy, then
    with ``fault`` injected; multi-block calls as in fast mode; then ``simulate``
    (the CLI's ``rotor-twin simulate``) with the same fault."""
    from rotor_twin.solvers.time_response import simulate
    from rotor_twin.solvers.twin_simulation import TwinSimulation

    m = _model(file)
    sim = TwinSimulation(m, n_modes=20)
    sim.step_blocks(100, 2)
    if fault is not None:
        r = sim.command_fault(fault, "", "inject", {})
        assert r.accepted, r.reason
        sim.step_blocks(100, 2)
    speed = m.default_speed_rad_s
    simulate(m, speed, 20 * 2 * 3.14159 / speed, faults=[fault] if fault else None,
             n_modes=20, nodes=[m.node_labels[-1]])


def g_time_healthy():
    _stepper("two_span.yaml")


def g_time_rub():
    _stepper("two_span.yaml", "rub")


def g_time_partial_rub():
    _stepper("dual_rotor.yaml", "partial_rub")


def g_time_crack():
    _stepper("two_span.yaml", "crack")


def g_time_oil_film():
    _stepper("two_span.yaml", "oil_whirl")


def g_hb_1d():
    """Harmonic balance on one base frequency (the compiled Newton): the two-span
    rub (what the steady-state node solves with a model fault) and the dual
    rotor's partial rub on the collapsed set, without Floquet."""
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    steady_state(_model("two_span.yaml"), 450.0, faults=["rub"], stability=False)
    steady_state(_model("dual_rotor.yaml"), 100.0, faults=["partial_rub"], stability=False,
                 n_modes=10)


def g_hb_torus():
    """Harmonic balance on the 2-D torus (generic AFT, Python Newton)."""
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    steady_state(_model("dual_rotor.yaml"), 100.0, faults=["partial_rub"], torus=True,
                 stability=False, n_modes=10)


def g_floquet():
    """A steady state with its Floquet multipliers (``rotor-twin steady``)."""
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    steady_state(_model("two_span.yaml"), 450.0, faults=["rub"], stability=True)


def g_continuation():
    """A short arclength continuation (``rotor-twin sweep``) with stability."""
    from rotor_twin.solvers.harmonic_balance.api import sweep
    from rotor_twin.solvers.harmonic_balance.continuation import ContinuationOptions

    sweep(_model("two_span.yaml"), 445.0, 450.0, faults=["rub"],
          options=ContinuationOptions(max_points=4))


GROUPS = {name[2:]: fn for name, fn in dict(globals()).items() if name.startswith("g_")}


def _dispatchers():
    """(qualified name, number of signatures) of every numba dispatcher in rotor_twin."""
    from numba.core.registry import CPUDispatcher

    out = {}
    for modname, mod in list(sys.modules.items()):
        if not modname.startswith("rotor_twin") or mod is None:
            continue
        for attr, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and obj.__module__ == modname:
                out[f"{modname.removeprefix('rotor_twin.')}.{attr}"] = len(obj.signatures)
    return out


def child(groups: list[str]) -> None:
    t0, c0 = time.perf_counter(), time.process_time()
    import numpy  # noqa: F401
    import rotor_twin.faults.kernels  # noqa: F401
    import rotor_twin.solvers.harmonic_balance.api  # noqa: F401
    import rotor_twin.solvers.stepper  # noqa: F401
    import rotor_twin.solvers.time_response  # noqa: F401
    import rotor_twin.solvers.twin_simulation  # noqa: F401
    laps = {"import": (time.perf_counter() - t0, time.process_time() - c0)}
    for g in groups:
        t0, c0 = time.perf_counter(), time.process_time()
        GROUPS[g]()
        laps[g] = (time.perf_counter() - t0, time.process_time() - c0)
    import rotor_twin

    disp = _dispatchers()
    print("RESULT " + json.dumps({"laps": laps, "sigs": sum(disp.values()),
                                  "multi": {k: v for k, v in disp.items() if v > 1},
                                  "package": str(Path(rotor_twin.__file__).parent)}))


# ---------------------------------------------------------------- driver (parent side)
def run(tree: Path, groups: list[str], cache: str) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(tree / "src" / "rotor_twin"),
               OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MPLBACKEND="Agg",
               PYTHONWARNINGS="ignore")
    p = subprocess.run([sys.executable, __file__, "--child", ",".join(groups)], env=env,
                       cwd=tree, capture_output=True, text=True)
    for line in p.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[7:])
    raise RuntimeError(f"group {groups} failed on {tree}:\n{p.stderr[-3000:]}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--groups", default=",".join(GROUPS), help="comma-separated groups")
    ap.add_argument("--tree", action="append", type=Path,
                    help="checkout(s) to measure (default: this one)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--no-sequence", action="store_true", help="skip the all-groups run")
    ap.add_argument("--jobs", type=int, default=1,
                    help="measurements run side by side (CPU seconds are compared; wall "
                         "seconds then include the other jobs' load)")
    args = ap.parse_args()
    if args.child:
        child(args.child.split(","))
        return
    groups = args.groups.split(",")
    trees = [t.resolve() for t in (args.tree or [ROOT])]
    label = {t: (t.name if len(set(x.name for x in trees)) == len(trees) else str(t))
             for t in trees}
    print(f"numba compile time per kernel group; {os.cpu_count()} CPUs, load "
          f"{os.getloadavg()[0]:.1f}; trees: "
          + ", ".join(f"{label[t]} ({_commit(t)})" for t in trees), flush=True)
    print(f"{'group':<18}{'tree':<16}{'cold wall s':>12}{'cold CPU s':>11}{'warm wall s':>12}"
          f"{'warm CPU s':>11}{'sigs':>6}  functions with > 1 signature", flush=True)
    totals = {t: [0.0, 0.0, 0.0, 0.0] for t in trees}

    def cold_and_warm(g, t):
        with tempfile.TemporaryDirectory(prefix="numba_cold_") as cache:
            return run(t, [g], cache), run(t, [g], cache)

    pairs = [(g, t) for g in groups for t in trees]
    with ThreadPoolExecutor(max_workers=max(args.jobs, 1)) as pool:
        futures = [pool.submit(cold_and_warm, g, t) for g, t in pairs]
        for (g, t), fut in zip(pairs, futures, strict=True):
            cold, warm = fut.result()
            cw, cc = cold["laps"][g]
            ww, wc = warm["laps"][g]
            for i, v in enumerate((cw, cc, ww, wc)):
                totals[t][i] += v
            multi = ", ".join(f"{k} {v}" for k, v in cold["multi"].items())
            print(f"{g:<18}{label[t]:<16}{cw:>12.1f}{cc:>11.1f}{ww:>12.2f}{wc:>11.2f}"
                  f"{cold['sigs']:>6}  {multi}", flush=True)
    for t in trees:
        print(f"{'sum of groups':<18}{label[t]:<16}{totals[t][0]:>12.1f}{totals[t][1]:>11.1f}"
              f"{totals[t][2]:>12.2f}{totals[t][3]:>11.2f}", flush=True)
    if args.no_sequence:
        return
    print("\nall groups in one process from an empty cache (each lap: what it adds):")
    for t in trees:
        with tempfile.TemporaryDirectory(prefix="numba_cold_") as cache:
            seq = run(t, groups, cache)
            warm = run(t, groups, cache)
        laps = seq["laps"]
        tw = sum(v[0] for k, v in laps.items() if k != "import")
        tc = sum(v[1] for k, v in laps.items() if k != "import")
        ww = sum(v[0] for k, v in warm["laps"].items() if k != "import")
        wc = sum(v[1] for k, v in warm["laps"].items() if k != "import")
        print(f"  {label[t]}: " + ", ".join(f"{k} {v[1]:.1f}" for k, v in laps.items()
                                          if k != "import")
              + f" (CPU s); total cold {tw:.1f} s wall / {tc:.1f} s CPU, warm {ww:.1f} s wall"
              f" / {wc:.1f} s CPU, {seq['sigs']} signatures", flush=True)


def _commit(tree: Path) -> str:
    try:
        return subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True).stdout.strip() or "?"
    except OSError:
        return "?"


if __name__ == "__main__":
    main()
