"""The one error family of rotor_twin (and its one warning).

- :class:`RotorTwinError`: root; the CLI's ``main`` and the nodes catch it.
- :class:`UserError`: something the user can fix (an argument, a file, a request); the CLI
  prints it as one line and exits with status 2. Kinds: :class:`RotorFileError` here, and
  where they are raised ``ScenarioError`` (nodes.scenario), ``BagError`` (io.bag_reader),
  ``BagExistsError`` (io.bag_writer), ``MessageDefinitionError`` (io.msgdef).
- :class:`SolverError`: a computation on a valid model that failed (no convergence,
  ill-conditioning); its message says what to change. :class:`ConvergenceError` is the
  base of both solvers' failures: :class:`TimeStepConvergenceError` (Newmark–Newton) and
  :class:`HarmonicBalanceConvergenceError` (harmonic-balance Newton / continuation).
- ``LaunchError`` (nodes.launch): the node set could not be started or died.
- :class:`TimeStepWarning`: a time step too coarse for the excitation or the modes.

Kinds keep a standard base where callers used to catch one (``ValueError``,
``RuntimeError``, ``FileExistsError``, ``LookupError``).
"""

from __future__ import annotations

import numpy as np


class RotorTwinError(Exception):
    """Root of every error rotor_twin raises on purpose."""


class UserError(RotorTwinError):
    """A mistake the user can fix: printed as one line, exit status 2."""


class RotorFileError(UserError, ValueError):
    """A rotor file that is malformed or physically impossible."""

    def __init__(self, source: str, entry: str, problem: str):
        self.source, self.entry, self.problem = source, entry, problem
        super().__init__(f"{source}: {entry}: {problem}")


class SolverError(RotorTwinError, RuntimeError):
    """A solver failed on a valid model; the message says what to change."""


class ConvergenceError(SolverError):
    """A Newton iteration did not converge (either solver); catch this one."""


class TimeStepConvergenceError(ConvergenceError):
    """A Newmark time step did not converge, even with substeps.

    Carries the time (s), reference speed (rad/s), the residual (m, on the
    interface equations) and the fault DOF states at the failed step.
    """

    def __init__(self, time_s: float, speed_rad_s: float, residual: float,
                 fault_states: dict[str, dict[str, list[float]]], reason: str = "Newton"):
        self.time_s = float(time_s)
        self.speed_rad_s = float(speed_rad_s)
        self.residual = float(residual)
        self.fault_states = fault_states
        self.reason = reason
        states = "; ".join(
            f"{name}: q={np.array2string(np.asarray(s['q']), precision=3)} m, "
            f"qd={np.array2string(np.asarray(s['qd']), precision=3)} m/s"
            for name, s in fault_states.items())
        super().__init__(
            f"time step did not converge ({reason}) at t = {self.time_s:.6g} s, "
            f"speed {self.speed_rad_s:.6g} rad/s, residual {self.residual:.3g} m, "
            f"after 4 and 16 substeps" + (f" ({states})" if states else ""))


class HarmonicBalanceConvergenceError(ConvergenceError):
    """Harmonic-balance Newton did not converge; carries the speed (rad/s), the last
    relative residual and the iterations taken."""

    def __init__(self, speed: float, residual: float, iterations: int, reason: str = ""):
        self.speed, self.residual, self.iterations = float(speed), float(residual), iterations
        self.reason = reason
        super().__init__(f"harmonic balance did not converge at {speed:.6g} rad/s after "
                         f"{iterations} iterations (relative residual {residual:.3e})"
                         + (f": {reason}" if reason else ""))


class TimeStepWarning(UserWarning):
    """The time step is too coarse for the excitation or the retained modes."""
