"""Newmark with fault forces: consistency, reduction, switching, failure."""

import numpy as np
import pytest
from rotor_twin.errors import TimeStepConvergenceError
from rotor_twin.faults import build_faults
from rotor_twin.reduction.craig_bampton import full_order
from rotor_twin.solvers import speed_profile
from rotor_twin.solvers.newmark import newmark_full
from rotor_twin.solvers.stepper import NewmarkIntegrator
from rotor_twin.solvers.time_response import reduce_model, simulate


def rub(model):
    f = build_faults(model, ["rub"])
    f[0].active = True
    return f


def test_kernel_equals_full_newton_reference_with_rub(two_span):
    """Interface Newton (Woodbury) on the full model = plain Newton on the full
    Jacobian, with the rub force consistent in the loop."""
    W, n = 450.0, 500
    dt = 2 * np.pi / W / 100
    w, th, al = speed_profile.ramp(W, 0.0, W, 0.0, dt, n)
    faults = rub(two_span)
    h = newmark_full(two_span, dt, w, th, al, faults=faults)
    assert h.contact[:, 0].mean() > 0.3  # the rub is active
    ig = NewmarkIntegrator(full_order(two_span, faults[0].dofs), dt, speed=W, faults=faults,
                           output_matrix=np.eye(two_span.n_dof))
    b = ig.step_block(n)
    assert np.abs(b.outputs - h.q[1:]).max() < 1e-9 * np.abs(h.q).max()
    np.testing.assert_array_equal(b.contact[:, 0], h.contact[1:, 0])


def test_cms_converges_with_rub_at_450(two_span):
    T = 20 * 2 * np.pi / 450.0
    ref = simulate(two_span, 450.0, T, faults=["rub"], nodes=[24], n_modes=None)
    errs = []
    for k in (5, 10, 20):
        r = simulate(two_span, 450.0, T, faults=["rub"], nodes=[24], n_modes=k)
        errs.append(np.abs(r.outputs[:, :2] - ref.outputs[:, :2]).max()
                    / np.abs(ref.outputs[:, :2]).max())
    assert errs[0] > errs[1] > errs[2], errs
    assert errs[2] < 0.03, errs


def test_faults_switch_and_change_between_blocks(two_span):
    faults = rub(two_span)
    rm = reduce_model(two_span, faults, 10)
    out = np.eye(two_span.n_dof)[faults[0].dofs]
    dt = 2 * np.pi / 450.0 / 100
    lin = NewmarkIntegrator(rm, dt, speed=450.0, output_matrix=out)
    ig = NewmarkIntegrator(rm, dt, speed=450.0, faults=faults, output_matrix=out)
    ig.set_fault_active("rub", False)
    a = ig.step_block(2000)
    np.testing.assert_allclose(a.outputs, lin.step_block(2000).outputs, rtol=0, atol=1e-15)
    assert not a.contact.any()
    ig.set_fault_active("rub", True)
    b = ig.step_block(2000)
    r_on = np.hypot(*b.outputs[-200:].T).max()
    assert b.contact[-200:].any() and r_on < np.hypot(*a.outputs[-200:].T).max()
    faults[0].set_params(clearance_m=2.0e-4)  # beyond the orbit: contact ends
    c = ig.step_block(3000)
    assert not c.contact[-500:].any()


def test_newton_failure_is_reported_with_time_and_state(two_span):
    faults = rub(two_span)
    rm = reduce_model(two_span, faults, 5)
    ig = NewmarkIntegrator(rm, 2 * np.pi / 450 / 100, speed=450.0, faults=faults, max_iter=1)
    with pytest.raises(TimeStepConvergenceError) as exc:
        ig.step_block(5000)
    e = exc.value
    assert e.time_s > 0 and e.speed_rad_s == 450.0 and e.residual > 0
    assert "rub" in e.fault_states and len(e.fault_states["rub"]["q"]) == 2
    assert np.hypot(*e.fault_states["rub"]["q"]) > 8e-5  # failed in contact
    assert "t = " in str(e) and "\n" not in str(e)
    assert ig.t == pytest.approx(e.time_s - ig.dt)  # state kept at the failed step's start


def test_kernel_equals_full_newton_reference_in_a_run_up_with_rub(two_span):
    """Through a ramp (S refactored, speed-change iteration at every step) with the
    rub in contact, the compiled kernel on the full model equals plain Newton on
    the full Jacobian at the exact speed of every step."""
    dt = 2 * np.pi / 450.0 / 100
    n = 1500
    w, th, al = speed_profile.ramp(420.0, 0.0, 480.0, 400.0, dt, n)
    faults = rub(two_span)
    h = newmark_full(two_span, dt, w, th, al, faults=faults, omega0=420.0)
    assert h.contact[:, 0].mean() > 0.2
    ig = NewmarkIntegrator(full_order(two_span, faults[0].dofs), dt, speed=420.0,
                           faults=faults, output_matrix=np.eye(two_span.n_dof))
    b = ig.step_block(n, target=480.0, ramp_rate=400.0)
    assert ig.stats[3] > 1  # refactorised during the ramp
    assert np.abs(b.outputs - h.q[1:]).max() < 1e-9 * np.abs(h.q).max()
    np.testing.assert_array_equal(b.contact[:, 0], h.contact[1:, 0])


def test_a_retried_step_equals_four_steps_of_a_quarter(two_span):
    """A step whose Newton fails is done again as 4 substeps: the same state as
    4 steps of dt/4 (speed linear in time) from the state before it."""
    faults = rub(two_span)
    rm = reduce_model(two_span, faults, 10)
    dt = 2 * np.pi / 450.0 / 25  # coarse: Newton needs several iterations in contact
    ig = NewmarkIntegrator(rm, dt, speed=400.0, faults=faults, max_iter=2)
    ig.set_speed(450.0, 2000.0)
    for _ in range(500):
        before = ig.snapshot()
        ig.step_block(1)
        if ig.stats[2]:
            break
    assert ig.stats[2] == 1, "no step was retried"
    fine = NewmarkIntegrator(rm, dt / 4, speed=400.0, faults=faults)
    fine.restore(before)
    w0, w1 = before.omega, ig.omega
    fine.step_block(4, speed=w0 + (w1 - w0) * np.arange(1, 5) / 4)
    assert fine.theta == pytest.approx(ig.theta, rel=1e-12)
    scale = np.abs(ig.q).max()
    assert np.abs(fine.q - ig.q).max() < 1e-8 * scale
    assert np.abs(fine.qd - ig.qd).max() < 1e-8 * np.abs(ig.qd).max()


def test_restored_snapshot_repeats_the_steps_exactly(two_span):
    """snapshot/restore rewinds: the same blocks again, bit for bit, also after
    the step matrices were prepared for another speed in between."""
    faults = rub(two_span)
    rm = reduce_model(two_span, faults, 10)
    ig = NewmarkIntegrator(rm, 2 * np.pi / 450 / 100, speed=450.0, faults=faults,
                           output_matrix=np.eye(two_span.n_dof)[faults[0].dofs])
    ig.step_block(500)
    s = ig.snapshot()
    a = ig.step_block(800, target=470.0, ramp_rate=300.0)
    ig.step_block(300, target=300.0)  # far from the snapshot's speed: S refactored
    ig.restore(s)
    assert (ig.t, ig.omega, ig.target) == (s.t, s.omega, s.target)
    b = ig.step_block(800, target=470.0, ramp_rate=300.0)
    np.testing.assert_array_equal(a.outputs, b.outputs)
    np.testing.assert_array_equal(a.contact, b.contact)
    with pytest.raises(ValueError, match="cannot restore"):
        NewmarkIntegrator(reduce_model(two_span, faults, 5), ig.dt, speed=450.0,
                          faults=faults).restore(s)
