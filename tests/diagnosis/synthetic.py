"""Synthetic probe signals with known content, for the order-tracking and comparator tests."""

from __future__ import annotations

import itertools

import numpy as np


def speed_profile(t: np.ndarray, segments: list[tuple[float, float]],
                  ramp_s: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    """Speed (rad/s) and shaft angle for piecewise-constant speeds joined by linear ramps.

    ``segments``: (start time s, speed rad/s), in time order.
    """
    w = np.full_like(t, segments[0][1])
    for (_, w_prev), (t1, w1) in itertools.pairwise(segments):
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


# --------------------------------------------------------------------------- a toy machine
WN, ZETA, MR = 429.0, 0.03, 4.0e-6  # natural frequency (rad/s), damping ratio, unbalance/mass


def healthy_1x(speed: np.ndarray | float) -> np.ndarray:
    """Forward 1× circle radius of an isotropic one-mode rotor: r Ω² / (ωn² − Ω² + 2iζωnΩ)."""
    w = np.asarray(speed, dtype=float)
    return MR * w**2 / (WN**2 - w**2 + 2j * ZETA * WN * w)


def prediction_for(speed: float):
    from rotor_twin.diagnosis.features import SyncPrediction

    xf = complex(healthy_1x(speed))
    # circle z = X_f e^{iθ}: x = Re(X_f e^{iθ}), y = Re(-i X_f e^{iθ})
    return SyncPrediction(speed, xf, -1j * xf)


def healthy_orbit(t: np.ndarray, w: np.ndarray, theta: np.ndarray, kick_m: float = 60e-6,
                  kick_zeta: float = 0.01) -> np.ndarray:
    """Quasi-steady 1× plus the free transient a speed change excites (at ωn, decaying)."""
    z = healthy_1x(w) * np.exp(1j * theta)
    moving = np.concatenate([[False], np.abs(np.diff(w)) > 1e-9])
    # each speed change kicks a free whirl at ωn decaying with kick_zeta·ωn (0.23 s)
    for k in np.flatnonzero(moving & ~np.roll(moving, 1)):
        tau = np.clip(t - t[k], 0, None)
        z = z + kick_m * np.exp(-kick_zeta * WN * tau) * np.exp(1j * WN * tau) * (t >= t[k])
    return z


def probe_stream(t, z, noise_m=0.3e-6, seed=0):
    """x and y probe channels (90° apart) with white noise."""
    rng = np.random.default_rng(seed)
    return np.vstack([z.real + rng.normal(0, noise_m, t.size),
                      z.imag + rng.normal(0, noise_m, t.size)])


def run_comparator(t, samples, theta, comparator, predict=prediction_for, block_s=0.1,
                   n_revs=32, step_revs=16, clearance_m=None):
    """Stream blocks through an OrderTracker into a Comparator; return (features, updates)."""
    from rotor_twin.diagnosis.tracker import OrderTracker, PlaneSpec

    tracker = OrderTracker([PlaneSpec("n24", 0, 1, clearance_m=clearance_m)], n_revs=n_revs,
                           step_revs=step_revs)
    fs = 1.0 / (t[1] - t[0])
    n_block = round(block_s * fs)
    feats, updates = [], []
    for i in range(0, t.size, n_block):
        sl = slice(i, i + n_block)
        for f in tracker.push(t[sl], samples[:, sl], shaft_angle_rad=theta[sl]):
            feats.append(f)
            pred = predict(f.speed_rad_s) if predict is not None else None
            updates.append((f, comparator.update(f, pred)))
    return feats, updates
