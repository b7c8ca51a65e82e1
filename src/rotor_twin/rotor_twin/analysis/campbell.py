"""Campbell diagram: modes tracked over a speed range, and critical speeds.

Modes are followed from one speed to the next by eigenvector correlation
(MAC, with an optimal assignment), not by sorting, so crossing curves keep
their identity. A critical speed is a speed where a tracked curve ω_k(Ω)
meets an excitation line ``order · Ω``; it is refined by the secant method
on ``ω_k(Ω) − order·Ω`` with fresh modal solutions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from rotor_twin.analysis.modes import ModalResults, complex_modes, mac
from rotor_twin.model.assembly import RotorModel

_EXTRA_CANDIDATES = 6


@dataclass
class CriticalSpeed:
    """Where tracked mode ``mode`` meets the line ``order × Ω``."""

    speed_rad_s: float
    mode: int
    order: float
    whirl: str
    frequency_rad_s: float

    def to_dict(self) -> dict:
        return {"speed_rad_s": self.speed_rad_s, "speed_rpm": self.speed_rad_s * 30 / np.pi,
                "mode": self.mode, "order": self.order, "whirl": self.whirl,
                "frequency_rad_s": self.frequency_rad_s}


@dataclass
class CampbellResults:
    """Tracked modes over speed: arrays ``[n_speeds, n_modes]``."""

    speeds_rad_s: np.ndarray
    natural_frequency_rad_s: np.ndarray
    damped_frequency_rad_s: np.ndarray
    damping_ratio: np.ndarray
    whirl_index: np.ndarray
    damped: bool
    critical_speeds: list[CriticalSpeed] = field(default_factory=list)
    orders: tuple[float, ...] = (1.0,)

    @property
    def n_modes(self) -> int:
        return self.natural_frequency_rad_s.shape[1]

    def whirl(self, mode: int) -> str:
        """Whirl of a tracked mode (majority over the speeds above zero)."""
        w = self.whirl_index[self.speeds_rad_s > 0, mode]
        if w.size == 0:
            w = self.whirl_index[:, mode]
        return "forward" if np.median(w) > 0 else "backward"

    def to_dict(self) -> dict:
        return {
            "speeds_rad_s": self.speeds_rad_s,
            "damped": self.damped,
            "orders": list(self.orders),
            "modes": [
                {"mode": k, "whirl": self.whirl(k),
                 "frequency_rad_s": self.natural_frequency_rad_s[:, k],
                 "damping_ratio": self.damping_ratio[:, k]}
                for k in range(self.n_modes)
            ],
            "critical_speeds": [c.to_dict() for c in self.critical_speeds],
        }

    def plot(self, path: str | None = None, title: str | None = None):
        from rotor_twin.plots.linear import plot_campbell

        return plot_campbell(self, path=path, title=title)


def _track_step(prev_shapes: np.ndarray, prev_w: np.ndarray, res: ModalResults,
                n_cand: int) -> np.ndarray:
    """Indices into ``res`` of the modes that continue each tracked mode."""
    cand = min(n_cand, res.n_modes)
    m = mac(prev_shapes, res.shapes[:, :cand])
    jump = np.abs(prev_w[:, None] - res.natural_frequency_rad_s[None, :cand]) / (
        prev_w[:, None] + 1.0)
    rows, cols = linear_sum_assignment((1.0 - m) + 0.1 * jump)
    out = np.empty(len(prev_w), dtype=int)
    out[rows] = cols
    return out


def campbell(
    model: RotorModel,
    speeds_rad_s: np.ndarray,
    n_modes: int = 8,
    *,
    damped: bool = False,
    orders: tuple[float, ...] = (1.0,),
    refine: bool = True,
    progress: bool = False,
) -> CampbellResults:
    """Track the first ``n_modes`` modes over reference speeds (rad/s).

    ``damped=False`` (default) gives the undamped gyroscopic frequencies, the
    usual basis of critical speeds (API 684); ``damped=True`` keeps C and
    reports ω_n = |λ| and ζ. At zero speed the degenerate x/y pairs are
    split with a vanishing speed so that their whirl is defined.
    """
    speeds = np.asarray(speeds_rad_s, dtype=float)
    if speeds.ndim != 1 or speeds.size < 2 or np.any(np.diff(speeds) <= 0):
        raise ValueError("speeds must be an increasing 1-D array of at least two values")
    tiny = 1e-7 * max(abs(speeds[-1]), 1.0)
    n_cand = n_modes + _EXTRA_CANDIDATES
    N = speeds.size
    wn = np.full((N, n_modes), np.nan)
    wd = np.full((N, n_modes), np.nan)
    zeta = np.full((N, n_modes), np.nan)
    wi = np.full((N, n_modes), np.nan)
    shapes_hist = []
    prev_shapes = prev_w = None
    it = range(N)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="campbell", unit="speed", file=__import__("sys").stderr)
    for i in it:
        s = speeds[i] if speeds[i] != 0 else tiny
        res = complex_modes(model, s, damped=damped, with_undamped=False)
        if res.n_modes < n_modes:
            raise ValueError(f"only {res.n_modes} oscillatory modes at {speeds[i]:g} rad/s; "
                             f"ask for fewer than {n_modes}")
        idx = (np.arange(n_modes) if prev_shapes is None
               else _track_step(prev_shapes, prev_w, res, n_cand))
        wn[i] = res.natural_frequency_rad_s[idx]
        wd[i] = res.damped_frequency_rad_s[idx]
        zeta[i] = res.damping_ratio[idx]
        wi[i] = res.whirl_index[idx]
        prev_shapes, prev_w = res.shapes[:, idx], wn[i]
        shapes_hist.append(prev_shapes)
    out = CampbellResults(speeds, wn, wd, zeta, wi, damped, orders=tuple(orders))
    out.critical_speeds = _critical_speeds(model, out, shapes_hist, damped, refine)
    return out


def _critical_speeds(model, cr: CampbellResults, shapes_hist, damped: bool,
                     refine: bool) -> list[CriticalSpeed]:
    out: list[CriticalSpeed] = []
    s = cr.speeds_rad_s
    for order in cr.orders:
        for k in range(cr.n_modes):
            f = cr.natural_frequency_rad_s[:, k] - order * s
            for i in np.nonzero(np.sign(f[:-1]) * np.sign(f[1:]) <= 0)[0]:
                if f[i] == 0 and i > 0:
                    continue  # counted in the previous interval
                a, b, fa, fb = s[i], s[i + 1], f[i], f[i + 1]
                x = a if fa == fb else a - fa * (b - a) / (fb - fa)
                w = x * order
                if refine and fa != fb:
                    ref = shapes_hist[i][:, k : k + 1]
                    x, w = _secant(model, order, ref, a, fa, b, fb, damped)
                out.append(CriticalSpeed(float(x), k, float(order), cr.whirl(k), float(w)))
    out.sort(key=lambda c: (c.order, c.speed_rad_s))
    return out


def _secant(model, order, ref_shape, a, fa, b, fb, damped, iters: int = 8):
    """Refine a root of ω(Ω) − order·Ω in [a, b] (Illinois regula falsi, fresh modes)."""

    def f(x: float) -> float:
        res = complex_modes(model, x, damped=damped, with_undamped=False)
        j = int(np.argmax(mac(ref_shape, res.shapes)[0]))
        return float(res.natural_frequency_rad_s[j] - order * x)

    side = 0
    x = a - fa * (b - a) / (fb - fa)
    for _ in range(iters):
        fx = f(x)
        if abs(fx) < 1e-7 * (abs(x) + 1.0):
            break
        if np.sign(fx) == np.sign(fa):
            a, fa = x, fx
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb = x, fx
            if side == 1:
                fa *= 0.5
            side = 1
        x = a - fa * (b - a) / (fb - fa)
    return x, x * order
