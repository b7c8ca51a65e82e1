"""Linear stability of a rotor on an oil film: the onset speed of oil whirl.

The film's linearised stiffness and damping about its static position
(:meth:`rotor_twin.faults.OilFilm.linearised`) are added to the rotor without the
bearing the film replaces; the speed where the least stable eigenvalue of that
linear model crosses into the right half-plane is the whirl threshold, and its
imaginary part over the speed is the whirl frequency ratio there. Independent of
the time integration, so the time-domain and diagnosis tests can check against it.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from rotor_twin.model.assembly import RotorModel


def film_matrices(lin: RotorModel, oil, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """K and C + ΩG of ``lin`` (the rotor without the replaced bearing) with the film's
    linearised coefficients at ``speed`` (rad/s) added on its DOFs."""
    lin = lin.at_speed(speed)  # speed-dependent bearings at this speed
    K = lin.K.copy()
    C = lin.C + lin.gyroscopic(speed)
    k, c = oil.linearised(speed)
    d = np.asarray(oil.dofs)
    K[np.ix_(d, d)] += k
    C[np.ix_(d, d)] += c
    return K, C


def least_stable_eigenvalue(lin: RotorModel, oil, speed: float) -> complex:
    """Rightmost eigenvalue (1/s) of the linearised rotor–film system at ``speed``."""
    K, C = film_matrices(lin, oil, speed)
    n = K.shape[0]
    Minv = np.linalg.inv(lin.M)  # M does not depend on speed
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    lam = np.linalg.eigvals(A)
    return complex(lam[np.argmax(lam.real)])


def whirl_threshold(lin: RotorModel, oil, speed_from: float, speed_to: float,
                    n_grid: int = 15, xtol: float = 0.1) -> tuple[float, float]:
    """(threshold speed rad/s, whirl frequency ratio there) in ``[speed_from, speed_to]``.

    Raises ValueError when the linear model is unstable already at ``speed_from`` or
    still stable at ``speed_to``."""
    grid = np.linspace(speed_from, speed_to, n_grid)
    re = np.array([least_stable_eigenvalue(lin, oil, s).real for s in grid])
    if re[0] >= 0 or not np.any(re > 0):
        raise ValueError(f"no oil-whirl threshold between {speed_from:g} and "
                         f"{speed_to:g} rad/s (growth rates {re[0]:.3g} .. {re[-1]:.3g} 1/s)")
    k = int(np.argmax(re > 0))
    th = brentq(lambda s: least_stable_eigenvalue(lin, oil, s).real, grid[k - 1], grid[k],
                xtol=xtol)
    return float(th), abs(least_stable_eigenvalue(lin, oil, th).imag) / th
