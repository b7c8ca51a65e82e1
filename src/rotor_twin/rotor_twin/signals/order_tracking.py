"""Synchronous order tracking: probe signals resampled to the shaft angle.

Why the shaft angle: at variable speed a line at order k (k cycles per revolution)
smears across frequency bins, but it stays at one bin in the angle domain. A window
that spans an integer number of revolutions, sampled uniformly in angle, puts every
integer (and, for an even count, half) order exactly on a DFT bin, so its amplitude
and phase come out exactly (no leakage) for constant and ramped speed alike.

Conventions (docs/conventions.md): a real signal's order-k content is
``x(θ) = Re(X_k e^{i k θ})`` with θ the shaft angle, zero at the keyphasor mark, so
``X_k`` is the 0-peak complex amplitude and ``angle(X_k)`` the phase relative to the
keyphasor (positive = lead; the industry "phase lag" is ``-angle``). For an x/y pair,
the orbit ``z = x + i y = Σ_k [X_f,k e^{ikθ} + conj(X_b,k) e^{-ikθ}]`` with forward
``X_f = (X + iY)/2`` and backward ``X_b = (X - iY)/2`` circles (full spectrum).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

TWO_PI = 2.0 * np.pi


# --------------------------------------------------------------------------- angle
def shaft_angle_from_keyphasor(t: np.ndarray, keyphasor_times: np.ndarray) -> np.ndarray:
    """Unwrapped shaft angle (rad) at times ``t`` from once-per-rev keyphasor times.

    The angle is 2πk at the k-th mark (k from 0) and a not-a-knot cubic spline in
    between, which is exact for constant speed and constant acceleration. Times
    outside the marks are extrapolated by the spline; callers use only windows
    between marks (``track_orders`` does).
    """
    kp = np.asarray(keyphasor_times, dtype=float)
    if kp.ndim != 1 or kp.size < 2:
        raise ValueError("keyphasor_times: need at least 2 once-per-revolution marks")
    if np.any(np.diff(kp) <= 0):
        raise ValueError("keyphasor_times: must be strictly increasing")
    angles = TWO_PI * np.arange(kp.size)
    if kp.size < 4:  # too few marks for a cubic: constant speed between them
        return np.interp(t, kp, angles)
    return CubicSpline(kp, angles, bc_type="not-a-knot")(t)


def keyphasor_times_from_angle(t: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Times where the unwrapped shaft angle crosses a multiple of 2π (linear interp)."""
    theta = np.asarray(theta, dtype=float)
    k0 = np.ceil(theta[0] / TWO_PI)
    k1 = np.floor(theta[-1] / TWO_PI)
    marks = TWO_PI * np.arange(k0, k1 + 1)
    return np.interp(marks, theta, t)


def keyphasor_marks(t: np.ndarray, angle: np.ndarray, angle_before: float,
                    dt: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Keyphasor times of a block of samples: the times at which the unwrapped shaft
    angle crosses a multiple of 2π (linear interpolation) and, for each, the sample
    index ``i`` whose interval (sample i-1, sample i] holds the crossing, counting from
    ``angle_before``, the angle at the sample before the block (so a signal split into
    blocks gives the same marks as a whole, each in one block); ``dt``: the sample
    interval (default: from ``t``). :func:`keyphasor_times_from_angle` is the
    whole-signal form."""
    a = np.concatenate(([angle_before], angle))
    if dt is None:
        dt = t[1] - t[0] if len(t) > 1 else 0.0
    rev = np.floor(a / TWO_PI)
    idx = np.flatnonzero(rev[1:] > rev[:-1])
    if idx.size == 0:
        return np.zeros(0), idx
    mark = (rev[idx] + 1.0) * TWO_PI
    frac = (mark - a[idx]) / (a[idx + 1] - a[idx])
    t_before = t[idx] - dt  # time of the sample before the crossing interval's end
    return t_before + frac * dt, idx


def probes_to_xy(
    r1: np.ndarray, r2: np.ndarray, angle1_rad: float, angle2_rad: float
) -> tuple[np.ndarray, np.ndarray]:
    """x and y displacements from two probes reading along ``angle1``/``angle2`` from x.

    Solves ``r_j = x cos a_j + y sin a_j``; the probes must not be (anti)parallel.
    """
    c1, s1, c2, s2 = np.cos(angle1_rad), np.sin(angle1_rad), np.cos(angle2_rad), np.sin(angle2_rad)
    det = c1 * s2 - s1 * c2
    if abs(det) < 1e-6:
        raise ValueError(
            f"probe angles {np.degrees(angle1_rad):.1f} and {np.degrees(angle2_rad):.1f} deg "
            "are parallel: cannot resolve x and y")
    r1 = np.asarray(r1, dtype=float)
    r2 = np.asarray(r2, dtype=float)
    return (s2 * r1 - s1 * r2) / det, (c1 * r2 - c2 * r1) / det


# --------------------------------------------------------------------------- resampling
@dataclass
class AngleWindows:
    """Signals resampled on a uniform shaft-angle grid, window by window.

    ``samples``: ``[n_windows, n_channels, n_revs * samples_per_rev]`` (signal units);
    ``theta``: ``[n_windows, n]`` grid angles (rad, unwrapped, start at 2πk);
    ``t``: times of the grid points (s); ``speed_rad_s``: mean speed per window;
    ``speed_min_rad_s``/``speed_max_rad_s``: extreme instantaneous speeds in the window.
    """

    samples: np.ndarray
    theta: np.ndarray
    t: np.ndarray
    n_revs: int
    samples_per_rev: int
    speed_rad_s: np.ndarray
    speed_min_rad_s: np.ndarray
    speed_max_rad_s: np.ndarray

    @property
    def t_start(self) -> np.ndarray:
        return self.t[:, 0]

    @property
    def t_end(self) -> np.ndarray:
        # time at the end of the last revolution (one grid step past the last point)
        dt_last = self.t[:, -1] - self.t[:, -2]
        return self.t[:, -1] + dt_last


def _as_channels(signals: np.ndarray) -> np.ndarray:
    s = np.asarray(signals, dtype=float)
    if s.ndim == 1:
        s = s[None, :]
    if s.ndim != 2:
        raise ValueError(f"signals: expected [n_channels, n_samples], got shape {s.shape}")
    return s


def resample_to_angle(
    t: np.ndarray,
    signals: np.ndarray,
    theta: np.ndarray,
    n_revs: int,
    step_revs: int | None = None,
    samples_per_rev: int = 128,
) -> AngleWindows:
    """Cut the record into windows of ``n_revs`` whole revolutions and resample them in angle.

    Windows start at keyphasor marks (θ = 2πk) and advance by ``step_revs``
    (default ``n_revs``, i.e. no overlap). ``theta`` is the unwrapped shaft angle per
    sample (increasing). Signals are interpolated by cubic splines in time; the grid
    times come from inverting θ(t) linearly between samples.
    """
    t = np.asarray(t, dtype=float)
    theta = np.asarray(theta, dtype=float)
    s = _as_channels(signals)
    if not (t.shape == theta.shape == s.shape[1:]):
        raise ValueError(
            f"t {t.shape}, theta {theta.shape} and signals {s.shape} disagree in length")
    if n_revs < 1:
        raise ValueError(f"n_revs must be >= 1, got {n_revs}")
    step = n_revs if step_revs is None else int(step_revs)
    if step < 1:
        raise ValueError(f"step_revs must be >= 1, got {step_revs}")
    if np.any(np.diff(theta) <= 0):
        raise ValueError("shaft angle must increase strictly (forward rotation)")
    k_first = int(np.ceil(theta[0] / TWO_PI - 1e-9))
    k_last = int(np.floor(theta[-1] / TWO_PI + 1e-9))
    starts = np.arange(k_first, k_last - n_revs + 1, step)
    n = n_revs * samples_per_rev
    if starts.size == 0:
        empty = np.zeros((0, n))
        return AngleWindows(np.zeros((0, s.shape[0], n)), empty, empty, n_revs,
                            samples_per_rev, np.zeros(0), np.zeros(0), np.zeros(0))
    grid = TWO_PI * (starts[:, None] + np.arange(n)[None, :] / samples_per_rev)
    grid = np.minimum(grid, theta[-1])
    tg = np.interp(grid, theta, t)
    spline = CubicSpline(t, s, axis=1)
    samples = np.moveaxis(spline(tg), 0, 1)  # [n_win, n_ch, n]
    t_end = np.interp(TWO_PI * (starts + n_revs), theta, t)
    mean_speed = TWO_PI * n_revs / (t_end - tg[:, 0])
    # instantaneous speed from the grid itself (dθ/dt between grid points)
    dtheta = TWO_PI / samples_per_rev
    inst = dtheta / np.diff(np.concatenate([tg, t_end[:, None]], axis=1), axis=1)
    return AngleWindows(samples, grid, tg, n_revs, samples_per_rev, mean_speed,
                        inst.min(axis=1), inst.max(axis=1))


# --------------------------------------------------------------------------- spectra
def order_spectrum(windows: AngleWindows, hann: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """One-sided order spectrum of real channels: ``(orders, X)``.

    ``X[w, c, j]`` is the complex 0-peak amplitude at ``orders[j] = j / n_revs`` in the
    convention ``x = Re(X e^{ikθ})`` (the DC term is the mean). With ``hann`` the
    window is Hann and amplitudes are scaled by its coherent gain (for peak finding
    of non-integer orders).
    """
    x = windows.samples
    n = x.shape[-1]
    if hann:
        w = np.hanning(n + 1)[:-1]  # periodic Hann: integer orders hit ±1 bin only
        x = x * w
        gain = w.sum()
    else:
        gain = n
    F = np.fft.rfft(x, axis=-1) / gain
    F[..., 1:] *= 2.0
    if n % 2 == 0:
        F[..., -1] /= 2.0
    # rfft(x)[j] = Σ x e^{-i k θ} = N X / 2 for x = Re(X e^{i k θ}), k = j / n_revs
    orders = np.arange(F.shape[-1]) / windows.n_revs
    return orders, F * _phase_to_origin(windows, orders)


def _phase_to_origin(windows: AngleWindows, orders: np.ndarray) -> np.ndarray:
    """Factor that refers each window's phases to θ = 0 instead of the window start.

    Integer orders are unchanged (the start is a multiple of 2π); fractional orders
    (½×) are then consistent between windows, referred to the record's angle origin
    (the first keyphasor mark when the angle comes from keyphasor times).
    """
    return np.exp(-1j * orders[None, None, :] * windows.theta[:, :1, None])


def full_spectrum(
    windows: AngleWindows, ix: int = 0, iy: int = 1, hann: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Full (two-sided) spectrum of the orbit ``z = x + i y``: ``(orders, Z)``.

    ``Z[w, j]`` is the complex radius of the circle at ``orders[j]`` (positive =
    forward whirl, negative = backward): ``z = Σ_j Z_j e^{i orders_j θ}``, so
    ``Z(+k) = X_f,k`` and ``Z(-k) = conj(X_b,k)``. Orders are sorted ascending.
    """
    z = windows.samples[:, ix, :] + 1j * windows.samples[:, iy, :]
    n = z.shape[-1]
    if hann:
        w = np.hanning(n + 1)[:-1]
        z = z * w
        gain = w.sum()
    else:
        gain = n
    Z = np.fft.fftshift(np.fft.fft(z, axis=-1) / gain, axes=-1)
    orders = np.fft.fftshift(np.fft.fftfreq(n, d=1.0 / n)) / windows.n_revs
    return orders, Z * np.exp(-1j * orders[None, :] * windows.theta[:, :1])


def order_amplitudes(
    windows: AngleWindows, orders: tuple[float, ...] | np.ndarray = (0.5, 1.0, 2.0, 3.0),
    hann: bool = False,
) -> np.ndarray:
    """Complex 0-peak amplitudes ``[n_windows, n_channels, len(orders)]`` at exact orders.

    Each order times ``n_revs`` must be an integer (e.g. ½× needs an even ``n_revs``).
    Steady lines are exact with either window; ``hann`` trades that for less leakage
    from lines whose amplitude changes within the window (fast run-ups through a
    resonance), at the cost of mixing in lines one bin away.
    """
    orders = np.asarray(orders, dtype=float)
    bins = orders * windows.n_revs
    if np.any(np.abs(bins - np.round(bins)) > 1e-9):
        raise ValueError(
            f"orders {orders.tolist()} do not fall on bins of a {windows.n_revs}-revolution "
            "window (order x n_revs must be an integer)")
    _, X = order_spectrum(windows, hann=hann)
    return X[..., np.round(bins).astype(int)]


def forward_backward(X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Forward and backward complex circle radii ``(X_f, X_b)`` from x and y amplitudes."""
    return 0.5 * (X + 1j * Y), 0.5 * (X - 1j * Y)


def band_amplitude(
    orders: np.ndarray, spectrum_hann: np.ndarray, lo: float, hi: float,
    exclude: tuple[float, ...] = (0.0, 1.0), n_revs: int | None = None,
) -> np.ndarray:
    """RMS-equivalent 0-peak amplitude of the lines with ``lo <= |order| <= hi``.

    ``spectrum_hann`` is a Hann spectrum (coherent-gain scaled) over the last axis;
    energy is summed and divided by the Hann equivalent noise bandwidth (1.5 bins),
    so a single line of amplitude a in the band gives a. Bins within one bin of an
    ``exclude`` order (the main lobe of an on-bin line) are left out.
    """
    o = np.abs(orders)
    sel = (o >= lo - 1e-12) & (o <= hi + 1e-12)
    if n_revs is not None:
        for e in exclude:
            sel &= np.abs(o - e) > 1.0 / n_revs + 1e-9
    energy = np.sum(np.abs(spectrum_hann[..., sel]) ** 2, axis=-1) / 1.5
    return np.sqrt(energy)


def peak_order(orders: np.ndarray, spectrum_hann: np.ndarray, sel: np.ndarray) -> np.ndarray:
    """Order of the largest line among ``sel`` bins, refined by Gaussian interpolation.

    Returns ``[..., 2]``-shaped ``(order, amplitude)`` estimates; for a Hann window the
    log-parabola through the three top bins is accurate to a few hundredths of a bin.
    """
    mag = np.abs(spectrum_hann)
    idx_sel = np.flatnonzero(sel)
    sub = mag[..., idx_sel]
    j = idx_sel[np.argmax(sub, axis=-1)]
    jm = np.clip(j - 1, 0, mag.shape[-1] - 1)
    jp = np.clip(j + 1, 0, mag.shape[-1] - 1)
    def take(k):
        return np.take_along_axis(mag, k[..., None], axis=-1)[..., 0]

    a, b, c = (np.log(np.maximum(take(k), 1e-300)) for k in (jm, j, jp))
    denom = a - 2 * b + c
    delta = np.where(np.abs(denom) > 1e-12, 0.5 * (a - c) / np.where(denom == 0, 1, denom), 0.0)
    delta = np.clip(delta, -0.5, 0.5)
    d_order = orders[1] - orders[0]
    # the vertex of the log-parabola estimates the main-lobe peak, i.e. the amplitude
    amp = np.exp(b - 0.25 * (a - c) * delta)
    return np.stack([orders[j] + delta * d_order, amp], axis=-1)


# --------------------------------------------------------------------------- orbit shape
@dataclass
class OrbitShape:
    """Orbit shape features per window (arrays over windows).

    ``major_m``/``minor_m``: 1× ellipse semi-axes (|X_f|±|X_b|); ``ellipticity``:
    minor/major, signed (+ forward, − backward 1× whirl); ``max_radius_m``,
    ``rms_radius_m``: of the mean-removed orbit; ``crest_ratio``: max/RMS radius
    (√2 for a line, 1 for a circle); ``ellipse_residual``: RMS departure of the orbit
    from its 1× ellipse over its RMS radius (flattening, loops, harmonics);
    ``flatness``: RMS of the radius about its mean over the 1× ellipse radius scale —
    0 for a circle; ``reverse_fraction``: fraction of the window where the orbit turns
    against the 1× whirl (inner loops); ``inner_loops_per_rev``: reversal segments per
    revolution; ``contact_fraction``: fraction of the window with |z| (absolute, not
    mean-removed) at or beyond ``clearance_m`` (NaN when no clearance is given).
    """

    major_m: np.ndarray
    minor_m: np.ndarray
    ellipticity: np.ndarray
    max_radius_m: np.ndarray
    rms_radius_m: np.ndarray
    crest_ratio: np.ndarray
    ellipse_residual: np.ndarray
    reverse_fraction: np.ndarray
    inner_loops_per_rev: np.ndarray
    flat_fraction: np.ndarray
    contact_fraction: np.ndarray


def orbit_shape(
    windows: AngleWindows, ix: int = 0, iy: int = 1, clearance_m: float | None = None,
    contact_tolerance: float = 0.02, sync: tuple[np.ndarray, np.ndarray] | None = None,
) -> OrbitShape:
    """Shape features of the orbit traced by channels ``ix``/``iy`` in each window.
    ``sync``: the windows' 1× x and y amplitudes when the caller has them already."""
    x = windows.samples[:, ix, :]
    y = windows.samples[:, iy, :]
    z = x + 1j * y
    zc = z - z.mean(axis=-1, keepdims=True)
    if sync is None:
        X1, Y1 = (order_amplitudes(windows, (1.0,))[:, c, 0] for c in (ix, iy))
    else:
        X1, Y1 = sync
    Xf, Xb = forward_backward(X1, Y1)
    af, ab = np.abs(Xf), np.abs(Xb)
    major = af + ab
    minor = np.abs(af - ab)
    ellip = np.sign(af - ab) * minor / np.maximum(major, 1e-300)
    r = np.abs(zc)
    rms = np.sqrt(np.mean(r**2, axis=-1))
    rmax = r.max(axis=-1)
    th = windows.theta
    ellipse = Xf[:, None] * np.exp(1j * th) + np.conj(Xb)[:, None] * np.exp(-1j * th)
    resid = np.sqrt(np.mean(np.abs(zc - ellipse) ** 2, axis=-1)) / np.maximum(rms, 1e-300)
    # turning direction: sign of Im(conj(dz) d2z) ~ angular velocity of the orbit
    dz = np.gradient(zc, axis=-1)
    turn = np.imag(np.conj(zc) * dz)
    sense = np.where(af >= ab, 1.0, -1.0)[:, None]
    against = (turn * sense) < 0
    rev_frac = against.mean(axis=-1)
    starts = np.sum(against & ~np.roll(against, 1, axis=-1), axis=-1)
    loops = starts / windows.n_revs
    zabs = np.abs(z)
    zfit = np.abs(z.mean(axis=-1, keepdims=True) + ellipse)
    dwell = np.mean(zabs >= 0.98 * zabs.max(axis=-1, keepdims=True), axis=-1)
    dwell_fit = np.mean(zfit >= 0.98 * zfit.max(axis=-1, keepdims=True), axis=-1)
    flat = dwell - dwell_fit
    if clearance_m is None:
        contact = np.full(x.shape[0], np.nan)
    else:
        contact = np.mean(np.abs(z) >= clearance_m * (1.0 - contact_tolerance), axis=-1)
    return OrbitShape(major, minor, ellip, rmax, rms, rmax / np.maximum(rms, 1e-300), resid,
                      rev_frac, loops, flat, contact)


# --------------------------------------------------------------------------- front end
def shaft_angle(
    t: np.ndarray, keyphasor_times: np.ndarray | None = None, theta: np.ndarray | None = None
) -> np.ndarray:
    """The unwrapped shaft angle per sample from exactly one of keyphasor times or angles."""
    if (keyphasor_times is None) == (theta is None):
        raise ValueError("give exactly one of keyphasor_times or shaft_angle (theta)")
    if theta is not None:
        th = np.unwrap(np.asarray(theta, dtype=float))
        if th.shape != np.shape(t):
            raise ValueError(f"shaft angle has shape {th.shape}, samples have {np.shape(t)}")
        return th
    kp = np.asarray(keyphasor_times, dtype=float)
    th = shaft_angle_from_keyphasor(t, kp)
    inside = (t >= kp[0]) & (t <= kp[-1])
    # outside the marks the angle is not known: mark as NaN, callers trim
    return np.where(inside, th, np.nan)


def track_orders(
    signals: np.ndarray,
    sample_rate_hz: float,
    *,
    keyphasor_times: np.ndarray | None = None,
    shaft_angle_rad: np.ndarray | None = None,
    t0: float = 0.0,
    n_revs: int = 16,
    step_revs: int | None = None,
    samples_per_rev: int = 128,
) -> AngleWindows:
    """Resample uniformly sampled channels ``[n_ch, n]`` to the shaft angle, per window.

    The shaft angle comes from keyphasor times (mark = θ 0 mod 2π) or is given per
    sample. Samples outside the keyphasor marks are dropped.
    """
    if sample_rate_hz <= 0:
        raise ValueError(f"sample_rate_hz must be > 0, got {sample_rate_hz}")
    s = _as_channels(signals)
    t = t0 + np.arange(s.shape[1]) / sample_rate_hz
    th = shaft_angle(t, keyphasor_times, shaft_angle_rad)
    ok = np.isfinite(th)
    if ok.sum() < 4:
        raise ValueError("fewer than 4 samples lie between the keyphasor marks")
    return resample_to_angle(t[ok], s[:, ok], th[ok], n_revs, step_revs, samples_per_rev)


# --------------------------------------------------------------------------- run-ups
@dataclass
class Waterfall:
    """Order amplitudes against speed (a run-up/coast-down), window by window.

    ``amplitudes[w, c, j]``: complex 0-peak amplitude of channel ``c`` at ``orders[j]``;
    ``spectrum[w, c, k]``: |amplitude| at ``spectrum_orders[k]`` (Hann) for the waterfall.
    """

    speed_rad_s: np.ndarray
    t_s: np.ndarray
    orders: np.ndarray
    amplitudes: np.ndarray
    spectrum_orders: np.ndarray
    spectrum: np.ndarray
    channel_names: list[str]

    def bode(self, order: float, channel: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(speed, amplitude 0-peak, phase rad)`` of one order on one channel."""
        j = int(np.argmin(np.abs(self.orders - order)))
        if abs(self.orders[j] - order) > 1e-9:
            raise ValueError(f"order {order} was not tracked; tracked {self.orders.tolist()}")
        a = self.amplitudes[:, channel, j]
        return self.speed_rad_s, np.abs(a), np.unwrap(np.angle(a))

    def plot_bode(self, orders: tuple[float, ...] = (1.0, 2.0), channel: int = 0, ax=None,
                  title: str | None = None):
        """Bode plot of the tracked orders, per sweep direction (see ``plots.signals``)."""
        from rotor_twin.plots.signals import plot_order_bode

        return plot_order_bode(self, orders, channel, ax, title=title)

    def plot_waterfall(self, channel: int = 0, max_order: float = 4.0, ax=None,
                       title: str | None = None):
        """Order spectrum against time, speed beside it (see ``plots.signals``)."""
        from rotor_twin.plots.signals import plot_order_waterfall

        return plot_order_waterfall(self, channel, max_order, ax, title=title)


def waterfall(
    signals: np.ndarray,
    sample_rate_hz: float,
    *,
    keyphasor_times: np.ndarray | None = None,
    shaft_angle_rad: np.ndarray | None = None,
    t0: float = 0.0,
    n_revs: int = 8,
    step_revs: int | None = None,
    orders: tuple[float, ...] = (0.5, 1.0, 2.0, 3.0),
    samples_per_rev: int = 64,
    channel_names: list[str] | None = None,
) -> Waterfall:
    """Order tracking over a run-up: Bode data of ``orders`` and a waterfall per window.

    Amplitudes use a Hann window (less leakage between orders while the response
    changes fast through a resonance); windows of a few revolutions follow the speed.
    """
    win = track_orders(signals, sample_rate_hz, keyphasor_times=keyphasor_times,
                       shaft_angle_rad=shaft_angle_rad, t0=t0, n_revs=n_revs,
                       step_revs=step_revs, samples_per_rev=samples_per_rev)
    amps = order_amplitudes(win, orders, hann=True)
    so, S = order_spectrum(win, hann=True)
    names = channel_names or [f"ch{i}" for i in range(win.samples.shape[1])]
    tmid = 0.5 * (win.t_start + win.t_end)
    return Waterfall(win.speed_rad_s, tmid, np.asarray(orders, float), amps, so, np.abs(S), names)
