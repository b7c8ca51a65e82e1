"""ROS-free cores of the nodes: command checks, speed ramp, keyphasor, healthy prediction."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from rotor_twin.io.rotor_file import load_model
from rotor_twin.nodes.prediction import SteadyStatePredictor
from rotor_twin.nodes.scenario import ScenarioError, load_scenario
from rotor_twin.signals.order_tracking import keyphasor_marks
from rotor_twin.solvers.speed_profile import SpeedRamp
from rotor_twin.solvers.twin_simulation import TwinSimulation

ROOT = Path(__file__).resolve().parents[2]
TWO_SPAN = ROOT / "config" / "two_span.yaml"


@pytest.fixture(scope="module")
def model():
    return load_model(TWO_SPAN)


@pytest.mark.parametrize("target, ramp, words", [
    (float("nan"), 0.0, "finite"), (float("inf"), 0.0, "finite"), (-1.0, 0.0, ">= 0"),
    (1000.5, 0.0, "maximum"), (100.0, -5.0, "ramp"), (100.0, float("nan"), "ramp")])
def test_invalid_speed_commands_are_refused_and_change_nothing(model, target, ramp, words):
    sim = TwinSimulation(model, initial_speed_rad_s=300.0)
    sim.step_block(10)
    before = (sim.speed_rad_s, sim.target_rad_s, sim.ramp.ramp)
    res = sim.command_speed(target, ramp)
    assert not res.accepted and words in res.reason
    assert (sim.speed_rad_s, sim.target_rad_s, sim.ramp.ramp) == before


def test_speed_follows_the_commanded_ramp(model):
    sim = TwinSimulation(model, initial_speed_rad_s=300.0, sample_rate_hz=5000.0)
    assert sim.command_speed(310.0, 40.0).accepted
    blocks = [sim.step_block(100) for _ in range(20)]  # 0.4 s: 300 -> 310 at 40 rad/s^2 = 0.25 s
    t = np.concatenate([b.t0_s + np.arange(100) / 5000.0 for b in blocks])
    w = np.concatenate([b.speed_rad_s for b in blocks])
    ramping = (w > 300.0 + 1e-9) & (w < 310.0 - 1e-9)
    slope = np.polyfit(t[ramping], w[ramping], 1)[0]
    assert slope == pytest.approx(40.0, rel=1e-6)
    assert w[-1] == 310.0 and np.all(np.diff(w) >= 0)
    # the angle is the integral of the speed
    th = np.concatenate([b.shaft_angle_rad for b in blocks])
    assert np.allclose(np.diff(th), 0.5 * (w[1:] + w[:-1]) / 5000.0, rtol=1e-12)


def test_ramp_down_and_default_ramp():
    r = SpeedRamp(100.0, 20.0)
    r.command(99.0, 20.0)
    s, _, nxt = r.advance(10, 0.01)
    assert s[0] == 100.0 and s[5] == pytest.approx(99.0) and nxt == 99.0


@pytest.mark.parametrize("start, target, rate", [(300.0, 450.0, 50.0), (450.0, 215.0, 37.3),
                                                  (100.0, 100.3, 1e3)])
def test_ramp_speeds_do_not_depend_on_how_the_samples_are_split(start, target, rate):
    dt = 1e-4
    whole, split = SpeedRamp(start, rate), SpeedRamp(start, rate)
    whole.command(target, rate)
    split.command(target, rate)
    n = int(abs(target - start) / rate / dt) + 500  # through the end of the ramp
    w = whole.step_end_speeds(n, dt)
    parts = np.concatenate([split.step_end_speeds(k, dt)
                            for k in np.diff(np.r_[0:n:137, n])])
    np.testing.assert_array_equal(parts, w)
    assert w[-1] == target and split.speed == whole.speed == target
    k = np.arange(1, n + 1)
    moving = k * dt * rate < abs(target - start)
    np.testing.assert_allclose(w[moving], start + np.sign(target - start) * rate * k[moving] * dt,
                               rtol=1e-14)


def test_keyphasor_marks_at_whole_revolutions():
    w = 37.0
    t = np.arange(1, 2001) * 1e-3
    th = w * t
    kp = keyphasor_marks(t, th, 0.0 - 1e-15)[0]
    expect = 2 * math.pi * np.arange(0, 12) / w
    expect = expect[(expect >= 0) & (expect <= t[-1])]
    assert np.allclose(kp, expect[-len(kp):], atol=1e-12)


def test_prediction_matches_the_published_unbalance_response(model):
    # brief: unbalance response at node 24 at 450 rad/s = 1.1638e-4 m (equal to ROSS)
    pred = SteadyStatePredictor(model).predict(450.0)
    i = pred.probe_names.index("n24_x")
    h1 = [list(v) for v in pred.harmonic_indices].index([1])
    assert abs(pred.amplitudes[i, h1]) == pytest.approx(1.1638e-4, rel=2e-3)
    assert pred.converged and pred.stable
    again = SteadyStatePredictor.predict(SteadyStatePredictor(model), 450.0)
    assert not again.cached
    p = SteadyStatePredictor(model)
    p.predict(450.0)
    assert p.predict(450.0).cached


def test_unknown_fault_is_refused_with_a_reason(model):
    sim = TwinSimulation(model)
    res = sim.command_fault("nosuch", "", "clear", {})
    assert not res.accepted and "nosuch" in res.reason
    res = sim.command_fault("rub", "", "explode", {})
    assert not res.accepted and "inject, change or clear" in res.reason


def test_request_checks_agree_with_the_commands_and_change_nothing(model):
    """The checks the integrator makes before undoing blocks stepped ahead: whatever they
    refuse, the command refuses with the same reason; what they pass, the command (with
    the fault library) decides; a refusal leaves every fault as it was."""
    sim = TwinSimulation(model, initial_speed_rad_s=300.0)
    assert sim.command_fault("rub", "", "inject", {}).accepted
    faults = [("rub", "", "explode", {}), ("", "", "inject", {}), ("ghost", "", "clear", {}),
              ("ghost", "", "change", {"clearance_m": "1e-4"}), ("ghost", "", "inject", {}),
              ("rub", "crack", "change", {}), ("crack", "rub", "inject", {}),
              ("rub", "", "change", {"clearance_m": "0x10"}),
              ("rub", "", "change", {"clearance_m": "1" * 200}),
              ("rub", "", "change", {"clearance_m": "nan"}),  # the library refuses it
              ("rub", "", "change", {"no_such_key": "1"}),  # likewise
              ("rub", "crack", "clear", {}),  # a clear does not look at the kind
              ("rub", "", "change", {"clearance_m": "9e-5"})]
    refused_first = 0
    for args in faults:
        before = {n: (f.active, dict(f.values)) for n, f in sim.faults.items()}
        problem = sim.fault_command_problem(*args)
        res = sim.command_fault(*args)
        if problem:
            refused_first += 1
            assert not res.accepted and res.reason == problem, (args, res)
        if not res.accepted:
            assert {n: (f.active, dict(f.values)) for n, f in sim.faults.items()} == before
    assert refused_first == 9
    assert sim.faults["rub"].values["clearance_m"] == 9e-5 and not sim.faults["rub"].active
    for target, ramp in ((math.nan, 0.0), (-1.0, 0.0), (2e3, 0.0), (400.0, -1.0)):
        assert sim.speed_command_problem(target, ramp) == sim.command_speed(target, ramp).reason
    assert sim.speed_command_problem(400.0, 0.0) == "" and sim.command_speed(400.0).accepted


def test_default_scenario_loads_and_bad_ones_are_named(tmp_path):
    sc = load_scenario(ROOT / "config" / "scenario_default.yaml")
    assert sc.mode == "fast" and sc.steps[-1].action == "stop"
    bad = tmp_path / "bad.yaml"
    bad.write_text("steps:\n  - {at_s: 2.0, stop: true}\n  - {at_s: 1.0, stop: true}\n")
    with pytest.raises(ScenarioError, match=r"steps\[1\]\.at_s"):
        load_scenario(bad)
