"""Balancing on the two-span rotor (paper case A): the correction computed from 1× vectors
measured in the Newmark simulation, applied in the simulation, must leave < 10 % of the
initial 1× at both speeds; the model-based and the trial-weight (influence-coefficient)
corrections must agree."""

from __future__ import annotations

import numpy as np
import pytest
from rotor_twin.analysis.balancing import (
    OneX,
    measure_one_x,
    model_correction,
    model_influence,
    one_x_vectors,
    solve_correction,
    trial_influence,
    weight_row,
    with_unbalance,
)
from rotor_twin.errors import UserError
from rotor_twin.io.rotor_file import load_model
from rotor_twin.paths import default_case

SPEEDS = [300.0, 450.0]  # rad/s: below and at the paper's rub speed (rub left inactive)
PLANES = ["9", "25"]  # balance planes: next to the unbalances, not on them


@pytest.fixture(scope="module")
def model():
    return load_model(default_case("two_span.yaml"))


@pytest.fixture(scope="module")
def initial(model):
    return measure_one_x(model, SPEEDS)


def test_one_x_of_a_known_signal():
    theta = np.linspace(0, 2 * np.pi * 30, 30 * 64 + 1)
    t = theta / 100.0
    V = np.array([3e-5 * np.exp(0.7j), 1e-5 * np.exp(-2.0j)])
    x = np.real(V[None, :] * np.exp(1j * theta)[:, None]) + 4e-6 * np.cos(2 * theta)[:, None]
    got = one_x_vectors(t, theta, x, 20)
    assert np.allclose(got, V, rtol=1e-6, atol=1e-12)


def test_simulated_one_x_matches_the_unbalance_response(model, initial):
    """The 'measurement' (Newmark) and the model (frequency domain) agree: the simulation
    has settled and the phase conventions match."""
    A = model_influence(model, [str(int(r[0]) + 1) for r in model.unbalance], SPEEDS)
    predicted = A @ (model.unbalance[:, 1] * np.exp(1j * model.unbalance[:, 2]))
    assert np.allclose(initial.vectors, predicted, rtol=0.02, atol=0.01 * initial.rms())


def test_balancing_in_the_simulation(model, initial):
    corr = model_correction(model, initial, PLANES)
    # classical cross-check: one trial-weight run per plane, measured in the simulation
    trials = []
    for node, phase in zip(PLANES, (0.0, 90.0), strict=True):
        trial = 0.02 * np.exp(1j * np.radians(phase))
        run = measure_one_x(with_unbalance(model, weight_row(model, node, 0.02, phase)),
                            SPEEDS)
        trials.append((trial, run))
    ic = solve_correction(trial_influence(initial, trials), initial, PLANES,
                          "influence_coefficients")
    assert np.allclose(ic.weights, corr.weights, rtol=0.05, atol=0.02 * abs(corr.weights).max())

    after = measure_one_x(with_unbalance(model, corr.unbalance_rows(model)), SPEEDS)
    ratio = after.rms_per_speed() / initial.rms_per_speed()
    print("residual 1x / initial per speed:", ratio)
    assert np.all(ratio < 0.10), ratio
    # the weights reduce the vibration about as the least squares predicted
    assert after.rms() == pytest.approx(
        np.sqrt(np.mean(np.abs(corr.predicted_residual) ** 2)), rel=0.3, abs=0.01 * initial.rms())


def test_bad_input_is_named(model, initial):
    with pytest.raises(UserError, match="node 99"):
        model_correction(model, initial, ["99"])
    with pytest.raises(UserError, match="probe"):
        model_influence(model, ["9"], SPEEDS, ["nope"])
    one = OneX(np.array([300.0]), ["n24_x"], np.array([[1e-5 + 0j]]))
    with pytest.raises(UserError, match="readings"):
        model_correction(model, one, PLANES)
