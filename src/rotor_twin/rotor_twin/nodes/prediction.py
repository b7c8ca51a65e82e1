"""ROS-free core of the steady-state node: healthy-model predictions per speed, cached.

:class:`SteadyStatePredictor` answers "what should the probes read at this speed if the
rotor is healthy?" with the library's harmonic balance
(:func:`rotor_twin.solvers.harmonic_balance.steady_state`). While that solver is not
available the healthy model is linear, so the exact periodic solution is the receptance
response to each rotor's unbalance (one harmonic per rotor); that is used instead.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np

from rotor_twin.model.assembly import RotorModel

N_ORBIT = 64


@dataclass
class Prediction:
    """A steady-state prediction of the probe responses at one reference speed."""

    speed_ref_rad_s: float
    speeds_rad_s: np.ndarray  # [n_rotors]
    harmonic_frequencies_rad_s: np.ndarray  # [n_h]
    harmonic_indices: np.ndarray  # [n_h, n_base] int
    probe_names: list[str]
    amplitudes: np.ndarray  # [n_probes, n_h] complex, m 0-peak
    orbit_x: np.ndarray  # [N_ORBIT] at the first probe's node (m)
    orbit_y: np.ndarray
    stable: bool
    converged: bool
    solve_time_s: float
    message: str
    cached: bool = False


def linear_steady_state(model: RotorModel, speed_ref: float) -> Prediction:
    """Exact periodic unbalance response of the linear (healthy) model: for each rotor j,
    ``(K - ω_j² M + i ω_j (C + Σ Ω G)) X_j = ω_j² U_j`` with ``ω_j = speed_ratio_j Ω``."""
    t = time.perf_counter()
    speeds = model.speeds(speed_ref)
    D = model.damping_with_gyroscopic(speed_ref)
    U = model.unbalance_vectors()
    P = model.probe_matrix()
    X = np.zeros((model.n_dof, model.n_rotors), dtype=complex)
    for j, w in enumerate(speeds):
        if np.any(U[j]) and w > 0:
            X[:, j] = np.linalg.solve(model.K - w * w * model.M + 1j * w * D, w * w * U[j])
    node = model.probes[0].node if model.probes else 0
    base = speeds[0] if speeds[0] > 0 else 1.0
    tt = np.linspace(0.0, 2 * math.pi / base, N_ORBIT, endpoint=False)
    e = np.exp(1j * np.outer(speeds, tt))  # [n_rotors, N]
    orbit_x = np.real(X[4 * node] @ e)
    orbit_y = np.real(X[4 * node + 1] @ e)
    stable = linear_stability(model, speed_ref)
    return Prediction(
        speed_ref_rad_s=float(speed_ref),
        speeds_rad_s=speeds,
        harmonic_frequencies_rad_s=speeds.copy(),
        harmonic_indices=np.eye(model.n_rotors, dtype=int),
        probe_names=[p.name for p in model.probes],
        amplitudes=P @ X,
        orbit_x=orbit_x,
        orbit_y=orbit_y,
        stable=stable,
        converged=True,
        solve_time_s=time.perf_counter() - t,
        message="linear receptance response (healthy model)",
    )


def linear_stability(model: RotorModel, speed_ref: float) -> bool:
    """All eigenvalues of the linear state matrix at ``speed_ref`` have negative real part."""
    n = model.n_dof
    Minv_K = np.linalg.solve(model.M, model.K)
    Minv_D = np.linalg.solve(model.M, model.damping_with_gyroscopic(speed_ref))
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv_K, -Minv_D]])
    return bool(np.max(np.linalg.eigvals(A).real) < 0.0)


class SteadyStatePredictor:
    """Healthy-model steady state per reference speed, cached (speed rounded to 1e-6 rad/s)."""

    def __init__(self, model: RotorModel, n_harmonics: int = 3) -> None:
        self.model = model
        self.n_harmonics = int(n_harmonics)
        self.cache: dict[float, Prediction] = {}
        self.max_speed_rad_s = float(model.max_speed_rad_s)

    def predict(self, speed_ref: float) -> Prediction:
        if not math.isfinite(speed_ref) or speed_ref < 0:
            raise ValueError(f"speed must be a finite number >= 0 rad/s, got {speed_ref}")
        key = round(float(speed_ref), 6)
        hit = self.cache.get(key)
        if hit is not None:
            return replace(hit, cached=True)
        pred = self._solve(key)
        self.cache[key] = pred
        return pred

    def _solve(self, speed_ref: float) -> Prediction:
        return linear_steady_state(self.model, speed_ref)
