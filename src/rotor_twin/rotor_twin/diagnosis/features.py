"""Vibration features of one measurement plane (an x/y probe pair) per analysis window.

The comparator node and the offline analysis both get their features here, from the
one order-tracking implementation in ``rotor_twin.signals.order_tracking``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from rotor_twin.signals import order_tracking as ot

#: Orders tracked exactly (order × n_revs must be an integer: n_revs a multiple of 6
#: gives ⅓× too; ½× needs an even n_revs): ½×, 1×, 2×, 3× and the contact harmonics 4–10×.
TRACKED_ORDERS: tuple[float, ...] = (0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0)
#: The full spectrum kept per window reaches this order (both whirl directions).
SPECTRUM_MAX_ORDER = 10.5
SUBSYNC_BAND = (0.05, 0.95)  # orders: the whole sub-synchronous range, 1× excluded
HALF_BAND = (0.3, 0.7)  # orders: oil whirl / half-order rub band
HIGH_HARMONICS = (4.0, 10.0)  # orders: sharp-contact (rub) signature


@dataclass
class FeatureSet:
    """Features of one window (an integer number of revolutions) at one plane.

    Complex amplitudes are 0-peak, phase relative to the keyphasor, in the convention
    ``x = Re(X e^{ikθ})``; ``forward``/``backward`` are the whirl circles
    ``X_f = (X+iY)/2``, ``X_b = (X−iY)/2`` of each order (full spectrum).
    Sub-synchronous quantities come from a Hann spectrum of the orbit ``x + iy``:
    ``subsync_order`` is the frequency of the largest sub-synchronous line as a
    fraction of running speed, signed (+ forward whirl, − backward).
    """

    plane: str
    t_start_s: float
    t_end_s: float
    n_revs: int
    speed_rad_s: float
    speed_min_rad_s: float
    speed_max_rad_s: float
    orders: np.ndarray  # [n_orders]
    x: np.ndarray  # complex [n_orders]
    y: np.ndarray
    forward: np.ndarray
    backward: np.ndarray
    subsync_amplitude_m: float  # band SUBSYNC_BAND, forward + backward
    half_band_amplitude_m: float  # band HALF_BAND
    subsync_order: float  # signed fraction of running speed of the largest line
    subsync_peak_m: float  # that line's amplitude (circle radius)
    high_harmonics_m: float  # root-sum-square of the circles at orders ±4..±10
    major_m: float  # 1× ellipse semi-major axis
    ellipticity: float  # 1× minor/major, + forward, − backward
    max_radius_m: float
    rms_radius_m: float
    crest_ratio: float
    ellipse_residual: float
    reverse_fraction: float
    inner_loops_per_rev: float
    flat_fraction: float  # dwell at the maximum radius beyond the 1× ellipse's
    contact_fraction: float  # NaN without a clearance
    # for model-based residuals: the orbit's full spectrum (rectangular window, circles
    # Z(order) as in ``order_tracking.full_spectrum``) up to ±SPECTRUM_MAX_ORDER, the
    # window's revolution boundary times (speed profile) and its start angle
    spectrum_orders: np.ndarray | None = None
    spectrum: np.ndarray | None = None
    rev_times_s: np.ndarray | None = None
    theta_start_rad: float = 0.0
    abs_max_radius_m: float = float("nan")  # max |x + iy| (from the probes' zero)
    abs_min_radius_m: float = float("nan")  # min |x + iy|

    # ------------------------------------------------------------------ helpers
    def _j(self, order: float) -> int:
        j = int(np.argmin(np.abs(self.orders - order)))
        if abs(self.orders[j] - order) > 1e-9:
            raise KeyError(f"order {order} not tracked (tracked {self.orders.tolist()})")
        return j

    def major(self, order: float) -> float:
        """Semi-major axis (m) of the order's ellipse: |X_f| + |X_b|."""
        j = self._j(order)
        return float(abs(self.forward[j]) + abs(self.backward[j]))

    def ratio(self, order: float) -> float:
        """Semi-major axis of ``order`` over that of 1×."""
        return self.major(order) / max(self.major(1.0), 1e-300)

    @property
    def subsync_ratio(self) -> float:
        """Sub-synchronous band amplitude over the 1× semi-major axis."""
        return self.subsync_amplitude_m / max(self.major(1.0), 1e-300)

    @property
    def subsync_frequency_rad_s(self) -> float:
        """Frequency of the largest sub-synchronous line (rad/s, unsigned)."""
        return abs(self.subsync_order) * self.speed_rad_s

    @property
    def whirl_1x(self) -> int:
        """+1 forward, −1 backward 1× whirl."""
        return 1 if abs(self.forward[self._j(1.0)]) >= abs(self.backward[self._j(1.0)]) else -1

    @property
    def speed_spread(self) -> float:
        """(max − min) instantaneous speed over the mean, within the window."""
        return (self.speed_max_rad_s - self.speed_min_rad_s) / max(self.speed_rad_s, 1e-300)

    @property
    def rev_speeds_rad_s(self) -> np.ndarray:
        """Mean speed of each revolution of the window (rad/s)."""
        if self.rev_times_s is None:
            return np.full(self.n_revs, self.speed_rad_s)
        return 2.0 * np.pi / np.diff(self.rev_times_s)

    def as_dict(self) -> dict:
        """Plain-Python form (complex numbers as [re, im]) for JSON and messages;
        the spectrum and the revolution times are left out."""
        d = asdict(self)
        for k in ("x", "y", "forward", "backward"):
            d[k] = [[float(v.real), float(v.imag)] for v in getattr(self, k)]
        d["orders"] = [float(v) for v in self.orders]
        for k in ("spectrum_orders", "spectrum", "rev_times_s"):
            d.pop(k, None)
        return d


def features_from_windows(
    windows: ot.AngleWindows,
    plane: str = "plane",
    ix: int = 0,
    iy: int = 1,
    clearance_m: float | None = None,
    orders: tuple[float, ...] = TRACKED_ORDERS,
) -> list[FeatureSet]:
    """One ``FeatureSet`` per resampled window for the x/y channels ``ix``/``iy``."""
    nw = windows.samples.shape[0]
    if nw == 0:
        return []
    if windows.n_revs < 4:
        raise ValueError(f"n_revs must be >= 4 to resolve sub-synchronous lines, got "
                         f"{windows.n_revs}")
    bins = np.asarray(orders, float) * windows.n_revs
    if np.any(np.abs(bins - np.round(bins)) > 1e-9):
        raise ValueError(f"orders {list(orders)} do not fall on bins of a {windows.n_revs}-"
                         "revolution window (order x n_revs must be an integer)")
    # one rectangular full spectrum of the orbit gives every order's circles exactly
    # (Z(+k) = X_f, Z(−k) = conj(X_b)); harmonics are read on their bins, so broadband
    # noise does not pass for sharp-contact harmonics
    fo_r, Z_r = ot.full_spectrum(windows, ix, iy, hann=False)
    centre = int(np.searchsorted(fo_r, -1e-9))
    jb = np.round(bins).astype(int)
    Xf, Xb = Z_r[:, centre + jb], np.conj(Z_r[:, centre - jb])
    X, Y = Xf + Xb, -1j * (Xf - Xb)
    fo, Z = ot.full_spectrum(windows, ix, iy, hann=True)
    sub = ot.band_amplitude(fo, Z, *SUBSYNC_BAND, exclude=(0.0, 1.0), n_revs=windows.n_revs)
    half = ot.band_amplitude(fo, Z, *HALF_BAND, exclude=(0.0, 1.0), n_revs=windows.n_revs)
    ks = np.arange(int(HIGH_HARMONICS[0]), int(HIGH_HARMONICS[1]) + 1)
    ks = ks[ks * windows.n_revs < fo_r.size // 2]
    cols = np.concatenate([np.searchsorted(fo_r, ks - 1e-9), np.searchsorted(fo_r, -ks - 1e-9)])
    high = np.sqrt(np.sum(np.abs(Z_r[:, cols]) ** 2, axis=-1))
    o = np.abs(fo)
    sel = (o >= SUBSYNC_BAND[0]) & (o <= SUBSYNC_BAND[1]) & (o < 1.0 - 1.0 / windows.n_revs)
    pk = ot.peak_order(fo, Z, sel)
    j1 = int(np.argmin(np.abs(np.asarray(orders) - 1.0)))
    shape = ot.orbit_shape(windows, ix, iy, clearance_m, sync=(X[:, j1], Y[:, j1])
                           if abs(orders[j1] - 1.0) < 1e-12 else None)
    keep = np.abs(fo_r) <= SPECTRUM_MAX_ORDER + 1e-9
    spr = windows.samples_per_rev
    rabs = np.hypot(windows.samples[:, ix, :], windows.samples[:, iy, :])
    zabs, zmin = rabs.max(axis=-1), rabs.min(axis=-1)
    out = []
    for w in range(nw):
        out.append(FeatureSet(
            plane=plane,
            t_start_s=float(windows.t_start[w]),
            t_end_s=float(windows.t_end[w]),
            n_revs=windows.n_revs,
            speed_rad_s=float(windows.speed_rad_s[w]),
            speed_min_rad_s=float(windows.speed_min_rad_s[w]),
            speed_max_rad_s=float(windows.speed_max_rad_s[w]),
            orders=np.asarray(orders, float),
            x=X[w].copy(), y=Y[w].copy(), forward=Xf[w].copy(), backward=Xb[w].copy(),
            subsync_amplitude_m=float(sub[w]),
            half_band_amplitude_m=float(half[w]),
            subsync_order=float(pk[w, 0]),
            subsync_peak_m=float(pk[w, 1]),
            high_harmonics_m=float(high[w]),
            major_m=float(shape.major_m[w]),
            ellipticity=float(shape.ellipticity[w]),
            max_radius_m=float(shape.max_radius_m[w]),
            rms_radius_m=float(shape.rms_radius_m[w]),
            crest_ratio=float(shape.crest_ratio[w]),
            ellipse_residual=float(shape.ellipse_residual[w]),
            reverse_fraction=float(shape.reverse_fraction[w]),
            inner_loops_per_rev=float(shape.inner_loops_per_rev[w]),
            flat_fraction=float(shape.flat_fraction[w]),
            contact_fraction=float(shape.contact_fraction[w]),
            spectrum_orders=fo_r[keep],
            spectrum=Z_r[w, keep].copy(),
            rev_times_s=np.concatenate([windows.t[w, ::spr], windows.t_end[w:w + 1]]),
            theta_start_rad=float(windows.theta[w, 0]),
            abs_max_radius_m=float(zabs[w]),
            abs_min_radius_m=float(zmin[w]),
        ))
    return out


def extract_features(
    x: np.ndarray,
    y: np.ndarray,
    sample_rate_hz: float,
    *,
    keyphasor_times: np.ndarray | None = None,
    shaft_angle_rad: np.ndarray | None = None,
    t0: float = 0.0,
    n_revs: int = 32,
    step_revs: int | None = None,
    samples_per_rev: int = 128,
    plane: str = "plane",
    clearance_m: float | None = None,
) -> list[FeatureSet]:
    """Features per window from a whole record of an x/y pair (offline analysis)."""
    win = ot.track_orders(np.vstack([x, y]), sample_rate_hz, keyphasor_times=keyphasor_times,
                          shaft_angle_rad=shaft_angle_rad, t0=t0, n_revs=n_revs,
                          step_revs=step_revs, samples_per_rev=samples_per_rev)
    return features_from_windows(win, plane, 0, 1, clearance_m)


@dataclass(frozen=True)
class SyncPrediction:
    """Healthy-model steady 1× at a plane for one speed (complex 0-peak, m)."""

    speed_rad_s: float
    x: complex
    y: complex

    @property
    def forward(self) -> complex:
        return 0.5 * (self.x + 1j * self.y)

    @property
    def backward(self) -> complex:
        return 0.5 * (self.x - 1j * self.y)

    @property
    def major_m(self) -> float:
        return abs(self.forward) + abs(self.backward)
