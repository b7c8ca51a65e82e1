"""Harmonic-balance kernels compiled, or loaded from the cache, ahead of use.

The harmonic balance's groups of ``python -m rotor_twin.cli.warmup`` (what ``./twin
setup`` precompiles): each runs the library calls the steady-state node and the CLI
run (``steady``, ``sweep``) on the built-in rotor files, so the kernels are compiled
with exactly the argument types of those calls; each returns what ran.
"""

from __future__ import annotations


def _model(name: str):
    from rotor_twin.io.rotor_file import load_model
    from rotor_twin.paths import default_case

    return load_model(default_case(name))


def one_frequency() -> str:
    """Harmonic balance on one base frequency (the compiled Newton loop)."""
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    steady_state(_model("two_span.yaml"), 450.0, faults=["rub"], stability=False,
                 use_cache=False)
    steady_state(_model("dual_rotor.yaml"), 100.0, faults=["partial_rub"], stability=False,
                 use_cache=False, n_modes=10)
    return "two-span rub, dual-rotor partial rub"


def torus() -> str:
    """Harmonic balance on a torus (several base frequencies: generic AFT)."""
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    steady_state(_model("dual_rotor.yaml"), 100.0, faults=["partial_rub"], torus=True,
                 stability=False, use_cache=False, n_modes=10)
    return "dual-rotor partial rub"


def floquet() -> str:
    """Floquet multipliers of a periodic solution (``rotor-twin steady``)."""
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    steady_state(_model("two_span.yaml"), 450.0, faults=["rub"], stability=True,
                 use_cache=False)
    return "two-span rub"


def continuation() -> str:
    """Arclength continuation (``rotor-twin sweep``), its speed derivative."""
    from rotor_twin.solvers.harmonic_balance.api import sweep
    from rotor_twin.solvers.harmonic_balance.continuation import ContinuationOptions

    sweep(_model("two_span.yaml"), 445.0, 450.0, faults=["rub"],
          options=ContinuationOptions(max_points=3))
    return "two-span rub, 3 points"
