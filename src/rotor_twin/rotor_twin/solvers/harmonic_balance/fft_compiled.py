"""Real FFTs of power-of-two length inside compiled (numba nopython) code.

numpy's FFT cannot be called from nopython code, so a compiled Newton loop for
the harmonic balance needs its own: an iterative radix-2 complex FFT (two
stages per pass, radix 2²) on split real/imaginary arrays with precomputed
bit-reversal and per-stage twiddle tables (:func:`fft_tables`, built once per
problem), and two real signals per complex transform (``x = a + i b``; the
half spectra of ``a`` and ``b`` are the Hermitian and anti-Hermitian parts of
that transform). Conventions are numpy's: :func:`rfft_two` gives
``np.fft.rfft`` of both signals, :func:`irfft_two` ``np.fft.irfft`` of both half
spectra (the imaginary parts of the mean and Nyquist terms ignored, as numpy
does). ``tables = (rev, cos, sin)``; ``work`` a (2, n) scratch array (callers
in a loop allocate it once). 256 points: about 1 µs per complex transform.
"""

from __future__ import annotations

import numpy as np
from numba import njit

import rotor_twin.numba_cache  # noqa: F401  (one cache directory; before any @njit)


@njit(cache=True)
def fft_tables(n):
    """Tables of a length-``n`` FFT (``n`` a power of two, >= 4): bit-reversal
    permutation ``rev`` and the twiddles ``cos, sin`` of all stages, stage with
    half-width ``h`` at ``[h − 1, 2h − 1)`` (``cos/sin(π k / h)``, contiguous)."""
    if n < 4 or n & (n - 1):
        raise ValueError("FFT length must be a power of two >= 4")
    bits = 0
    while (1 << bits) < n:
        bits += 1
    rev = np.zeros(n, dtype=np.int64)
    for i in range(n):
        j, v = 0, i
        for _ in range(bits):
            j = (j << 1) | (v & 1)
            v >>= 1
        rev[i] = j
    cos_t = np.empty(n - 1)
    sin_t = np.empty(n - 1)
    h = 1
    while h < n:
        for k in range(h):
            a = np.pi * k / h
            cos_t[h - 1 + k] = np.cos(a)
            sin_t[h - 1 + k] = np.sin(a)
        h *= 2
    return rev, cos_t, sin_t


@njit(cache=True)
def fft_inplace(xr, xi, tables, sign):
    """Unnormalised complex DFT of ``xr + i xi`` in place,
    ``X_k = Σ_t x_t e^{sign·2πi kt/n}`` (``sign`` −1: forward, +1: inverse)."""
    rev = tables[0]
    for i in range(xr.shape[0]):
        j = rev[i]
        if i < j:
            xr[i], xr[j] = xr[j], xr[i]
            xi[i], xi[j] = xi[j], xi[i]
    fft_bit_reversed(xr, xi, tables, sign)


@njit(cache=True, forceinline=True)
def _dft4(x0r, x0i, x1r, x1i, x2r, x2i, x3r, x3i, sign):
    """4-point DFT of inputs in bit-reversed order (x0, x1, x2, x3 = samples 0, 2, 1, 3)."""
    a0r, a0i = x0r + x1r, x0i + x1i
    a1r, a1i = x0r - x1r, x0i - x1i
    a2r, a2i = x2r + x3r, x2i + x3i
    a3r, a3i = x2r - x3r, x2i - x3i
    tr, ti = -sign * a3i, sign * a3r  # (sign·i) a3
    return (a0r + a2r, a0i + a2i, a1r + tr, a1i + ti,
            a0r - a2r, a0i - a2i, a1r - tr, a1i - ti)


@njit(cache=True)
def fft_bit_reversed(xr, xi, tables, sign):
    """:func:`fft_inplace` on input already in bit-reversed order (callers that
    build the input scatter it there and skip the permutation pass)."""
    n = xr.shape[0]
    for i in range(0, n, 4):  # stages h = 1, 2
        o = _dft4(xr[i], xi[i], xr[i + 1], xi[i + 1], xr[i + 2], xi[i + 2], xr[i + 3],
                  xi[i + 3], sign)
        xr[i], xi[i], xr[i + 1], xi[i + 1] = o[0], o[1], o[2], o[3]
        xr[i + 2], xi[i + 2], xr[i + 3], xi[i + 3] = o[4], o[5], o[6], o[7]
    _stages(xr, xi, tables[1], tables[2], sign)


@njit(cache=True)
def _stages(xr, xi, cos_t, sin_t, sign):
    """The stages h = 4, 8, ... after the 4-point pass: two radix-2 stages per pass
    (three twiddle products per four points, half the passes over the data)."""
    n = xr.shape[0]
    h = 4
    while 2 * h < n:  # stages h and 2h; slices let the compiler vectorise
        wr, ws = cos_t[h - 1: 2 * h - 1], sin_t[h - 1: 2 * h - 1]
        vr, vs = cos_t[2 * h - 1: 4 * h - 1], sin_t[2 * h - 1: 4 * h - 1]
        for start in range(0, n, 4 * h):
            x0r, x0i = xr[start: start + h], xi[start: start + h]
            x1r, x1i = xr[start + h: start + 2 * h], xi[start + h: start + 2 * h]
            x2r, x2i = xr[start + 2 * h: start + 3 * h], xi[start + 2 * h: start + 3 * h]
            x3r, x3i = xr[start + 3 * h: start + 4 * h], xi[start + 3 * h: start + 4 * h]
            for k in range(h):
                c1, s1 = wr[k], sign * ws[k]  # stage h twiddle
                c2, s2 = vr[k], sign * vs[k]  # stage 2h twiddle
                t1r = c1 * x1r[k] - s1 * x1i[k]
                t1i = c1 * x1i[k] + s1 * x1r[k]
                t3r = c1 * x3r[k] - s1 * x3i[k]
                t3i = c1 * x3i[k] + s1 * x3r[k]
                a0r, a0i = x0r[k] + t1r, x0i[k] + t1i
                a1r, a1i = x0r[k] - t1r, x0i[k] - t1i
                a2r, a2i = x2r[k] + t3r, x2i[k] + t3i
                a3r, a3i = x2r[k] - t3r, x2i[k] - t3i
                t2r = c2 * a2r - s2 * a2i
                t2i = c2 * a2i + s2 * a2r
                # the partner twiddle of a3 is the stage-2h one times sign·i
                u = c2 * a3r - s2 * a3i
                v = c2 * a3i + s2 * a3r
                t4r, t4i = -sign * v, sign * u
                x0r[k], x0i[k] = a0r + t2r, a0i + t2i
                x2r[k], x2i[k] = a0r - t2r, a0i - t2i
                x1r[k], x1i[k] = a1r + t4r, a1i + t4i
                x3r[k], x3i[k] = a1r - t4r, a1i - t4i
        h *= 4
    if h < n:  # an odd number of stages: the last radix-2 stage
        wr, ws = cos_t[h - 1: 2 * h - 1], sin_t[h - 1: 2 * h - 1]
        ur, ui = xr[:h], xi[:h]
        vr, vi = xr[h:], xi[h:]
        for k in range(h):
            c1, s1 = wr[k], sign * ws[k]
            tr = c1 * vr[k] - s1 * vi[k]
            ti = c1 * vi[k] + s1 * vr[k]
            vr[k], vi[k] = ur[k] - tr, ui[k] - ti
            ur[k], ui[k] = ur[k] + tr, ui[k] + ti


@njit(cache=True)
def rfft_two(a, b, tables, out_a, out_b, work):
    """Half spectra ``np.fft.rfft`` of the real signals ``a`` and ``b`` (length n)
    into ``out_a, out_b`` (n/2 + 1), by one complex FFT of ``a + i b`` (its first
    pass reading the signals in bit-reversed order)."""
    rev = tables[0]
    n = a.shape[0]
    xr = work[0]
    xi = work[1]
    for i in range(0, n, 4):
        j0, j1, j2, j3 = rev[i], rev[i + 1], rev[i + 2], rev[i + 3]
        o = _dft4(a[j0], b[j0], a[j1], b[j1], a[j2], b[j2], a[j3], b[j3], -1.0)
        xr[i], xi[i], xr[i + 1], xi[i + 1] = o[0], o[1], o[2], o[3]
        xr[i + 2], xi[i + 2], xr[i + 3], xi[i + 3] = o[4], o[5], o[6], o[7]
    _stages(xr, xi, tables[1], tables[2], -1.0)
    out_a[0] = complex(xr[0], 0.0)
    out_b[0] = complex(xi[0], 0.0)
    for k in range(1, n // 2 + 1):
        pr, pi, qr, qi = xr[k], xi[k], xr[n - k], xi[n - k]  # X_k and X_{n−k}
        out_a[k] = complex(0.5 * (pr + qr), 0.5 * (pi - qi))
        out_b[k] = complex(0.5 * (pi + qi), 0.5 * (qr - pr))


@njit(cache=True)
def irfft_two(ha, hb, tables, out_a, out_b, work):
    """Real signals ``np.fft.irfft`` (length n, 1/n normalised) of the half
    spectra ``ha`` and ``hb`` (n/2 + 1) into ``out_a, out_b``, by one complex
    inverse FFT of the spectrum of ``a + i b``."""
    rev = tables[0]
    n = out_a.shape[0]
    half = n // 2
    xr = work[0]
    xi = work[1]
    xr[0] = ha[0].real  # the spectrum of a + i b, stored bit-reversed (rev[0] = 0)
    xi[0] = hb[0].real
    j = rev[half]
    xr[j] = ha[half].real
    xi[j] = hb[half].real
    for k in range(1, half):
        ar, ai, br, bi = ha[k].real, ha[k].imag, hb[k].real, hb[k].imag
        j = rev[k]
        xr[j] = ar - bi  # A + iB
        xi[j] = ai + br
        j = rev[n - k]
        xr[j] = ar + bi  # conj(A) + i conj(B)
        xi[j] = br - ai
    fft_bit_reversed(xr, xi, tables, 1.0)
    inv = 1.0 / n
    for t in range(n):
        out_a[t] = xr[t] * inv
        out_b[t] = xi[t] * inv
