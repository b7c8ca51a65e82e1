"""Synthetic probe signals with known content, for the order-tracking and comparator tests."""

from __future__ import annotations

import numpy as np


def speed_profile(t: np.ndarray, segments: list[tuple[float, float]],
                  ramp_s: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """Speed (rad/s) and shaft angle for piecewise-constant speeds joined by linear ramps.

    ``segments``: (start time s, speed rad/s), in time order.
    """
    w = np.full_like(t, segments[0][1])
    for (t0, w_prev), (t1, w1) in zip(segments[:-1], segments[1:]):
        frac = np.clip((t - t1) / ramp_s, 0.0, 1.0)
        w = np.where(t >= t1, w_prev + (w1 - w_prev) * frac, w)
    theta = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(t))])
    return w, theta


def orbit(theta: np.ndarray, circles: dict[float, tuple[complex, complex]]) -> np.ndarray:
    """z = x + iy from forward/backward circles per order: {order: (X_f, X_b)}."""
    z = np.zeros(theta.shape, complex)
    for k, (xf, xb) in circles.items():
        z += xf * np.exp(1j * k * theta) + np.conj(xb) * np.exp(-1j * k * theta)
    return z


def clip_radius(z: np.ndarray, clearance: float, centre: complex = 0.0) -> np.ndarray:
    """Clip the orbit radially at a clearance circle (a crude rub: the stator stops it)."""
    r = np.abs(z - centre)
    scale = np.where(r > clearance, clearance / np.maximum(r, 1e-300), 1.0)
    return centre + (z - centre) * scale
