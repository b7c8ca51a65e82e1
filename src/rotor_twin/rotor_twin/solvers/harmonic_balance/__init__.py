"""Harmonic balance on the fault DOFs: receptance condensation, AFT, Newton,
continuation and Floquet stability (docs/harmonic-balance.md).

High-level entry points: :func:`steady_state`, :func:`sweep`,
:func:`periodic_state`; failures raise
:class:`rotor_twin.errors.HarmonicBalanceConvergenceError`.
"""

from rotor_twin.solvers.harmonic_balance.api import steady_state, sweep
from rotor_twin.solvers.harmonic_balance.harmonics import (
    HarmonicSet,
    box,
    collapse_to_one_frequency,
    for_model,
    single_frequency,
)
from rotor_twin.solvers.harmonic_balance.results import (
    Branch,
    PeriodicSolution,
    Stability,
    periodic_state,
)
from rotor_twin.solvers.harmonic_balance.solve import HarmonicBalanceProblem

__all__ = [
    "Branch",
    "HarmonicBalanceProblem",
    "HarmonicSet",
    "PeriodicSolution",
    "Stability",
    "box",
    "collapse_to_one_frequency",
    "for_model",
    "periodic_state",
    "single_frequency",
    "steady_state",
    "sweep",
]
