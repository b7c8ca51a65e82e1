"""Full annular and partial rub: Jacobians against finite differences and
the contact/friction law against its definition."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from jacobian_check import assert_jacobian_close, fd_jacobians
from rotor_twin.errors import RotorFileError
from rotor_twin.faults import build_faults, kernels, make_fault

DELTA = 1e-4


def rub_params(kc, mu, R, cc, veps, arc0=0.0, arcw=2 * math.pi):
    p = np.zeros(kernels.RUB_NPARAMS)
    p[kernels.RUB_KC], p[kernels.RUB_DELTA], p[kernels.RUB_MU] = kc, DELTA, mu
    p[kernels.RUB_RADIUS], p[kernels.RUB_CC], p[kernels.RUB_VEPS] = R, cc, veps
    p[kernels.RUB_ARC0], p[kernels.RUB_ARCW] = arc0, arcw
    return p


def kernel_force(code, p, speed):
    def fun(q, qd):
        f, J, Jd = np.zeros(2), np.zeros((2, 2)), np.zeros((2, 2))
        kernels.fault_eval(code, p, q, qd, 0.0, speed, f, J, Jd)
        return f
    return fun


def kernel_all(code, p, q, qd, speed):
    f, J, Jd = np.zeros(2), np.zeros((2, 2)), np.zeros((2, 2))
    kernels.fault_eval(code, p, q, qd, 0.0, speed, f, J, Jd)
    return f, J, Jd


states = st.fixed_dictionaries({
    "r_ratio": st.floats(0.3, 3.0),
    "phi": st.floats(-math.pi, math.pi),
    "vx": st.floats(-0.5, 0.5),
    "vy": st.floats(-0.5, 0.5),
    "speed": st.floats(-500.0, 500.0),
    "kc": st.floats(1e6, 1e9),
    "mu": st.floats(0.0, 0.5),
    "R": st.floats(0.01, 0.3),
    "cc": st.sampled_from([0.0, 1e3, 1e5]),
    "veps": st.sampled_from([0.0, 1e-3, 0.5]),
})


def _state(s):
    r = s["r_ratio"] * DELTA
    q = np.array([r * math.cos(s["phi"]), r * math.sin(s["phi"])])
    qd = np.array([s["vx"], s["vy"]])
    return q, qd


def _away_from_kinks(s, q, qd):
    """Keep the finite-difference stencil off the non-smooth sets."""
    r = np.hypot(*q)
    assume(abs(r - DELTA) > 0.05 * DELTA)
    vw = (q[0] * qd[1] - q[1] * qd[0]) / r
    v = s["R"] * s["speed"] + vw
    assume(abs(v) > 1e-2)
    fn = s["kc"] * (r - DELTA) + s["cc"] * (q @ qd) / r
    assume(r < DELTA or fn > 0.05 * s["kc"] * DELTA)


@settings(max_examples=300, deadline=None)
@given(states)
def test_rub_kernel_jacobian_matches_finite_differences(s):
    q, qd = _state(s)
    _away_from_kinks(s, q, qd)
    p = rub_params(s["kc"], s["mu"], s["R"], s["cc"], s["veps"])
    _, J, Jd = kernel_all(kernels.KIND_RUB, p, q, qd, s["speed"])
    J_fd, Jd_fd = fd_jacobians(kernel_force(kernels.KIND_RUB, p, s["speed"]), q, qd,
                               1e-9 * DELTA, 1e-7)
    scale = s["kc"] * (1 + s["mu"]) * (1 + abs(s["cc"]) / s["kc"] * 1e3)
    assert_jacobian_close(J, J_fd, scale)
    assert_jacobian_close(Jd, Jd_fd, s["cc"] + s["kc"] * DELTA * (1 + s["mu"]))


@settings(max_examples=150, deadline=None)
@given(states, st.floats(0.0, 360.0), st.floats(10.0, 350.0), st.sampled_from([0.0, 2.0, 5.0]),
       st.booleans())
def test_partial_rub_array_evaluate_jacobian(two_span, s, arc0, width, edge, near_edge):
    """FD Jacobian of ``Fault.evaluate`` anywhere (smoothed edges: also inside the
    edge zones, where ∂w/∂φ and the edge term matter; sharp edges: off them)."""
    if near_edge and edge > 0:  # put the state inside one of the smoothed edge zones
        s = {**s, "phi": math.radians(arc0 + (s["phi"] / math.pi) * 0.5 * edge
                                      + (width if s["vx"] > 0 else 0.0))}
    q, qd = _state(s)
    _away_from_kinks(s, q, qd)
    phi = math.degrees(math.atan2(q[1], q[0])) % 360.0
    d = (phi - arc0) % 360.0
    if edge == 0.0:
        assume(min(abs(d), abs(d - width), abs(360 - d)) > 1.0)  # off the sharp arc edges
    fault = make_fault(two_span, "pr", "partial_rub", {
        "node": 24, "clearance_m": DELTA, "contact_stiffness_n_per_m": s["kc"],
        "friction": s["mu"], "radius_m": s["R"], "contact_damping_n_s_per_m": s["cc"],
        "friction_velocity_scale_m_per_s": s["veps"],
        "arc_start_deg": arc0, "arc_end_deg": (arc0 + width) % 360.0, "arc_edge_deg": edge})
    # three instants of the same state: all must agree with FD
    Q = np.stack([q, q, q])
    Qd = np.stack([qd, qd, qd])
    f, J, Jd = fault.evaluate(Q, Qd, np.zeros(3), np.full(3, s["speed"]))

    def fun(qq, qqd):
        return fault.evaluate(qq[None], qqd[None], 0.0, s["speed"])[0][0]

    J_fd, Jd_fd = fd_jacobians(fun, q, qd, 1e-9 * DELTA, 1e-7)
    scale = s["kc"] * (1 + s["mu"]) * (1 + abs(s["cc"]) / s["kc"] * 1e3)
    if edge > 0:  # the edge term: kc (r − δ)²/2 · w'(φ)/r² with w' up to 1.875/edge
        r = np.hypot(*q)
        scale += s["kc"] * (r - DELTA) ** 2 / r**2 * 2.0 / math.radians(edge) ** 2
    for k in range(3):
        assert_jacobian_close(J[k], J_fd, scale)
        assert_jacobian_close(Jd[k], Jd_fd, s["cc"] + s["kc"] * DELTA * (1 + s["mu"]))
    # where the force is non-zero: inside the (smoothed) arc; on the very boundary of the
    # window the force is exactly zero, so that measure-zero set is left out
    u = (phi - arc0 + 0.5 * edge) % 360.0 if edge else d
    span = width + edge if edge else width
    if min(u, abs(u - span), 360.0 - u) > 1e-6:
        support = u < span
        assert (np.abs(f[0]).max() > 0) == (bool(support) and np.hypot(*q) > DELTA)


@pytest.mark.parametrize("edge", [2.0, 5.0])
def test_partial_rub_edge_zone_jacobian_dense(two_span, edge):
    """Analytic Jacobian against FD on a dense sweep across both edge zones."""
    fault = make_fault(two_span, "pr", "partial_rub", {
        "node": 24, "clearance_m": DELTA, "contact_stiffness_n_per_m": 1e9,
        "friction": 0.15, "radius_m": 0.2, "contact_damping_n_s_per_m": 1e3,
        "arc_start_deg": 0.0, "arc_end_deg": 90.0, "arc_edge_deg": edge})
    qd = np.array([0.01, -0.02])
    for centre in (0.0, 90.0):
        for deg in centre + np.linspace(-0.6, 0.6, 25) * edge:
            for rr in (1.3, 2.5):
                a = math.radians(deg)
                q = rr * DELTA * np.array([math.cos(a), math.sin(a)])
                _, J, Jd = fault.evaluate(q[None], qd[None], 0.0, 300.0)

                def fun(qq, qqd):
                    return fault.evaluate(qq[None], qqd[None], 0.0, 300.0)[0][0]

                J_fd, Jd_fd = fd_jacobians(fun, q, qd, 1e-9 * DELTA, 1e-7)
                scale = 1e9 * (1.15 + (1 - 1 / rr) ** 2 * 2.0 / math.radians(edge) ** 2)
                assert_jacobian_close(J[0], J_fd, scale)
                assert_jacobian_close(Jd[0], Jd_fd, 1e3 + 1e9 * DELTA * 1.15)


@pytest.mark.parametrize("edge", [0.0, 5.0])
def test_partial_rub_normal_force_work_around_closed_loop(two_span, edge):
    """Without friction and damping the smoothed partial rub is a potential force:
    no net work around a loop that enters the arc deep and leaves it shallow.
    The sharp window (edge 0) is not: it pumps kc (r − δ)²/2 per entry."""
    kc, d = 1e9, 2e-4
    fault = make_fault(two_span, "pr", "partial_rub", {
        "node": 24, "clearance_m": d, "contact_stiffness_n_per_m": kc,
        "arc_start_deg": 0.0, "arc_end_deg": 90.0, "arc_edge_deg": edge})
    ang = np.radians(np.linspace(-20.0, 40.0, 6001))
    r_in, r_out = 3e-4, 2.2e-4  # enter at depth 100 µm, leave at 20 µm
    path = np.concatenate([r_in * np.c_[np.cos(ang), np.sin(ang)],
                           r_out * np.c_[np.cos(ang[::-1]), np.sin(ang[::-1])],
                           [[r_in * np.cos(ang[0]), r_in * np.sin(ang[0])]]])
    mid = 0.5 * (path[1:] + path[:-1])
    f = fault.evaluate(mid, np.zeros_like(mid), 0.0, 0.0)[0]
    work_on_rotor = -np.sum(f * np.diff(path, axis=0))
    pumped = 0.5 * kc * ((r_in - d) ** 2 - (r_out - d) ** 2)
    if edge:
        assert abs(work_on_rotor) < 1e-3 * pumped
    else:
        assert work_on_rotor == pytest.approx(pumped, rel=0.02)


def test_partial_rub_edge_width_checked(two_span):
    with pytest.raises(RotorFileError, match="faults.pr.arc_edge_deg: must be at most 30"):
        make_fault(two_span, "pr", "partial_rub", {
            "node": 24, "clearance_m": 1e-4, "contact_stiffness_n_per_m": 1e9,
            "arc_start_deg": 0.0, "arc_end_deg": 30.0, "arc_edge_deg": 40.0})


def _normal_tangential(f, q):
    n = q / np.linalg.norm(q)
    t = np.array([-n[1], n[0]])
    return f @ n, f @ t


@pytest.mark.parametrize("phi", [0.3, 2.0, -2.5])
def test_normal_force_is_penalty_and_radial(phi):
    kc, mu = 2e8, 0.2
    p = rub_params(kc, mu, 0.1, 0.0, 0.0)
    r = 1.7 * DELTA
    q = r * np.array([math.cos(phi), math.sin(phi)])
    f, _, _ = kernel_all(kernels.KIND_RUB, p, q, np.zeros(2), 300.0)
    fn, ft = _normal_tangential(f, q)
    assert fn == pytest.approx(kc * (r - DELTA), rel=1e-12)
    assert abs(ft) == pytest.approx(mu * fn, rel=1e-12)
    # inside the clearance: nothing at all
    f0, J0, Jd0 = kernel_all(kernels.KIND_RUB, p, 0.99 * DELTA / r * q, np.ones(2), 300.0)
    assert not f0.any() and not J0.any() and not Jd0.any()


def test_friction_opposes_relative_surface_velocity_forward_and_backward():
    """Restoring force f = −(force on rotor). The rotor surface slides at
    v = RΩ + whirl speed; friction on the rotor is against v, so the tangential
    component of f has the sign of v."""
    kc, mu, R = 1e8, 0.3, 0.05
    p = rub_params(kc, mu, R, 0.0, 0.0)
    r = 2 * DELTA
    q = np.array([0.0, r])  # at +y: tangent t = (-1, 0)
    spin = 100.0  # R Ω = 5 m/s
    # forward whirl (ccw, same as spin): v > 0
    qd_fwd = np.array([-1.0, 0.0])  # tangential velocity +1 m/s
    f, _, _ = kernel_all(kernels.KIND_RUB, p, q, qd_fwd, spin)
    fn, ft = _normal_tangential(f, q)
    assert ft == pytest.approx(+mu * fn)
    assert f[0] < 0  # force on the rotor (−f) points along +x, against surface motion (−x)
    # backward whirl faster than the surface speed: v = 5 − 8 < 0, friction flips
    qd_bwd = np.array([8.0, 0.0])
    f, _, _ = kernel_all(kernels.KIND_RUB, p, q, qd_bwd, spin)
    fn, ft = _normal_tangential(f, q)
    assert ft == pytest.approx(-mu * fn)
    # backward spin, no whirl: v = −5
    f, _, _ = kernel_all(kernels.KIND_RUB, p, q, np.zeros(2), -spin)
    assert _normal_tangential(f, q)[1] == pytest.approx(-mu * kc * (r - DELTA))


def test_smoothed_friction_tends_to_coulomb():
    p_sharp = rub_params(1e8, 0.2, 0.1, 0.0, 0.0)
    p_smooth = rub_params(1e8, 0.2, 0.1, 0.0, 1e-3)
    q = np.array([1.5 * DELTA, 0.5 * DELTA])
    a = kernel_all(kernels.KIND_RUB, p_sharp, q, np.zeros(2), 100.0)[0]
    b = kernel_all(kernels.KIND_RUB, p_smooth, q, np.zeros(2), 100.0)[0]
    np.testing.assert_allclose(a, b, rtol=1e-12)  # v = 10 m/s >> 1 mm/s
    c = kernel_all(kernels.KIND_RUB, p_smooth, q, np.zeros(2), 0.0)[0]
    assert _normal_tangential(c, q)[1] == pytest.approx(0.0, abs=1e-9)


def test_contact_damping_adds_to_normal_force_and_never_pulls():
    kc, cc = 1e8, 1e4
    p = rub_params(kc, 0.0, 0.1, cc, 0.0)
    q = np.array([1.2 * DELTA, 0.0])
    f, _, Jd = kernel_all(kernels.KIND_RUB, p, q, np.array([0.1, 0.0]), 0.0)
    assert f[0] == pytest.approx(kc * 0.2 * DELTA + cc * 0.1)
    assert Jd[0, 0] == pytest.approx(cc)
    f, _, _ = kernel_all(kernels.KIND_RUB, p, q, np.array([-10.0, 0.0]), 0.0)
    assert not f.any()  # leaving fast: kc·pen + cc·ṙ < 0 would pull, so no force


def test_partial_rub_zero_outside_arc_and_equal_inside(dual_rotor):
    pr, = build_faults(dual_rotor, overrides={"partial_rub": {"active": True}})
    rub = make_fault(dual_rotor, "ring", "rub", {
        k: v for k, v in pr.values.items() if not k.startswith("arc_")})
    qd = np.zeros((1, 2))
    r = 2 * pr.values["clearance_m"]
    for deg, inside in [(10, True), (80, True), (100, False), (200, False), (-30, False)]:
        a = math.radians(deg)
        q = r * np.array([[math.cos(a), math.sin(a)]])
        f_p = pr.evaluate(q, qd, 0.0, 100.0)[0]
        f_r = rub.evaluate(q, qd, 0.0, 100.0)[0]
        if inside:
            np.testing.assert_array_equal(f_p, f_r)
            assert np.abs(f_r).max() > 0
        else:
            assert not f_p.any()


def test_arc_wrapping_through_zero(two_span):
    pr = make_fault(two_span, "w", "partial_rub", {
        "node": 24, "clearance_m": 1e-5, "contact_stiffness_n_per_m": 1e8,
        "arc_start_deg": 300.0, "arc_end_deg": 30.0})
    for deg, inside in [(-50, True), (0, True), (25, True), (45, False), (250, False)]:
        a = math.radians(deg)
        q = 2e-5 * np.array([[math.cos(a), math.sin(a)]])
        assert bool(np.abs(pr.evaluate(q, q * 0, 0.0, 1.0)[0]).max() > 0) == inside


def test_inactive_fault_gives_zero_and_switches_at_run_time(two_span):
    rub, = build_faults(two_span, names=["rub"])  # file says active: false
    q = np.array([[2e-4, 0.0]])
    assert not rub.evaluate(q, q * 0, 0.0, 450.0)[0].any()
    params = rub.params
    rub.set_params(active=True, contact_stiffness_n_per_m=5e8)
    assert rub.params is params and params[kernels.RUB_KC] == 5e8  # changed in place
    f = rub.evaluate(q, q * 0, 0.0, 450.0)[0]
    assert f[0, 0] == pytest.approx(5e8 * (2e-4 - 8e-5))
    with pytest.raises(RotorFileError, match="faults.rub.node.*cannot change"):
        rub.set_params(node=23)
    with pytest.raises(RotorFileError, match="faults.rub.clearance_m.*>= 0"):
        rub.set_params(clearance_m=-1e-5)
    assert params[kernels.RUB_KC] == 5e8  # a refused change leaves the fault as it was


@pytest.mark.parametrize("key,value,match", [
    ("clearance_m", -1e-5, ">= 0"),
    ("contact_stiffness_n_per_m", 0.0, "> 0"),
    ("friction", "high", "expected a number"),
    ("node", 99, "node 99 does not exist"),
    ("colour", "red", "unknown key"),
    ("arc_start_deg", 400.0, r"\[0.0, 360.0\]"),
    ("arc_end_deg", 0.0, "empty"),
])
def test_bad_parameters_are_named(two_span, key, value, match):
    good = {"node": 24, "clearance_m": 1e-4, "contact_stiffness_n_per_m": 1e9,
            "arc_start_deg": 0.0, "arc_end_deg": 90.0}
    with pytest.raises(RotorFileError, match=f"faults.pr.{key}: .*{match}|faults.pr: .*{match}"):
        make_fault(two_span, "pr", "partial_rub", {**good, key: value})


def test_unknown_kind_and_fault_name(two_span):
    with pytest.raises(RotorFileError, match="faults.x.kind: unknown fault kind"):
        make_fault(two_span, "x", "corrosion", {})
    with pytest.raises(RotorFileError, match="no fault named 'nope'"):
        build_faults(two_span, names=["nope"])


def test_radius_defaults_to_shaft_radius(two_span):
    rub = make_fault(two_span, "r", "rub", {"node": 24, "clearance_m": 1e-4,
                                             "contact_stiffness_n_per_m": 1e9})
    assert rub.params[kernels.RUB_RADIUS] == pytest.approx(0.23)  # D 460 mm, seg 23
    assert list(rub.dofs) == [two_span.dof_index(24, "x"), two_span.dof_index(24, "y")]
