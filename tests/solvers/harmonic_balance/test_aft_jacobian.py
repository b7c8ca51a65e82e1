"""AFT forces and the analytic (Toeplitz/Hankel) HB Jacobian against finite differences."""

import numpy as np
import pytest
from nonlinearities import CubicSpring
from rotor_twin.solvers.harmonic_balance.aft import AFT, FaultLayout, aliasing_error
from rotor_twin.solvers.harmonic_balance.api import problem_for, resolve_faults
from rotor_twin.solvers.harmonic_balance.condensation import condense
from rotor_twin.solvers.harmonic_balance.harmonics import (
    box,
    collapse_to_one_frequency,
    single_frequency,
)
from rotor_twin.solvers.harmonic_balance.solve import HarmonicBalanceProblem


def _fd_jacobian(p, z, w, h):
    J = np.zeros((len(z), len(z)))
    for i in range(len(z)):
        e = np.zeros(len(z))
        e[i] = h
        J[:, i] = (p.residual(z + e, w, False)[0] - p.residual(z - e, w, False)[0]) / (2 * h)
    return J


def test_cubic_force_amplitudes_exact():
    """q = a cos θ: the cubic gives (3/4) a³ at 1× and (1/4) a³ at 3× exactly."""
    hs = single_frequency(3)
    aft = AFT(hs)
    Q = np.zeros((4, 1), complex)
    Q[1, 0] = 2.0
    q = aft.to_time(Q)
    f, _, _ = CubicSpring(0, 1.0).evaluate(q, q, None, None)
    F = aft.to_freq(f)
    assert F[1, 0] == pytest.approx(0.75 * 8) and F[3, 0] == pytest.approx(0.25 * 8)


@pytest.mark.parametrize("case,fault,hset,speed", [
    ("two_span", "rub", single_frequency(3), 450.0),
    ("dual_rotor", "partial_rub", box((2, 2), (1.0, 1.4)), 100.0),
    ("dual_rotor", "partial_rub",
     collapse_to_one_frequency(box((2, 2), (1.0, 1.4)), oversampling=2), 100.0),
])
def test_hb_jacobian_matches_finite_differences(request, case, fault, hset, speed):
    model = request.getfixturevalue(case)
    over = {fault: {"friction_velocity_scale_m_per_s": 0.5, "contact_damping_n_s_per_m": 2e3}}
    _, objs = resolve_faults(model, [fault], over)
    p = problem_for(model, objs, hset)
    lin = p.cache.get(speed)
    rng = np.random.default_rng(1)
    Q = lin.Q_lin_nl * 1.1
    Q[1:] += 3e-6 * (rng.normal(size=Q[1:].shape) + 1j * rng.normal(size=Q[1:].shape))
    z = p.pack(Q)
    _, J, _ = p.residual(z, speed)
    Jfd = _fd_jacobian(p, z, speed, 1e-11)
    assert np.abs(J - Jfd).max() <= 1e-5 * np.abs(J).max()


def test_real_fft_path_equals_generic_fft_path(dual_rotor):
    """One base frequency: the real-FFT forces and the compiled real-Jacobian
    assembly give what the generic n-D complex-FFT path gives (64 samples, so
    the k + l indices wrap around the grid)."""
    _, objs = resolve_faults(dual_rotor, ["partial_rub"])
    hs = collapse_to_one_frequency(box((2, 2), (1.0, 1.4)), oversampling=2)
    fast = problem_for(dual_rotor, objs, hs)
    from rotor_twin.solvers.harmonic_balance.condensation import LinearStructure

    ref = HarmonicBalanceProblem(LinearStructure.from_rotor_model(dual_rotor), objs, hs)
    ref.aft.real_fft = False
    assert fast.aft.real_fft and hs.grid == (64,) and 2 * hs.indices.max() > 32
    z = fast.pack(fast.cache.get(100.0).Q_lin_nl * 1.2)
    fast.force_factor = ref.force_factor = 0.7
    try:
        r1, J1, F1 = fast.residual(z, 100.0)
        r2, J2, F2 = ref.residual(z, 100.0)
    finally:
        fast.force_factor = 1.0
    assert np.abs(F1).max() > 0
    assert np.allclose(F1, F2, rtol=0, atol=1e-12 * np.abs(F2).max())
    assert np.allclose(r1, r2, rtol=0, atol=1e-12 * np.abs(r2).max())
    assert np.allclose(J1, J2, rtol=0, atol=1e-12 * np.abs(J2).max())


def test_speed_derivative_of_condensed_stiffness(two_span):
    _, objs = resolve_faults(two_span, ["rub"])
    nl = FaultLayout.from_faults(objs).nl_dofs
    from rotor_twin.solvers.harmonic_balance.condensation import LinearStructure

    st = LinearStructure.from_rotor_model(two_span)
    hs = single_frequency(3)
    a = condense(st, nl, hs, 450.0, derivative=True)
    h = 1e-3
    ap, am = condense(st, nl, hs, 450.0 + h), condense(st, nl, hs, 450.0 - h)
    assert np.abs((ap.Zc - am.Zc) / (2 * h) - a.dZc).max() < 1e-6 * np.abs(a.dZc).max()
    dq = (ap.Q_lin_nl - am.Q_lin_nl) / (2 * h)
    assert np.abs(dq - a.dQ_lin_nl).max() < 1e-6 * np.abs(a.dQ_lin_nl).max()


def test_residual_speed_derivative(two_span):
    _, objs = resolve_faults(two_span, ["rub"])
    p = problem_for(two_span, objs, single_frequency(3))
    sol = p.solve(450.0, stability=False)
    h = 1e-3
    fd = (p.residual(sol.z, 450.0 + h, False)[0] - p.residual(sol.z, 450.0 - h, False)[0]) / (2 * h)
    an = p.residual_dspeed(sol.z, 450.0)
    assert np.abs(an - fd).max() < 1e-5 * np.abs(an).max()


def test_aliasing_check_is_small_with_the_sampling_rule(two_span, dual_rotor):
    _, objs = resolve_faults(dual_rotor, ["partial_rub"],
                             {"partial_rub": {"contact_stiffness_n_per_m": 1e6}})
    p = problem_for(dual_rotor, objs, box((3, 3), (1.0, 1.4)))
    sol = p.solve(100.0, stability=False)
    err = aliasing_error(p.layout, p.hset, sol.Q_nl, 100.0)
    # the 5° smoothed arc edge is barely resolved on the 64 x 64 grid (measured 5.5 %);
    # once it is (128, 256) the error falls ~8x per doubling (0.7 %, 0.05 %)
    assert 0 < err < 0.08
    from rotor_twin.solvers.harmonic_balance.harmonics import HarmonicSet

    def grid(n):
        return HarmonicSet(p.hset.base_ratios, p.hset.indices, p.hset.rotor_index, (n, n))

    assert aliasing_error(p.layout, grid(8), sol.Q_nl, 100.0) > 2 * err
    assert aliasing_error(p.layout, grid(128), sol.Q_nl, 100.0) < err / 2
    # the default 1-D set (256 samples, cell-averaged windows; measured 2.2 % of the
    # largest force amplitude, 0.07 % on the displacements): point samples on the same
    # grid alias 6x more (14 %)
    from rotor_twin.solvers.harmonic_balance.harmonics import for_model

    p1 = problem_for(dual_rotor, objs, for_model(dual_rotor.speed_ratios, 3))
    s1 = p1.solve(100.0, stability=False)
    err1 = aliasing_error(p1.layout, p1.hset, s1.Q_nl, 100.0)
    assert p1.hset.grid == (256,) and 0 < err1 < 0.05
    assert aliasing_error(p1.layout, p1.hset, s1.Q_nl, 100.0, cell_average=False) > 3 * err1
    # the smooth full annular rub on a circular orbit: no aliasing at all
    _, rub = resolve_faults(two_span, ["rub"])
    p2 = problem_for(two_span, rub, single_frequency(3))
    s2 = p2.solve(450.0, stability=False)
    assert aliasing_error(p2.layout, p2.hset, s2.Q_nl, 450.0) < 1e-10
