"""Compiled fault-force kernels: one implementation for time stepping and HB.

Every kernel has the signature ``(params, q, qd, theta, speed, f, J, Jd)``:
``q, qd`` are the fault's local DOFs (``n_local <= 8``), ``theta, speed`` the
shaft angle (rad) and spin speed (rad/s) of the rotor that drives it. It writes,
without allocating, the restoring force ``f`` (left-hand side of
``M q'' + ... + f_nl = f_u``) and its exact Jacobians ``J = ∂f/∂q`` and
``Jd = ∂f/∂q'`` into the caller's arrays. ``fault_eval`` dispatches on the kind
code so a compiled Newmark loop can call any fault; ``fault_eval_many`` loops
over N instants (harmonic balance, AFT). Equations: docs/faults.md.
The dispatcher and the rub kernels are marked ``forceinline``: numba compiles
each once (one signature) and LLVM inlines the machine code into the callers'
loops, as fast per instant as numba's IR-level inlining (``inline="always"``),
which instead re-runs numba's type inference on the inlined code at every call
site and cost about 25 s of CPU per site for the dispatcher (benchmarks/
bench_compile.py). The rub kernels' arithmetic is on scalars (``rub_force``,
``partial_rub_force``: result tuples), which hot loops call directly (see the
note above ``NO_FORCE``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

import rotor_twin.numba_cache  # noqa: F401  (one cache directory; before any @njit)

KIND_RUB = 1
KIND_PARTIAL_RUB = 2
KIND_CRACK = 3
KIND_OIL_FILM = 4

N_LOCAL = {KIND_RUB: 2, KIND_PARTIAL_RUB: 2, KIND_CRACK: 8, KIND_OIL_FILM: 2}

# --- rub parameter layout (shared by full and partial rub) -----------------
RUB_KC, RUB_DELTA, RUB_MU, RUB_RADIUS, RUB_CC, RUB_VEPS, RUB_ARC0, RUB_ARCW, RUB_EDGE = range(9)
# RUB_CELL: duration (s) of the quadrature cell around the instant, set by the
# harmonic balance's AFT only (0: the window at the instant, time stepping)
RUB_CELL = 9
RUB_NPARAMS = 10

TWO_PI = 2.0 * math.pi


@njit(cache=True, forceinline=True)
def _wrap(angle):
    """``angle % 2π`` without the float modulo (4x faster in compiled loops)."""
    return angle - TWO_PI * math.floor(angle / TWO_PI)


@njit(cache=True, forceinline=True)
def _zero(f, J, Jd):
    n = f.shape[0]
    for i in range(n):
        f[i] = 0.0
        for j in range(n):
            J[i, j] = 0.0
            Jd[i, j] = 0.0


# --- rub: scalar cores --------------------------------------------------------
# The rub kernels are computed on scalars and return their results as a tuple
# ``(f0, f1, J00, J01, J10, J11, Jd00, Jd01, Jd10, Jd11)``; the array kernels
# (``rub_eval``, ``partial_rub_eval``) only unpack ``params, q, qd`` and store
# the tuple. Why: array arguments of branchy code inlined into a caller's loop
# cost numba reference-count calls (NRT_incref/NRT_decref, atomic, not inlined)
# that its refcount pruner cannot pair across the early returns (28 call
# sites in a loop over the old partial rub). With the branches on scalars
# only, the partial rub (cell-averaged window) over 256 AFT samples of the
# dual rotor: 18 -> 10 µs through the array kernel, 4.5 µs through
# partial_rub_force (measured; atan2 alone: 2.7 µs).
NO_FORCE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@njit(cache=True, forceinline=True)
def rub_params(params):
    """The rub parameter vector (``RUB_*`` layout) as a tuple of floats."""
    return (params[RUB_KC], params[RUB_DELTA], params[RUB_MU], params[RUB_RADIUS],
            params[RUB_CC], params[RUB_VEPS], params[RUB_ARC0], params[RUB_ARCW],
            params[RUB_EDGE], params[RUB_CELL])


@njit(cache=True, forceinline=True)
def _store(out, f, J, Jd):
    """Write a kernel's result tuple into the caller's (f, J, Jd)."""
    f[0] = out[0]
    f[1] = out[1]
    J[0, 0] = out[2]
    J[0, 1] = out[3]
    J[1, 0] = out[4]
    J[1, 1] = out[5]
    Jd[0, 0] = out[6]
    Jd[0, 1] = out[7]
    Jd[1, 0] = out[8]
    Jd[1, 1] = out[9]


@njit(cache=True, forceinline=True)
def rub_force(p, x, y, xd, yd, speed):
    """:func:`rub_eval` on scalars: ``p = rub_params(params)``, the node's
    ``(x, y)``, ``(ẋ, ẏ)``; returns ``(f0, f1, J00, J01, J10, J11, Jd00, Jd01,
    Jd10, Jd11)`` (all zero out of contact)."""
    r2 = x * x + y * y
    delta = p[RUB_DELTA]
    if r2 <= delta * delta:
        return NO_FORCE
    ir = 1.0 / math.sqrt(r2)
    r = r2 * ir
    kc = p[RUB_KC]
    cc = p[RUB_CC]
    vn = (x * xd + y * yd) * ir  # radial (normal) velocity
    Fn = kc * (r - delta) + cc * vn
    if Fn <= 0.0:
        return NO_FORCE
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
    mu = p[RUB_MU]
    vw = (x * yd - y * xd) * ir  # whirl (tangential) velocity of the centre
    v = p[RUB_RADIUS] * speed + vw
    veps = p[RUB_VEPS]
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
    return (g * ux, g * uy,
            g_x * ux + g * (1.0 - y * a_x), g_y * ux + g * (-a - y * a_y),
            g_x * uy + g * (a + x * a_x), g_y * uy + g * (1.0 + x * a_y),
            g_xd * ux - g * y * a_xd, g_yd * ux - g * y * a_yd,
            g_xd * uy + g * x * a_xd, g_yd * uy + g * x * a_yd)


@njit(cache=True, forceinline=True)
def rub_eval(params, q, qd, theta, speed, f, J, Jd):
    """Rotor–stator rub at a node: penalty contact plus Coulomb friction.

    ``r = |(x, y)|``, penetration ``r − δ``; normal force
    ``Fn = kc (r − δ) + cc ṙ`` (zero inside the clearance, never pulling);
    friction ``μ Fn s(v)`` tangential, opposing the relative surface velocity
    ``v = R Ω + (x ẏ − y ẋ)/r``; ``s = sign`` or ``tanh(v/v_ε)``. Restoring force
    ``f = Fn/r (x − μ s y, y + μ s x)``. (Computed by :func:`rub_force`.)
    """
    _store(rub_force(rub_params(params), q[0], q[1], qd[0], qd[1], speed), f, J, Jd)


@njit(cache=True, forceinline=True)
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
        return (1.0 if _wrap(phi - arc_start) <= arc_width else 0.0), 0.0, 0.0
    d = _wrap(phi - arc_start + 0.5 * edge)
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


@njit(cache=True, forceinline=True)
def _window_derivatives(d, width, edge):
    """w and its first four derivatives in φ at ``d = φ − arc_start + edge/2``
    (any real d; the window of :func:`arc_window`, ``edge > 0``)."""
    d = _wrap(d)
    if d < edge:
        t = d / edge
        sgn = 1.0
    elif d <= width:
        return 1.0, 0.0, 0.0, 0.0, 0.0
    elif d < width + edge:
        t = (width + edge - d) / edge
        sgn = -1.0
    else:
        return 0.0, 0.0, 0.0, 0.0, 0.0
    u = t * (1.0 - t)
    ie = 1.0 / edge
    return (t * t * t * (10.0 - 15.0 * t + 6.0 * t * t), sgn * 30.0 * u * u * ie,
            60.0 * u * (1.0 - 2.0 * t) * ie * ie,
            sgn * (60.0 - 360.0 * t + 360.0 * t * t) * ie * ie * ie,
            (720.0 * t - 360.0) * ie * ie * ie * ie)


@njit(cache=True, forceinline=True)
def _window_value(d, width, edge):
    """w at ``d`` (edge >= 0; edge 0: the indicator of [0, width])."""
    if edge > 0.0:
        return _window_derivatives(d, width, edge)[0]
    return 1.0 if _wrap(d) <= width else 0.0


@njit(cache=True, forceinline=True)
def _window_integral(d, width, edge):
    """Antiderivative ``W(d) = ∫_0^d w``, unwrapped over whole turns (W grows by
    ``width`` per turn): the quintic's integral ``P(t) = 5t⁴/2 − 3t⁵ + t⁶``."""
    turns = math.floor(d / TWO_PI)
    d = d - turns * TWO_PI
    base = turns * width
    if edge <= 0.0:
        return base + min(d, width)
    if d < edge:
        t = d / edge
        return base + edge * t * t * t * t * (2.5 - 3.0 * t + t * t)
    if d <= width:
        return base + d - 0.5 * edge
    if d < width + edge:
        t = (width + edge - d) / edge
        return base + width - edge * t * t * t * t * (2.5 - 3.0 * t + t * t)
    return base + width


@njit(cache=True, forceinline=True)
def arc_window_cell(x, y, phidot, cell, arc_start, arc_width, edge):
    """The stator-arc window averaged over a quadrature cell of ``cell`` seconds
    in which the whirl angle moves linearly, φ(τ) = φ + φ̇ τ, |τ| ≤ cell/2:

        w̄ = (1/Δ) ∫ w(φ + s) ds over |s| ≤ Δ/2,  Δ = φ̇ · cell,

    exact through the window's antiderivative, so a 5° edge crossed within one
    AFT sample still contributes its true share (a point sample either misses
    it or weighs it a whole cell). Returns ``(w̄, ∂w̄/∂φ, ∂w̄/∂Δ, m̄, ∂m̄/∂φ,
    ∂m̄/∂Δ)`` with m̄ the cell average of w' (= ∂w̄/∂φ), for the edge force.
    Below |Δ| = 10⁻³·edge the Taylor series of the averages are used (the
    difference quotients would cancel)."""
    phi = math.atan2(y, x)
    if arc_width >= TWO_PI:
        return 1.0, 0.0, 0.0, 0.0, 0.0, 0.0
    d = _wrap(phi - arc_start + 0.5 * edge)
    delta = phidot * cell
    if edge > 0.0 and abs(delta) < 1e-3 * edge:
        w0, w1, w2, w3, w4 = _window_derivatives(d, arc_width, edge)
        d2 = delta * delta / 24.0
        return (w0 + w2 * d2, w1 + w3 * d2, w2 * delta / 12.0, w1 + w3 * d2, w2 + w4 * d2,
                w3 * delta / 12.0)
    if edge <= 0.0 and abs(delta) < 1e-12:
        return _window_value(d, arc_width, 0.0), 0.0, 0.0, 0.0, 0.0, 0.0
    dp = d + 0.5 * delta
    dm = d - 0.5 * delta
    if abs(delta) < min(arc_width - edge, TWO_PI - arc_width - edge):
        # the whole cell on one flat part of the window: exactly 1 or 0
        up, um = _wrap(dp), _wrap(dm)
        if edge <= up <= arc_width and edge <= um <= arc_width:
            return 1.0, 0.0, 0.0, 0.0, 0.0, 0.0
        if up >= arc_width + edge and um >= arc_width + edge:
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    idl = 1.0 / delta
    wb = (_window_integral(dp, arc_width, edge) - _window_integral(dm, arc_width, edge)) * idl
    if edge > 0.0:
        wp, wp1 = _window_derivatives(dp, arc_width, edge)[:2]
        wm, wm1 = _window_derivatives(dm, arc_width, edge)[:2]
    else:
        wp, wp1 = _window_value(dp, arc_width, 0.0), 0.0
        wm, wm1 = _window_value(dm, arc_width, 0.0), 0.0
    a1 = (wp - wm) * idl
    a2 = (0.5 * (wp + wm) - wb) * idl
    b1 = (wp1 - wm1) * idl
    b2 = (0.5 * (wp1 + wm1) - a1) * idl
    return wb, a1, a2, a1, b1, b2


@njit(cache=True, forceinline=True)
def partial_rub_force(p, x, y, xd, yd, speed):
    """:func:`partial_rub_eval` on scalars (``p = rub_params(params)``), the
    result tuple of :func:`rub_force`: the cell-averaged window if
    ``p[RUB_CELL] > 0`` (:func:`partial_rub_cell_force`, called), else the window at
    the instant (inlined)."""
    if p[RUB_CELL] > 0.0:
        return _partial_rub_cell_force_call(p, x, y, xd, yd, speed)
    w, w1, w2 = arc_window(x, y, p[RUB_ARC0], p[RUB_ARCW], p[RUB_EDGE])
    if w == 0.0 and w1 == 0.0:
        return NO_FORCE
    out = rub_force(p, x, y, xd, yd, speed)
    f0, f1, J00, J01, J10, J11, D00, D01, D10, D11 = out
    if w == 1.0 or (f0 == 0.0 and f1 == 0.0):  # full weight, or no contact (r ≤ δ)
        return out
    r2 = x * x + y * y
    ir2 = 1.0 / r2
    px = -y * ir2 * w1  # w' ∂φ/∂x
    py = x * ir2 * w1
    J00 = w * J00 + f0 * px
    J01 = w * J01 + f0 * py
    D00 *= w
    D01 *= w
    J10 = w * J10 + f1 * px
    J11 = w * J11 + f1 * py
    D10 *= w
    D11 *= w
    f0 = w * f0
    f1 = w * f1
    if w1 == 0.0:
        return f0, f1, J00, J01, J10, J11, D00, D01, D10, D11
    # edge term e = h (−y, x), h = w' U / r², U = kc (r − δ)²/2
    kc = p[RUB_KC]
    r = math.sqrt(r2)
    pen = r - p[RUB_DELTA]
    U = 0.5 * kc * pen * pen
    h = w1 * U * ir2
    # ∇h = w' ∇U / r² + U w'' ∇φ / r² + w' U ∇(r⁻²);  ∇U = kc pen (x, y)/r,
    # ∇φ = (−y, x)/r², ∇(r⁻²) = −2 (x, y)/r⁴
    cu = w1 * kc * pen / r * ir2 - 2.0 * w1 * U * ir2 * ir2
    cp = U * w2 * ir2 * ir2
    hx = cu * x - cp * y
    hy = cu * y + cp * x
    return (f0 + -y * h, f1 + x * h, J00 + -y * hx, J01 + (-h - y * hy),
            J10 + (h + x * hx), J11 + x * hy, D00, D01, D10, D11)


@njit(cache=True, forceinline=True)
def partial_rub_eval(params, q, qd, theta, speed, f, J, Jd):
    """Partial rub: the contact potential ``V = w(φ) kc (r − δ)²/2`` windowed by
    the stator arc (``arc_window``), plus the windowed damping and friction.

    ``f = w f_rub + e``, ``e = ∇(w) kc (r − δ)²/2 = h (−y, x)``, so
    ``∂f/∂q = w ∂f_rub/∂q + f_rub (w' ∇φ)ᵀ + ∂e/∂q``,
    ``h = w'(φ) kc (r − δ)² / (2 r²)``: the edge term makes the windowed normal
    force conservative (the tangential push of the arc's end on a rotor that
    slides into the arc already penetrated); without it a radial force switched
    on by the angle pumps energy ``kc (r − δ)²/2`` into every orbit entering the
    arc at depth. Exact Jacobians (``∂φ/∂q = (−y, x)/r²``). With
    ``params[RUB_CELL] > 0`` the window is averaged over the AFT cell
    (:func:`partial_rub_cell_force`). Computed by :func:`partial_rub_force`."""
    _store(partial_rub_force(rub_params(params), q[0], q[1], qd[0], qd[1], speed), f, J, Jd)


@njit(cache=True)
def _partial_rub_cell_force_call(p, x, y, xd, yd, speed):
    """:func:`partial_rub_cell_force`, not inlined: only the harmonic balance's AFT
    uses the cell average, and its hot loop (``aft._rub_fields``) inlines that
    function itself; the Newmark loop, which inlines ``fault_eval``, never takes
    this branch and does not carry its code."""
    return partial_rub_cell_force(p, x, y, xd, yd, speed)


@njit(cache=True, forceinline=True)
def partial_rub_cell_force(p, x, y, xd, yd, speed):
    """The partial rub with the window averaged over the AFT cell
    (``arc_window_cell``, cell = p[RUB_CELL] s): ``f = w̄ f_rub + h̄ (−y, x)``,
    ``h̄ = m̄ kc (r − δ)²/(2r²)``. w̄ and m̄ depend on φ and on the whirl rate
    ``φ̇ = (x ẏ − y ẋ)/r²``, so ∂f/∂q' gains the terms through φ̇. Exact Jacobians."""
    r2 = x * x + y * y
    if r2 <= p[RUB_DELTA] * p[RUB_DELTA]:
        return NO_FORCE
    ir2 = 1.0 / r2
    phidot = (x * yd - y * xd) * ir2
    cell = p[RUB_CELL]
    edge = p[RUB_EDGE]
    wb, a1, a2, mb, b1, b2 = arc_window_cell(x, y, phidot, cell, p[RUB_ARC0], p[RUB_ARCW],
                                             edge)
    if wb == 0.0 and a1 == 0.0 and a2 == 0.0:
        return NO_FORCE
    out = rub_force(p, x, y, xd, yd, speed)
    f0, f1, J00, J01, J10, J11, D00, D01, D10, D11 = out
    if f0 == 0.0 and f1 == 0.0:  # no contact force (r ≤ δ or Fn ≤ 0)
        return out
    if wb == 1.0 and a1 == 0.0 and a2 == 0.0:
        return out
    # gradients of φ and φ̇
    phx = -y * ir2
    phy = x * ir2
    pdx = (yd - 2.0 * x * phidot) * ir2
    pdy = (-xd - 2.0 * y * phidot) * ir2
    pdxd = -y * ir2
    pdyd = x * ir2
    c2 = a2 * cell
    wx = a1 * phx + c2 * pdx
    wy = a1 * phy + c2 * pdy
    wxd = c2 * pdxd
    wyd = c2 * pdyd
    J00 = wb * J00 + f0 * wx
    J01 = wb * J01 + f0 * wy
    D00 = wb * D00 + f0 * wxd
    D01 = wb * D01 + f0 * wyd
    J10 = wb * J10 + f1 * wx
    J11 = wb * J11 + f1 * wy
    D10 = wb * D10 + f1 * wxd
    D11 = wb * D11 + f1 * wyd
    f0 = wb * f0
    f1 = wb * f1
    if edge <= 0.0:
        return f0, f1, J00, J01, J10, J11, D00, D01, D10, D11
    # edge term e = h̄ (−y, x), h̄ = m̄ U / r², U = kc (r − δ)²/2
    kc = p[RUB_KC]
    r = math.sqrt(r2)
    pen = r - p[RUB_DELTA]
    U = 0.5 * kc * pen * pen
    g = U * ir2
    h = mb * g
    cg = kc * pen / r * ir2 - 2.0 * U * ir2 * ir2  # ∇(U/r²) = cg (x, y)
    e2 = b2 * cell
    hx = (b1 * phx + e2 * pdx) * g + mb * cg * x
    hy = (b1 * phy + e2 * pdy) * g + mb * cg * y
    hxd = e2 * pdxd * g
    hyd = e2 * pdyd * g
    return (f0 + -y * h, f1 + x * h, J00 + -y * hx, J01 + (-h - y * hy),
            J10 + (h + x * hx), J11 + x * hy, D00 + -y * hxd, D01 + -y * hyd,
            D10 + x * hxd, D11 + x * hyd)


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


# --- short-bearing (Ocvirk) oil film, Gümbel π-film --------------------------
OIL_K, OIL_C, OIL_FX, OIL_FY = range(4)  # K = μ R L³/(4 C²) = μ R L (R/C)² (L/D)²; load
OIL_NPARAMS = 4
OIL_EPS_MAX = 0.999


# Forward-mode dual numbers (value, ∂/∂x, ∂/∂y, ∂/∂ẋ, ∂/∂ẏ) as tuples: exact
# derivatives without allocation.
@njit(cache=True)
def _d_add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4])


@njit(cache=True)
def _d_lin(a, s, b, t):
    """s a + t b for scalars s, t."""
    return (s * a[0] + t * b[0], s * a[1] + t * b[1], s * a[2] + t * b[2],
            s * a[3] + t * b[3], s * a[4] + t * b[4])


@njit(cache=True)
def _d_scale(a, s):
    return (s * a[0], s * a[1], s * a[2], s * a[3], s * a[4])


@njit(cache=True)
def _d_mul(a, b):
    return (a[0] * b[0], a[1] * b[0] + a[0] * b[1], a[2] * b[0] + a[0] * b[2],
            a[3] * b[0] + a[0] * b[3], a[4] * b[0] + a[0] * b[4])


@njit(cache=True)
def _d_fun(a, v, dv):
    """g(a) from its value v = g(a₀) and slope dv = g'(a₀)."""
    return (v, dv * a[1], dv * a[2], dv * a[3], dv * a[4])


@njit(cache=True)
def _d_div(a, b):
    return _d_mul(a, _d_fun(b, 1.0 / b[0], -1.0 / (b[0] * b[0])))


@njit(cache=True)
def _d_addc(a, c):
    return (a[0] + c, a[1], a[2], a[3], a[4])


@njit(cache=True)
def oil_film_eval(params, q, qd, theta, speed, f, J, Jd):
    """Short-bearing oil film, half-Sommerfeld (Gümbel) π-film with the boundary
    moving with the squeeze velocity (closed form of Capone 1991).

    Dimensionless X = x/C, Y = y/C; ``a = ω X − 2ẏ/C``, ``b = ω Y + 2ẋ/C`` (rad/s).
    The short-bearing pressure is ∝ −(a sin α − b cos α)/H³, positive on
    α ∈ (α_s, α_s + π) with ``(cos α_s, sin α_s) = −(a, b)/ρ``, ``ρ = |(a, b)|``.
    With ``ε² = X² + Y²``, ``u = Y cos α_s − X sin α_s``, ``v = X cos α_s + Y sin α_s``:
    ``G = 2/√(1−ε²) (π/2 + atan(u/√(1−ε²)))``, ``V = (2 + u G)/(1−ε²)``,
    ``S = v/(1−v²)``; film force on the journal
    ``F = −K ρ/(1−ε²) (3XV − G sin α_s − 2S cos α_s, 3YV + G cos α_s − 2S sin α_s)``.
    Restoring force ``f = −F − F_load``. No sign switch: the force is smooth for
    ρ > 0 and Lipschitz at ρ = 0 (a half-speed circular whirl, where the film
    pressure vanishes; there the Jacobian is the one-sided one along α_s = ψ + π).
    ε is frozen at OIL_EPS_MAX beyond the clearance. Exact Jacobians by dual numbers.
    """
    K = params[OIL_K]
    Cl = params[OIL_C]
    w = speed
    x = (q[0], 1.0, 0.0, 0.0, 0.0)
    y = (q[1], 0.0, 1.0, 0.0, 0.0)
    r2 = q[0] * q[0] + q[1] * q[1]
    emax = OIL_EPS_MAX * Cl
    if r2 > emax * emax:  # beyond the clearance the model has no meaning: freeze ε
        r = math.sqrt(r2)
        ir = _d_fun(_d_add(_d_mul(x, x), _d_mul(y, y)), 1.0 / r, -0.5 / (r * r2))
        X = _d_scale(_d_mul(x, ir), OIL_EPS_MAX)
        Y = _d_scale(_d_mul(y, ir), OIL_EPS_MAX)
    else:
        X = _d_scale(x, 1.0 / Cl)
        Y = _d_scale(y, 1.0 / Cl)
    xd = (qd[0], 0.0, 0.0, 1.0, 0.0)
    yd = (qd[1], 0.0, 0.0, 0.0, 1.0)
    a = _d_lin(X, w, yd, -2.0 / Cl)
    b = _d_lin(Y, w, xd, 2.0 / Cl)
    rho0 = math.sqrt(a[0] * a[0] + b[0] * b[0])
    if rho0 > 1e-300:
        rhod = _d_lin(a, a[0] / rho0, b, b[0] / rho0)  # ρ and dρ = (a da + b db)/ρ
        cs = _d_scale(_d_div(a, rhod), -1.0)
        sn = _d_scale(_d_div(b, rhod), -1.0)
    else:  # ρ = 0: one-sided derivative along the static direction α_s = ψ + π
        e0 = math.sqrt(X[0] * X[0] + Y[0] * Y[0])
        sg = -1.0 if w < 0.0 else 1.0
        c0, s0 = (-sg * X[0] / e0, -sg * Y[0] / e0) if e0 > 0.0 else (-1.0, 0.0)
        cs = (c0, 0.0, 0.0, 0.0, 0.0)
        sn = (s0, 0.0, 0.0, 0.0, 0.0)
    rho = _d_lin(_d_mul(cs, a), -1.0, _d_mul(sn, b), -1.0)
    om = _d_addc(_d_lin(_d_mul(X, X), -1.0, _d_mul(Y, Y), -1.0), 1.0)
    som = _d_fun(om, math.sqrt(om[0]), 0.5 / math.sqrt(om[0]))
    u = _d_lin(_d_mul(Y, cs), 1.0, _d_mul(X, sn), -1.0)
    v = _d_lin(_d_mul(X, cs), 1.0, _d_mul(Y, sn), 1.0)
    t = _d_div(u, som)
    at = _d_fun(t, math.atan(t[0]), 1.0 / (1.0 + t[0] * t[0]))
    G = _d_scale(_d_div(_d_addc(at, 0.5 * math.pi), som), 2.0)
    V = _d_div(_d_addc(_d_mul(u, G), 2.0), om)
    S = _d_div(v, _d_addc(_d_mul(v, v), -1.0))
    S = _d_scale(S, -1.0)
    XV3 = _d_scale(_d_mul(X, V), 3.0)
    YV3 = _d_scale(_d_mul(Y, V), 3.0)
    bx = _d_add(_d_lin(XV3, 1.0, _d_mul(G, sn), -1.0), _d_scale(_d_mul(S, cs), -2.0))
    by = _d_add(_d_lin(YV3, 1.0, _d_mul(G, cs), 1.0), _d_scale(_d_mul(S, sn), -2.0))
    g = _d_div(rho, om)
    # restoring force f = −F − F_load = K ρ/(1−ε²) (bx, by) − F_load
    fx = _d_mul(g, bx)
    fy = _d_mul(g, by)
    f[0] = K * fx[0] - params[OIL_FX]
    f[1] = K * fy[0] - params[OIL_FY]
    for k in range(2):
        J[0, k] = K * fx[1 + k]
        J[1, k] = K * fy[1 + k]
        Jd[0, k] = K * fx[3 + k]
        Jd[1, k] = K * fy[3 + k]


@njit(cache=True, forceinline=True)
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
