"""Partial rub with its arc window averaged over an AFT cell (harmonic balance):
the average against a brute-force quadrature of the window along the cell,
the point-sampled limit, and the analytic Jacobians against finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from jacobian_check import assert_jacobian_close, fd_jacobians
from rotor_twin.faults import kernels

DELTA = 2e-4
ARC0, ARCW = 0.0, math.pi / 2


def params(edge_deg, cell, kc=1e6, mu=0.15, cc=50.0, veps=1e-3):
    p = np.zeros(kernels.RUB_NPARAMS)
    p[kernels.RUB_KC], p[kernels.RUB_DELTA], p[kernels.RUB_MU] = kc, DELTA, mu
    p[kernels.RUB_RADIUS], p[kernels.RUB_CC], p[kernels.RUB_VEPS] = 0.1, cc, veps
    p[kernels.RUB_ARC0], p[kernels.RUB_ARCW] = ARC0, ARCW
    p[kernels.RUB_EDGE] = math.radians(edge_deg)
    p[kernels.RUB_CELL] = cell
    return p


def evaluate(p, q, qd, speed=140.0):
    f, J, Jd = np.zeros(2), np.zeros((2, 2)), np.zeros((2, 2))
    kernels.partial_rub_eval(p, np.asarray(q, float), np.asarray(qd, float), 0.0, speed,
                             f, J, Jd)
    return f, J, Jd


@pytest.mark.parametrize("edge_deg", [0.0, 5.0])
@pytest.mark.parametrize("phi_deg", [-4.0, -1.0, 0.3, 2.0, 45.0, 88.5, 91.0, 93.0, 200.0])
@pytest.mark.parametrize("delta_deg", [0.01, 3.0, 12.0, -12.0])
def test_window_average_equals_quadrature_along_the_cell(edge_deg, phi_deg, delta_deg):
    """w̄ = (1/Δ)∫ w over the cell (2·10⁵-point midpoint rule of the pointwise
    window; 4000 points for the smooth one) and m̄ = average of w' (for the edge force)."""
    edge = math.radians(edge_deg)
    phi, delta = math.radians(phi_deg), math.radians(delta_deg)
    cell = 1e-3
    phidot = delta / cell
    wb, a1, a2, mb, b1, b2 = kernels.arc_window_cell(math.cos(phi), math.sin(phi), phidot,
                                                     cell, ARC0, ARCW, edge)
    s = (np.arange(200_000) + 0.5) / 200_000 - 0.5
    ang = phi + s * delta
    s4 = (np.arange(4000) + 0.5) / 4000 - 0.5  # plenty for the smooth window
    w = np.array([kernels.arc_window(math.cos(a), math.sin(a), ARC0, ARCW, edge)[:2]
                  for a in phi + s4 * delta])
    if edge_deg == 0.0:  # the indicator: count the fine points inside the arc
        inside = ((ang - ARC0) % (2 * math.pi)) <= ARCW
        np.testing.assert_allclose(wb, inside.mean(), atol=2e-5)
    else:
        np.testing.assert_allclose(wb, w[:, 0].mean(), atol=2e-6)
        np.testing.assert_allclose(mb, w[:, 1].mean(), atol=2e-6 / edge)


@pytest.mark.parametrize("edge_deg", [0.0, 5.0])
def test_cell_average_tends_to_the_point_window(edge_deg):
    """As the cell shrinks the averaged force tends to the point-sampled one."""
    q = 1.8 * DELTA * np.array([math.cos(math.radians(0.1)), math.sin(math.radians(0.1))])
    qd = np.array([-0.02, 0.03])
    f0, J0, D0 = evaluate(params(edge_deg, 0.0), q, qd)
    errs = []
    for cell in (1e-4, 1e-5, 1e-6):
        f, _, _ = evaluate(params(edge_deg, cell), q, qd)
        errs.append(np.abs(f - f0).max() / np.abs(f0).max())
    assert errs[-1] < 1e-4
    assert errs[0] > 1e-3 and errs[0] >= errs[1] >= errs[2]  # the largest cell straddles


states = st.fixed_dictionaries({
    "r_ratio": st.floats(1.05, 3.0),
    "phi": st.one_of(st.floats(-0.3, 0.3), st.floats(math.pi / 2 - 0.3, math.pi / 2 + 0.3),
                     st.floats(-math.pi, math.pi)),
    "vx": st.floats(-0.1, 0.1),
    "vy": st.floats(-0.1, 0.1),
    "edge": st.sampled_from([0.0, 2.0, 5.0]),
    "cell": st.sampled_from([1e-6, 1e-4, 1e-3, 1e-2]),
    "mu": st.sampled_from([0.0, 0.15]),
    "cc": st.sampled_from([0.0, 50.0]),
})


@settings(max_examples=400, deadline=None)
@given(states)
def test_cell_jacobians_match_finite_differences(s):
    r = s["r_ratio"] * DELTA
    q = r * np.array([math.cos(s["phi"]), math.sin(s["phi"])])
    qd = np.array([s["vx"], s["vy"]])
    p = params(s["edge"], s["cell"], mu=s["mu"], cc=s["cc"])
    fn = 1e6 * (r - DELTA) + s["cc"] * (q @ qd) / r
    assume(fn > 0.05 * 1e6 * DELTA)  # off the contact-loss kink
    phidot = (q[0] * qd[1] - q[1] * qd[0]) / r**2
    # finite-difference steps; the velocity step changes the cell's span Δ = φ̇·cell by
    # ≤ cell·h_qd/r: at most 10⁻³ of it, so the 1/Δ of a straddled sharp edge's average
    # stays within the central difference's O(h²) (relative error (δΔ/Δ)²)
    h_q = 1e-8 * DELTA
    h_qd = min(1e-6, max(1e-3 * r * abs(phidot), 1e-9))
    # off the kinks of the sharp window's average (cell ends on an arc edge), by
    # more than the steps move a cell end
    d = math.atan2(q[1], q[0]) - ARC0
    if s["edge"] == 0.0:
        for end in (0.0, ARCW):
            for sgn in (-0.5, 0.5):
                gap = (d + sgn * phidot * s["cell"] - end + math.pi) % (2 * math.pi) - math.pi
                assume(abs(gap) > 1e-6 + s["cell"] * h_qd / r)

    def fun(qq, qqd):
        return evaluate(p, qq, qqd)[0]

    _, J, Jd = evaluate(p, q, qd)
    J_fd, Jd_fd = fd_jacobians(fun, q, qd, h_q, h_qd)
    scale = 1e6 * 1.2
    if s["edge"] > 0:
        scale += 1e6 * (1 - 1 / s["r_ratio"]) ** 2 * 2.0 / math.radians(s["edge"]) ** 2
    if s["edge"] == 0.0 and s["cell"] > 0:  # w̄' ~ 1/Δ on cells straddling an edge
        scale += 1e6 * r / max(abs(phidot) * s["cell"], 1e-6) * 1e-2
    scale_d = 50.0 + scale * s["cell"] * r * 10
    span = abs(phidot) * s["cell"]
    if s["cell"] > 0 and span >= max(1e-12, 1e-3 * math.radians(s["edge"])):
        # the difference quotients w̄ = (W(d + Δ/2) − W(d − Δ/2))/Δ, ... of angles
        # wrapped to [0, 2π) carry a roundoff ~ 8 eps·2π/|Δ| (φ ≈ 0⁻ wrapped to ≈ 2π),
        # which the central differences divide by their steps (below 10⁻¹² or
        # 10⁻³·edge the kernel uses the point value or Taylor series instead); skip
        # states where that noise would swamp the check
        noise = fn * 1e-14 / span
        assume(noise / h_q < 1e4 and noise / h_qd < 1.0)
        scale += noise / h_q / 1e-4
        scale_d += noise / h_qd / 1e-4
    assert_jacobian_close(J, J_fd, scale, rtol=1e-4)
    assert_jacobian_close(Jd, Jd_fd, scale_d, rtol=1e-4)
