"""What a live dashboard shows of the probe stream (no ROS): traces, orbits, 1×/2× vectors.

:class:`LiveView` keeps the last ``n_revs`` revolutions of every probe with the shaft
angle, and gives, on demand: the recent traces, the orbit of each measurement plane (x/y
from its two probes, :func:`~rotor_twin.signals.order_tracking.probes_to_xy`), and the
1× and 2× vectors of every probe, ``X_k = (2/N) Σ x_n e^{-i k θ_n}`` over whole
revolutions of the shaft angle θ — the convention of the steady-state prediction
(``x(t) = Re(X e^{i k Ω t})``), so :func:`predicted_vectors` is directly comparable.
Units at the edge: µm and degrees.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rotor_twin.signals.order_tracking import probes_to_xy

UM = 1e6  # m -> µm


@dataclass(frozen=True)
class Plane:
    """A measurement plane: its name and the indices and angles (rad) of its two probes."""

    name: str
    a: int
    b: int
    angle_a_rad: float
    angle_b_rad: float


def vector(k: int, x: np.ndarray, theta: np.ndarray) -> complex:
    """The k× vector (m, 0-peak) of ``x`` over whole revolutions of ``theta`` (rad)."""
    return complex(2.0 / x.size * np.sum(x * np.exp(-1j * k * theta))) if x.size else 0j


def polar(z: complex) -> dict[str, float]:
    """Amplitude (µm, 0-peak) and phase (deg) of a vector."""
    return {"amplitude_um": abs(z) * UM, "phase_deg": math.degrees(math.atan2(z.imag, z.real))}


class LiveView:
    """A rolling buffer of probe samples with views of it (see the module docstring)."""

    def __init__(self, probe_names: Sequence[str], planes: Sequence[Plane],
                 n_revs: int = 8, max_samples: int = 200_000) -> None:
        if n_revs < 1:
            raise ValueError(f"n_revs must be >= 1, got {n_revs}")
        self.probe_names = list(probe_names)
        self.planes = list(planes)
        self.n_revs = int(n_revs)
        self.max_samples = int(max_samples)
        self.t = np.zeros(0)
        self.theta = np.zeros(0)
        self.x = np.zeros((len(self.probe_names), 0))

    def push(self, t: np.ndarray, samples: np.ndarray, theta: np.ndarray) -> None:
        """Add a block: times (s), samples [n_probes, n] (m), shaft angle (rad)."""
        if samples.shape != (len(self.probe_names), t.size) or theta.size != t.size:
            raise ValueError(f"block shape {samples.shape} does not match "
                             f"{len(self.probe_names)} probes x {t.size} samples")
        self.t = np.concatenate([self.t, t])[-self.max_samples:]
        self.theta = np.concatenate([self.theta, theta])[-self.max_samples:]
        self.x = np.concatenate([self.x, samples], axis=1)[:, -self.max_samples:]

    def window(self) -> slice:
        """The samples of the last ``n_revs`` whole revolutions (all, if fewer)."""
        if self.theta.size < 2:
            return slice(0, self.theta.size)
        span = 2 * math.pi * self.n_revs
        start = int(np.searchsorted(self.theta, self.theta[-1] - span, side="right"))
        return slice(start, self.theta.size)

    def traces(self, n: int) -> dict[str, list[float]]:
        """The last ``n`` samples: time (s) and every probe (µm)."""
        out = {"t_s": self.t[-n:].tolist()}
        for i, name in enumerate(self.probe_names):
            out[name] = (self.x[i, -n:] * UM).tolist()
        return out

    def orbits(self) -> dict[str, dict[str, list[float]]]:
        """x/y (µm) of each plane over the window."""
        w = self.window()
        out = {}
        for p in self.planes:
            x, y = probes_to_xy(self.x[p.a, w], self.x[p.b, w], p.angle_a_rad, p.angle_b_rad)
            out[p.name] = {"x_um": (x * UM).tolist(), "y_um": (y * UM).tolist()}
        return out

    def vectors(self) -> dict[str, dict[str, dict[str, float]]]:
        """1× and 2× of every probe over the window: {probe: {"order1": polar, "order2": polar}}."""
        w = self.window()
        th = self.theta[w]
        return {name: {f"order{k}": polar(vector(k, self.x[i, w], th)) for k in (1, 2)}
                for i, name in enumerate(self.probe_names)}


def predicted_vectors(probe_names: Sequence[str], real: Sequence[Sequence[float]],
                      imag: Sequence[Sequence[float]], harmonic_indices: np.ndarray
                      ) -> dict[str, dict[str, dict[str, float]]]:
    """The predicted 1× and 2× (of the first base frequency) of every probe, as
    :meth:`LiveView.vectors` gives the measured ones; ``harmonic_indices`` [n_h, n_base]."""
    idx = np.asarray(harmonic_indices, dtype=int)
    out: dict[str, dict[str, dict[str, float]]] = {}
    for name, re, im in zip(probe_names, real, imag, strict=True):
        out[name] = {}
        for k in (1, 2):
            unit = np.zeros(idx.shape[1], dtype=int)
            unit[0] = k
            rows = np.flatnonzero((idx == unit).all(axis=1)) if idx.size else []
            if len(rows):
                out[name][f"order{k}"] = polar(complex(re[rows[0]], im[rows[0]]))
    return out
