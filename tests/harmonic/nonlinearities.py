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


class RadialClearanceSpring:
    """Annular contact with friction, smoothed: f = k (r−δ)₊ [(x, y) − μ s (−y, x)]/r
    with s = tanh(v_rel/ε), v_rel = R Ω + (x y' − y x')/r. Test-only stand-in for the
    faults branch rub."""

    kind_code, active, replaces_bearing, rotor = -2, True, None, 0

    def __init__(self, dof_x: int, clearance: float, k: float, mu: float = 0.0,
                 radius: float = 0.2, eps: float = 1e-3, smooth: float = 0.0):
        self.dofs = np.array([dof_x, dof_x + 1])
        self.params = np.array([clearance, k, mu, radius, eps])

    def evaluate(self, q, qd, theta, speed):
        d, k, mu, R, eps = self.params
        x, y = q[:, 0], q[:, 1]
        xd, yd = qd[:, 0], qd[:, 1]
        r = np.sqrt(x * x + y * y) + 1e-30
        pen = np.maximum(r - d, 0.0)
        on = (r > d).astype(float)
        w = (x * yd - y * xd) / r
        v = R * speed + w
        s = np.tanh(v / eps)
        ds = (1 - s * s) / eps
        Fn = k * pen
        # f = Fn/r * [x + mu s y, y - mu s x]
        a = Fn / r
        fx = a * (x + mu * s * y)
        fy = a * (y - mu * s * x)
        f = np.stack([fx, fy], axis=1)
        # derivatives
        da_dr = k * (on / r - pen / r**2)
        dr_dx, dr_dy = x / r, y / r
        # w = (x yd − y xd)/r
        dw_dx = yd / r - w * x / r**2
        dw_dy = -xd / r - w * y / r**2
        dw_dxd, dw_dyd = -y / r, x / r
        J = np.zeros((len(x), 2, 2))
        D = np.zeros((len(x), 2, 2))
        for j, (dr, dw, e) in enumerate(((dr_dx, dw_dx, (1, 0)), (dr_dy, dw_dy, (0, 1)))):
            da = da_dr * dr
            dsj = ds * dw
            J[:, 0, j] = da * (x + mu * s * y) + a * (e[0] + mu * dsj * y + mu * s * e[1])
            J[:, 1, j] = da * (y - mu * s * x) + a * (e[1] - mu * dsj * x - mu * s * e[0])
        for j, dw in enumerate((dw_dxd, dw_dyd)):
            dsj = ds * dw
            D[:, 0, j] = a * mu * dsj * y
            D[:, 1, j] = -a * mu * dsj * x
        return f, J, D
