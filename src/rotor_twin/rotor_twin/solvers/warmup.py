"""Time-stepping kernels compiled, or loaded from the cache, before anyone waits.

numba compiles a kernel on its first call and keeps the machine code on disk
(:mod:`rotor_twin.numba_cache`: one directory per installation).
:func:`warm_up_model` runs the Newmark kernel of a twin of one model healthy and with
each fault its rotor file names: a node calls it at start, so every fault kind is
loaded and run once before the node reports ready. :func:`time_stepping` is the
time-domain group of ``python -m rotor_twin.cli.warmup`` (what ``./twin setup``
precompiles, with the harmonic balance's groups of
:mod:`rotor_twin.solvers.harmonic_balance.warmup`).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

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


# ---------------------------------------------------------------- the setup group
def _model(name: str):
    from rotor_twin.io.rotor_file import load_model
    from rotor_twin.paths import default_case

    return load_model(default_case(name))


def time_stepping() -> str:
    """The integrator node's stepper and ``simulate``: healthy and every fault kind
    (the built-in rotor files name them all); returns what ran."""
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
