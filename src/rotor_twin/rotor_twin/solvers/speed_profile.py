"""Reference speed as a function of time: constant, ramp to a setpoint, or arbitrary.

Every profile gives, at the end of each time step, the reference speed Ω,
the reference shaft angle θ = ∫ Ω dt (integrated exactly for piecewise-linear
speed) and the angular acceleration Ω'. Rotor j turns at ``r_j Ω`` with
angle ``r_j θ`` (its speed ratio). :class:`SpeedRamp` is the stateful form the live
twin steps in blocks (speeds independent of how the samples are split).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np


def ramp(omega0: float, theta0: float, target: float, rate: float, dt: float,
         n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Speed moving from ``omega0`` toward ``target`` at ``|rate|`` rad/s², then
    holding. Returns (Ω, θ, Ω') at t = dt, 2 dt, ..., n dt after the start.

    θ is the exact integral of the piecewise-linear Ω; Ω' is the mean
    acceleration over each step (0 once the target is reached).
    """
    tau = dt * np.arange(1, n + 1)
    rate = abs(float(rate))
    d = float(target) - float(omega0)
    if rate == 0.0 or d == 0.0:
        w = np.full(n, float(omega0))
        return w, theta0 + omega0 * tau, np.zeros(n)
    s = np.sign(d)
    t_end = abs(d) / rate
    tr = np.minimum(tau, t_end)
    w = omega0 + s * rate * tr
    th = theta0 + omega0 * tr + 0.5 * s * rate * tr**2 + target * (tau - tr)
    w_prev = np.r_[omega0, w[:-1]]
    return w, th, (w - w_prev) / dt


def from_function(speed: Callable[[np.ndarray], np.ndarray], t0: float, omega0: float,
                  theta0: float, dt: float, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Arbitrary speed Ω(t) sampled at the step ends; θ by the trapezoidal rule,
    Ω' by the step difference. ``speed`` takes an array of times (s)."""
    t = t0 + dt * np.arange(1, n + 1)
    w = np.asarray(speed(t), dtype=float).reshape(n)
    w_prev = np.r_[omega0, w[:-1]]
    th = theta0 + np.cumsum(0.5 * dt * (w + w_prev))
    return w, th, (w - w_prev) / dt


def from_samples(w: np.ndarray, omega0: float, theta0: float,
                 dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Speeds given at the end of each step (array); θ by trapezoids, accumulated step
    by step from ``theta0`` (so a profile split into several calls gives bitwise the same
    angles as one call)."""
    w = np.asarray(w, dtype=float).ravel()
    w_prev = np.empty_like(w)  # (np.r_ costs more than the rest together)
    w_prev[:1] = omega0
    w_prev[1:] = w[:-1]
    inc = 0.5 * dt * (w + w_prev)
    if inc.size:
        inc[0] += theta0
    return w, np.cumsum(inc), (w - w_prev) / dt


class SpeedRamp:
    """Reference spin speed moving toward a setpoint at a constant rate (rad/s, rad/s²).

    The speed at a sample is a function of the samples elapsed since the command only,
    not of how they are split into calls, so stepping in blocks of any size (the
    integrator's fast mode) gives bitwise the same speeds."""

    def __init__(self, speed_rad_s: float, ramp_rad_s2: float) -> None:
        self.speed = float(speed_rad_s)
        self.target = float(speed_rad_s)
        self.ramp = float(ramp_rad_s2)
        self._from = self.speed  # speed when the command was given
        self._elapsed = 0  # samples stepped since

    def command(self, target_rad_s: float, ramp_rad_s2: float) -> None:
        self.target = float(target_rad_s)
        self.ramp = float(ramp_rad_s2)
        self._from, self._elapsed = self.speed, 0

    def state(self) -> tuple:
        """Everything the ramp's future depends on (for :meth:`restore`)."""
        return self.speed, self.target, self.ramp, self._from, self._elapsed

    def restore(self, state: tuple) -> None:
        self.speed, self.target, self.ramp, self._from, self._elapsed = state

    def advance(self, n: int, dt: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Speeds at the next ``n`` samples (the first is the current speed), their
        accelerations, and the speed at the sample after them (the new current speed)."""
        s = self._profile(n, dt)
        accel = np.diff(s) / dt
        return s[:-1], accel, float(s[-1])

    def step_end_speeds(self, n: int, dt: float) -> np.ndarray:
        """Speeds at the ends of the next ``n`` steps (the last is the new current speed);
        the same as ``advance``'s samples shifted by one, without the accelerations."""
        return self._profile(n, dt)[1:]

    def _profile(self, n: int, dt: float) -> np.ndarray:
        """Speeds at the current sample and the ``n`` after it; moves the ramp on by n."""
        gap = self.target - self._from
        if gap == 0.0:
            s = np.full(n + 1, self.target)
        else:
            ramped = self.ramp * ((self._elapsed + np.arange(n + 1)) * dt)
            s = np.where(ramped >= abs(gap), self.target,
                         self._from + math.copysign(1.0, gap) * ramped)
        self._elapsed += n
        self.speed = float(s[-1])
        return s
