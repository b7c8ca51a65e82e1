"""Short-bearing oil film: forces against quadrature of the short-bearing
Reynolds pressure, the Ocvirk closed forms, Jacobians, whirl ratio."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from jacobian_check import fd_jacobians
from rotor_twin.faults import build_faults, make_fault
from rotor_twin.faults.oil_film import attitude_angle, ocvirk_load
from rotor_twin.io.rotor_file import RotorFileError

R, L, C, MU = 0.05, 0.04, 1e-4, 0.03


@pytest.fixture(scope="module")
def film(two_span):
    return make_fault(two_span, "o", "oil_film", {
        "bearing": "left_drive_end", "radius_m": R, "length_m": L, "clearance_m": C,
        "viscosity_pa_s": MU})


@pytest.fixture(scope="module")
def sharp_film(two_span):
    """The same film with the sharp π-film switch (film_switch_width 0), the model
    the quadrature integrates."""
    return make_fault(two_span, "o", "oil_film", {
        "bearing": "left_drive_end", "radius_m": R, "length_m": L, "clearance_m": C,
        "viscosity_pa_s": MU, "film_switch_width": 0.0})


def film_force_quadrature(x, y, xd, yd, w, region="clip", n=20000):
    """Force of the oil on the journal from the short-bearing pressure
    ``∫p dz = −L³/(12 h³) (6 μ ω ∂h/∂α + 12 μ ∂h/∂t)`` integrated over α:
    ``clip`` keeps p > 0 (half-Sommerfeld); ``pi`` keeps the half behind the
    line of centres chosen as in the π-film model."""
    u = (np.arange(n) + 0.5) / n
    if region == "clip":
        al = u * 2 * np.pi
    else:  # the half-circle β = α − ψ in (−π, 0) if ω − 2ψ̇ > 0, else (0, π)
        wr = w - 2 * (x * yd - y * xd) / (x * x + y * y)
        al = math.atan2(y, x) + np.sign(wr) * (u - 1) * np.pi
    h = C - x * np.cos(al) - y * np.sin(al)
    dh_da = x * np.sin(al) - y * np.cos(al)
    dh_dt = -xd * np.cos(al) - yd * np.sin(al)
    P = -L**3 / (12 * h**3) * (6 * MU * w * dh_da + 12 * MU * dh_dt)
    if region == "clip":
        P = np.maximum(P, 0.0)
    da = (2 * np.pi if region == "clip" else np.pi) / n
    return -R * np.array([(P * np.cos(al)).sum(), (P * np.sin(al)).sum()]) * da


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


@settings(max_examples=60, deadline=None)
@given(st.floats(0.05, 0.9), st.floats(-math.pi, math.pi), st.floats(-0.05, 0.05),
       st.floats(-0.05, 0.05), st.floats(-600, 600))
def test_dynamic_force_matches_pi_film_quadrature(film, sharp_film, eps, psi, xd, yd, w):
    x, y = eps * C * math.cos(psi), eps * C * math.sin(psi)
    wr = w - 2 * (x * yd - y * xd) / (x * x + y * y)
    assume(abs(wr) > 1.0)
    ref = film_force_quadrature(x, y, xd, yd, w, region="pi")
    F = -sharp_film.evaluate(np.array([[x, y]]), np.array([[xd, yd]]), 0.0, w)[0][0]
    np.testing.assert_allclose(F, ref, rtol=1e-4, atol=1e-6 * np.abs(ref).max())
    if abs(wr) > 0.5 * abs(w):  # the default smoothing (w_s = 0.05 |ω|) is invisible here
        F = -film.evaluate(np.array([[x, y]]), np.array([[xd, yd]]), 0.0, w)[0][0]
        np.testing.assert_allclose(F, ref, rtol=1e-4, atol=1e-6 * np.abs(ref).max())


@settings(max_examples=200, deadline=None)
@given(st.floats(0.02, 0.9), st.floats(-math.pi, math.pi), st.floats(-0.05, 0.05),
       st.floats(-0.05, 0.05), st.floats(-800, 800))
def test_oil_film_jacobian_matches_finite_differences(film, eps, psi, xd, yd, w):
    q = eps * C * np.array([math.cos(psi), math.sin(psi)])
    qd = np.array([xd, yd])
    wr = w - 2 * (q[0] * qd[1] - q[1] * qd[0]) / (q @ q)
    assume(abs(wr) > 5.0)  # off the π-film switch w = ω − 2ψ̇ = 0

    def fun(qq, qqd):
        return film.evaluate(qq[None], qqd[None], 0.0, w)[0][0]

    _, J, Jd = film.evaluate(q[None], qd[None], 0.0, w)
    J_fd, Jd_fd = fd_jacobians(fun, q, qd, 1e-7 * C, 1e-7)
    np.testing.assert_allclose(J[0], J_fd, rtol=1e-5, atol=1e-6 * np.abs(J_fd).max())
    np.testing.assert_allclose(Jd[0], Jd_fd, rtol=1e-5, atol=1e-6 * np.abs(Jd_fd).max())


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
    assert o.replaces_bearing == "left_drive_end" and not o.active
    lin = two_span.without_bearings([o.replaces_bearing])
    assert "left_drive_end" not in [b.name for b in lin.bearings]
    assert list(o.dofs) == [two_span.dof_index(2, "x"), two_span.dof_index(2, "y")]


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
