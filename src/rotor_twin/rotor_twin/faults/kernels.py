"""Compiled fault-force kernels: one implementation for time stepping and HB.

Every kernel has the signature ``(params, q, qd, theta, speed, f, J, Jd)``:
``q, qd`` are the fault's local DOFs (``n_local <= 8``), ``theta, speed`` the
shaft angle (rad) and spin speed (rad/s) of the rotor that drives it. It writes,
without allocating, the restoring force ``f`` (left-hand side of
``M q'' + ... + f_nl = f_u``) and its exact Jacobians ``J = ∂f/∂q`` and
``Jd = ∂f/∂q'`` into the caller's arrays. ``fault_eval`` dispatches on the kind
code so a compiled Newmark loop can call any fault; ``fault_eval_many`` loops
over N instants (harmonic balance, AFT). Equations: docs/faults.md.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

KIND_RUB = 1
KIND_PARTIAL_RUB = 2
KIND_CRACK = 3
KIND_OIL_FILM = 4

N_LOCAL = {KIND_RUB: 2, KIND_PARTIAL_RUB: 2, KIND_CRACK: 8, KIND_OIL_FILM: 2}

# --- rub parameter layout (shared by full and partial rub) -----------------
RUB_KC, RUB_DELTA, RUB_MU, RUB_RADIUS, RUB_CC, RUB_VEPS, RUB_ARC0, RUB_ARCW, RUB_EDGE = range(9)
RUB_NPARAMS = 9

TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _zero(f, J, Jd):
    n = f.shape[0]
    for i in range(n):
        f[i] = 0.0
        for j in range(n):
            J[i, j] = 0.0
            Jd[i, j] = 0.0


@njit(cache=True)
def in_arc(x, y, arc_start, arc_width):
    """True if the whirl angle atan2(y, x) lies in [arc_start, arc_start + arc_width]
    (radians, counted from x toward y, wrapping through 0)."""
    phi = math.atan2(y, x)
    d = (phi - arc_start) % TWO_PI
    return d <= arc_width


@njit(cache=True)
def rub_eval(params, q, qd, theta, speed, f, J, Jd):
    """Rotor–stator rub at a node: penalty contact plus Coulomb friction.

    ``r = |(x, y)|``, penetration ``r − δ``; normal force
    ``Fn = kc (r − δ) + cc ṙ`` (zero inside the clearance, never pulling);
    friction ``μ Fn s(v)`` tangential, opposing the relative surface velocity
    ``v = R Ω + (x ẏ − y ẋ)/r``; ``s = sign`` or ``tanh(v/v_ε)``. Restoring force
    ``f = Fn/r (x − μ s y, y + μ s x)``.
    """
    _zero(f, J, Jd)
    x = q[0]
    y = q[1]
    r2 = x * x + y * y
    delta = params[RUB_DELTA]
    if r2 <= delta * delta:
        return
    ir = 1.0 / math.sqrt(r2)
    r = r2 * ir
    xd = qd[0]
    yd = qd[1]
    kc = params[RUB_KC]
    cc = params[RUB_CC]
    vn = (x * xd + y * yd) * ir  # radial (normal) velocity
    Fn = kc * (r - delta) + cc * vn
    if Fn <= 0.0:
        return
    # gradients of r and vn
    rx = x * ir
    ry = y * ir
    vn_x = (xd - vn * rx) * ir
    vn_y = (yd - vn * ry) * ir
    vn_xd = rx
    vn_yd = ry
    Fn_x = kc * rx + cc * vn_x
    Fn_y = kc * ry + cc * vn_y
    Fn_xd = cc * vn_xd
    Fn_yd = cc * vn_yd
    # g = Fn / r
    g = Fn * ir
    g_x = (Fn_x - g * rx) * ir
    g_y = (Fn_y - g * ry) * ir
    g_xd = Fn_xd * ir
    g_yd = Fn_yd * ir
    # a = μ s(v), v = R Ω + (x ẏ − y ẋ)/r
    mu = params[RUB_MU]
    vw = (x * yd - y * xd) * ir  # whirl (tangential) velocity of the centre
    v = params[RUB_RADIUS] * speed + vw
    veps = params[RUB_VEPS]
    if veps > 0.0:
        th = math.tanh(v / veps)
        a = mu * th
        a_v = mu * (1.0 - th * th) / veps
    else:
        if v > 0.0:
            a = mu
        elif v < 0.0:
            a = -mu
        else:
            a = 0.0
        a_v = 0.0
    a_x = a_v * (yd - vw * rx) * ir
    a_y = a_v * (-xd - vw * ry) * ir
    a_xd = a_v * (-y * ir)
    a_yd = a_v * (x * ir)
    ux = x - a * y
    uy = y + a * x
    f[0] = g * ux
    f[1] = g * uy
    J[0, 0] = g_x * ux + g * (1.0 - y * a_x)
    J[0, 1] = g_y * ux + g * (-a - y * a_y)
    J[1, 0] = g_x * uy + g * (a + x * a_x)
    J[1, 1] = g_y * uy + g * (1.0 + x * a_y)
    Jd[0, 0] = g_xd * ux - g * y * a_xd
    Jd[0, 1] = g_yd * ux - g * y * a_yd
    Jd[1, 0] = g_xd * uy + g * x * a_xd
    Jd[1, 1] = g_yd * uy + g * x * a_yd


@njit(cache=True)
def arc_window(x, y, arc_start, arc_width, edge):
    """Stator-arc window ``w(φ)`` of the whirl angle φ = atan2(y, x), with
    ``dw/dφ`` and ``d²w/dφ²``.

    ``edge == 0``: the indicator of [arc_start, arc_start + arc_width].
    ``edge > 0``: each edge is the quintic smoothstep ``10t³ − 15t⁴ + 6t⁵`` over
    the angle ``edge`` centred on the nominal edge: w is C² in φ, equals 1 inside
    the arc more than edge/2 from its ends, and its integral is still arc_width."""
    phi = math.atan2(y, x)
    if arc_width >= TWO_PI:
        return 1.0, 0.0, 0.0
    if edge <= 0.0:
        return (1.0 if (phi - arc_start) % TWO_PI <= arc_width else 0.0), 0.0, 0.0
    d = (phi - arc_start + 0.5 * edge) % TWO_PI
    if d < edge:
        t = d / edge
        sgn = 1.0
    elif d <= arc_width:
        return 1.0, 0.0, 0.0
    elif d < arc_width + edge:
        t = (arc_width + edge - d) / edge
        sgn = -1.0
    else:
        return 0.0, 0.0, 0.0
    u = t * (1.0 - t)
    return (t * t * t * (10.0 - 15.0 * t + 6.0 * t * t), sgn * 30.0 * u * u / edge,
            60.0 * u * (1.0 - 2.0 * t) / (edge * edge))


@njit(cache=True)
def partial_rub_eval(params, q, qd, theta, speed, f, J, Jd):
    """Partial rub: the contact potential ``V = w(φ) kc (r − δ)²/2`` windowed by
    the stator arc (``arc_window``), plus the windowed damping and friction.

    ``f = w f_rub + e``, ``e = ∇(w) kc (r − δ)²/2 = h (−y, x)``, so
    ``∂f/∂q = w ∂f_rub/∂q + f_rub (w' ∇φ)ᵀ + ∂e/∂q``,
    ``h = w'(φ) kc (r − δ)² / (2 r²)``: the edge term makes the windowed normal
    force conservative (the tangential push of the arc's end on a rotor that
    slides into the arc already penetrated); without it a radial force switched
    on by the angle pumps energy ``kc (r − δ)²/2`` into every orbit entering the
    arc at depth. Exact Jacobians (``∂φ/∂q = (−y, x)/r²``)."""
    x = q[0]
    y = q[1]
    w, w1, w2 = arc_window(x, y, params[RUB_ARC0], params[RUB_ARCW], params[RUB_EDGE])
    if w == 0.0 and w1 == 0.0:
        _zero(f, J, Jd)
        return
    rub_eval(params, q, qd, theta, speed, f, J, Jd)
    if w == 1.0 or (f[0] == 0.0 and f[1] == 0.0):  # full weight, or no contact (r ≤ δ)
        return
    r2 = x * x + y * y
    ir2 = 1.0 / r2
    px = -y * ir2 * w1  # w' ∂φ/∂x
    py = x * ir2 * w1
    for i in range(2):
        fi = f[i]
        J[i, 0] = w * J[i, 0] + fi * px
        J[i, 1] = w * J[i, 1] + fi * py
        Jd[i, 0] *= w
        Jd[i, 1] *= w
        f[i] = w * fi
    if w1 == 0.0:
        return
    # edge term e = h (−y, x), h = w' U / r², U = kc (r − δ)²/2
    kc = params[RUB_KC]
    r = math.sqrt(r2)
    pen = r - params[RUB_DELTA]
    U = 0.5 * kc * pen * pen
    h = w1 * U * ir2
    # ∇h = w' ∇U / r² + U w'' ∇φ / r² + w' U ∇(r⁻²);  ∇U = kc pen (x, y)/r,
    # ∇φ = (−y, x)/r², ∇(r⁻²) = −2 (x, y)/r⁴
    cu = w1 * kc * pen / r * ir2 - 2.0 * w1 * U * ir2 * ir2
    cp = U * w2 * ir2 * ir2
    hx = cu * x - cp * y
    hy = cu * y + cp * x
    f[0] += -y * h
    f[1] += x * h
    J[0, 0] += -y * hx
    J[0, 1] += -h - y * hy
    J[1, 0] += h + x * hx
    J[1, 1] += x * hy


# --- breathing crack --------------------------------------------------------
CRACK_MODEL, CRACK_BXI, CRACK_BETA, CRACK_OFFSET, CRACK_OPEN = range(5)
CRACK_KPLANE = 5  # 16 entries: the element's 4x4 planar stiffness, row-major
CRACK_NPARAMS = CRACK_KPLANE + 16
CRACK_SWITCHING = 0.0
CRACK_COSINE = 1.0

# element DOFs of the x-z plane [x1, ry1, x2, ry2] and the y-z plane
# [y1, -rx1, y2, -rx2] (see model/elements.py)
_PLANE_IDX = ((0, 3, 4, 7), (1, 2, 5, 6))
_PLANE_SGN = ((1.0, 1.0, 1.0, 1.0), (1.0, -1.0, 1.0, -1.0))


@njit(cache=True)
def crack_breathing(model, psi_rel):
    """Opening h in [0, 1] of a crack whose normal is ``psi_rel`` from the
    opening direction: switching ``h = [cos ψ > 0]``, cosine ``h = (1 + cos ψ)/2``."""
    cp = math.cos(psi_rel)
    if model == CRACK_COSINE:
        return 0.5 * (1.0 + cp)
    return 1.0 if cp > 0.0 else 0.0


@njit(cache=True)
def crack_eval(params, q, qd, theta, speed, f, J, Jd):
    """Breathing crack: ``f = ΔK(θ) q_e`` on the 8 element DOFs with
    ``ΔK = −h(ψ) Σ_ab D_ab T_aᵀ K_plane T_b``, ``D = Rᵀ diag(β_ξ, β_η) R``,
    ``R`` the rotation by the crack angle ``ψ = θ + offset`` (fixed frame)."""
    _zero(f, J, Jd)
    psi = theta + params[CRACK_OFFSET]
    h = crack_breathing(params[CRACK_MODEL], psi - params[CRACK_OPEN])
    if h == 0.0:
        return
    c = math.cos(psi)
    s = math.sin(psi)
    bx = params[CRACK_BXI]
    be = params[CRACK_BETA]
    d00 = -h * (bx * c * c + be * s * s)
    d01 = -h * (bx - be) * c * s
    d11 = -h * (bx * s * s + be * c * c)
    for a in range(2):
        for b in range(2):
            if a == 0 and b == 0:
                dab = d00
            elif a == 1 and b == 1:
                dab = d11
            else:
                dab = d01
            for m in range(4):
                im = _PLANE_IDX[a][m]
                sm = _PLANE_SGN[a][m] * dab
                for n in range(4):
                    J[im, _PLANE_IDX[b][n]] += (sm * _PLANE_SGN[b][n]
                                                * params[CRACK_KPLANE + 4 * m + n])
    for i in range(8):
        acc = 0.0
        for j in range(8):
            acc += J[i, j] * q[j]
        f[i] = acc


# --- short-bearing (Ocvirk) oil film, π-film --------------------------------
OIL_K, OIL_C, OIL_FX, OIL_FY = range(4)  # K = μ R L³ / (2 C²); (FX, FY) external load
OIL_NPARAMS = 4
OIL_EPS_MAX = 0.999


@njit(cache=True)
def oil_film_eval(params, q, qd, theta, speed, f, J, Jd):
    """Short-bearing oil film with a π-film on the line of centres (Ocvirk).

    Line-of-centres forces on the journal (ε = e/C, ψ attitude):
    ``F_r = −K [2 ε² |w|/(1−ε²)² + π ε̇ (1+2ε²)/(1−ε²)^{5/2}]``,
    ``F_t = K [π ε w/(2 (1−ε²)^{3/2}) + 4 sign(w) ε ε̇/(1−ε²)²]``, ``w = ω − 2ψ̇``,
    ``K = μ R L³/(2 C²)``. Restoring force ``f = −F − F_load``. Written in
    Cartesian form (X = x/C, ...) with its exact gradient.
    """
    _zero(f, J, Jd)
    K = params[OIL_K]
    Cl = params[OIL_C]
    X = q[0] / Cl
    Y = q[1] / Cl
    Xd = qd[0] / Cl
    Yd = qd[1] / Cl
    E = X * X + Y * Y
    if E < 1e-24:
        X = 1e-12
        E = X * X + Y * Y
    emax2 = OIL_EPS_MAX * OIL_EPS_MAX
    if E > emax2:  # beyond the clearance the model has no meaning: freeze ε
        sc = math.sqrt(emax2 / E)
        X *= sc
        Y *= sc
        E = emax2
    w = speed
    om = 1.0 - E
    rho = 1.0 / math.sqrt(E)
    rho2 = rho * rho
    a = 1.0 / (om * om)
    a_E = 2.0 * a / om
    c = a * math.sqrt(om)  # om^-1.5
    c_E = 1.5 * c / om
    b = (1.0 + 2.0 * E) * c / om  # (1+2E) om^-2.5
    b_E = 2.0 * c / om + 2.5 * b / om
    m = E * w - 2.0 * (X * Yd - Y * Xd)
    p = X * Xd + Y * Yd
    # the π-film lies where the pressure is positive: its half flips with sign(ω − 2ψ̇)
    sg = 1.0 if m >= 0.0 else -1.0
    A1 = sg * m * a * rho
    A2 = p * b * rho2
    A3 = m * c * rho2
    A4 = sg * p * a * rho
    hp = 0.5 * math.pi
    Fx = -2.0 * A1 * X - math.pi * A2 * X - hp * A3 * Y - 4.0 * A4 * Y
    Fy = -2.0 * A1 * Y - math.pi * A2 * Y + hp * A3 * X + 4.0 * A4 * X
    f[0] = -K * Fx - params[OIL_FX]
    f[1] = -K * Fy - params[OIL_FY]
    # gradients w.r.t. (X, Y, Xd, Yd)
    dE = (2.0 * X, 2.0 * Y, 0.0, 0.0)
    ds = (Yd, -Xd, -Y, X)
    dp = (Xd, Yd, X, Y)
    dX = (1.0, 0.0, 0.0, 0.0)
    dY = (0.0, 1.0, 0.0, 0.0)
    g = -K / Cl
    for k in range(4):
        dEk = dE[k]
        drho = -0.5 * rho * rho2 * dEk
        drho2 = -rho2 * rho2 * dEk
        dm = w * dEk - 2.0 * ds[k]
        dpk = dp[k]
        dA1 = sg * (dm * a * rho + m * a_E * dEk * rho + m * a * drho)
        dA2 = dpk * b * rho2 + p * b_E * dEk * rho2 + p * b * drho2
        dA3 = dm * c * rho2 + m * c_E * dEk * rho2 + m * c * drho2
        dA4 = sg * (dpk * a * rho + p * a_E * dEk * rho + p * a * drho)
        dFx = (-2.0 * (dA1 * X + A1 * dX[k]) - math.pi * (dA2 * X + A2 * dX[k])
               - hp * (dA3 * Y + A3 * dY[k]) - 4.0 * (dA4 * Y + A4 * dY[k]))
        dFy = (-2.0 * (dA1 * Y + A1 * dY[k]) - math.pi * (dA2 * Y + A2 * dY[k])
               + hp * (dA3 * X + A3 * dX[k]) + 4.0 * (dA4 * X + A4 * dX[k]))
        if k < 2:
            J[0, k] = g * dFx
            J[1, k] = g * dFy
        else:
            Jd[0, k - 2] = g * dFx
            Jd[1, k - 2] = g * dFy


@njit(cache=True)
def fault_eval(kind_code, params, q, qd, theta, speed, f, J, Jd):
    """Dispatch to the kernel of ``kind_code`` (see the KIND_* constants)."""
    if kind_code == KIND_RUB:
        rub_eval(params, q, qd, theta, speed, f, J, Jd)
    elif kind_code == KIND_PARTIAL_RUB:
        partial_rub_eval(params, q, qd, theta, speed, f, J, Jd)
    elif kind_code == KIND_CRACK:
        crack_eval(params, q, qd, theta, speed, f, J, Jd)
    elif kind_code == KIND_OIL_FILM:
        oil_film_eval(params, q, qd, theta, speed, f, J, Jd)
    else:
        _zero(f, J, Jd)


@njit(cache=True)
def fault_eval_many(kind_code, params, q, qd, theta, speed, f, J, Jd):
    """``fault_eval`` on N instants: ``q, qd, f`` [N, n], ``J, Jd`` [N, n, n]."""
    for k in range(q.shape[0]):
        fault_eval(kind_code, params, q[k], qd[k], theta[k], speed[k], f[k], J[k], Jd[k])


def empty_outputs(n_instants: int, n_local: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Preallocated (f, J, Jd) for ``fault_eval_many``."""
    return (np.zeros((n_instants, n_local)), np.zeros((n_instants, n_local, n_local)),
            np.zeros((n_instants, n_local, n_local)))
