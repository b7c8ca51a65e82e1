"""Breathing crack: section moments against quadrature, ΔK against an
independent rotation of the reduced planar stiffness, breathing and averages."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from jacobian_check import fd_jacobians
from rotor_twin.errors import RotorFileError
from rotor_twin.faults import make_fault
from rotor_twin.faults.crack import cracked_section_moments
from rotor_twin.model.elements import plane_maps


@pytest.fixture(scope="module")
def crack(two_span):
    return make_fault(two_span, "c", "crack", {"nodes": [21, 22], "depth_ratio": 0.4})


def reference_delta_k(fault, theta, h):
    """−h (β_ξ T_ξᵀ Kp T_ξ + β_η T_ηᵀ Kp T_η), T_ξ, T_η the rotating-frame planes."""
    tx, ty = plane_maps()
    kp = fault.element.K_plane
    psi = theta + math.radians(fault.values["angle_offset_deg"])
    t_xi = math.cos(psi) * tx + math.sin(psi) * ty
    t_eta = -math.sin(psi) * tx + math.cos(psi) * ty
    b_xi, b_eta = fault.params[1], fault.params[2]
    return -h * (b_xi * t_xi.T @ kp @ t_xi + b_eta * t_eta.T @ kp @ t_eta)


@pytest.mark.parametrize("depth", [0.05, 0.25, 0.4, 0.5])
def test_section_moments_match_quadrature(depth):
    n = 1600
    g = (np.arange(n) + 0.5) / n * 2 - 1
    xi, eta = np.meshgrid(g, g, indexing="ij")
    keep = (xi**2 + eta**2 <= 1) & (xi <= 1 - 2 * depth)  # the crack removes ξ > 1 − 2a/D
    da = (2 / n) ** 2
    area = keep.sum() * da
    xc = (xi * keep).sum() * da / area
    i_xi = (((xi - xc) ** 2) * keep).sum() * da
    i_eta = ((eta**2) * keep).sum() * da
    a, b = cracked_section_moments(depth)
    assert a == pytest.approx(i_xi, rel=3e-3)
    assert b == pytest.approx(i_eta, rel=3e-3)


def test_switching_crack_closed_is_zero_and_open_is_rotated_reduction(crack):
    # crack normal at ψ = θ; opens facing −y (270°): closed at θ = 90°, open at θ = −90°
    assert not crack.delta_stiffness(math.pi / 2).any()
    assert not crack.delta_stiffness(math.radians(170)).any()
    for theta in (-math.pi / 2, math.radians(-60), math.radians(200)):
        np.testing.assert_allclose(crack.delta_stiffness(theta),
                                   reference_delta_k(crack, theta, 1.0),
                                   rtol=1e-12, atol=1e-6 * np.abs(crack.element.K_plane).max())


def test_cosine_crack_breathes_smoothly(two_span):
    c = make_fault(two_span, "c", "crack", {"nodes": [22, 23], "depth_ratio": 0.3,
                                            "model": "cosine", "angle_offset_deg": 25.0})
    for theta in np.linspace(0, 2 * np.pi, 7):
        psi = theta + math.radians(25.0)
        h = 0.5 * (1 + math.cos(psi - math.radians(270.0)))
        np.testing.assert_allclose(c.delta_stiffness(theta), reference_delta_k(c, theta, h),
                                   rtol=1e-12, atol=1e-6 * np.abs(c.element.K_plane).max())


@pytest.mark.parametrize("model", ["switching", "cosine"])
def test_average_over_a_revolution(two_span, model):
    """Both models: mean ΔK = −(β_ξ + β_η)/4 (Txᵀ Kp Tx + Tyᵀ Kp Ty), since the
    open fraction averages 1/2 and the 2θ terms average out."""
    c = make_fault(two_span, "c", "crack", {"nodes": [21, 22], "depth_ratio": 0.45,
                                            "model": model})
    n = 3600
    theta = (np.arange(n) + 0.5) / n * 2 * np.pi
    z = np.zeros((n, 8))
    mean = c.evaluate(z, z, theta, np.zeros(n))[1].mean(axis=0)
    tx, ty = plane_maps()
    kp = c.element.K_plane
    expect = -(c.params[1] + c.params[2]) / 4 * (tx.T @ kp @ tx + ty.T @ kp @ ty)
    np.testing.assert_allclose(mean, expect, atol=2e-3 * np.abs(expect).max())
    # the cracked element stays positive semi-definite (it only loses stiffness)
    for th in theta[::300]:
        w = np.linalg.eigvalsh(c.element.K + c.delta_stiffness(th))
        assert w.min() > -1e-6 * w.max()


def test_force_is_delta_k_times_displacement(crack):
    rng = np.random.default_rng(3)
    q = rng.normal(size=(5, 8)) * 1e-4
    theta = rng.uniform(0, 2 * np.pi, 5)
    f, J, Jd = crack.evaluate(q, q * 0, theta, np.full(5, 300.0))
    np.testing.assert_allclose(f, np.einsum("kij,kj->ki", J, q), rtol=1e-12)
    assert not Jd.any()


@settings(max_examples=60, deadline=None)
@given(st.floats(0, 2 * math.pi), st.sampled_from(["switching", "cosine"]),
       st.lists(st.floats(-1e-3, 1e-3), min_size=8, max_size=8))
def test_crack_jacobian_matches_finite_differences(two_span, theta, model, qv):
    assume(abs(math.cos(theta + math.pi / 2)) > 1e-3)  # off the switching instants
    c = make_fault(two_span, "c", "crack", {"nodes": [23, 24], "depth_ratio": 0.35,
                                            "model": model})
    q = np.array(qv)

    def fun(qq, qqd):
        return c.evaluate(qq[None], qqd[None], theta, 100.0)[0][0]

    _, J, Jd = c.evaluate(q[None], q[None] * 0, theta, 100.0)
    J_fd, Jd_fd = fd_jacobians(fun, q, q * 0, 1e-6, 1e-6)
    scale = np.abs(c.element.K_plane).max()
    np.testing.assert_allclose(J[0], J_fd, atol=1e-6 * scale)
    np.testing.assert_allclose(Jd[0], Jd_fd, atol=1e-6 * scale)


def test_deeper_crack_at_run_time_updates_in_place(crack):
    params = crack.params
    before = params[1]
    crack.set_params(depth_ratio=0.2)
    assert crack.params is params and params[1] < before
    crack.set_params(depth_ratio=0.4)
    assert params[1] == pytest.approx(before)


@pytest.mark.parametrize("values,match", [
    ({"nodes": [21, 22], "depth_ratio": 0.6}, r"depth_ratio: must lie in \[0.0, 0.5\]"),
    ({"nodes": [21, 23], "depth_ratio": 0.3}, "nodes: no shaft element joins nodes 21 and 23"),
    ({"nodes": [21, 99], "depth_ratio": 0.3}, "nodes: node 99 does not exist"),
    ({"depth_ratio": 0.3}, "either as nodes"),
    ({"nodes": [21, 22], "element": "coupling", "depth_ratio": 0.3}, "either as nodes"),
    ({"element": "coupling", "depth_ratio": 0.3}, "element: .*hollow"),
    ({"element": "rotor9", "depth_ratio": 0.3}, "element: no shaft element labelled"),
    ({"nodes": [21, 22], "depth_ratio": 0.3, "model": "gasch"}, "model: expected one of"),
])
def test_bad_crack_parameters(two_span, values, match):
    with pytest.raises(RotorFileError, match=match):
        make_fault(two_span, "c", "crack", values)
