"""Tapered Timoshenko elements (against a finely stepped shaft), free-free beams (against
the analytic free-free frequencies) and mass-proportional damping on the shaft elements
only."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg as sla
from rotor_twin.analysis.campbell import campbell
from rotor_twin.analysis.modes import complex_modes
from rotor_twin.analysis.unbalance import unbalance_response
from rotor_twin.errors import UserError
from rotor_twin.io.rotor_file import parse_rotor_dict
from rotor_twin.model.assembly import build_model

E, NU, RHO = 2.1e11, 0.3, 7800.0
MAT = {"s": {"youngs_modulus_pa": E, "density_kg_m3": RHO, "poisson": NU}}


def undamped(m, count):
    """Lowest distinct undamped frequencies at rest (rad/s), each x/y pair once."""
    w2 = sla.eigh(m.K, m.M, eigvals_only=True, subset_by_index=[0, 2 * count + 1])
    w = np.sqrt(np.maximum(w2, 0.0))
    return w[::2][:count]


L_T, OD0, OD1, ID_T = 1.2, 0.12, 0.06, 0.03


def conical(n_el):
    seg = {"length_m": L_T, "od_m": OD0, "od_end_m": OD1, "id_m": ID_T, "subdivide": n_el}
    return build_model(parse_rotor_dict({
        "materials": MAT, "shafts": [{"material": "s", "segments": [seg]}],
        "disks": [{"node": 2, "mass_kg": 6.0, "diametral_kg_m2": 0.02, "polar_kg_m2": 0.04}],
        "bearings": [{"node": 1, "kxx": 5e7, "kyy": 5e7}, {"node": 2, "kxx": 5e7, "kyy": 5e7}],
    }, "conical"))


def stepped(n_el):
    """The same shaft as n_el uniform steps, each at its mid-length diameter."""
    segs = [{"length_m": L_T / n_el, "od_m": OD0 + (OD1 - OD0) * (k + 0.5) / n_el,
             "id_m": ID_T} for k in range(n_el)]
    return build_model(parse_rotor_dict({
        "materials": MAT, "shafts": [{"material": "s", "segments": segs}],
        "disks": [{"node": n_el + 1, "mass_kg": 6.0, "diametral_kg_m2": 0.02,
                   "polar_kg_m2": 0.04}],
        "bearings": [{"node": 1, "kxx": 5e7, "kyy": 5e7},
                     {"node": n_el + 1, "kxx": 5e7, "kyy": 5e7}],
    }, "stepped"))


def test_tapered_element_converges_to_a_finely_stepped_shaft(monkeypatch):
    """Four x/y pairs of a conical hollow shaft with a disk: the tapered elements
    converge (second order, as the uniform element does on this rotor) to the limit of
    finely stepped shafts (Richardson-extrapolated from 200 and 400 steps), and beat a
    stepped shaft with as many elements."""
    # the 400-element reference is above the default DOF budget
    monkeypatch.setenv("ROTOR_TWIN_MAX_DOF", "2000")
    s200, s400 = undamped(stepped(200), 4), undamped(stepped(400), 4)
    ref = s400 + (s400 - s200) / 3
    errs = {n: np.abs(undamped(conical(n), 4) / ref - 1.0).max() for n in (4, 8, 16, 32)}
    assert errs[32] < 2e-4
    for a, b in ((4, 8), (8, 16), (16, 32)):
        assert errs[a] / errs[b] > 3.0
    for n in (8, 16):
        assert np.abs(undamped(stepped(n), 4) / ref - 1.0).max() > 1.5 * errs[n]
    # statics are exact with one element: a tapered cantilever's tip deflection
    from rotor_twin.model.elements import Material, _planar_matrices_tapered, section_properties
    from scipy.integrate import quad

    mat = Material("s", E, RHO, NU)
    _, _, kb = _planar_matrices_tapered(L_T, (OD0, OD1), (ID_T, ID_T), mat, shear=False)

    def EI(z):
        return E * section_properties(OD0 + (OD1 - OD0) * z / L_T, ID_T)[1]

    exact = quad(lambda z: (L_T - z) ** 2 / EI(z), 0, L_T, epsrel=1e-13)[0]
    assert np.linalg.solve(kb[2:, 2:], [1.0, 0.0])[0] == pytest.approx(exact, rel=1e-10)
    # mass: a frustum with a bore, exactly
    m = conical(3)
    mass = RHO * math.pi / 4 * L_T * ((OD0**2 + OD0 * OD1 + OD1**2) / 3 - ID_T**2)
    assert m.total_mass_kg == pytest.approx(mass + 6.0, rel=1e-12)


def test_tapered_schema_errors():
    from rotor_twin.errors import RotorFileError

    seg = {"length_m": 1.0, "od_m": 0.1, "od_end_m": 0.04, "id_m": 0.05}
    with pytest.raises(RotorFileError, match=r"segments\[0\]\.id_end_m: inner diameter "):
        build_model(parse_rotor_dict({"materials": MAT, "shafts": [
            {"material": "s", "segments": [seg]}]}, "bad"))


def free_beam(L, D, n_el):
    return build_model(parse_rotor_dict({
        "materials": MAT,
        "shafts": [{"material": "s", "segments": [{"length_m": L, "od_m": D,
                                                   "subdivide": n_el}]}]}, "free"))


def test_free_free_beam_against_the_analytic_frequencies():
    L, D = 2.0, 0.01
    m = free_beam(L, D, 80)
    assert not m.held
    A, I = math.pi * D**2 / 4, math.pi * D**4 / 64  # noqa: E741
    beta_l = np.array([4.730040745, 7.853204624, 10.99560784])
    expected = beta_l**2 * math.sqrt(E * I / (RHO * A * L**4))
    res = complex_modes(m, 0.0)
    w = res.natural_frequency_rad_s
    assert w.size >= 6
    np.testing.assert_allclose(w[:6:2], expected, rtol=1e-3)  # Euler–Bernoulli, < 0.1 %
    np.testing.assert_allclose(w[1:6:2], expected, rtol=1e-3)  # the y plane
    assert w[0] > 0.5 * expected[0]  # the rigid-body modes are left out
    # spinning: gyroscopic splitting, no rigid-body precession in the list
    cr = campbell(m, np.linspace(0.0, 200.0, 5), n_modes=4)
    np.testing.assert_allclose(cr.natural_frequency_rad_s[0, :4:2], expected[:2], rtol=1e-3)


def test_free_free_rotor_refuses_forced_response_and_time_domain():
    from rotor_twin.solvers.time_response import simulate

    m = free_beam(1.0, 0.05, 10)
    with pytest.raises(UserError, match="free-free rotor.*unbalance response needs supports"):
        unbalance_response(m, np.linspace(0, 100, 3))
    with pytest.raises(UserError, match="free-free rotor"):
        simulate(m, 100.0, 0.01)


def test_a_rotor_with_too_few_bearings_is_still_refused():
    from rotor_twin.errors import RotorFileError

    with pytest.raises(RotorFileError, match="not held.*free-free"):
        build_model(parse_rotor_dict({
            "materials": MAT, "bearings": [{"node": 1, "kxx": 1e8, "kyy": 1e8}],
            "shafts": [{"material": "s", "segments": [{"length_m": 1.0, "od_m": 0.05}]}]},
            "one"))


def jeffcott(alpha_mass):
    return build_model(parse_rotor_dict({
        "materials": MAT,
        "shafts": [{"material": "s", "segments": [{"length_m": 0.5, "od_m": 0.04,
                                                   "subdivide": 4}] * 2}],
        "disks": [{"node": 2, "mass_kg": 60.0, "diametral_kg_m2": 0.5, "polar_kg_m2": 1.0}],
        "bearings": [{"node": 1, "kxx": 1e9, "kyy": 1e9}, {"node": 3, "kxx": 1e9, "kyy": 1e9}],
        "damping": {"alpha0": 4.0, "alpha0_mass": alpha_mass},
    }, "jeffcott"))


def test_alpha0_on_the_shaft_elements_only():
    full, shaft = jeffcott("all"), jeffcott("shaft")
    # C = alpha0 · (sum of the shaft elements' mass matrices), assembled here anew
    Ms = np.zeros_like(full.M)
    for el in shaft.elements:
        Ms[np.ix_(el.dofs, el.dofs)] += el.M
    np.testing.assert_allclose(shaft.C, 4.0 * Ms, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(full.C, 4.0 * full.M, rtol=1e-13, atol=1e-12)
    # alpha0 M is proportional damping: ζ = α/(2ω) exactly at rest
    r = complex_modes(full, 0.0)
    np.testing.assert_allclose(r.damping_ratio[:2], 4.0 / (2 * r.undamped_frequency_rad_s[:2]),
                               rtol=1e-9)
    # the disk carries most of the first mode's kinetic energy: shaft-only alpha damps it
    # several times less (the peer's per-element alpha)
    zs = complex_modes(shaft, 0.0).damping_ratio[0]
    assert r.damping_ratio[0] / zs > 4.0


def test_alpha0_mass_schema():
    from rotor_twin.errors import RotorFileError

    with pytest.raises(RotorFileError, match=r"damping\.alpha0_mass: expected all .* or shaft"):
        build_model(parse_rotor_dict({
            "materials": MAT, "damping": {"alpha0": 1.0, "alpha0_mass": "disks"},
            "shafts": [{"material": "s", "segments": [{"length_m": 1.0, "od_m": 0.05}]}]},
            "x"))
