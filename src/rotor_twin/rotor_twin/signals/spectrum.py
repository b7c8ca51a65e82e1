"""Amplitude spectra of sampled signals and their leading lines.

One module for every user of spectra (time-domain results, the comparator,
the analysis tools): a windowed FFT scaled so that a sinusoid
``a cos(2π f t + φ)`` shows a line of height ``a`` (0-peak), and a peak
picker that refines the frequency and amplitude of each line between bins.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.signal as ss

TWO_PI = 2.0 * np.pi


@dataclass(frozen=True)
class Spectrum:
    """One-sided amplitude spectrum (0-peak, signal units) of one or more channels.

    ``amplitude`` has shape ``[..., n_freq]`` (channels first, as the input).
    """

    frequency_hz: np.ndarray
    amplitude: np.ndarray
    window: str
    fs: float
    n_samples: int

    @property
    def frequency_rad_s(self) -> np.ndarray:
        return TWO_PI * self.frequency_hz

    @property
    def resolution_hz(self) -> float:
        return self.fs / self.n_samples

    def amplitude_at(self, frequency_hz: float | np.ndarray) -> np.ndarray:
        """Amplitude of the bin nearest each frequency (no interpolation)."""
        k = np.rint(np.asarray(frequency_hz) / self.resolution_hz).astype(int)
        k = np.clip(k, 0, self.frequency_hz.size - 1)
        return self.amplitude[..., k]


@dataclass(frozen=True)
class Line:
    """A spectral line: frequency (Hz) and 0-peak amplitude."""

    frequency_hz: float
    amplitude: float

    @property
    def frequency_rad_s(self) -> float:
        return TWO_PI * self.frequency_hz


def _window(name: str, n: int) -> np.ndarray:
    aliases = {"rect": "boxcar", "rectangular": "boxcar", "none": "boxcar", "hanning": "hann"}
    key = aliases.get(name.lower(), name.lower())
    try:
        return ss.get_window(key, n, fftbins=True)
    except ValueError:
        raise ValueError(f"unknown window {name!r} (use hann, boxcar, flattop, blackman, ...)") \
            from None


def amplitude_spectrum(x: np.ndarray, fs: float, window: str = "hann",
                       detrend: bool = False) -> Spectrum:
    """Windowed FFT amplitude spectrum with 0-peak scaling.

    ``x`` has samples on its last axis; ``fs`` is the sampling rate (Hz).
    Scaling by the window's coherent gain makes a sinusoid that falls on a
    bin read its true amplitude; the DC bin reads the mean. For lines between
    bins use :func:`leading_lines` (which interpolates for the Hann window)
    or a flat-top window.
    """
    x = np.asarray(x, dtype=float)
    n = x.shape[-1]
    if n < 2:
        raise ValueError(f"need at least 2 samples for a spectrum, got {n}")
    if not (np.isfinite(fs) and fs > 0):
        raise ValueError(f"sampling rate must be a positive number, got {fs}")
    if detrend:
        x = x - x.mean(axis=-1, keepdims=True)
    w = _window(window, n)
    X = np.fft.rfft(x * w, axis=-1)
    amp = np.abs(X) / w.sum()
    amp[..., 1:] *= 2.0
    if n % 2 == 0:
        amp[..., -1] /= 2.0  # Nyquist bin is not doubled
    return Spectrum(np.fft.rfftfreq(n, 1.0 / fs), amp, window, float(fs), n)


def _hann_interpolate(amp: np.ndarray, k: int) -> tuple[float, float]:
    """Grandke interpolation for the Hann window: (bin offset δ, amplitude)."""
    a0 = amp[k]
    left = amp[k - 1] if k > 0 else 0.0
    right = amp[k + 1] if k + 1 < amp.size else 0.0
    if a0 <= 0.0:
        return 0.0, 0.0
    if right >= left:
        alpha, sign = right / a0, 1.0
    else:
        alpha, sign = left / a0, -1.0
    delta = (2.0 * alpha - 1.0) / (alpha + 1.0)
    delta = float(np.clip(delta, 0.0, 1.0))
    if delta < 1e-9:
        return 0.0, float(a0)
    corr = np.pi * delta * (1.0 - delta**2) / np.sin(np.pi * delta)
    return sign * delta, float(a0 * corr)


def leading_lines(spectrum: Spectrum, n_lines: int = 5, min_relative: float = 0.01,
                  channel: int | None = None, include_dc: bool = False) -> list[Line]:
    """The ``n_lines`` largest local maxima of a spectrum, largest first.

    Lines smaller than ``min_relative`` times the largest are dropped. For a
    multi-channel spectrum give ``channel``, or the root-sum-square over
    channels is used. With the Hann window each line's frequency and
    amplitude are refined between bins (exact for an isolated sinusoid).
    """
    amp = spectrum.amplitude
    if amp.ndim > 1:
        amp = amp.reshape(-1, amp.shape[-1])
        amp = amp[channel] if channel is not None else np.sqrt((amp**2).sum(axis=0))
    interior = np.r_[amp[0] > amp[1], (amp[1:-1] >= amp[:-2]) & (amp[1:-1] > amp[2:]),
                     amp[-1] > amp[-2]]
    if not include_dc:
        interior[0] = False
    peaks = np.flatnonzero(interior)
    if peaks.size == 0:
        return []
    peaks = peaks[np.argsort(amp[peaks])[::-1]]
    top = amp[peaks[0]]
    out: list[Line] = []
    df = spectrum.resolution_hz
    hann = spectrum.window.lower() in ("hann", "hanning")
    for k in peaks:
        if amp[k] < min_relative * top or len(out) >= n_lines:
            break
        if hann and k > 0:
            d, a = _hann_interpolate(amp, int(k))
        else:
            d, a = 0.0, float(amp[k])
        out.append(Line(float((k + d) * df), a))
    return out


def line_amplitudes(x: np.ndarray, fs: float, frequencies_hz: np.ndarray) -> np.ndarray:
    """Amplitude (0-peak) of the given frequencies in ``x`` by least squares
    on cos/sin pairs — exact for a signal made of those lines, whatever the
    record length. ``x`` samples on its last axis."""
    x = np.asarray(x, dtype=float)
    t = np.arange(x.shape[-1]) / fs
    f = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    cols = [np.ones_like(t)]
    for fk in f:
        if fk == 0.0:
            continue
        cols += [np.cos(TWO_PI * fk * t), np.sin(TWO_PI * fk * t)]
    A = np.stack(cols, axis=1)
    coef, *_ = np.linalg.lstsq(A, x.reshape(-1, t.size).T, rcond=None)
    out = np.empty((coef.shape[1], f.size))
    j = 1
    for i, fk in enumerate(f):
        if fk == 0.0:
            out[:, i] = np.abs(coef[0])
        else:
            out[:, i] = np.hypot(coef[j], coef[j + 1])
            j += 2
    return out.reshape(x.shape[:-1] + (f.size,))
