"""Residuals of one window: measured order content minus the healthy model's, in units of
its uncertainty.

For every plane and tracked order k (forward circle at +k, backward at −k of the orbit's
full spectrum) the residual is ``R = Z_measured − Z_healthy`` with the healthy spectrum
synthesised over the window's own speed profile (so 1× leakage during a ramp is
predicted). Its variance is

    v = v_noise + ε² (|Z_healthy(+k)|² + |Z_healthy(−k)|²)

with ``v_noise`` the residual spectrum's mean power in the bins around the order (the
window's own noise floor: broadband noise, and the smeared free transients a speed change
leaves; a line sits on one bin, these do not) and ε the healthy model's relative
uncertainty (1× and its leakage) of the plane's whole amplitude at that order, in either
whirl direction (so a noise-free record of an isotropic rotor, whose backward circle is
~0, does not read the model's small backward error as a fault). Under a healthy machine
``|R|²/v`` is then ~Exp(1) per complex value (F(2, 2m) with the floor from m bins),
whatever the speed, the amplitude or the window length — the thresholds follow from
that, not from the machine.

Also here: the strongest sub-synchronous line of the residual (oil whirl/whip, rub
sub-harmonics, free transients), with its order refined by interpolation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rotor_twin.diagnosis.features import FeatureSet
from rotor_twin.diagnosis.reference import HealthyReference

#: bins either side of an order that give its noise floor
NOISE_BINS = 8
SUBSYNC_BAND = (0.05, 0.95)
SYNTH_SAMPLES_PER_REV = 64


@dataclass
class Residual:
    """Normalised residuals of one window over all planes.

    ``y[k]``: complex residual / sqrt(v) for order ``orders[k]``, layout ``[2P]``
    (plane-major, forward then backward circle); ``raw[k]`` the residual in m,
    ``sigma[k]`` sqrt(v) in m, ``pvalue[k]`` per value (F test against the floor).
    """

    speed_rad_s: float
    t_start_s: float
    t_end_s: float
    n_revs: int
    orders: tuple[float, ...]
    y: np.ndarray  # [n_orders, 2P] complex
    raw: np.ndarray  # [n_orders, 2P] complex (m)
    sigma: np.ndarray  # [n_orders, 2P] (m)
    healthy: np.ndarray  # [n_orders, 2P] complex: the healthy circles (m)
    measured: np.ndarray  # [n_orders, 2P] complex: measured circles (m)
    chi2_equiv: np.ndarray  # [n_orders, 2P]: χ²(2)-equivalent of each value's F test
    noise_dof: int
    # strongest sub-synchronous residual line
    sub_order: float  # signed (+ forward)
    sub_amplitude_m: float  # per plane max
    sub_chi2: float  # χ²(2) equivalent of its F statistic, corrected for the bins searched
    sub_plane_amplitudes: np.ndarray  # [P] complex circle amplitude at the line's bin
    abs_max_radius_m: np.ndarray  # [P]
    abs_min_radius_m: np.ndarray  # [P]
    speed_spread: float

    def order_index(self, order: float) -> int:
        return int(np.argmin(np.abs(np.asarray(self.orders) - order)))


def f2_logsf(x: np.ndarray, m: np.ndarray) -> np.ndarray:
    """ln P(F > x) for F(2, 2m) — exactly ``−m ln(1 + x/m)`` (|R|²/v̂ of one complex value
    against a floor from m bins)."""
    return -m * np.log1p(np.maximum(x, 0.0) / m)


def _floors(power: np.ndarray, excluded: np.ndarray, n: int = NOISE_BINS,
            guard: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Mean power and bin count in the ``n`` bins either side of every bin, leaving out
    the ``excluded`` bins and the ``guard`` bins next to the centre (the centre too)."""
    ok = np.ones(power.size)
    ok[excluded] = 0.0
    pw = power * ok
    k = np.ones(2 * n + 1)
    k[n - guard:n + guard + 1] = 0.0
    s = np.convolve(pw, k, mode="same")
    c = np.convolve(ok, k, mode="same")
    return s / np.maximum(c, 1.0), np.maximum(c, 1.0).astype(int)


def window_residual(features: list[FeatureSet], reference: HealthyReference,
                    orders: tuple[float, ...], model_uncertainty: float) -> Residual:
    """The normalised residual of one window; ``features``: one per plane, in the
    reference's plane order, all of the same window."""
    f0 = features[0]
    so = np.asarray(f0.spectrum_orders)
    n_revs = f0.n_revs
    pred = reference.window_spectrum(f0.rev_times_s, f0.theta_start_rad,
                                     SYNTH_SAMPLES_PER_REV, so)
    P = len(features)
    no = len(orders)
    centre = int(np.argmin(np.abs(so)))  # bin of order 0
    order_bins = sorted({int(round(sg * o * n_revs)) for o in orders for sg in (1, -1)} | {0})
    excl = centre + np.array(order_bins)
    excl_set = set(excl.tolist())
    shape = (no, 2 * P)
    raw = np.zeros(shape, complex)
    hea = np.zeros(shape, complex)
    mea = np.zeros(shape, complex)
    var = np.zeros(shape)
    fstat = np.zeros(shape)
    mbins = np.zeros(shape, int)
    sub_lo, sub_hi = SUBSYNC_BAND
    sub_idx = [int(i) for i in np.flatnonzero((np.abs(so) >= sub_lo) & (np.abs(so) <= sub_hi))
               if int(i) not in excl_set and 0 < i < so.size - 1]
    best = (-np.inf, 0, 0)  # (F statistic, bin, m)
    residual_spectra = []
    for p, f in enumerate(features):
        Zm = np.asarray(f.spectrum)
        Zh = pred[p]
        R = Zm - Zh
        residual_spectra.append(R)
        power = np.abs(R) ** 2
        floor, count = _floors(power, excl)
        for k, o in enumerate(orders):
            i_f, i_b = centre + int(round(o * n_revs)), centre - int(round(o * n_revs))
            # the model's error at a plane is ε of its whole healthy amplitude there, in
            # either whirl direction (an isotropic rotor's backward circle is ~0, its error
            # is not)
            v_model = model_uncertainty ** 2 * (abs(Zh[i_f]) ** 2 + abs(Zh[i_b]) ** 2)
            for side, sgn in enumerate((1, -1)):
                idx = i_f if sgn > 0 else i_b
                v_noise, m = float(floor[idx]), int(count[idx])
                v = v_noise + v_model
                val, h, me = R[idx], Zh[idx], Zm[idx]
                if sgn < 0:  # backward circle X_b = conj(Z(−k))
                    val, h, me = np.conj(val), np.conj(h), np.conj(me)
                j = 2 * p + side
                raw[k, j], hea[k, j], mea[k, j] = val, h, me
                var[k, j] = max(v, 1e-300)
                fstat[k, j] = abs(val) ** 2 / var[k, j]
                mbins[k, j] = m
        if sub_idx:
            floor2, count2 = _floors(power, excl, guard=2)
            fs_all = power[sub_idx] / np.maximum(floor2[sub_idx], 1e-300)
            i = int(np.argmax(fs_all))
            if fs_all[i] > best[0]:
                best = (float(fs_all[i]), sub_idx[i], int(count2[sub_idx[i]]))
    sig = np.sqrt(var)
    y = raw / sig
    # F(2, 2m) test of each value against its floor, as a χ²(2) equivalent
    chi = -2.0 * f2_logsf(fstat, mbins)  # χ²(2) has ln P(> c) = −c/2
    fs, idx, m = best
    if np.isfinite(fs):
        # the largest of the bins searched: P ≈ n · P(one), as a χ²(2) equivalent
        log_p = min(0.0, math.log(len(sub_idx) * P) + float(f2_logsf(np.array(fs), m)))
        sub_chi2 = -2.0 * log_p
        plane_amps = np.array([R[idx] for R in residual_spectra])
        k_best = int(np.argmax(np.abs(plane_amps)))
        # back to the window's own DFT phases (the spectrum is referred to θ = 0)
        R = residual_spectra[k_best][idx - 1:idx + 2] * np.exp(
            1j * so[idx - 1:idx + 2] * f0.theta_start_rad)
        a, b, c = R
        den = 2 * b - a - c
        delta = float(np.real((a - c) / den)) if abs(den) > 0 else 0.0
        sub_order = float(so[idx] + np.clip(delta, -0.5, 0.5) / n_revs)
        sub_amp = float(np.max(np.abs(plane_amps)))
    else:
        sub_order, sub_chi2, plane_amps, sub_amp = 0.0, 0.0, np.zeros(P, complex), 0.0
    return Residual(
        speed_rad_s=float(np.mean([f.speed_rad_s for f in features])),
        t_start_s=f0.t_start_s, t_end_s=f0.t_end_s, n_revs=n_revs, orders=tuple(orders),
        y=y, raw=raw, sigma=sig, healthy=hea, measured=mea, chi2_equiv=chi,
        noise_dof=int(2 * mbins.min()),
        sub_order=sub_order, sub_amplitude_m=sub_amp, sub_chi2=sub_chi2,
        sub_plane_amplitudes=plane_amps,
        abs_max_radius_m=np.array([f.abs_max_radius_m for f in features]),
        abs_min_radius_m=np.array([f.abs_min_radius_m for f in features]),
        speed_spread=float(max(f.speed_spread for f in features)),
    )
