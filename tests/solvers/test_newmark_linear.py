"""Newmark on linear models against independent references."""

import warnings

import numpy as np
import pytest
from rotor_twin.errors import TimeStepWarning
from rotor_twin.reduction.craig_bampton import craig_bampton, full_order
from rotor_twin.solvers import speed_profile
from rotor_twin.solvers.newmark import newmark_full
from rotor_twin.solvers.stepper import NewmarkIntegrator
from rotor_twin.solvers.time_response import simulate


def harmonic_reference(model, speed, t, dof):
    """Steady unbalance response: Σ_j Re(X_j e^{iΩ_j t}) with
    (K − Ω_j² M + iΩ_j (C + Σ_k Ω_k G_k)) X_j = Ω_j² U_j (all rotors spin)."""
    G = model.gyroscopic(speed)
    U = model.unbalance_vectors()
    x = np.zeros_like(t)
    for j, r in enumerate(model.speed_ratios):
        w = r * speed
        X = np.linalg.solve(model.K - w**2 * model.M + 1j * w * (model.C + G), w**2 * U[j])
        x += np.real(X[dof] * np.exp(1j * w * t))
    return x


def test_two_span_steady_state_equals_frequency_domain(two_span):
    W = 450.0
    r = simulate(two_span, W, 30 * 2 * np.pi / W, nodes=[24], steps_per_rev=400)
    ss = r.last_revolutions(2)
    for d in ("x", "y"):
        ref = harmonic_reference(two_span, W, ss.t, two_span.dof_index(24, d))
        err = np.abs(ss.channel(f"24:{d}") - ref).max() / np.abs(ref).max()
        assert err < 3e-4, (d, err)
    assert ss.max_radius(24) == pytest.approx(1.1638e-4, rel=5e-4)


def test_dual_rotor_two_speeds_steady_state(dual_rotor):
    """Two unbalances at ω1 and 1.4 ω1 (each rotor's gyroscopics at its speed)."""
    W = 100.0
    r = simulate(dual_rotor, W, 10.0, nodes=[4, 12], n_modes=None, steps_per_rev=400)
    ss = r.steady_state()  # base period 5 revs, repeated to >= 10 revs
    assert ss.theta[-1, 0] - ss.theta[0, 0] == pytest.approx(2 * np.pi * 10, abs=0.05)
    for node in (4, 12):
        ref = harmonic_reference(dual_rotor, W, ss.t, dual_rotor.dof_index(node, "x"))
        err = np.abs(ss.channel(f"{node}:x") - ref).max() / np.abs(ref).max()
        assert err < 1.5e-3, (node, err)


def test_second_order_in_time_step(two_span):
    """Transient from rest: error against a 64× finer run drops ≈ 4× per halving."""
    rm = craig_bampton(two_span, [two_span.dof_index(24, "x"), two_span.dof_index(24, "y")], 10)
    out = np.eye(two_span.n_dof)[[two_span.dof_index(24, "x")]]
    T, W = 0.01, 450.0

    def run(n):
        ig = NewmarkIntegrator(rm, T / n, speed=W, output_matrix=out)
        b = ig.step_block(n)
        return b.outputs[:, 0]

    base = 40
    fine = run(base * 64)
    errs = []
    for f in (1, 2, 4):
        x = run(base * f)
        ref = fine[64 // f - 1::64 // f]
        errs.append(np.abs(x - ref).max())
    ratios = [errs[0] / errs[1], errs[1] / errs[2]]
    assert all(3.6 < q < 4.4 for q in ratios), (errs, ratios)


def test_kernel_equals_reference_newmark_in_a_run_up(two_span):
    """Speed ramp 300 → 520 rad/s: the kernel (S refactored only every 1 %,
    ΔΩ G iterated) and the plain Newton reference agree to round-off."""
    dt, n = 2e-4, 600
    w, th, al = speed_profile.ramp(300.0, 0.0, 520.0, 2000.0, dt, n)
    h = newmark_full(two_span, dt, w, th, al, omega0=300.0)
    ig = NewmarkIntegrator(full_order(two_span), dt, speed=300.0,
                           output_matrix=np.eye(two_span.n_dof))
    ig.set_speed(520.0, 2000.0)
    b1 = ig.step_block(350)
    b2 = ig.step_block(n - 350)
    q = np.vstack([b1.outputs, b2.outputs])
    assert np.abs(q - h.q[1:]).max() < 1e-8 * np.abs(h.q).max()
    np.testing.assert_allclose(np.r_[b1.speed, b2.speed], w)
    assert ig.omega == pytest.approx(520.0)


def test_ramp_profile_integrates_angle_exactly():
    dt, n = 1e-3, 1000
    w, th, al = speed_profile.ramp(100.0, 0.5, 300.0, 400.0, dt, n)
    t = dt * np.arange(1, n + 1)
    t_end = 0.5
    w_ex = np.where(t < t_end, 100 + 400 * t, 300.0)
    th_ex = np.where(t < t_end, 0.5 + 100 * t + 200 * t**2,
                     0.5 + 100 * t_end + 200 * t_end**2 + 300 * (t - t_end))
    np.testing.assert_allclose(w, w_ex)
    np.testing.assert_allclose(th, th_ex, rtol=1e-13)
    assert al[:499] == pytest.approx(400.0) and np.all(al[501:] == 0.0)


def test_angular_acceleration_term_of_unbalance(two_span):
    """With Ω = 0 and Ω' = α the unbalance force is α·u·(sin, −cos): the
    kernel's response to a pure acceleration equals the reference's."""
    dt, n = 1e-4, 150
    w, th, al = speed_profile.ramp(0.0, 0.0, 1000.0, 2000.0, dt, n)
    h = newmark_full(two_span, dt, w, th, al, omega0=0.0)
    ig = NewmarkIntegrator(full_order(two_span), dt, speed=0.0,
                           output_matrix=np.eye(two_span.n_dof))
    b = ig.step_block(n, target=1000.0, ramp_rate=2000.0)
    assert np.abs(h.q[1:]).max() > 0
    assert np.abs(b.outputs - h.q[1:]).max() < 1e-8 * np.abs(h.q).max()
    # dropping the α term changes the early response substantially
    f_no = two_span.unbalance_force(np.array([th[0]]), np.array([w[0]]), np.array([0.0]))
    f_yes = two_span.unbalance_force(np.array([th[0]]), np.array([w[0]]), np.array([al[0]]))
    assert np.abs(f_yes - f_no).max() > 10 * np.abs(f_no).max()


def test_blocks_equal_one_run_and_setpoint_change(two_span):
    rm = craig_bampton(two_span, [], 12)
    out = np.eye(two_span.n_dof)[[two_span.dof_index(24, "x")]]
    one = NewmarkIntegrator(rm, 1e-4, speed=400.0, output_matrix=out)
    a = one.step_block(1000).outputs
    many = NewmarkIntegrator(rm, 1e-4, speed=400.0, output_matrix=out)
    b = np.vstack([many.step_block(k).outputs for k in (1, 99, 400, 500)])
    np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * np.abs(a).max())
    blk = many.step_block(200, target=450.0, ramp_rate=5000.0)
    assert blk.speed[0] == pytest.approx(400.5) and blk.speed[-1] == pytest.approx(450.0)
    assert many.t == pytest.approx(0.12)


def test_coarse_time_step_is_warned(two_span):
    with pytest.warns(TimeStepWarning, match="steps per period"):
        simulate(two_span, 450.0, 0.01, steps_per_rev=8, n_modes=5)
    with pytest.warns(TimeStepWarning, match="highest retained mode"):
        simulate(two_span, 450.0, 0.005, steps_per_rev=100, n_modes=40)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(two_span, 450.0, 0.005, steps_per_rev=100, n_modes=10)


def test_bad_input(two_span):
    with pytest.raises(ValueError, match="duration"):
        simulate(two_span, 450.0, -1.0)
    with pytest.raises(ValueError, match="both zero"):
        simulate(two_span, 0.0, 0.1)
    with pytest.raises(ValueError, match="ramp rate"):
        simulate(two_span, 100.0, 0.1, ramp_to=200.0)
