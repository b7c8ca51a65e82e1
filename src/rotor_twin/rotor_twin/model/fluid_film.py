"""Short-bearing (Ocvirk) π-film: closed forms for a journal at rest in its film.

The static film force, the load capacity and attitude angle, and the eight linearised
stiffness and damping coefficients about a static position (Friswell, Penny, Garvey &
Lees, *Dynamics of Rotating Machines*, CUP 2010, §5.5; Ocvirk 1952). These are the
linear face of the nonlinear film in :mod:`rotor_twin.faults.oil_film` (the same π-film,
whose Jacobian at the static position equals these coefficients: tested), used to build
speed-dependent bearing tables (:func:`coefficient_table`).

Frames: x, y fixed, the journal turns from x toward y at ``speed`` (rad/s, > 0). The
film force on the journal at eccentricity ε along ``e_r`` is
``F = −K₀ ω (4ε²/(1−ε²)²) e_r + K₀ ω (π ε/(1−ε²)^{3/2}) e_t`` with
``K₀ = μ R L³/(4 C²)`` and ``e_t`` = ``e_r`` turned by +90°. Coefficients follow the
restoring-force convention of the bearings: ``f = K (x, y) + C (ẋ, ẏ)`` is the force
the journal feels back (the film force is ``−f``).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

#: The closed forms are used up to this eccentricity ratio (the film is then 1 % thick).
EPS_MAX = 0.99


def film_constant(viscosity: float, radius: float, length: float, clearance: float) -> float:
    """``K₀ = μ R L³ / (4 C²)`` (N·s/m): the film force per unit speed scale."""
    return viscosity * radius * length**3 / (4.0 * clearance**2)


def ocvirk_load(eps: float, viscosity: float, radius: float, length: float,
                clearance: float, speed: float) -> float:
    """Static load capacity (N): ``W = μ U L³/(4 C²) ε/(1−ε²)² √(π²(1−ε²) + 16 ε²)``."""
    u = radius * speed
    return (viscosity * u * length**3 / (4 * clearance**2) * eps / (1 - eps**2) ** 2
            * math.sqrt(math.pi**2 * (1 - eps**2) + 16 * eps**2))


def attitude_angle(eps: float) -> float:
    """Ocvirk attitude angle (rad): ``tan φ = π √(1−ε²) / (4ε)``."""
    return math.atan2(math.pi * math.sqrt(1 - eps**2), 4 * eps)


def static_eccentricity(load: float, viscosity: float, radius: float, length: float,
                        clearance: float, speed: float) -> float:
    """Eccentricity ratio carrying ``load`` at ``speed`` (inverse of ``ocvirk_load``)."""
    if load <= 0:
        return 0.0
    return brentq(lambda e: ocvirk_load(e, viscosity, radius, length, clearance, speed)
                  - load, 1e-12, 1 - 1e-12, xtol=1e-14)


def journal_position(load_vector: np.ndarray, viscosity: float, radius: float, length: float,
                     clearance: float, speed: float) -> np.ndarray:
    """Journal centre (x, y) in m where the film carries ``load_vector`` (N, the load on
    the journal, e.g. its weight share) at ``speed``: eccentricity from the load, the
    line of centres turned from the load direction by the attitude angle, toward the
    rotation."""
    W = float(np.hypot(*load_vector))
    eps = static_eccentricity(W, viscosity, radius, length, clearance, abs(speed))
    if eps == 0.0:
        return np.zeros(2)
    psi = math.atan2(load_vector[1], load_vector[0]) + math.copysign(attitude_angle(eps), speed)
    return eps * clearance * np.array([math.cos(psi), math.sin(psi)])


def restoring_force(position: np.ndarray, viscosity: float, radius: float, length: float,
                    clearance: float, speed: float) -> np.ndarray:
    """Static restoring force (N) ``f = −F_film`` of a journal at rest at ``position``."""
    x, y = float(position[0]), float(position[1])
    e = math.hypot(x, y) / clearance
    if e == 0.0 or speed == 0.0:
        return np.zeros(2)
    if e >= 1.0:
        raise ValueError(f"journal at eccentricity {e:.3f} is outside the clearance")
    er = np.array([x, y]) / (e * clearance)
    et = np.array([-er[1], er[0]])
    k0w = film_constant(viscosity, radius, length, clearance) * abs(speed)
    s = 1.0 - e * e
    Fr = -k0w * 4.0 * e * e / s**2
    Ft = math.copysign(k0w * math.pi * e / s**1.5, speed)
    return -(Fr * er + Ft * et)


def load_frame_coefficients(eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Dimensionless coefficients ``k C/W`` and ``c C ω/W`` (Friswell et al. 2010, §5.5)
    in the load frame: first axis perpendicular to the load (the load direction turned
    by +90°, toward the rotation), second axis against the load."""
    pi, e = math.pi, eps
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


def coefficients_at(position: np.ndarray, viscosity: float, radius: float, length: float,
                    clearance: float, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness (N/m) and damping (N·s/m), 2×2 in x, y, of the film about a journal at
    rest at ``position`` (the Jacobians of the restoring force there). A journal turning
    the other way (``speed < 0``) is the mirror image in y."""
    if speed == 0:
        raise ValueError("film coefficients need a turning journal (speed ≠ 0)")
    if speed < 0:
        S = np.diag([1.0, -1.0])
        K, C = coefficients_at(S @ np.asarray(position, float), viscosity, radius, length,
                               clearance, -speed)
        return S @ K @ S, S @ C @ S
    e = math.hypot(*position) / clearance
    if not 0.0 < e < 1.0:
        raise ValueError(f"eccentricity ratio {e:.3g} outside (0, 1)")
    f = restoring_force(position, viscosity, radius, length, clearance, speed)
    W = float(np.hypot(*f))  # the load the film carries there
    load_dir = -f / W  # the load on the journal points against the film's push
    perp = np.array([-load_dir[1], load_dir[0]])
    T = np.array([perp, -load_dir])  # rows: the load frame's axes in x, y
    Kn, Cn = load_frame_coefficients(e)
    return T.T @ Kn @ T * (W / clearance), T.T @ Cn @ T * (W / (clearance * speed))


def equilibrium_coefficients(load_vector: np.ndarray, viscosity: float, radius: float,
                             length: float, clearance: float, speed: float
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(position, K, C) of a journal carrying ``load_vector`` at ``speed``."""
    p = journal_position(load_vector, viscosity, radius, length, clearance, speed)
    K, C = coefficients_at(p, viscosity, radius, length, clearance, speed)
    return p, K, C


# --- coefficient tables about the static position ------------------------------------
def _film_args(spec) -> tuple[float, float, float, float]:
    return spec.viscosity_pa_s, spec.radius_m, spec.length_m, spec.clearance_m


def static_equilibrium(K_rest: np.ndarray, f_ext: np.ndarray, films: list, *,
                       tol: float = 1e-11, max_iter: int = 60) -> tuple[np.ndarray, list]:
    """Static deflection ``q`` of a rotor on linear supports (``K_rest``) and short-bearing
    films under ``f_ext``: Newton on ``K_rest q + Σ P f_film(P q) = f_ext``.

    ``films``: (dofs (x, y), spec, journal speed (rad/s, signed)) per film. Returns
    (q, [journal position (x, y) per film]). Raises ValueError when a film carries no
    load or Newton fails (the journal would leave its clearance)."""
    n = K_rest.shape[0]
    if not films:
        return np.linalg.solve(K_rest, f_ext), []
    # start: each journal held rigidly; its reaction is the load its film must carry
    k_big = 1e3 * float(np.max(np.abs(np.diag(K_rest))))
    K0 = K_rest.copy()
    for dofs, _, _ in films:
        K0[dofs, dofs] += k_big
    q0 = np.linalg.solve(K0, f_ext)
    b = np.concatenate([d for d, _, _ in films])
    p0 = []
    for dofs, spec, w in films:
        load = k_big * q0[dofs]
        if np.hypot(*load) <= 1e-12 * max(np.abs(f_ext).max(), 1e-300):
            raise ValueError("the journal carries no static load (no gravity along the "
                             "shaft's lateral plane and no load given), so its film "
                             "coefficients are undefined: give load_n")
        p0.append(journal_position(load, *_film_args(spec), w))
    # the rest of the rotor follows the journals (static condensation)
    i = np.setdiff1d(np.arange(n), b)
    q = np.zeros(n)
    q[b] = np.concatenate(p0)
    q[i] = np.linalg.solve(K_rest[np.ix_(i, i)], f_ext[i] - K_rest[np.ix_(i, b)] @ q[b])

    def residual(q):
        r = K_rest @ q - f_ext
        J = K_rest.copy()
        for dofs, spec, w in films:
            r[dofs] += restoring_force(q[dofs], *_film_args(spec), w)
            Kf, _ = coefficients_at(q[dofs], *_film_args(spec), w)
            J[np.ix_(dofs, dofs)] += Kf
        return r, J

    scale = max(float(np.abs(f_ext).max()), 1e-300)
    r, J = residual(q)
    for _ in range(max_iter):
        if np.abs(r).max() < tol * scale:
            return q, [q[d].copy() for d, _, _ in films]
        dq = -np.linalg.solve(J, r)
        lam = 1.0
        while lam > 1e-6:
            qn = q + lam * dq
            ok = all(np.hypot(*qn[d]) < EPS_MAX * s.clearance_m for d, s, _ in films)
            if ok:
                rn, Jn = residual(qn)
                if np.abs(rn).max() < np.abs(r).max() or lam < 1e-3:
                    break
            lam *= 0.5
        else:
            break
        q, r, J = qn, rn, Jn
    raise ValueError("no static equilibrium found with the journals inside their "
                     f"clearances (eccentricity ratio would exceed {EPS_MAX}): the film "
                     "is too weak for its load at this speed")


def film_tables(desc, films: list, bearings: list, M: np.ndarray, K_shaft: np.ndarray,
                gravity: np.ndarray, ratios: np.ndarray) -> dict:
    """Coefficient tables of the ``fluid_film`` bearings, about their static positions.

    At every table speed the rotor's static equilibrium under gravity is solved with the
    other bearings at that speed and every film's nonlinear static force (films with
    ``load_n`` given sit at the position that load gives, linearised there); the film's
    eight coefficients are the Jacobians of its force at the journal's position.
    ``films``: (index in ``bearings``, Bearing, FluidFilmSpec). Returns index → table.
    """
    from rotor_twin.errors import RotorFileError
    from rotor_twin.model.bearings import CoefficientTable, SpeedOutOfRangeError

    n = M.shape[0]
    acc = np.zeros(n)
    acc[0::4], acc[1::4] = gravity[0], gravity[1]
    f_g = M @ acc
    g_dir = math.atan2(gravity[1], gravity[0]) if np.any(gravity) else math.radians(270.0)
    film_idx = {k for k, _, _ in films}
    grids = {k: np.asarray(spec.speeds_rad_s) / abs(ratios[b.rotor]) for k, b, spec in films}
    union = np.unique(np.concatenate(list(grids.values())))
    rows: dict[int, dict[float, tuple]] = {k: {} for k in grids}
    for w_ref in union:
        Kr = K_shaft.copy()
        for j, b in enumerate(bearings):
            if j in film_idx:
                continue
            try:
                bb = b.at_speed(abs(ratios[b.rotor]) * w_ref)
            except SpeedOutOfRangeError as exc:
                k0, _, _ = films[0]
                raise RotorFileError(desc.source, f"{desc.bearings[k0].entry}.fluid_film",
                                     f"its static position at {w_ref:g} rad/s needs the other "
                                     f"bearings there: {exc}") from None
            d = bb.dofs
            Kr[np.ix_(d, d)] += bb.block("K")
        fext = f_g.copy()
        auto, fixed = [], []
        for k, b, spec in films:
            w = float(ratios[b.rotor] * w_ref)
            dofs = np.array([4 * b.node_i, 4 * b.node_i + 1])
            if spec.load_n is None:
                auto.append((k, dofs, spec, w))
                continue
            a = g_dir if spec.load_direction_deg is None else math.radians(spec.load_direction_deg)
            load = spec.load_n * np.array([math.cos(a), math.sin(a)])
            p = journal_position(load, *_film_args(spec), w)
            Kf, _ = coefficients_at(p, *_film_args(spec), w)
            fixed.append((k, p, load, w, spec))
            # linearised about its typed-in equilibrium: f = load + Kf (q_J − p)
            Kr[np.ix_(dofs, dofs)] += Kf
            fext[dofs] += Kf @ p - load
        try:
            pos = (static_equilibrium(Kr, fext, [(d, s, w) for _, d, s, w in auto])[1]
                   if auto else [])
        except ValueError as exc:
            k0 = auto[0][0]
            raise RotorFileError(desc.source, f"{desc.bearings[k0].entry}.fluid_film",
                                 f"at {w_ref * abs(ratios[bearings[k0].rotor]):g} rad/s: "
                                 f"{exc}") from None
        states = [(k, p, restoring_force(p, *_film_args(s), w), w, s)
                  for (k, _, s, w), p in zip(auto, pos, strict=True)] + fixed
        for k, p, load, w, spec in states:
            if not np.any(np.isclose(abs(w), spec.speeds_rad_s, rtol=1e-12, atol=0)):
                continue
            Kf, Cf = coefficients_at(p, *_film_args(spec), w)
            rows[k][abs(w)] = (Kf, Cf, p, load, math.hypot(*p) / spec.clearance_m)
    out = {}
    for k, b, spec in films:
        speeds = np.array(sorted(rows[k]))
        data = [rows[k][w] for w in speeds]
        values = np.array([np.r_[K.ravel(), C.ravel()] for K, C, _, _, _ in data])
        info = {"eccentricity_ratio": np.array([e for *_, e in data]),
                "journal_position_m": np.array([p for _, _, p, _, _ in data]),
                "static_load_n": np.array([np.hypot(*ld) for _, _, _, ld, _ in data]),
                "journal_load_n": np.array([ld for _, _, _, ld, _ in data]),
                "load_from": "static analysis" if spec.load_n is None else "load_n"}
        out[k] = CoefficientTable(b.name, speeds, values, spec.interpolation, spec.outside,
                                  origin="fluid_film", info=info)
    return out
