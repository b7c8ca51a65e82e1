"""Order vectors of a recording at its steady speeds, with the noise of each estimate.

A probe series (``t``, shaft angle θ, speed, readings) is cut into its constant-speed stretches
(the twin holds speeds at set points; ramps are left out). Each stretch is split into windows
of whole revolutions; in each window the complex amplitude of order k is
``V = (1/(π R)) Σ x e^{−ikθ} Δθ`` (``x = Re(V e^{ikθ})``). The mean over the windows is the
order vector, its standard error (window-to-window scatter / √n) the noise that weights the
fit and sets the intervals.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np


@dataclass
class OrderVectors:
    """``vectors[s, p, o]``: complex amplitude (m, 0-peak) of order ``orders[o]`` of probe
    ``probes[p]`` at speed ``speeds_rad_s[s]``; ``sigma`` the standard error (m) of each
    (per real and imaginary part)."""

    speeds_rad_s: np.ndarray
    probes: list[str]
    orders: np.ndarray
    vectors: np.ndarray
    sigma: np.ndarray
    windows: np.ndarray  # windows averaged per speed

    def order(self, k: float) -> tuple[np.ndarray, np.ndarray]:
        o = int(np.argmin(np.abs(self.orders - k)))
        if abs(self.orders[o] - k) > 1e-9:
            raise KeyError(f"order {k} was not estimated (orders {list(self.orders)})")
        return self.vectors[:, :, o], self.sigma[:, :, o]


def steady_stretches(speed: np.ndarray, rel_tol: float = 2e-3, min_samples: int = 64
                     ) -> list[tuple[int, int]]:
    """(start, stop) index ranges where the speed stays within ``rel_tol`` of its value."""
    out = []
    n = len(speed)
    a = 0
    while a < n:
        ref = speed[a]
        tol = rel_tol * max(abs(ref), 1e-9)
        b = a + 1
        while b < n and abs(speed[b] - ref) <= tol:
            b += 1
        if b - a >= min_samples and abs(ref) > 0:
            out.append((a, b))
        a = b
    return out


def order_vectors(t: np.ndarray, theta: np.ndarray, speed: np.ndarray, data: np.ndarray,
                  probes: Sequence[str], orders: Sequence[float] = (1.0, 2.0, 3.0, 0.5), *,
                  revolutions_per_window: int = 8, min_windows: int = 4,
                  settle_revolutions: int = 20) -> OrderVectors:
    """Order vectors at every steady stretch of at least ``settle_revolutions`` +
    ``min_windows`` windows; the first ``settle_revolutions`` of a stretch are skipped (the
    transient after a speed change). ``data`` is [n_probes, N]."""
    data = np.atleast_2d(np.asarray(data, dtype=float))
    orders = np.asarray(orders, dtype=float)
    R = int(revolutions_per_window)
    if R % 2 and np.any(np.abs(orders * R - np.round(orders * R)) > 1e-9):
        R += 1  # whole periods of the half order too
    speeds, V, S, W = [], [], [], []
    for a, b in steady_stretches(speed):
        th = theta[a:b] - theta[a]
        start = 2 * np.pi * settle_revolutions
        n_win = int((th[-1] - start) // (2 * np.pi * R))
        if n_win < min_windows:
            continue
        est = np.zeros((n_win, data.shape[0], len(orders)), dtype=complex)
        for w in range(n_win):
            lo, hi = start + 2 * np.pi * R * w, start + 2 * np.pi * R * (w + 1)
            i0 = int(np.searchsorted(th, lo, side="right"))
            i1 = int(np.searchsorted(th, hi, side="right"))
            if i0 < 1 or i1 <= i0:
                continue
            tw = th[i0:i1]
            dth = np.diff(th[i0 - 1:i1])
            E = np.exp(-1j * np.outer(tw + theta[a], orders)) * dth[:, None]  # [n, O]
            # normalised by the angle the samples cover (2πR to within a sample, when the
            # sampling is not locked to the revolutions)
            est[w] = data[:, a + i0:a + i1] @ E / (0.5 * dth.sum())
        speeds.append(float(np.median(speed[a:b])))
        V.append(est.mean(axis=0))
        # standard error of the mean, per real/imag part (pooled)
        spread = np.sqrt(0.5 * np.sum(np.abs(est - est.mean(axis=0)) ** 2, axis=0)
                         / max(n_win - 1, 1))
        S.append(spread / np.sqrt(n_win))
        W.append(n_win)
    if not speeds:
        raise ValueError("no steady-speed stretch long enough for order estimates "
                         f"({settle_revolutions} + {min_windows} x {R} revolutions)")
    return OrderVectors(np.array(speeds), list(probes), orders, np.array(V), np.array(S),
                        np.array(W))


def order_vectors_from_windows(windows: Sequence[Sequence], probes: Sequence[tuple[str, int,
                                                                                 float]],
                               orders: Sequence[float] = (1.0, 2.0, 3.0), *,
                               rel_tol: float = 2e-3, min_windows: int = 2) -> OrderVectors:
    """Order vectors from the comparator's tracked windows instead of a recording.

    ``windows``: complete windows, each a sequence of per-plane features (objects with
    ``plane``, ``t_start_s``, ``t_end_s``, ``speed_rad_s``, ``speed_min_rad_s``,
    ``speed_max_rad_s``, ``orders`` and the x/y complex amplitudes ``x``, ``y`` in the
    convention ``x = Re(X e^{ikθ})``, as :class:`rotor_twin.diagnosis.features.FeatureSet`);
    ``probes``: (probe name, index of its plane in a window, probe angle rad) — a probe at
    angle α reads ``cos α X + sin α Y``. Only steady windows (speed spread ≤ ``rel_tol``)
    that do not overlap each other are used; they are grouped by speed, and a speed with
    fewer than ``min_windows`` of them is left out. Mean and standard error as
    :func:`order_vectors`."""
    orders = np.asarray(orders, dtype=float)
    steady = sorted((w for w in windows
                     if (w[0].speed_max_rad_s - w[0].speed_min_rad_s)
                     <= rel_tol * max(abs(w[0].speed_rad_s), 1e-9)),
                    key=lambda w: w[0].t_start_s)
    groups: list[list] = []
    t_free = -np.inf
    for w in steady:
        if w[0].t_start_s < t_free - 1e-9:
            continue  # overlaps the last window taken: not independent
        t_free = w[0].t_end_s
        g = next((g for g in groups if abs(g[0][0].speed_rad_s - w[0].speed_rad_s)
                  <= rel_tol * abs(g[0][0].speed_rad_s)), None)
        if g is None:
            groups.append([w])
        else:
            g.append(w)
    speeds, V, S, W = [], [], [], []
    for g in groups:
        if len(g) < min_windows:
            continue
        est = np.zeros((len(g), len(probes), len(orders)), dtype=complex)
        for i, w in enumerate(g):
            for p, (_, plane, ang) in enumerate(probes):
                f = w[plane]
                idx = [int(np.argmin(np.abs(np.asarray(f.orders) - k))) for k in orders]
                if any(abs(f.orders[j] - k) > 1e-9 for j, k in zip(idx, orders, strict=True)):
                    raise KeyError(f"orders {list(orders)} not all tracked "
                                   f"({list(f.orders)})")
                est[i, p] = np.cos(ang) * f.x[idx] + np.sin(ang) * f.y[idx]
        n = len(g)
        mean = est.mean(axis=0)
        spread = np.sqrt(0.5 * np.sum(np.abs(est - mean) ** 2, axis=0) / max(n - 1, 1))
        speeds.append(float(np.mean([w[0].speed_rad_s for w in g])))
        V.append(mean)
        S.append(spread / np.sqrt(n))
        W.append(n)
    if not speeds:
        raise ValueError(f"no steady speed with {min_windows} non-overlapping windows "
                         f"({len(steady)} steady windows of {len(windows)})")
    return OrderVectors(np.array(speeds), [p[0] for p in probes], orders, np.array(V),
                        np.array(S), np.array(W))
