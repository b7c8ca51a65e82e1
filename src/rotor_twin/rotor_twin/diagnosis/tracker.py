"""Incremental order tracking: probe blocks in, one ``FeatureSet`` per plane per window out.

For a node that receives probe samples block by block. Windows are fixed: ``n_revs``
whole revolutions starting at keyphasor marks, advancing by ``step_revs`` (overlap
when smaller than ``n_revs``). The same resampling and feature code as the offline
``extract_features`` runs on each completed window.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rotor_twin.diagnosis.features import FeatureSet, features_from_windows
from rotor_twin.signals import order_tracking as ot

_MARGIN = 8  # samples kept either side of a window for the cubic interpolation


@dataclass(frozen=True)
class PlaneSpec:
    """A measurement plane: two probe channels (indices into the block) and their angles.

    ``clearance_m``, when known (a seal or a rub-prone location), enables the orbit's
    contact fraction; ``node`` (the model's node index) ties the plane to the rotor model
    for model-based residuals.
    """

    name: str
    channel_a: int
    channel_b: int
    angle_a_rad: float = 0.0
    angle_b_rad: float = np.pi / 2
    clearance_m: float | None = None
    node: int | None = None


class OrderTracker:
    """Accepts probe blocks incrementally and emits features per completed window.

    Give the shaft angle per sample, the speed per sample (angle integrated from the
    first sample: phases then relate to that instant, not a keyphasor), or keyphasor
    times (each mark is θ = 0 mod 2π; marks may arrive in any block, in time order).
    """

    def __init__(self, planes: list[PlaneSpec], n_revs: int = 32, step_revs: int | None = None,
                 samples_per_rev: int = 128) -> None:
        if not planes:
            raise ValueError("OrderTracker: at least one PlaneSpec is needed")
        if n_revs < 4 or n_revs % 2:
            raise ValueError(f"n_revs must be even and >= 4 (½× on a bin), got {n_revs}")
        self.planes = list(planes)
        self.n_revs = int(n_revs)
        self.step_revs = int(step_revs or n_revs)
        if not 1 <= self.step_revs:
            raise ValueError(f"step_revs must be >= 1, got {step_revs}")
        self.samples_per_rev = int(samples_per_rev)
        self._t = np.zeros(0)
        self._s: np.ndarray | None = None
        self._theta = np.zeros(0)  # NaN where unknown (keyphasor mode, past the last mark)
        self._marks: list[float] = []
        self._mark0 = 0  # global index of self._marks[0]
        self._mode: str | None = None
        self._next_rev: int | None = None  # revolution at which the next window starts

    # ------------------------------------------------------------------ input
    def push(
        self,
        t: np.ndarray,
        samples: np.ndarray,
        *,
        shaft_angle_rad: np.ndarray | None = None,
        speed_rad_s: np.ndarray | None = None,
        keyphasor_times: np.ndarray | None = None,
    ) -> list[FeatureSet]:
        """Add a block (``t`` [n], ``samples`` [n_channels, n]); return completed windows."""
        t = np.asarray(t, dtype=float)
        s = np.asarray(samples, dtype=float)
        if s.ndim != 2 or s.shape[1] != t.size:
            raise ValueError(f"samples must be [n_channels, {t.size}], got {s.shape}")
        need = max(max(p.channel_a, p.channel_b) for p in self.planes) + 1
        if s.shape[0] < need:
            raise ValueError(f"block has {s.shape[0]} channels, planes need {need}")
        if self._t.size and t.size and t[0] <= self._t[-1]:
            raise ValueError("block times must follow the previous block's")
        mode = ("angle" if shaft_angle_rad is not None else
                "speed" if speed_rad_s is not None else
                "keyphasor" if keyphasor_times is not None else None)
        if mode is None:
            raise ValueError("give shaft_angle_rad, speed_rad_s or keyphasor_times per block")
        if self._mode is None:
            self._mode = mode
        elif mode != self._mode:
            raise ValueError(f"block gives {mode} but the stream started with {self._mode}")
        theta = self._angle_for_block(t, shaft_angle_rad, speed_rad_s, keyphasor_times)
        self._t = np.concatenate([self._t, t])
        self._s = s if self._s is None else np.concatenate([self._s, s], axis=1)
        self._theta = np.concatenate([self._theta, theta])
        if self._mode == "keyphasor":
            self._theta = self._angle_from_marks(self._t)
        return self._emit()

    def _angle_for_block(self, t, angle, speed, kp) -> np.ndarray:
        if self._mode == "angle":
            th = np.asarray(angle, dtype=float)
            if th.shape != t.shape:
                raise ValueError(f"shaft_angle_rad has shape {th.shape}, block has {t.shape}")
            if self._theta.size:
                th = np.unwrap(np.concatenate([self._theta[-1:], th]))[1:]
            else:
                th = np.unwrap(th)
            return th
        if self._mode == "speed":
            w = np.asarray(speed, dtype=float)
            if w.shape != t.shape:
                raise ValueError(f"speed_rad_s has shape {w.shape}, block has {t.shape}")
            if self._theta.size:
                tt = np.concatenate([self._t[-1:], t])
                ww = np.concatenate([self._last_speed, w])
                start = self._theta[-1]
            else:
                tt, ww, start = t, w, 0.0
            inc = np.concatenate([[0.0], np.cumsum(0.5 * (ww[1:] + ww[:-1]) * np.diff(tt))])
            self._last_speed = w[-1:]
            return start + (inc[1:] if self._theta.size else inc)
        kpa = np.atleast_1d(np.asarray(kp, dtype=float))
        for m in kpa:
            if self._marks and m <= self._marks[-1]:
                raise ValueError("keyphasor times must increase across blocks")
            self._marks.append(float(m))
        return np.full(t.shape, np.nan)

    def _angle_from_marks(self, t: np.ndarray) -> np.ndarray:
        if len(self._marks) < 2:
            return np.full(t.shape, np.nan)
        kp = np.asarray(self._marks)
        th = ot.shaft_angle_from_keyphasor(t, kp) + ot.TWO_PI * self._mark0
        return np.where((t >= kp[0]) & (t <= kp[-1]), th, np.nan)

    # ------------------------------------------------------------------ output
    def _emit(self) -> list[FeatureSet]:
        out: list[FeatureSet] = []
        ok = np.isfinite(self._theta)
        if not ok.any():
            return out
        th_ok = self._theta[ok]
        if self._next_rev is None:
            self._next_rev = int(np.ceil(th_ok[0] / ot.TWO_PI - 1e-9))
        while True:
            a0 = ot.TWO_PI * self._next_rev
            a1 = ot.TWO_PI * (self._next_rev + self.n_revs)
            # keyphasor mode: one mark beyond the window keeps the spline end away
            if self._mode == "keyphasor" and (self._mark0 + len(self._marks) - 1
                                              < self._next_rev + self.n_revs + 1):
                break
            if th_ok[-1] < a1 + 1e-9:
                break
            idx = np.flatnonzero(ok)
            i0 = max(idx[np.searchsorted(th_ok, a0, side="right") - 1] - _MARGIN, idx[0])
            i1 = min(idx[np.searchsorted(th_ok, a1, side="left")] + _MARGIN, idx[-1])
            sl = slice(i0, i1 + 1)
            out.extend(self._window_features(self._t[sl], self._s[:, sl], self._theta[sl], a0))
            self._next_rev += self.step_revs
        self._trim()
        return out

    def _window_features(self, t, s, theta, a0) -> list[FeatureSet]:
        # every plane's x and y resampled together (one spline), then features per plane
        xy = []
        for p in self.planes:
            xy.extend(ot.probes_to_xy(s[p.channel_a], s[p.channel_b], p.angle_a_rad,
                                      p.angle_b_rad))
        win = ot.resample_to_angle(t, np.vstack(xy), theta, self.n_revs, self.n_revs,
                                   self.samples_per_rev)
        k = int(np.argmin(np.abs(win.theta[:, 0] - a0))) if win.theta.shape[0] else -1
        if k < 0 or abs(win.theta[k, 0] - a0) > 1e-6:
            return []
        sub = ot.AngleWindows(win.samples[k:k + 1], win.theta[k:k + 1], win.t[k:k + 1],
                              win.n_revs, win.samples_per_rev, win.speed_rad_s[k:k + 1],
                              win.speed_min_rad_s[k:k + 1], win.speed_max_rad_s[k:k + 1])
        feats = []
        for i, p in enumerate(self.planes):
            feats.extend(features_from_windows(sub, p.name, 2 * i, 2 * i + 1, p.clearance_m))
        return feats

    def _trim(self) -> None:
        a0 = ot.TWO_PI * self._next_rev
        ok = np.isfinite(self._theta)
        idx = np.flatnonzero(ok & (self._theta < a0))
        if idx.size > _MARGIN + 1:
            cut = idx[-_MARGIN - 1]
            self._t = self._t[cut:]
            self._s = self._s[:, cut:]
            self._theta = self._theta[cut:]
        if self._mode == "keyphasor" and len(self._marks) > 8:
            # keep the marks the spline needs around the next window
            keep_from = max(0, min(self._next_rev - self._mark0 - 3, len(self._marks) - 4))
            if self._t.size:
                keep_from = min(keep_from, int(np.searchsorted(self._marks, self._t[0])) - 1)
            keep_from = max(keep_from, 0)
            self._marks = self._marks[keep_from:]
            self._mark0 += keep_from
