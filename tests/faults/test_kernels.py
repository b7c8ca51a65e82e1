"""The scalar kernel (what the Newmark loop calls) and ``Fault.evaluate``
(what HB calls) are one implementation; the scalar kernels' Jacobians of the
crack and the oil film against finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from jacobian_check import fd_jacobians
from rotor_twin.faults import build_faults, fault_eval


def scalar(fault, q, qd, theta, speed):
    n = fault.n_local
    f, J, Jd = np.zeros(n), np.zeros((n, n)), np.zeros((n, n))
    fault_eval(fault.kind_code, fault.params, q, qd, theta, speed, f, J, Jd)
    return f, J, Jd


@pytest.mark.parametrize("name", ["rub", "crack", "oil_whirl"])
def test_scalar_kernel_equals_array_evaluate(two_span, name):
    fault, = build_faults(two_span, names=[name], overrides={name: {"active": True}})
    rng = np.random.default_rng(7)
    n = fault.n_local
    q = rng.normal(scale=1e-4, size=(20, n))
    qd = rng.normal(scale=1e-2, size=(20, n))
    theta = rng.uniform(0, 2 * np.pi, 20)
    speed = rng.uniform(50, 900, 20)
    f, J, Jd = fault.evaluate(q, qd, theta, speed)
    for k in range(20):
        fs, Js, Jds = scalar(fault, q[k], qd[k], theta[k], speed[k])
        np.testing.assert_array_equal(fs, f[k])
        np.testing.assert_array_equal(Js, J[k])
        np.testing.assert_array_equal(Jds, Jd[k])


@pytest.mark.parametrize("name", ["crack", "oil_whirl"])
def test_scalar_kernel_jacobian_matches_finite_differences(two_span, name):
    fault, = build_faults(two_span, names=[name], overrides={name: {"active": True}})
    rng = np.random.default_rng(11)
    n = fault.n_local
    for _ in range(20):
        q = rng.normal(scale=5e-5, size=n)
        qd = rng.normal(scale=5e-3, size=n)
        theta, speed = rng.uniform(0, 2 * np.pi), rng.uniform(100, 900)
        if np.cos(theta + np.pi / 2) ** 2 < 1e-4:
            continue  # a switching instant of the crack

        def fun(qq, qqd, theta=theta, speed=speed):
            return scalar(fault, qq, qqd, theta, speed)[0]

        _, J, Jd = scalar(fault, q, qd, theta, speed)
        J_fd, Jd_fd = fd_jacobians(fun, q, qd, 1e-9, 1e-7)
        np.testing.assert_allclose(J, J_fd, rtol=1e-5, atol=1e-6 * np.abs(J_fd).max())
        np.testing.assert_allclose(Jd, Jd_fd, rtol=1e-5,
                                   atol=1e-6 * max(np.abs(Jd_fd).max(), 1.0))


def test_oil_film_jacobian_near_half_speed_whirl(two_span):
    """States whirling close to ω/2 (small ρ = |(ω x − 2ẏ, ω y + 2ẋ)|/C, where the
    Gümbel film boundary turns fast with the velocity): the exact Jacobian still
    matches finite differences."""
    fault, = build_faults(two_span, names=["oil_whirl"], overrides={"oil_whirl": {"active": True}})
    C, speed = fault.values["clearance_m"], 700.0
    for eps, ang, rel, edot in [(0.3, 0.4, 0.05, 0.2), (0.5, 2.0, -0.1, -0.3),
                                (0.2, -1.0, 0.2, 0.0), (0.7, 3.0, 0.02, 0.5)]:
        e = eps * C
        q = e * np.array([np.cos(ang), np.sin(ang)])
        t = np.array([-np.sin(ang), np.cos(ang)])
        qd = e * 0.5 * speed * (1.0 + rel) * t + edot * 0.05 * speed * q

        def fun(qq, qqd):
            return scalar(fault, qq, qqd, 0.0, speed)[0]

        _, J, Jd = scalar(fault, q, qd, 0.0, speed)
        J_fd, Jd_fd = fd_jacobians(fun, q, qd, 1e-9 * C, 1e-9 * C * speed)
        np.testing.assert_allclose(J, J_fd, rtol=1e-5, atol=1e-6 * np.abs(J_fd).max())
        np.testing.assert_allclose(Jd, Jd_fd, rtol=1e-5, atol=1e-6 * np.abs(Jd_fd).max())
