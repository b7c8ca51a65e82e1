"""The live dashboard's views against signals of known content."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rotor_twin.signals.live_view import LiveView, Plane, predicted_vectors


def _signal(n_blocks=40, block=100, fs=10_000.0, w=300.0, ramp=0.0):
    """Probes a (0°) and b (90°) of a forward whirl with 1× (A, φ) and 2× (B, ψ)."""
    t = np.arange(n_blocks * block) / fs
    theta = w * t + 0.5 * ramp * t**2 + 0.3
    A, phi, B, psi = 20e-6, 0.7, 5e-6, -1.1
    x = A * np.cos(theta + phi) + B * np.cos(2 * theta + psi)
    y = A * np.sin(theta + phi) + B * np.sin(2 * theta + psi)
    return t, theta, np.vstack([x, y]), (A, phi, B, psi)


@pytest.mark.parametrize("ramp", [0.0, 40.0])
def test_vectors_and_orbit_of_a_known_whirl(ramp):
    t, theta, xy, (A, phi, B, psi) = _signal(ramp=ramp)
    view = LiveView(["a", "b"], [Plane("p", 0, 1, 0.0, math.pi / 2)], n_revs=8)
    for k in range(0, t.size, 100):
        view.push(t[k:k + 100], xy[:, k:k + 100], theta[k:k + 100])
    v = view.vectors()
    # whole revolutions of the shaft angle: the DFT over θ gives amplitude and phase
    # to within the sampling of the last partial sample (< 0.5 %)
    assert v["a"]["order1"]["amplitude_um"] == pytest.approx(A * 1e6, rel=5e-3)
    assert v["a"]["order1"]["phase_deg"] == pytest.approx(math.degrees(phi), abs=0.5)
    assert v["a"]["order2"]["amplitude_um"] == pytest.approx(B * 1e6, rel=2e-2)
    assert v["a"]["order2"]["phase_deg"] == pytest.approx(math.degrees(psi), abs=1.0)
    # probe b lags a by 90° at 1× (forward whirl): y = A sin(θ+φ) = A cos(θ+φ-90°)
    assert v["b"]["order1"]["phase_deg"] == pytest.approx(math.degrees(phi) - 90.0, abs=0.5)
    # the window is the last 8 revolutions
    w = view.window()
    assert theta[-1] - theta[w][0] == pytest.approx(16 * math.pi, abs=0.1)
    orbit = view.orbits()["p"]
    np.testing.assert_allclose(orbit["x_um"], xy[0, w] * 1e6, atol=1e-9)
    np.testing.assert_allclose(orbit["y_um"], xy[1, w] * 1e6, atol=1e-9)
    traces = view.traces(50)
    assert len(traces["t_s"]) == 50 and traces["a"][-1] == pytest.approx(xy[0, -1] * 1e6)


def test_predicted_vectors_pick_the_first_base_frequencys_orders():
    idx = np.array([[0, 0], [1, 0], [0, 1], [2, 0]])
    re, im = [[1.0, 3e-6, 9.0, 0.0]], [[0.0, 4e-6, 9.0, -2e-6]]
    v = predicted_vectors(["a"], re, im, idx)
    assert v["a"]["order1"]["amplitude_um"] == pytest.approx(5.0)
    assert v["a"]["order2"] == {"amplitude_um": pytest.approx(2.0), "phase_deg": -90.0}


def test_a_block_of_the_wrong_shape_is_refused():
    view = LiveView(["a", "b"], [])
    with pytest.raises(ValueError, match="does not match"):
        view.push(np.arange(3.0), np.zeros((3, 3)), np.arange(3.0))
