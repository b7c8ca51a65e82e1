"""OrderTracker (block stream) gives the same windows as the offline feature extraction."""

import numpy as np
import pytest
from rotor_twin.diagnosis.features import extract_features
from rotor_twin.diagnosis.tracker import OrderTracker, PlaneSpec
from rotor_twin.signals.order_tracking import keyphasor_times_from_angle
from synthetic import orbit

FS = 5000.0


def _record():
    t = np.arange(int(3.0 * FS)) / FS
    theta = 350.0 * t + 0.5 * 60.0 * t**2
    z = orbit(theta, {1.0: (50e-6 * np.exp(0.2j), 10e-6), 2.0: (5e-6, 1e-6j), 0.5: (2e-6, 0)})
    return t, theta, z


@pytest.mark.parametrize("mode", ["angle", "keyphasor", "speed"])
def test_stream_matches_offline(mode):
    t, theta, z = _record()
    kp = keyphasor_times_from_angle(t, theta)
    offline = extract_features(z.real, z.imag, FS, shaft_angle_rad=theta, n_revs=16,
                               step_revs=8)
    # probes at 45° and 135° (not x/y): the tracker resolves x and y itself
    a1, a2 = np.radians(45.0), np.radians(135.0)
    r = np.vstack([z.real * np.cos(a) + z.imag * np.sin(a) for a in (a1, a2)])
    tr = OrderTracker([PlaneSpec("p", 0, 1, a1, a2)], n_revs=16, step_revs=8)
    got = []
    rng = np.random.default_rng(3)
    edges = np.sort(rng.choice(np.arange(100, t.size - 100), 25, replace=False))
    for lo, hi in zip(np.r_[0, edges], np.r_[edges, t.size], strict=True):
        sl = slice(lo, hi)
        if mode == "angle":
            got += tr.push(t[sl], r[:, sl], shaft_angle_rad=np.mod(theta[sl], 2 * np.pi))
        elif mode == "speed":
            got += tr.push(t[sl], r[:, sl], speed_rad_s=350.0 + 60.0 * t[sl])
        else:
            got += tr.push(t[sl], r[:, sl],
                           keyphasor_times=kp[(kp >= t[lo]) & (kp < t[hi - 1] + 0.5 / FS)])
    assert len(got) >= len(offline) - 3 and len(got) > 10
    by_start = {round(f.t_start_s, 4): f for f in offline}
    matched = 0
    for f in got:
        g = by_start.get(round(f.t_start_s, 4))
        if g is None:
            continue
        matched += 1
        # integer orders agree exactly in every mode (½× phase depends on the angle origin)
        np.testing.assert_allclose(f.x[1:], g.x[1:], atol=2e-9)
        np.testing.assert_allclose(f.y[1:], g.y[1:], atol=2e-9)
        assert abs(f.x[0]) == pytest.approx(abs(g.x[0]), abs=2e-9)
        assert f.speed_rad_s == pytest.approx(g.speed_rad_s, rel=1e-6)
    # (speed mode: the integrated angle starts at 0 at the first sample, as theta does)
    assert matched >= len(got) - 1


def test_tracker_rejects_bad_blocks():
    tr = OrderTracker([PlaneSpec("p", 0, 1)])
    with pytest.raises(ValueError, match="give shaft_angle_rad"):
        tr.push(np.arange(10.0), np.zeros((2, 10)))
    with pytest.raises(ValueError, match="channels"):
        tr.push(np.arange(10.0), np.zeros((1, 10)), shaft_angle_rad=np.arange(10.0))
    with pytest.raises(ValueError, match="even"):
        OrderTracker([PlaneSpec("p", 0, 1)], n_revs=15)


def test_feature_orders_are_the_order_tracking_amplitudes():
    # the features read every order's x/y from one full spectrum of the orbit: the same
    # numbers as order_amplitudes on each channel (½× included, with its phase origin)
    from rotor_twin.diagnosis.features import TRACKED_ORDERS, features_from_windows
    from rotor_twin.signals.order_tracking import order_amplitudes, track_orders

    t, theta, z = _record()
    win = track_orders(np.vstack([z.real, z.imag]), FS, shaft_angle_rad=theta, n_revs=16)
    feats = features_from_windows(win)
    ref = order_amplitudes(win, TRACKED_ORDERS)
    for w, f in enumerate(feats):
        np.testing.assert_allclose(f.x, ref[w, 0], atol=1e-12)
        np.testing.assert_allclose(f.y, ref[w, 1], atol=1e-12)
