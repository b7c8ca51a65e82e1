"""Amplitude spectrum scaling and line picking against synthetic sinusoids."""

import numpy as np
import pytest

from rotor_twin.signals.spectrum import amplitude_spectrum, leading_lines, line_amplitudes


@pytest.mark.parametrize("window", ["hann", "boxcar", "flattop"])
def test_on_bin_sinusoid_reads_its_zero_peak_amplitude(window):
    fs, n = 1000.0, 1000
    t = np.arange(n) / fs
    x = 0.3 + 2.5 * np.cos(2 * np.pi * 50 * t + 0.7) + 0.4 * np.sin(2 * np.pi * 120 * t)
    s = amplitude_spectrum(x, fs, window=window)
    assert s.amplitude_at(50.0) == pytest.approx(2.5, rel=1e-9)
    assert s.amplitude_at(120.0) == pytest.approx(0.4, rel=1e-9)
    assert s.amplitude_at(0.0) == pytest.approx(0.3, rel=1e-9)


def test_hann_lines_between_bins_are_interpolated():
    fs, n = 1000.0, 1000
    t = np.arange(n) / fs
    x = 1.7 * np.cos(2 * np.pi * 50.3 * t) + 0.5 * np.cos(2 * np.pi * 151.75 * t + 1.0)
    lines = leading_lines(amplitude_spectrum(x, fs), n_lines=2)
    assert [round(ln.frequency_hz, 2) for ln in lines] == [50.3, 151.75]
    assert lines[0].amplitude == pytest.approx(1.7, rel=2e-3)
    assert lines[1].amplitude == pytest.approx(0.5, rel=2e-3)
    # uncorrected peak bin would be off by up to 15 %
    assert amplitude_spectrum(x, fs).amplitude.max() < 1.7


def test_multichannel_and_relative_threshold():
    fs, n = 200.0, 400
    t = np.arange(n) / fs
    x = np.stack([np.cos(2 * np.pi * 10 * t), 0.001 * np.cos(2 * np.pi * 30 * t)])
    s = amplitude_spectrum(x, fs)
    assert s.amplitude.shape == (2, n // 2 + 1)
    assert len(leading_lines(s, n_lines=5, min_relative=0.01)) == 1
    assert leading_lines(s, channel=1)[0].frequency_hz == pytest.approx(30.0)


def test_line_amplitudes_least_squares():
    fs = 500.0
    t = np.arange(777) / fs
    x = 0.2 + 3.0 * np.cos(2 * np.pi * 13.1 * t + 0.3) + 1.0 * np.sin(2 * np.pi * 40.7 * t)
    a = line_amplitudes(x, fs, np.array([0.0, 13.1, 40.7]))
    np.testing.assert_allclose(a, [0.2, 3.0, 1.0], rtol=1e-10)


def test_bad_input():
    with pytest.raises(ValueError, match="sampling rate"):
        amplitude_spectrum(np.ones(10), -1.0)
    with pytest.raises(ValueError, match="window"):
        amplitude_spectrum(np.ones(10), 1.0, window="nope")
