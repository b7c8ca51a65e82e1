"""Short-bearing oil film (Gümbel π-film): forces against quadrature of the
short-bearing Reynolds pressure over its positive region, the Ocvirk closed forms,
published linearised coefficients, Jacobians against finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from jacobian_check import fd_jacobians
from rotor_twin.errors import RotorFileError
from rotor_twin.faults import build_faults, make_fault
from rotor_twin.faults.oil_film import attitude_angle, ocvirk_load

R, L, C, MU = 0.05, 0.04, 1e-4, 0.03


@pytest.fixture(scope="module")
def film(two_span):
    return make_fault(two_span, "o", "oil_film", {
        "bearing": "left_drive_end", "radius_m": R, "length_m": L, "clearance_m": C,
        "viscosity_pa_s": MU, "load_n": 0.0})  # unloaded: f is the film force alone


def film_force_quadrature(x, y, xd, yd, w, n=40000):
    """Force of the oil on the journal from the short-bearing pressure
    ``∫p dz = −L³/(12 h³) (6 μ ω ∂h/∂α + 12 μ ∂h/∂t)`` integrated over the whole
    circumference with p < 0 set to 0 (half-Sommerfeld / Gümbel: the positive
    region found numerically, whatever the journal velocity)."""
    al = (np.arange(n) + 0.5) / n * 2 * np.pi
    h = C - x * np.cos(al) - y * np.sin(al)
    dh_da = x * np.sin(al) - y * np.cos(al)
    dh_dt = -xd * np.cos(al) - yd * np.sin(al)
    P = np.maximum(-L**3 / (12 * h**3) * (6 * MU * w * dh_da + 12 * MU * dh_dt), 0.0)
    da = 2 * np.pi / n
    return -R * np.array([(P * np.cos(al)).sum(), (P * np.sin(al)).sum()]) * da


def gumbel_rho(x, y, xd, yd, w):
    """|(ω x − 2ẏ, ω y + 2ẋ)|/C: zero only for a circular whirl at exactly ω/2, where
    the pressure vanishes (the film force's one non-smooth point)."""
    return math.hypot(w * x - 2 * yd, w * y + 2 * xd) / C


@pytest.mark.parametrize("eps", [0.05, 0.3, 0.6, 0.85])
@pytest.mark.parametrize("psi", [-1.2, 2.0])
def test_static_force_matches_reynolds_and_ocvirk_closed_form(film, eps, psi):
    w = 400.0
    x, y = eps * C * math.cos(psi), eps * C * math.sin(psi)
    f = film.evaluate(np.array([[x, y]]), np.zeros((1, 2)), 0.0, w)[0][0]
    F = -f  # force of the film on the journal
    np.testing.assert_allclose(F, film_force_quadrature(x, y, 0, 0, w), rtol=1e-5)
    assert np.linalg.norm(F) == pytest.approx(ocvirk_load(eps, MU, R, L, C, w), rel=1e-10)
    # attitude: angle from the line of centres (−e_r) to the film force, toward rotation
    e_r = np.array([math.cos(psi), math.sin(psi)])
    e_t = np.array([-e_r[1], e_r[0]])
    assert math.atan2(F @ e_t, -(F @ e_r)) == pytest.approx(attitude_angle(eps), rel=1e-10)
    assert math.tan(attitude_angle(eps)) == pytest.approx(
        math.pi * math.sqrt(1 - eps**2) / (4 * eps))


@settings(max_examples=80, deadline=None)
@given(st.floats(0.0, 0.9), st.floats(-math.pi, math.pi), st.floats(-0.1, 0.1),
       st.floats(-0.1, 0.1), st.floats(-600, 600))
def test_dynamic_force_matches_gumbel_quadrature(film, eps, psi, xd, yd, w):
    """The closed form with the squeeze-dependent film boundary equals the pressure
    integrated where it is positive, for any journal velocity (including whirl
    faster than ω/2, pure squeeze at ω = 0 and reverse rotation)."""
    x, y = eps * C * math.cos(psi), eps * C * math.sin(psi)
    ref = film_force_quadrature(x, y, xd, yd, w)
    F = -film.evaluate(np.array([[x, y]]), np.array([[xd, yd]]), 0.0, w)[0][0]
    np.testing.assert_allclose(F, ref, rtol=1e-5, atol=1e-7 * np.abs(ref).max() + 1e-12)


def test_force_continuous_through_half_speed_whirl_and_zero_there(film):
    """No film switch: across ψ̇ = ω/2 (where the fixed π-film used to change halves)
    the force changes smoothly, and a circular whirl at exactly ω/2 carries no
    pressure at all (the wedge moves with the journal)."""
    w, eps, psi = 500.0, 0.4, 0.7
    q = eps * C * np.array([math.cos(psi), math.sin(psi)])
    t = np.array([-q[1], q[0]])  # q̇ = ψ̇ t for a circular whirl
    for dpsi in (0.0, 1e-3, -1e-3):
        qd = (0.5 * w + dpsi) * t
        F = -film.evaluate(q[None], qd[None], 0.0, w)[0][0]
        assert np.abs(F).max() < 2e-3 * ocvirk_load(eps, MU, R, L, C, w) * (1 + 1e3 * abs(dpsi))
    psid = 0.5 * w + np.linspace(-2.0, 2.0, 401)
    qd = psid[:, None] * t[None] + 20.0 * q[None]  # with a radial squeeze velocity
    F = film.evaluate(np.repeat(q[None], 401, 0), qd, 0.0, w)[0]
    jumps = np.abs(np.diff(F, axis=0)).max()
    assert jumps < 0.02 * np.abs(F).max()  # no jump: 401 samples, Lipschitz force


@settings(max_examples=200, deadline=None)
@given(st.floats(0.02, 0.9), st.floats(-math.pi, math.pi), st.floats(-0.1, 0.1),
       st.floats(-0.1, 0.1), st.floats(-800, 800))
def test_oil_film_jacobian_matches_finite_differences(film, eps, psi, xd, yd, w):
    q = eps * C * np.array([math.cos(psi), math.sin(psi)])
    qd = np.array([xd, yd])
    # off the one non-smooth point (ρ = 0, circular whirl at ω/2) by a margin
    assume(gumbel_rho(*q, *qd, w) > 0.02 * max(abs(w), 50.0) * eps + 1.0)

    def fun(qq, qqd):
        return film.evaluate(qq[None], qqd[None], 0.0, w)[0][0]

    _, J, Jd = film.evaluate(q[None], qd[None], 0.0, w)
    J_fd, Jd_fd = fd_jacobians(fun, q, qd, 1e-7 * C, 1e-7)
    np.testing.assert_allclose(J[0], J_fd, rtol=1e-5, atol=1e-6 * np.abs(J_fd).max())
    np.testing.assert_allclose(Jd[0], Jd_fd, rtol=1e-5, atol=1e-6 * np.abs(Jd_fd).max())


def test_jacobian_beyond_the_clearance_is_that_of_the_frozen_eccentricity(film):
    """Beyond ε = 0.999 the kernel freezes ε (direction only): its Jacobian is the
    exact one of that projected force."""
    q = 1.02 * C * np.array([math.cos(0.3), math.sin(0.3)])
    qd = np.array([0.01, -0.02])

    def fun(qq, qqd):
        return film.evaluate(qq[None], qqd[None], 0.0, 400.0)[0][0]

    _, J, Jd = film.evaluate(q[None], qd[None], 0.0, 400.0)
    J_fd, Jd_fd = fd_jacobians(fun, q, qd, 1e-8 * C, 1e-8)
    np.testing.assert_allclose(J[0], J_fd, rtol=1e-5, atol=1e-6 * np.abs(J_fd).max())
    np.testing.assert_allclose(Jd[0], Jd_fd, rtol=1e-5, atol=1e-6 * np.abs(Jd_fd).max())
    r = q / np.linalg.norm(q)
    assert abs(r @ J[0] @ r) < 1e-6 * np.abs(J[0]).max()  # no radial stiffness there


def whirl_ratio(K, Cm):
    """Lund's whirl-frequency ratio at the stability threshold of a rigid
    journal on linear coefficients (γ/ω with f = K q + C q')."""
    k0 = (K[0, 0] * Cm[1, 1] + K[1, 1] * Cm[0, 0] - K[0, 1] * Cm[1, 0]
          - K[1, 0] * Cm[0, 1]) / (Cm[0, 0] + Cm[1, 1])
    g2 = ((k0 - K[0, 0]) * (k0 - K[1, 1]) - K[0, 1] * K[1, 0]) / (
        Cm[0, 0] * Cm[1, 1] - Cm[0, 1] * Cm[1, 0])
    return math.sqrt(g2)


def test_linearised_whirl_ratio_half_at_small_eccentricity_and_lower_beyond(two_span):
    w = 500.0
    ratios = []
    for eps in (0.01, 0.1, 0.3, 0.5, 0.7):
        load = ocvirk_load(eps, MU, R, L, C, w)
        o = make_fault(two_span, "o", "oil_film", {
            "bearing": "left_drive_end", "radius_m": R, "length_m": L, "clearance_m": C,
            "viscosity_pa_s": MU, "load_n": load})
        q = o.static_position(w)
        assert np.hypot(*q) / C == pytest.approx(eps, rel=1e-8)
        f = o.evaluate(q[None], np.zeros((1, 2)), 0.0, w)[0][0]
        assert np.abs(f).max() < 1e-8 * load  # the film carries the load there
        K, Cm = o.linearised(w)
        ratios.append(whirl_ratio(K, Cm) / w)
    # ≈ 0.5 at small ε (k_xy = c ω / 2); the short π-film bearing rises slightly
    # (0.52 near ε = 0.4, as its published coefficients give, see below) then falls
    # fast: a rigid rotor on it is stable at any speed beyond ε ≈ 0.75.
    assert ratios[0] == pytest.approx(0.5, abs=0.001)
    assert ratios[1] == pytest.approx(0.5, abs=0.005)
    assert ratios[-2] < ratios[-3] and ratios[-1] < 0.4


def published_short_bearing_coefficients(e):
    """Dimensionless π-film short-bearing coefficients (k C/W, c C ω/W) in the
    load frame, e.g. Friswell et al., Dynamics of Rotating Machines (2010) §5.5."""
    pi = math.pi
    a0 = 1 / (pi**2 * (1 - e * e) + 16 * e * e) ** 1.5
    s = math.sqrt(1 - e * e)
    K = a0 * np.array([
        [4 * (pi**2 * (2 - e * e) + 16 * e * e),
         pi * (pi**2 * (1 - e * e) ** 2 - 16 * e**4) / (e * s)],
        [-pi * (pi**2 * (1 - e * e) * (1 + 2 * e * e) + 32 * e * e * (1 + e * e)) / (e * s),
         4 * (pi**2 * (1 + 2 * e * e) + 32 * e * e * (1 + e * e) / (1 - e * e))]])
    cxy = -8 * (pi**2 * (1 + 2 * e * e) - 16 * e * e)
    Cm = a0 * np.array([
        [2 * pi * s * (pi**2 * (1 + 2 * e * e) - 16 * e * e) / e, cxy],
        [cxy, 2 * pi * (pi**2 * (1 - e * e) ** 2 + 48 * e * e) / (e * s)]])
    return K, Cm


@pytest.mark.parametrize("eps", [0.05, 0.3, 0.6, 0.8])
def test_linearised_coefficients_match_published_short_bearing(two_span, eps):
    w = 300.0
    load = ocvirk_load(eps, MU, R, L, C, w)
    o = make_fault(two_span, "o", "oil_film", {
        "bearing": "left_drive_end", "radius_m": R, "length_m": L, "clearance_m": C,
        "viscosity_pa_s": MU, "load_n": load, "load_direction_deg": 200.0})
    K, Cm = o.linearised(w)
    Kn, Cn = K * C / load, Cm * C * w / load
    Kr, Cr = published_short_bearing_coefficients(eps)
    # frame-independent invariants (the two frames differ by a rotation)
    for a, b in ((Kn, Kr), (Cn, Cr)):
        assert np.trace(a) == pytest.approx(np.trace(b), rel=1e-9)
        assert np.linalg.det(a) == pytest.approx(np.linalg.det(b), rel=1e-9)
    assert np.trace(Kn @ Cn) == pytest.approx(np.trace(Kr @ Cr), rel=1e-9)


def test_config_oil_whirl_replaces_its_bearing(two_span):
    o, = build_faults(two_span, names=["oil_whirl"])
    assert o.replaces_bearing == "right_outboard" and not o.active
    lin = two_span.without_bearings([o.replaces_bearing])
    assert "right_outboard" not in [b.name for b in lin.bearings]
    assert list(o.dofs) == [two_span.dof_index(29, "x"), two_span.dof_index(29, "y")]


@pytest.mark.parametrize("values,match", [
    ({"bearing": "nope"}, "bearing: no bearing named 'nope'"),
    ({"clearance_m": 0.1}, "clearance_m: .*not smaller than the journal radius"),
    ({"viscosity_pa_s": -1.0}, "viscosity_pa_s: must be > 0"),
])
def test_bad_oil_film_parameters(two_span, values, match):
    good = {"bearing": "left_drive_end", "radius_m": R, "length_m": L, "clearance_m": C,
            "viscosity_pa_s": MU}
    with pytest.raises(RotorFileError, match=match):
        make_fault(two_span, "o", "oil_film", {**good, **values})


def test_inter_shaft_bearing_refused(dual_rotor):
    with pytest.raises(RotorFileError, match="bearing: bearing 'IV' joins two shafts"):
        make_fault(dual_rotor, "o", "oil_film", {"bearing": "IV", "radius_m": R,
                                                 "length_m": L, "clearance_m": C,
                                                 "viscosity_pa_s": MU})
