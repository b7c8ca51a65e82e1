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
