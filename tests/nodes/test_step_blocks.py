"""Several blocks per stepper call (the integrator's fast mode) give bitwise the same
ProbeBlocks as stepping block by block: sequence numbers, stamps, samples, keyphasor
marks, failures; and a rewind (checkpoint, restore, step again) continues bitwise as
before, so how the integrator batches its calls never changes the data."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rotor_twin.io.rotor_file import load_model
from rotor_twin.solvers.twin_simulation import TwinSimulation

ROOT = Path(__file__).resolve().parents[2]
N, COUNT = 50, 4  # blocks of 50 samples, 4 per call


@pytest.fixture(scope="module")
def model():
    return load_model(ROOT / "config" / "two_span.yaml")


def _run(model, fault, speed, count, calls=3, fail_at=None):
    """Blocks from ``calls`` rounds of COUNT blocks each, stepped ``count`` per call; a
    speed command (and the fault injection) between rounds, as the node applies them."""
    sim = TwinSimulation(model, n_modes=12, sample_rate_hz=10_000.0, initial_speed_rad_s=speed)
    if fail_at is not None:  # the solver fails on the step that ends at sample fail_at
        advance = sim.stepper.advance

        def failing(w, theta0, speed0):
            k = fail_at - sim.samples_done
            if 0 <= k < len(w):  # as the kernel: the steps before it are done, then it fails
                advance(w[:k], theta0, speed0)
                raise FloatingPointError("provoked failure")
            return advance(w, theta0, speed0)
        sim.stepper.advance = failing
    blocks = []
    for r in range(calls):
        if r == 1:
            assert sim.command_speed(speed + 20.0, 2000.0).accepted  # ramps for 10 ms
            if fault:
                assert sim.command_fault(fault, "", "inject", {}).accepted
        for _ in range(COUNT // count):
            blocks += sim.step_blocks(N, count)
    return blocks, sim


@pytest.mark.parametrize("fault, speed", [(None, 450.0), ("rub", 450.0), ("crack", 215.0)])
def test_multi_block_calls_equal_block_by_block(model, fault, speed):
    one, sim1 = _run(model, fault, speed, 1)
    many, sim4 = _run(model, fault, speed, COUNT)
    assert len(one) == len(many) == 3 * COUNT
    assert sim1.samples_done == sim4.samples_done == 3 * COUNT * N
    assert [b.sequence for b in many] == [b.sequence for b in one] == list(range(3 * COUNT))
    scale = max(np.abs(b.probes).max() for b in one)
    assert scale > 1e-6  # the rotor moves (unbalance response of tens of µm)
    n_marks = 0
    for a, b in zip(one, many, strict=True):
        assert b.t0_s == a.t0_s  # stamps identical, not only close
        assert b.probes.shape == a.probes.shape == (len(a.probe_names), N)
        np.testing.assert_array_equal(b.probes, a.probes)  # bitwise, not only close
        np.testing.assert_array_equal(b.speed_rad_s, a.speed_rad_s)
        np.testing.assert_array_equal(b.shaft_angle_rad, a.shaft_angle_rad)
        np.testing.assert_array_equal(b.keyphasor_times, a.keyphasor_times)
        assert b.target_speed_rad_s == a.target_speed_rad_s
        assert np.all((b.keyphasor_times > a.t0_s - 1e-4) & (b.keyphasor_times <= a.t0_s
                                                              + (N - 1) * 1e-4 + 1e-12))
        n_marks += len(a.keyphasor_times)
        if fault:
            np.testing.assert_array_equal(b.contact, a.contact)
    assert n_marks >= 2  # 60 ms at >= 215 rad/s: two revolutions or more
    if fault == "rub":
        assert any(b.contact.any() for b in many[COUNT:])  # the rub touches


def test_failure_in_a_multi_block_call_is_the_same_block_by_block(model):
    fail_at = COUNT * N + 2 * N + 7  # in the third block of the second call
    one, sim1 = _run(model, "rub", 450.0, 1, fail_at=fail_at)
    many, sim4 = _run(model, "rub", 450.0, COUNT, fail_at=fail_at)
    assert sim1.failures == sim4.failures == 1
    assert sim1.last_failure == sim4.last_failure
    bad = COUNT + 2
    assert [b is None for b in many] == [b is None for b in one] == \
        [i == bad for i in range(3 * COUNT)]
    for a, b in zip(one, many, strict=True):
        if a is not None:
            assert b.sequence == a.sequence and b.t0_s == a.t0_s
            np.testing.assert_array_equal(b.probes, a.probes)
            np.testing.assert_array_equal(b.keyphasor_times, a.keyphasor_times)
    # after the failure the rotor restarts from rest: small at first, then the same again
    assert np.abs(one[bad + 1].probes[:, 0]).max() < np.abs(one[bad - 1].probes).max()


@pytest.mark.parametrize("fault", [None, "rub"])
def test_rewind_and_step_again_is_bitwise_the_same(model, fault):
    """The integrator steps ahead of its clock and, when a command comes, goes back to the
    call's start and steps the blocks already published again: they must come out
    exactly as published, and the run must go on as if nothing had happened."""
    speed = 450.0
    ref = TwinSimulation(model, n_modes=12, sample_rate_hz=10_000.0, initial_speed_rad_s=speed)
    sim = TwinSimulation(model, n_modes=12, sample_rate_hz=10_000.0, initial_speed_rad_s=speed)
    for s in (ref, sim):
        assert s.command_speed(speed + 30.0, 3000.0).accepted  # a ramp across the calls
        if fault:
            assert s.command_fault(fault, "", "inject", {}).accepted
    straight = ref.step_blocks(N, 2 * COUNT)
    cp = sim.checkpoint()
    ahead = sim.step_blocks(N, COUNT)  # stepped ahead; 3 of them "published"
    sim.restore(cp)
    again = sim.step_blocks(N, 3)
    rest = sim.step_blocks(N, 2 * COUNT - 3)
    for a, b in zip(ahead[:3], again, strict=True):
        np.testing.assert_array_equal(a.probes, b.probes)
    for a, b in zip(straight, again + rest, strict=True):
        assert (a.sequence, a.t0_s) == (b.sequence, b.t0_s)
        np.testing.assert_array_equal(a.probes, b.probes)
        np.testing.assert_array_equal(a.speed_rad_s, b.speed_rad_s)
        np.testing.assert_array_equal(a.shaft_angle_rad, b.shaft_angle_rad)
        np.testing.assert_array_equal(a.keyphasor_times, b.keyphasor_times)
    assert sim.samples_done == ref.samples_done and sim.ramp.state() == ref.ramp.state()
