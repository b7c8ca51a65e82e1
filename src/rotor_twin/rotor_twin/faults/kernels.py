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
RUB_KC, RUB_DELTA, RUB_MU, RUB_RADIUS, RUB_CC, RUB_VEPS, RUB_ARC0, RUB_ARCW = range(8)
RUB_NPARAMS = 8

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
    r = math.sqrt(r2)
    xd = qd[0]
    yd = qd[1]
    kc = params[RUB_KC]
    cc = params[RUB_CC]
    vn = (x * xd + y * yd) / r  # radial (normal) velocity
    Fn = kc * (r - delta) + cc * vn
    if Fn <= 0.0:
        return
    ir = 1.0 / r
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
def partial_rub_eval(params, q, qd, theta, speed, f, J, Jd):
    """Rub law of ``rub_eval`` active only while the whirl angle lies in the
    stator arc ``[arc_start, arc_start + arc_width]``."""
    if in_arc(q[0], q[1], params[RUB_ARC0], params[RUB_ARCW]):
        rub_eval(params, q, qd, theta, speed, f, J, Jd)
    else:
        _zero(f, J, Jd)


@njit(cache=True)
def fault_eval(kind_code, params, q, qd, theta, speed, f, J, Jd):
    """Dispatch to the kernel of ``kind_code`` (see the KIND_* constants)."""
    if kind_code == KIND_RUB:
        rub_eval(params, q, qd, theta, speed, f, J, Jd)
    elif kind_code == KIND_PARTIAL_RUB:
        partial_rub_eval(params, q, qd, theta, speed, f, J, Jd)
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
