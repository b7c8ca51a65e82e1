"""Order tracking against signals whose order content is known exactly."""

import numpy as np
import pytest
from rotor_twin.signals import order_tracking as ot

FS = 8000.0


def _ramp_record(w0=300.0, accel=120.0, duration=2.5):
    t = np.arange(int(duration * FS)) / FS
    theta = w0 * t + 0.5 * accel * t**2 + 0.7  # arbitrary angle at t = 0
    return t, theta


AMPS = {0.5: 3e-6 * np.exp(0.7j), 1.0: 1e-4 * np.exp(0.3j), 2.0: 2e-5 * np.exp(-1.1j),
        3.0: 5e-6 * np.exp(2.0j)}


def _signal(theta, amps):
    return sum(np.real(a * np.exp(1j * k * theta)) for k, a in amps.items())


@pytest.mark.parametrize("accel", [0.0, 120.0])
def test_orders_recovered_constant_and_ramped_speed(accel):
    t, theta = _record = _ramp_record(accel=accel)
    x = _signal(theta, AMPS)
    kp = ot.keyphasor_times_from_angle(t, theta)
    # with keyphasor times the angle origin is the first mark (θ = 2π here): ½× phases
    # are referred to it, so they turn by ½·2π; integer orders do not see the difference
    half_shift = {"keyphasor_times": -1.0, "shaft_angle_rad": 1.0}
    for key, value in (("keyphasor_times", kp), ("shaft_angle_rad", theta)):
        win = ot.track_orders(x, FS, n_revs=16, step_revs=8, **{key: value})
        assert win.samples.shape[0] >= 10
        A = ot.order_amplitudes(win, tuple(AMPS))[:, 0, :]
        expected = np.array(list(AMPS.values()))
        expected[0] *= half_shift[key]
        # keyphasor mark = θ ≡ 0 mod 2π, the same reference as the synthetic phases
        np.testing.assert_allclose(A, np.broadcast_to(expected, A.shape), rtol=0, atol=2e-8)
        # mean speed per window = 2π n_revs / window duration = dθ/dt at mid-window (exact
        # for constant acceleration)
        tmid = 0.5 * (win.t_start + win.t_end)
        if accel == 0:
            np.testing.assert_allclose(win.speed_rad_s, 300.0, rtol=1e-9)
        else:
            np.testing.assert_allclose(win.speed_rad_s, 300.0 + accel * tmid, rtol=1e-4)


def test_fixed_frequency_fft_smears_but_order_tracking_does_not():
    # independent check of why resampling matters: a plain FFT of the ramped record
    # spreads 1× over many bins, the order spectrum keeps it in one
    _t, theta = _ramp_record(accel=120.0)
    x = np.cos(theta)
    win = ot.track_orders(x, FS, shaft_angle_rad=theta, n_revs=16)
    _orders, X = ot.order_spectrum(win)
    mag = np.abs(X[0, 0])
    assert mag[16] == pytest.approx(1.0, abs=1e-6)
    assert np.sum(mag**2) - mag[16] ** 2 < 1e-10
    seg = x[: int(16 * 2 * np.pi / 300 * FS)]
    F = np.abs(np.fft.rfft(seg)) * 2 / seg.size
    assert F.max() < 0.9


def test_forward_backward_of_known_ellipse():
    t = np.arange(8000) / FS
    theta = 400.0 * t
    xf, xb = 60e-6 * np.exp(0.4j), 20e-6 * np.exp(-1.0j)
    z = xf * np.exp(1j * theta) + np.conj(xb) * np.exp(-1j * theta)
    win = ot.track_orders(np.vstack([z.real, z.imag]), FS, shaft_angle_rad=theta, n_revs=8)
    A = ot.order_amplitudes(win, (1.0,))
    Xf, Xb = ot.forward_backward(A[:, 0, 0], A[:, 1, 0])
    np.testing.assert_allclose(Xf, xf, atol=1e-10)
    np.testing.assert_allclose(Xb, xb, atol=1e-10)
    orders, Z = ot.full_spectrum(win)
    np.testing.assert_allclose(Z[:, np.argmin(np.abs(orders - 1))], xf, atol=1e-10)
    np.testing.assert_allclose(Z[:, np.argmin(np.abs(orders + 1))], np.conj(xb), atol=1e-10)
    shape = ot.orbit_shape(win)
    # ellipse semi-axes |Xf| ± |Xb| and forward sense
    np.testing.assert_allclose(shape.major_m, 80e-6, rtol=1e-6)
    np.testing.assert_allclose(shape.minor_m, 40e-6, rtol=1e-6)
    np.testing.assert_allclose(shape.ellipticity, 0.5, rtol=1e-6)
    # RMS radius of an ellipse: sqrt((a² + b²) / 2); max radius a
    np.testing.assert_allclose(shape.rms_radius_m, np.sqrt((80e-6**2 + 40e-6**2) / 2), rtol=1e-6)
    np.testing.assert_allclose(shape.max_radius_m, 80e-6, rtol=1e-3)
    assert np.all(shape.ellipse_residual < 1e-6)
    assert np.all(shape.reverse_fraction == 0)


def test_backward_ellipse_has_negative_ellipticity():
    theta = 400.0 * np.arange(8000) / FS
    z = 10e-6 * np.exp(1j * theta) + 30e-6 * np.exp(-1j * theta)
    win = ot.track_orders(np.vstack([z.real, z.imag]), FS, shaft_angle_rad=theta, n_revs=8)
    assert np.all(ot.orbit_shape(win).ellipticity == pytest.approx(-0.5))


def test_inner_loop_detected_for_strong_forward_2x():
    # z = e^{iθ} + b e^{2iθ}: the curvature reverses (inner loop) when 4b > 1 ... for the
    # turning rate Im(conj(z) z') = 1 + 3b cos θ + 2b², which goes negative iff b > 1/2
    theta = 400.0 * np.arange(8000) / FS
    for b, loops in ((0.3, 0.0), (0.7, 1.0)):
        z = 50e-6 * (np.exp(1j * theta) + b * np.exp(2j * theta))
        win = ot.track_orders(np.vstack([z.real, z.imag]), FS, shaft_angle_rad=theta, n_revs=8)
        np.testing.assert_allclose(ot.orbit_shape(win).inner_loops_per_rev, loops)


def test_subsync_line_frequency_and_band_amplitude():
    theta = 450.0 * np.arange(24000) / FS
    z = 100e-6 * np.exp(1j * theta) + 25e-6 * np.exp(1j * (0.46 * theta + 0.3))
    win = ot.track_orders(np.vstack([z.real, z.imag]), FS, shaft_angle_rad=theta, n_revs=32)
    orders, Z = ot.full_spectrum(win, hann=True)
    sel = (np.abs(orders) > 0.05) & (np.abs(orders) < 0.95)
    pk = ot.peak_order(orders, Z, sel)
    np.testing.assert_allclose(pk[:, 0], 0.46, atol=2e-3)
    np.testing.assert_allclose(pk[:, 1], 25e-6, rtol=0.02)
    band = ot.band_amplitude(orders, Z, 0.05, 0.95, n_revs=32)
    np.testing.assert_allclose(band, 25e-6, rtol=0.03)
    # the 1× line leaks nothing into the band (on-bin Hann lobe is excluded)
    z1 = 100e-6 * np.exp(1j * theta)
    w1 = ot.track_orders(np.vstack([z1.real, z1.imag]), FS, shaft_angle_rad=theta, n_revs=32)
    o1, Z1 = ot.full_spectrum(w1, hann=True)
    assert np.all(ot.band_amplitude(o1, Z1, 0.05, 0.95, n_revs=32) < 1e-9)


def test_probe_pair_at_45_degrees_resolves_xy():
    rng = np.random.default_rng(1)
    x, y = rng.normal(size=50), rng.normal(size=50)
    a1, a2 = np.radians(45), np.radians(135)
    r1 = x * np.cos(a1) + y * np.sin(a1)
    r2 = x * np.cos(a2) + y * np.sin(a2)
    xx, yy = ot.probes_to_xy(r1, r2, a1, a2)
    np.testing.assert_allclose(xx, x, atol=1e-12)
    np.testing.assert_allclose(yy, y, atol=1e-12)
    with pytest.raises(ValueError, match="parallel"):
        ot.probes_to_xy(r1, r2, 0.0, np.pi)


def test_waterfall_bode_matches_known_resonance():
    # run-up through a single-DOF resonance: 1× response X = r Ω²/(ωn² − Ω² + 2iζωnΩ)
    # evaluated at the instantaneous speed (slow ramp, quasi-steady)
    wn, zeta, r = 400.0, 0.05, 1e-5
    t = np.arange(int(4.0 * FS)) / FS
    theta = 200.0 * t + 0.5 * 100.0 * t**2
    w = 200.0 + 100.0 * t
    H = r * w**2 / (wn**2 - w**2 + 2j * zeta * wn * w)
    c2 = 2e-6 * np.exp(0.5j)  # a constant 2× (e.g. a probe-track runout)
    x = np.real(H * np.exp(1j * theta)) + np.real(c2 * np.exp(2j * theta))
    wf = ot.waterfall(x, FS, shaft_angle_rad=theta, n_revs=4, orders=(1.0, 2.0))
    speed, amp, _phase = wf.bode(1.0)
    Hw = r * speed**2 / (wn**2 - speed**2 + 2j * zeta * wn * speed)
    np.testing.assert_allclose(amp, np.abs(Hw), rtol=0.03)
    _, amp2, phase2 = wf.bode(2.0)
    # the 1× changes fast through the resonance (50× the 2× at the peak) and leaks a
    # little into the 2× bin: a few percent of 2×, i.e. < 0.1 % of 1×
    np.testing.assert_allclose(amp2, abs(c2), rtol=0.04)
    np.testing.assert_allclose(phase2, 0.5, atol=0.04)
    assert speed[np.argmax(amp)] == pytest.approx(wn, rel=0.02)
    fig = wf.plot_bode()
    fig2 = wf.plot_waterfall()
    assert fig.axes and fig2.axes


def test_bad_input_names_the_problem():
    with pytest.raises(ValueError, match="keyphasor_times"):
        ot.shaft_angle_from_keyphasor(np.zeros(3), np.array([1.0]))
    with pytest.raises(ValueError, match="exactly one"):
        ot.track_orders(np.zeros(100), FS)
    theta = np.linspace(0, 100, 1000)
    win = ot.track_orders(np.zeros(1000), FS, shaft_angle_rad=theta, n_revs=3)
    with pytest.raises(ValueError, match="order x n_revs"):
        ot.order_amplitudes(win, (0.5,))
