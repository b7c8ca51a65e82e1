"""ROS-free core of the steady-state node: healthy-model predictions per speed, cached.

:class:`SteadyStatePredictor` answers "what should the probes read at this speed if the
rotor is healthy?". With model faults (nonlinear elements that belong to the healthy
machine, e.g. an oil-film bearing; fault objects or rotor-file names) it is the library's
harmonic balance (:func:`rotor_twin.solvers.harmonic_balance.api.steady_state`: harmonics
0..n_harmonics, Floquet stability). Without any, the healthy model is linear and its exact
periodic solution is the receptance response to each rotor's unbalance — what harmonic
balance returns for it too (the API itself refuses a fault-free problem; the equality is
tested with a seal that is never touched) — published with the same harmonics
0..n_harmonics (zero but the 1× of each rotor) and linear (eigenvalue) stability.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from rotor_twin.model.assembly import RotorModel
from rotor_twin.records import Prediction

N_ORBIT = 64


def linear_steady_state(model: RotorModel, speed_ref: float, n_harmonics: int = 1
                        ) -> Prediction:
    """Exact periodic unbalance response of the linear (healthy) model: for each rotor j,
    ``(K - ω_j² M + i ω_j (C + Σ Ω G)) X_j = ω_j² U_j`` with ``ω_j = speed_ratio_j Ω``."""
    t = time.perf_counter()
    model = model.at_speed(speed_ref)  # speed-dependent bearings at this speed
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
    # harmonics k·(one rotor's order) for k = 0..n_harmonics of each rotor; only 1× is
    # non-zero for the linear model
    idx = [np.zeros(model.n_rotors, dtype=int)] if n_harmonics > 1 else []
    amps = [np.zeros(P.shape[0], dtype=complex)] if n_harmonics > 1 else []
    for k in range(1, max(n_harmonics, 1) + 1):
        for j in range(model.n_rotors):
            e_j = np.zeros(model.n_rotors, dtype=int)
            e_j[j] = k
            idx.append(e_j)
            amps.append(P @ X[:, j] if k == 1 else np.zeros(P.shape[0], dtype=complex))
    idx_a = np.array(idx, dtype=int)
    return Prediction(
        speed_ref_rad_s=float(speed_ref),
        speeds_rad_s=speeds,
        harmonic_frequencies_rad_s=idx_a @ speeds,
        harmonic_indices=idx_a,
        probe_names=[p.name for p in model.probes],
        amplitudes=np.array(amps).T,
        orbit_x=orbit_x,
        orbit_y=orbit_y,
        stable=stable,
        converged=True,
        solve_time_s=time.perf_counter() - t,
        message="linear receptance response (healthy model)",
    )


def linear_stability(model: RotorModel, speed_ref: float) -> bool:
    """All eigenvalues of the linear state matrix at ``speed_ref`` have negative real part."""
    model = model.at_speed(speed_ref)
    n = model.n_dof
    Minv_K = np.linalg.solve(model.M, model.K)
    Minv_D = np.linalg.solve(model.M, model.damping_with_gyroscopic(speed_ref))
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv_K, -Minv_D]])
    return bool(np.max(np.linalg.eigvals(A).real) < 0.0)


def harmonic_balance_steady_state(model: RotorModel, speed_ref: float, faults: list,
                                  n_harmonics: int, n_modes: int | None = None
                                  ) -> Prediction:
    """Periodic steady state with nonlinear model elements by harmonic balance;
    ``n_modes``: None = exact condensation, an int = on the Craig–Bampton model."""
    from rotor_twin.solvers.harmonic_balance.api import steady_state

    t = time.perf_counter()
    sol = steady_state(model, speed_ref, faults=faults, harmonics=n_harmonics,
                       n_modes=n_modes)
    H = sol.harmonics()  # [n_h, n_dof]
    P = model.probe_matrix()
    node = model.probes[0].node if model.probes else 0
    tt = sol.sample_times(N_ORBIT)
    q, _ = sol.time_response(tt[:N_ORBIT], [4 * node, 4 * node + 1])
    return Prediction(
        speed_ref_rad_s=float(speed_ref),
        speeds_rad_s=model.speeds(speed_ref),
        harmonic_frequencies_rad_s=np.asarray(sol.frequencies, float),
        # multi-frequency index per term (l1, l2 on the rotor speeds for a dual rotor),
        # also when the solver ran the equivalent one-frequency set
        harmonic_indices=np.asarray(sol.hset.multi_indices, dtype=int).reshape(len(H), -1),
        probe_names=[p.name for p in model.probes],
        amplitudes=P @ H.T,
        orbit_x=q[:, 0],
        orbit_y=q[:, 1],
        stable=bool(sol.stable) if sol.stable is not None else None,
        converged=bool(sol.converged),
        solve_time_s=time.perf_counter() - t,
        message=f"harmonic balance, {len(H)} harmonics ({sol.hset.label}), Floquet: "
                f"{sol.stability.kind if sol.stability else 'not computed'}",
    )


class SteadyStatePredictor:
    """Healthy-model steady state per reference speed, cached (speed rounded to 1e-6 rad/s).

    ``faults``: nonlinear elements of the healthy machine (fault objects or rotor-file
    names) solved by harmonic balance; none (default): the linear model. ``n_modes``:
    harmonic balance on the Craig–Bampton model with that many fixed-interface modes
    (None: exact condensation of the full model)."""

    def __init__(self, model: RotorModel, n_harmonics: int = 3,
                 faults: list | None = None, n_modes: int | None = None) -> None:
        if n_modes is not None and int(n_modes) < 1:
            raise ValueError(f"n_modes must be >= 1 (or None for exact condensation), "
                             f"got {n_modes}")
        self.model = model
        self.n_harmonics = int(n_harmonics)
        self.n_modes = None if n_modes is None else int(n_modes)
        self.faults = list(faults or [])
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
        if self.faults:
            return harmonic_balance_steady_state(self.model, speed_ref, self.faults,
                                                 self.n_harmonics, self.n_modes)
        return linear_steady_state(self.model, speed_ref, self.n_harmonics)
