"""Static analysis under gravity against beam theory and statics by hand: a simply
supported and an overhung uniform beam (reactions, deflection, shear, bending moment),
a two-bearing rotor with disks, a tapered segment and an overhung disk (reactions from
the moment balance), and the oil film's static load taken from it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rotor_twin.analysis.static import static_analysis
from rotor_twin.errors import UserError
from rotor_twin.faults import make_fault
from rotor_twin.io.rotor_file import parse_rotor_dict
from rotor_twin.model.assembly import build_model

E, NU, RHO, G0 = 2.0e11, 0.3, 7850.0, 9.80665
KB = 1e15  # supports rigid next to the beam (deflection there ~1e-12 of the span's)


def beam(L, D, supports, n_el=40, gravity=None):
    """A uniform beam of length L on point supports at the given z (m); nodes at every
    support (segments split there)."""
    cuts = sorted({0.0, L, *supports})
    segs = [{"length_m": b - a, "od_m": D, "subdivide": max(1, round(n_el * (b - a) / L))}
            for a, b in zip(cuts, cuts[1:], strict=False)]
    data = {"materials": {"s": {"youngs_modulus_pa": E, "density_kg_m3": RHO, "poisson": NU}},
            "shafts": [{"material": "s", "segments": segs}],
            "bearings": [{"name": f"s{k}", "node": cuts.index(z) + 1, "kxx": KB, "kyy": KB}
                         for k, z in enumerate(supports)]}
    if gravity is not None:
        data["gravity"] = gravity
    return build_model(parse_rotor_dict(data, "beam"))


def section(D):
    A, I = math.pi * D**2 / 4, math.pi * D**4 / 64  # noqa: E741
    kappa = 6 * (1 + NU) / (7 + 6 * NU)  # Cowper, solid circle
    return A, I, kappa * E / (2 * (1 + NU)) * A


def along(res, z, plane=1):
    """Moment and shear at station z (first sample there)."""
    i = int(np.argmin(np.abs(res.z_m - z)))
    return res.moment_n_m[i, plane], res.shear_n[i, plane]


def test_simply_supported_beam_against_beam_theory():
    L, D = 3.0, 0.12
    m = beam(L, D, [0.0, L])
    r = static_analysis(m)
    A, I, kGA = section(D)  # noqa: E741
    q = RHO * A * G0
    assert r.weight_n[1] == pytest.approx(-q * L, rel=1e-12)
    for name in ("s0", "s1"):
        np.testing.assert_allclose(r.reaction(name), [0.0, q * L / 2], rtol=1e-9, atol=1e-9)
    # mid-span: M = qL²/8 (sagging), deflection 5qL⁴/(384EI) + qL²/(8κGA)
    mid = r.deflection(m.node_labels[len(m.node_labels) // 2])
    assert -mid[1] == pytest.approx(5 * q * L**4 / (384 * E * I) + q * L**2 / (8 * kGA),
                                    rel=1e-6)
    assert r.max_moment[0] == pytest.approx(q * L**2 / 8, rel=1e-9)
    assert r.max_moment[1] == pytest.approx(L / 2, abs=1e-9)
    # the whole diagram: M(z) = q z (L − z)/2, V(z) = q (L/2 − z)
    z = r.z_m
    np.testing.assert_allclose(r.moment_n_m[:, 1], q * z * (L - z) / 2, atol=1e-9 * q * L**2)
    np.testing.assert_allclose(r.shear_n[:, 1], q * (L / 2 - z), atol=1e-9 * q * L)
    np.testing.assert_allclose(r.moment_n_m[:, 0], 0.0, atol=1e-9)


def test_overhung_beam_against_beam_theory_with_gravity_along_x():
    """Supports at z = 0 and z = a, free overhang b: R_B = qL²/(2a), M_B = −q b²/2,
    tip deflection by the unit-load method (bending and shear)."""
    a, b, D = 2.0, 0.8, 0.1
    L = a + b
    m = beam(L, D, [0.0, a], n_el=56, gravity={"direction_deg": 0.0})
    r = static_analysis(m)
    A, I, kGA = section(D)  # noqa: E741
    q = RHO * A * G0
    RB = q * L**2 / (2 * a)
    RA = q * L - RB
    np.testing.assert_allclose(r.reaction("s1"), [-RB, 0.0], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(r.reaction("s0"), [-RA, 0.0], rtol=1e-9, atol=1e-9)
    # gravity along +x: the load is +x, sagging for the x plane means M_x < 0 at B
    MB, _ = along(r, a, plane=0)
    assert MB == pytest.approx(q * b**2 / 2, rel=1e-9)  # hogging under a +x load
    # tip deflection along +x: bending q b (3b³ + 4ab² − a³)/(24EI), plus shear
    # ∫ V v /(κGA) with the unit-tip-load shear v = −b/a (span), 1 (overhang)
    z1 = np.linspace(0, a, 20001)
    z2 = np.linspace(a, L, 20001)
    shear = (np.trapezoid((RA - q * z1) * (-b / a), z1)
             + np.trapezoid((RA + RB - q * z2) * 1.0, z2)) / kGA
    tip = q * b * (3 * b**3 + 4 * a * b**2 - a**3) / (24 * E * I) + shear
    assert r.deflection(m.node_labels[-1])[0] == pytest.approx(tip, rel=1e-6)
    np.testing.assert_allclose(r.displacement[:, 1], 0.0, atol=1e-18)


def two_bearing_rotor(extra=None):
    data = {
        "materials": {"s": {"youngs_modulus_pa": E, "density_kg_m3": RHO, "poisson": NU}},
        "shafts": [{"material": "s", "segments": [
            {"length_m": 0.3, "od_m": 0.08},                      # 1-2, overhang
            {"length_m": 0.5, "od_m": 0.12, "subdivide": 3},      # 2-3
            {"length_m": 0.4, "od_m": 0.15, "id_m": 0.05, "subdivide": 2},  # 3-4 hollow
            {"length_m": 0.6, "od_m": 0.12, "od_end_m": 0.07, "id_m": 0.02,
             "subdivide": 4},                                     # 4-5 tapered
            {"length_m": 0.2, "od_m": 0.07}]}],                   # 5-6, overhang
        "disks": [{"node": 1, "mass_kg": 35.0, "diametral_kg_m2": 0.4},
                  {"node": 3, "mass_kg": 80.0, "diametral_kg_m2": 1.1}],
        "bearings": [{"name": "A", "node": 2, "kxx": 3e8, "kyy": 5e8},
                     {"name": "B", "node": 5, "kxx": 2e8, "kyy": 2e8, "kxy": 1e7}],
    }
    data.update(extra or {})
    return build_model(parse_rotor_dict(data, "rotor"))


def hand_statics():
    """Weights (N) and their stations (m) typed in from the geometry: cylinders at their
    mid-length, the hollow frustum at its centroid; disks at their nodes."""
    def cyl(z0, L, od, id_=0.0):
        return RHO * math.pi / 4 * (od**2 - id_**2) * L * G0, z0 + L / 2

    def frustum(z0, L, od0, od1, id_):
        # outer cone minus inner cylinder: mass and centroid by integration of A(z)
        zz = np.linspace(0, L, 200001)
        A = math.pi / 4 * ((od0 + (od1 - od0) * zz / L) ** 2 - id_**2)
        mass = np.trapezoid(A, zz)
        return RHO * mass * G0, z0 + np.trapezoid(A * zz, zz) / mass

    parts = [cyl(0.0, 0.3, 0.08), cyl(0.3, 0.5, 0.12), cyl(0.8, 0.4, 0.15, 0.05),
             frustum(1.2, 0.6, 0.12, 0.07, 0.02), cyl(1.8, 0.2, 0.07),
             (35.0 * G0, 0.0), (80.0 * G0, 0.8)]
    W = sum(w for w, _ in parts)
    zA, zB = 0.3, 1.8
    RB = sum(w * (z - zA) for w, z in parts) / (zB - zA)
    return W, W - RB, RB


def test_two_bearing_rotor_reactions_against_statics_by_hand():
    m = two_bearing_rotor()
    r = static_analysis(m)
    W, RA, RB = hand_statics()
    assert -r.weight_n[1] == pytest.approx(W, rel=1e-9)
    np.testing.assert_allclose(r.reaction("A"), [0.0, RA], rtol=1e-8, atol=1e-6)
    # bearing B is cross-coupled (kxy): it pushes along y only, so the shaft moves in x
    np.testing.assert_allclose(r.reaction("B"), [0.0, RB], rtol=1e-8, atol=1e-6)
    # moment at a bearing from the overhang: the disk and the overhang's own weight
    MA, _ = along(r, 0.3)
    w_over = RHO * math.pi / 4 * 0.08**2 * 0.3 * G0
    assert MA == pytest.approx(-(35.0 * G0 * 0.3 + w_over * 0.15), rel=1e-8)
    # shear jumps by the reaction at A and by the disk's weight at node 3
    iA = np.nonzero(np.isclose(r.z_m, 0.3))[0]
    assert r.shear_n[iA[-1], 1] - r.shear_n[iA[0], 1] == pytest.approx(RA, rel=1e-8)
    i3 = np.nonzero(np.isclose(r.z_m, 0.8))[0]
    assert r.shear_n[i3[-1], 1] - r.shear_n[i3[0], 1] == pytest.approx(-80.0 * G0, rel=1e-8)
    # free ends carry no shear or moment
    for i in (0, -1):
        assert abs(r.moment_n_m[i, 1]) < 1e-6 * abs(MA)
    assert abs(r.shear_n[-1, 1]) < 1e-6 * RB


def test_oil_film_load_comes_from_the_static_analysis_with_an_override():
    m = two_bearing_rotor()
    _, _, RB = hand_statics()
    film = {"bearing": "B", "radius_m": 0.035, "length_m": 0.03, "clearance_m": 5e-5,
            "viscosity_pa_s": 0.02}
    o = make_fault(m, "o", "oil_film", film)
    np.testing.assert_allclose(o.load_vector(), [0.0, -RB], rtol=1e-8, atol=1e-6)
    o2 = make_fault(m, "o", "oil_film", {**film, "load_n": 1000.0})
    np.testing.assert_allclose(o2.load_vector(), [0.0, -1000.0], atol=1e-9)
    o3 = make_fault(m, "o", "oil_film", {**film, "load_n": 1000.0, "load_direction_deg": 0})
    np.testing.assert_allclose(o3.load_vector(), [1000.0, 0.0], atol=1e-9)
    # gravity along +x in the file: the film carries the reaction along x
    mx = two_bearing_rotor({"gravity": {"direction_deg": 0.0, "acceleration_m_s2": 3.0}})
    ox = make_fault(mx, "o", "oil_film", film)
    np.testing.assert_allclose(ox.load_vector(), [RB * 3.0 / G0, 0.0], rtol=1e-8, atol=1e-6)


def test_free_free_rotor_is_refused_with_a_clear_message():
    data = {"materials": {"s": {"youngs_modulus_pa": E, "density_kg_m3": RHO}},
            "shafts": [{"material": "s", "segments": [{"length_m": 1.0, "od_m": 0.1}]}]}
    m = build_model(parse_rotor_dict(data, "free"))
    with pytest.raises(UserError, match="free-free rotor.*static analysis needs supports"):
        static_analysis(m)


def test_gravity_schema_errors():
    from rotor_twin.errors import RotorFileError

    with pytest.raises(RotorFileError, match=r"gravity: unknown key 'g'"):
        two_bearing_rotor({"gravity": {"g": 9.8}})
    with pytest.raises(RotorFileError, match=r"gravity\.acceleration_m_s2: must be >= 0"):
        two_bearing_rotor({"gravity": {"acceleration_m_s2": -1}})
