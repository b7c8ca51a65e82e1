"""Small test-only nonlinearities following the fault contract (docs/conventions.md)."""

from __future__ import annotations

import numpy as np


class CubicSpring:
    """f = γ q³ on one DOF (Duffing)."""

    kind_code, active, replaces_bearing, rotor = -1, True, None, 0

    def __init__(self, dof: int, gamma: float):
        self.dofs = np.array([dof])
        self.params = np.array([gamma])

    def evaluate(self, q, qd, theta, speed):
        g = self.params[0]
        f = g * q**3
        return f, (3 * g * q**2)[:, :, None], np.zeros(q.shape + (1,))


class BreakingCubicSpring(CubicSpring):
    """A cubic spring whose force model fails (NaN) beyond |q| = limit: a stand-in
    for a force law leaving its range, to exercise failure handling."""

    def __init__(self, dof: int, gamma: float, limit: float):
        super().__init__(dof, gamma)
        self.limit = limit

    def evaluate(self, q, qd, theta, speed):
        f, J, D = super().evaluate(q, qd, theta, speed)
        bad = np.abs(q) > self.limit
        return np.where(bad, np.nan, f), J, D
