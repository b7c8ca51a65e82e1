"""Balancing: correction masses at chosen planes from measured 1× vectors.

A 1× vector is the complex amplitude ``V`` of a probe reading ``Re(V e^{iΩt})`` (m, 0-peak),
the convention of :mod:`rotor_twin.analysis.unbalance`. The synchronous response is linear in
the unbalance, so with an influence matrix ``A[s, p, k]`` (reading of probe p at speed s per
1 kg·m at 0° in plane k) a correction ``W`` (complex m·r per plane, ``m r e^{iφ}``) leaves

    R = R0 + A W,

and the least-squares correction over every probe and speed is ``W = −A⁺ R0``. Two ways to
get ``A``:

- **model-based** (:func:`model_influence`): the FE model's receptance at each plane, one
  unbalance-response solve per plane — no trial runs;
- **classical influence coefficients** (:func:`trial_influence`): from trial-weight runs,
  ``A[:, :, k] = (R_k − R0) / T_k``, measured on the machine (here: the simulation).

Both feed :func:`solve_correction`; agreement of the two is the engineer's cross-check that
the model represents the machine. :func:`measure_one_x` measures 1× vectors of a Newmark
simulation (the "machine" of the tests and of ``rotor-twin balance --simulate``).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rotor_twin.analysis.unbalance import unbalance_response
from rotor_twin.errors import UserError
from rotor_twin.model.assembly import RotorModel


@dataclass
class OneX:
    """Measured 1× vectors: ``vectors[s, p]`` (complex, m 0-peak) of probe ``probes[p]``
    at reference speed ``speeds_rad_s[s]``."""

    speeds_rad_s: np.ndarray
    probes: list[str]
    vectors: np.ndarray

    def rms(self) -> float:
        """RMS amplitude (m) over all probes and speeds."""
        return float(np.sqrt(np.mean(np.abs(self.vectors) ** 2)))

    def rms_per_speed(self) -> np.ndarray:
        return np.sqrt(np.mean(np.abs(self.vectors) ** 2, axis=1))


@dataclass
class Correction:
    """Correction weights: ``weights[k]`` complex m·r (kg·m) at user node ``planes[k]``,
    angle in the rotor file's unbalance convention (``phase_deg``)."""

    planes: list[str]
    weights: np.ndarray  # complex [K]
    method: str
    predicted_residual: np.ndarray  # complex [S, P] predicted 1× after the correction
    condition: float  # of the influence matrix

    @property
    def mr_kg_m(self) -> np.ndarray:
        return np.abs(self.weights)

    @property
    def angle_deg(self) -> np.ndarray:
        return np.degrees(np.angle(self.weights)) % 360.0

    def mass_kg(self, radius_m: float) -> np.ndarray:
        """Correction mass (kg) placed at ``radius_m``."""
        if not radius_m > 0:
            raise UserError(f"balance radius must be > 0 m, got {radius_m}")
        return self.mr_kg_m / radius_m

    def unbalance_rows(self, model: RotorModel) -> np.ndarray:
        """Rows (node 0-based, m·r, phase rad, rotor) to append to ``model.unbalance``."""
        rows = []
        for node, w in zip(self.planes, self.weights, strict=True):
            i = model.node_index(node)
            rows.append([i, abs(w), np.angle(w), model.node_rotor[i]])
        return np.array(rows, dtype=float).reshape(-1, 4)

    def to_dict(self, radius_m: float | None = None) -> dict:
        out = {"method": self.method, "condition": self.condition, "planes": []}
        for k, node in enumerate(self.planes):
            d = {"node": node, "mr_kg_m": float(self.mr_kg_m[k]),
                 "angle_deg": float(self.angle_deg[k])}
            if radius_m:
                d["mass_kg"] = float(self.mass_kg(radius_m)[k])
                d["radius_m"] = radius_m
            out["planes"].append(d)
        out["predicted_residual_rms_m"] = float(np.sqrt(np.mean(
            np.abs(self.predicted_residual) ** 2)))
        return out


def with_unbalance(model: RotorModel, extra_rows: np.ndarray) -> RotorModel:
    """A copy of ``model`` with unbalance rows added (e.g. trial or correction weights)."""
    out = copy.copy(model)
    out.unbalance = np.vstack([model.unbalance.reshape(-1, 4),
                               np.asarray(extra_rows, dtype=float).reshape(-1, 4)])
    return out


def weight_row(model: RotorModel, node: str | int, mr_kg_m: float, phase_deg: float
               ) -> np.ndarray:
    """One unbalance row (node 0-based, m·r, phase rad, rotor) at a user node."""
    i = _node(model, node)
    return np.array([[i, mr_kg_m, np.radians(phase_deg), model.node_rotor[i]]])


def _node(model: RotorModel, node: str | int) -> int:
    try:
        return model.node_index(node)
    except KeyError as exc:
        raise UserError(f"balance plane: {exc.args[0]}") from None


def _probe_index(model: RotorModel, probes: Sequence[str] | None) -> list[int]:
    names = [p.name for p in model.probes]
    if probes is None:
        if not names:
            raise UserError(f"{model.source}: probes: balancing needs probes in the rotor file")
        return list(range(len(names)))
    out = []
    for p in probes:
        if p not in names:
            raise UserError(f"probe {p!r} is not in {model.source} (probes: {', '.join(names)})")
        out.append(names.index(p))
    return out


def model_influence(model: RotorModel, planes: Sequence[str | int],
                    speeds_rad_s: Sequence[float], probes: Sequence[str] | None = None
                    ) -> np.ndarray:
    """Influence matrix ``A[s, p, k]`` (m per kg·m) of the FE model: probe p's 1× reading
    at speed s for 1 kg·m at 0° in plane k (user node), the model's own unbalance left out."""
    speeds = np.asarray(speeds_rad_s, dtype=float)
    idx = _probe_index(model, probes)
    A = np.zeros((speeds.size, len(idx), len(planes)), dtype=complex)
    for k, node in enumerate(planes):
        row = weight_row(model, node, 1.0, 0.0)
        res = unbalance_response(model, speeds, unbalance=row, method="direct")
        rotor = int(row[0, 3])
        for j, p in enumerate(idx):
            A[:, j, k] = res.probe(model.probes[p].name, rotor=rotor)
    return A


def trial_influence(initial: OneX, trials: Sequence[tuple[complex, OneX]]) -> np.ndarray:
    """Classical influence coefficients from trial-weight runs: ``trials[k]`` is (the trial
    weight in plane k as complex m·r (kg·m), the 1× vectors measured with it added);
    ``A[:, :, k] = (R_k − R0) / T_k``."""
    A = np.zeros(initial.vectors.shape + (len(trials),), dtype=complex)
    for k, (t, run) in enumerate(trials):
        if run.vectors.shape != initial.vectors.shape or list(run.probes) != list(initial.probes):
            raise UserError(f"trial run {k + 1}: its probes and speeds differ from the "
                            f"initial run's")
        if t == 0:
            raise UserError(f"trial run {k + 1}: the trial weight is zero")
        A[:, :, k] = (run.vectors - initial.vectors) / t
    return A


def solve_correction(A: np.ndarray, initial: OneX, planes: Sequence[str | int],
                     method: str = "model") -> Correction:
    """Least-squares correction ``W = argmin ‖R0 + A W‖`` over all probes and speeds."""
    S, P, K = A.shape
    if S * P < K:
        raise UserError(f"{K} balance planes need at least {K} readings (probes × speeds); "
                        f"got {S * P}")
    Af = A.reshape(S * P, K)
    r0 = initial.vectors.reshape(S * P)
    W, *_ = np.linalg.lstsq(Af, -r0, rcond=None)
    sv = np.linalg.svd(Af, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    return Correction(planes=[str(p) for p in planes], weights=W, method=method,
                      predicted_residual=(r0 + Af @ W).reshape(S, P), condition=cond)


def model_correction(model: RotorModel, initial: OneX, planes: Sequence[str | int]
                     ) -> Correction:
    """Model-based balancing: the correction from measured 1× vectors and the FE model's
    influence coefficients at the measured speeds and probes."""
    A = model_influence(model, planes, initial.speeds_rad_s, initial.probes)
    return solve_correction(A, initial, planes, "model")


def one_x_vectors(t: np.ndarray, theta: np.ndarray, signals: np.ndarray,
                  revolutions: int) -> np.ndarray:
    """1× vectors (complex, ``x = Re(V e^{iθ})``) of ``signals[:, c]`` over the last
    ``revolutions`` whole shaft revolutions (shaft angle ``theta``, rad)."""
    end = theta[-1]
    start = end - 2 * np.pi * revolutions
    first = int(np.searchsorted(theta, start + 1e-9 * (1.0 + abs(start)), side="left"))
    if first < 1 or len(theta) - first < 8 * revolutions:
        raise ValueError("the record is shorter than the revolutions asked for")
    # samples in (start, end], each weighted by its angle step: the rectangle rule, exact
    # for a periodic signal sampled evenly over whole revolutions
    th = theta[first:]
    dth = np.diff(theta[first - 1:])
    e = np.exp(-1j * th) * dth
    sel = slice(first, None)
    return (e @ signals[sel]) / (np.pi * revolutions)


def measure_one_x(model: RotorModel, speeds_rad_s: Sequence[float],
                  probes: Sequence[str] | None = None, *, settle_s: float | None = None,
                  revolutions: int = 20, steps_per_rev: int = 128,
                  n_modes: int | None = None) -> OneX:
    """1× vectors of a Newmark simulation of ``model`` (its unbalance rows) at each speed:
    run from rest for ``settle_s`` (default: 8 time constants of the least damped mode,
    at least 0.3 s), then read the last ``revolutions`` whole revolutions."""
    from rotor_twin.solvers.time_response import simulate

    idx = _probe_index(model, probes)
    names = [model.probes[i].name for i in idx]
    speeds = np.asarray(speeds_rad_s, dtype=float)
    settle = settle_time(model) if settle_s is None else settle_s
    V = np.zeros((speeds.size, len(idx)), dtype=complex)
    for s, w in enumerate(speeds):
        dur = settle + revolutions * 2 * np.pi / w
        res = simulate(model, float(w), dur, steps_per_rev=steps_per_rev, n_modes=n_modes)
        cols = [res.output_names.index(n) for n in names]
        V[s] = one_x_vectors(res.t, res.theta[:, 0], res.outputs[:, cols], revolutions)
    return OneX(speeds_rad_s=speeds, probes=names, vectors=V)


def settle_time(model: RotorModel, factor: float = 8.0, floor_s: float = 0.3,
                cap_s: float = 3.0) -> float:
    """Time (s) for the free transient of the least damped mode (at rest, no gyroscopics)
    to decay by ``e^{-factor}``, kept within [floor_s, cap_s]."""
    import scipy.linalg as sla

    n = model.n_dof
    lam = sla.eigvals(np.block([[np.zeros((n, n)), np.eye(n)],
                                [-np.linalg.solve(model.M, model.K),
                                 -np.linalg.solve(model.M, model.C)]]))
    decay = -lam.real[(np.abs(lam.imag) > 1e-6) & (lam.real < 0)]
    sigma = float(decay.min()) if decay.size else factor / cap_s
    return float(min(max(factor / sigma, floor_s), cap_s))
