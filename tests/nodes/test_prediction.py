"""Steady-state predictions: harmonic balance vs the linear receptance and vs Newmark."""

from pathlib import Path

import numpy as np
import pytest
from rotor_twin.faults import registry
from rotor_twin.io.rotor_file import load_model
from rotor_twin.nodes.prediction import SteadyStatePredictor
from rotor_twin.solvers.twin_simulation import TwinSimulation

CONFIG = Path(__file__).resolve().parents[2] / "config" / "two_span.yaml"


@pytest.fixture(scope="module")
def model():
    return load_model(CONFIG)


def test_harmonic_balance_with_untouched_seal_equals_linear_prediction(model):
    # a seal 10 mm away is never touched: the nonlinear problem is the healthy linear one
    seal = registry.build_faults(model, ["rub"], {"rub": {"active": True,
                                                          "clearance_m": 1e-2}})
    hb = SteadyStatePredictor(model, n_harmonics=3, faults=seal).predict(450.0)
    lin = SteadyStatePredictor(model, n_harmonics=3).predict(450.0)
    assert hb.converged and hb.stable and lin.stable
    k_hb = {int(i[0]): j for j, i in enumerate(hb.harmonic_indices)}
    k_lin = {int(i[0]): j for j, i in enumerate(lin.harmonic_indices)}
    assert set(k_hb) == set(k_lin) == {0, 1, 2, 3}
    np.testing.assert_allclose(hb.amplitudes[:, k_hb[1]], lin.amplitudes[:, k_lin[1]],
                               rtol=1e-6)
    assert abs(lin.amplitudes[0, k_lin[1]]) == pytest.approx(1.1638e-4, rel=1e-3)  # ROSS
    for k in (0, 2, 3):
        assert np.abs(hb.amplitudes[:, k_hb[k]]).max() < 1e-12
        assert np.abs(lin.amplitudes[:, k_lin[k]]).max() == 0.0


def test_harmonic_balance_rub_matches_the_integrators_steady_orbit(model):
    # rub at node 24 (80 µm, 1e9 N/m): HB's 1× against the Newmark (Craig–Bampton) orbit
    rub = registry.build_faults(model, ["rub"], {"rub": {"active": True}})
    hb = SteadyStatePredictor(model, n_harmonics=3, faults=rub).predict(450.0)
    j1 = [int(i[0]) for i in hb.harmonic_indices].index(1)
    sim = TwinSimulation(model, n_modes=20, initial_speed_rad_s=450.0, faults_active=["rub"])
    for _ in range(40):
        b = sim.step_block(100)
    r_newmark = np.hypot(b.probes[0], b.probes[1]).max()
    assert abs(hb.amplitudes[0, j1]) == pytest.approx(r_newmark, rel=0.02)
    assert abs(hb.amplitudes[0, j1]) < 0.85 * 1.1638e-4  # the seal holds the orbit


def test_prediction_cache_per_speed(model):
    pred = SteadyStatePredictor(model)
    a = pred.predict(300.0)
    b = pred.predict(300.0)
    assert not a.cached and b.cached
    np.testing.assert_array_equal(a.amplitudes, b.amplitudes)


def test_dual_rotor_prediction_indexes_harmonics_on_the_rotor_speeds(dual_rotor):
    # solved on the default one-frequency set (base ω1/5); the message still carries
    # (l1, l2) on (ω1, ω2), so the comparator's (1, 0) finds ω1 as with the torus
    pred = SteadyStatePredictor(dual_rotor, n_harmonics=3, faults=["partial_rub"])
    p = pred.predict(100.0)
    assert p.converged and p.harmonic_indices.shape == (25, 2)
    assert "1-D" in p.message
    np.testing.assert_allclose(p.harmonic_frequencies_rad_s,
                               p.harmonic_indices @ p.speeds_rad_s, atol=1e-9)
    rows = {tuple(r): h for h, r in enumerate(p.harmonic_indices)}
    assert {(0, 0), (1, 0), (0, 1), (2, -1)} <= set(rows)
    # the ω2 (outer rotor) line is the largest, as on the torus (tests/solvers/harmonic_balance)
    assert np.argmax(np.abs(p.amplitudes[0])) == rows[(0, 1)]


def test_predictor_on_the_craig_bampton_model_matches_exact_condensation(model):
    """The node's ``n_modes`` option: HB on the CB-40 model (the integrator's kind of
    model) gives the exact condensation's 1× to 1e-3; a bad count is refused."""
    rub = registry.build_faults(model, ["rub"], {"rub": {"active": True}})
    exact = SteadyStatePredictor(model, n_harmonics=3, faults=rub).predict(450.0)
    cms = SteadyStatePredictor(model, n_harmonics=3, faults=rub, n_modes=40).predict(450.0)
    j1 = [int(i[0]) for i in exact.harmonic_indices].index(1)
    assert abs(cms.amplitudes[0, j1]) == pytest.approx(abs(exact.amplitudes[0, j1]), rel=1e-3)
    with pytest.raises(ValueError, match="n_modes"):
        SteadyStatePredictor(model, faults=rub, n_modes=0)
