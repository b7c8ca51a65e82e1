"""Precompile the numba kernels, or load them from the cache, before anyone waits.

numba compiles a kernel on its first call and keeps the machine code on disk
(:mod:`rotor_twin.numba_cache`: one directory per installation). Each group
below runs the library functions the nodes and the CLI run, on the built-in
rotor files, so the kernels are compiled with exactly the argument types of
those calls and later processes load them from the cache:

    python -m rotor_twin.solvers.warmup [--groups a,b] [--list]

prints a line to stderr when a group starts and one with its time when it ends
(``./twin setup`` runs it when a compiled source changed or the cache is empty). A node calls
:func:`warm_up_model` at start: every fault kind its rotor file names is then
loaded and run once before the node reports ready.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rotor_twin.numba_cache import shared_cache_dir

WARM_UP_STEPS = 20


@dataclass
class WarmUpStep:
    """One part of a warm-up: what ran, how long it took (s), and how it ended."""

    label: str
    seconds: float
    note: str = ""


def _default_dt(model, dt: float | None) -> float:
    if dt is not None:
        return float(dt)
    w = float(model.default_speed_rad_s) or float(model.max_speed_rad_s)
    return 2.0 * np.pi / (100.0 * w)


def warm_up_model(model, n_modes: int | None = 20, *, dt: float | None = None,
                  steps: int = WARM_UP_STEPS,
                  progress: Callable[[str], None] | None = None) -> list[WarmUpStep]:
    """Compile (or load from the cache) and run once the time-stepping kernels a
    twin of ``model`` uses: the healthy model, then each fault the rotor file names
    alone and switched on (its DOFs as Craig–Bampton interface, a bearing it
    replaces removed), ``steps`` Newmark steps of ``dt`` (default: 100 per
    revolution at the file's default speed) at the default speed, from rest.

    ``n_modes``: fixed-interface modes (None: the full model). ``progress`` is
    called with a short text before each part (e.g. ``"compiling kernels: rub"``)
    so a node can report what it is doing. Returns what ran and how long it took.
    A solver failure in the few steps (a fault that does not converge from rest) is
    noted and ignored: the kernels are compiled before the first step; any other
    error is raised (a broken build shows at start-up, not at the first command)."""
    from rotor_twin.errors import SolverError
    from rotor_twin.faults import build_faults
    from rotor_twin.reduction.craig_bampton import craig_bampton, full_order
    from rotor_twin.solvers.stepper import NewmarkIntegrator

    dt = _default_dt(model, dt)
    speed = float(model.default_speed_rad_s)
    cases: list[tuple[str, list]] = [("healthy", [])]
    for spec in model.fault_specs:
        cases.append((spec.name, list(build_faults(model, [spec.name],
                                                   {spec.name: {"active": True}}))))
    done: list[WarmUpStep] = []
    for label, faults in cases:
        if progress is not None:
            progress(f"compiling kernels: {label}")
        t0 = time.perf_counter()
        replaced = sorted({f.replaces_bearing for f in faults if f.replaces_bearing})
        m = model.without_bearings(replaced) if replaced else model
        iface = (np.unique(np.concatenate([f.dofs for f in faults])) if faults
                 else np.zeros(0, dtype=int))
        rm = full_order(m, iface) if n_modes is None else craig_bampton(m, iface, int(n_modes))
        note = ""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                ig = NewmarkIntegrator(rm, dt, speed=speed, faults=faults,
                                       output_matrix=m.probe_matrix() if m.probes else None)
                ig.step_block(int(steps))
            except (SolverError, FloatingPointError,
                    np.linalg.LinAlgError) as exc:
                note = f"{type(exc).__name__}: {exc}"
        done.append(WarmUpStep(label, time.perf_counter() - t0, note))
    return done


# ---------------------------------------------------------------- groups of `python -m`
def _model(name: str):
    from rotor_twin.io.rotor_file import load_model
    from rotor_twin.paths import default_case

    return load_model(default_case(name))


def _time_stepping() -> str:
    """The integrator node's stepper and ``simulate``: healthy and every fault kind."""
    from rotor_twin.solvers.time_response import simulate

    kinds = []
    for name in ("two_span.yaml", "dual_rotor.yaml"):
        m = _model(name)
        warm_up_model(m, 20)
        kinds += [f.kind for f in m.fault_specs]
    m = _model("two_span.yaml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        simulate(m, 450.0, 0.002, faults=["rub"], n_modes=None, nodes=[m.node_labels[-1]])
    return "healthy, " + ", ".join(sorted(set(kinds)))


def _hb_1d() -> str:
    """Harmonic balance on one base frequency (the compiled Newton loop)."""
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    steady_state(_model("two_span.yaml"), 450.0, faults=["rub"], stability=False,
                 use_cache=False)
    steady_state(_model("dual_rotor.yaml"), 100.0, faults=["partial_rub"], stability=False,
                 use_cache=False, n_modes=10)
    return "two-span rub, dual-rotor partial rub"


def _hb_torus() -> str:
    """Harmonic balance on a torus (several base frequencies: generic AFT)."""
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    steady_state(_model("dual_rotor.yaml"), 100.0, faults=["partial_rub"], torus=True,
                 stability=False, use_cache=False, n_modes=10)
    return "dual-rotor partial rub"


def _floquet() -> str:
    """Floquet multipliers of a periodic solution (``rotor-twin steady``)."""
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    steady_state(_model("two_span.yaml"), 450.0, faults=["rub"], stability=True,
                 use_cache=False)
    return "two-span rub"


def _continuation() -> str:
    """Arclength continuation (``rotor-twin sweep``), its speed derivative."""
    from rotor_twin.solvers.harmonic_balance.api import sweep
    from rotor_twin.solvers.harmonic_balance.continuation import ContinuationOptions

    sweep(_model("two_span.yaml"), 445.0, 450.0, faults=["rub"],
          options=ContinuationOptions(max_points=3))
    return "two-span rub, 3 points"


GROUPS: dict[str, Callable[[], str]] = {
    "time stepping": _time_stepping,
    "harmonic balance 1-D": _hb_1d,
    "harmonic balance torus": _hb_torus,
    "Floquet": _floquet,
    "continuation": _continuation,
}


def warm_up(groups: list[str] | None = None, out=sys.stderr) -> float:
    """Run the warm-up groups (default: all), one line per group on ``out``;
    returns the total time (s)."""
    names = list(GROUPS) if groups is None else groups
    unknown = [g for g in names if g not in GROUPS]
    if unknown:
        raise ValueError(f"unknown warm-up group(s) {unknown} (groups: {', '.join(GROUPS)})")
    cache = shared_cache_dir()
    print(f"warm-up: numba kernels, cache {cache or 'numba default (__pycache__)'}",
          file=out, flush=True)
    total = 0.0
    for i, name in enumerate(names, 1):
        step = f"[{i}/{len(names)}] {name:<24s}"
        print(f"  {step} ...", file=out, flush=True)
        t0, c0 = time.perf_counter(), time.process_time()
        what = GROUPS[name]()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        total += wall
        print(f"  {step} {wall:6.1f} s ({cpu:5.1f} s CPU)  {what}", file=out, flush=True)
    return total


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rotor_twin.solvers.warmup",
                                 description="Compile the numba kernels into the cache.")
    ap.add_argument("--groups", help="comma-separated groups (default: all)")
    ap.add_argument("--list", action="store_true", help="list the groups and exit")
    args = ap.parse_args(argv)
    if args.list:
        for name, fn in GROUPS.items():
            print(f"{name}: {(fn.__doc__ or '').strip()}")
        return 0
    try:
        total = warm_up(args.groups.split(",") if args.groups else None)
    except ValueError as exc:
        ap.error(str(exc))
    print(f"warm-up done in {total:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
