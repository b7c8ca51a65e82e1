"""Failure and warning types of the time-domain solvers."""

from __future__ import annotations

import numpy as np


class TimeStepWarning(UserWarning):
    """The time step is too coarse for the excitation or the retained modes."""


class ConvergenceError(RuntimeError):
    """A Newton step did not converge, even with substeps.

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
