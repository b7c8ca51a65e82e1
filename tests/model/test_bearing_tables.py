"""Speed-dependent bearing coefficients: the table (interpolation, range policy, schema
errors), the short-bearing film table about its static position, and a Jeffcott rotor on a
speed-dependent support against its closed form at several speeds."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from rotor_twin.analysis.modes import complex_modes
from rotor_twin.analysis.unbalance import unbalance_response
from rotor_twin.errors import RotorFileError
from rotor_twin.faults import make_fault
from rotor_twin.io.rotor_file import parse_rotor_dict
from rotor_twin.model.assembly import build_model
from rotor_twin.model.bearings import CoefficientTable, SpeedOutOfRangeError

# --- Jeffcott rotor: a disk at midspan of a (nearly) massless Timoshenko shaft on two
# identical isotropic supports whose stiffness and damping change with speed.
E, NU, RHO_SHAFT, L, D = 2.0e11, 0.3, 1.0, 1.0, 0.05
MD, ID_DISK, ECC = 40.0, 0.2, 1e-4
K0, C0, W0 = 2.0e6, 300.0, 400.0


def support(w):
    """k(Ω), c(Ω) of each support: linear in speed (so linear and pchip tables are exact)."""
    return K0 * (1.0 + w / W0), C0 * (1.0 + 0.5 * w / W0)


TABLE_SPEEDS = np.linspace(0.0, 1200.0, 13)


def jeffcott(interpolation="pchip", outside="refuse"):
    k, c = support(TABLE_SPEEDS)
    table = {"speeds_rad_s": TABLE_SPEEDS.tolist(), "kxx": k.tolist(), "kyy": k.tolist(),
             "cxx": c.tolist(), "cyy": c.tolist(), "interpolation": interpolation,
             "outside": outside}
    data = {
        "materials": {"m": {"youngs_modulus_pa": E, "density_kg_m3": RHO_SHAFT, "poisson": NU}},
        "shafts": [{"material": "m", "segments": [{"length_m": L / 2, "od_m": D, "subdivide": 4},
                                                  {"length_m": L / 2, "od_m": D,
                                                   "subdivide": 4}]}],
        "disks": [{"node": 2, "mass_kg": MD, "diametral_kg_m2": ID_DISK}],
        "bearings": [{"name": "a", "node": 1, "table": table},
                     {"name": "b", "node": 3, "table": table}],
        "unbalances": [{"node": 2, "mr_kg_m": MD * ECC}],
        "speed": {"max_rad_s": 1200.0, "default_rad_s": 300.0},
    }
    return build_model(parse_rotor_dict(data, "jeffcott"))


def shaft_stiffness():
    """Midspan stiffness of the simply supported Timoshenko shaft:
    1/k = L³/(48 EI) + L/(4 κ G A)."""
    A, I = math.pi * D**2 / 4, math.pi * D**4 / 64  # noqa: E741
    kappa = 6 * (1 + NU) / (7 + 6 * NU)
    G = E / (2 * (1 + NU))
    return 1.0 / (L**3 / (48 * E * I) + L / (4 * kappa * G * A))


@pytest.mark.parametrize("interpolation", ["pchip", "linear"])
@pytest.mark.parametrize("w", [50.0, 275.0, 640.0, 1100.0])
def test_jeffcott_on_speed_dependent_supports_matches_closed_form(interpolation, w):
    m = jeffcott(interpolation)
    ks = shaft_stiffness()
    k, c = support(w)
    # undamped whirl of the disk: ω² = k_eq/m, 1/k_eq = 1/k_s + 1/(2 k(Ω))
    k_eq = 1.0 / (1.0 / ks + 1.0 / (2.0 * k))
    res = complex_modes(m, w, damped=False)
    assert res.natural_frequency_rad_s[0] == pytest.approx(math.sqrt(k_eq / MD), rel=2e-4)
    # unbalance: X = m e Ω² / (Z_eq − mΩ²), 1/Z_eq = 1/k_s + 1/(2 (k + iΩc))
    Z_eq = 1.0 / (1.0 / ks + 1.0 / (2.0 * (k + 1j * w * c)))
    X = MD * ECC * w**2 / (Z_eq - MD * w**2)
    for method in ("auto", "direct"):
        r = unbalance_response(m, np.array([w]), method=method)
        assert r.amplitude("2", "x")[0] == pytest.approx(abs(X), rel=3e-4)


def test_jeffcott_sweep_follows_the_support_through_its_critical_speed():
    """The critical speed where ω(Ω) = Ω with ω² = k_eq(Ω)/m: the unbalance peak of the
    table model sits there, not where the constant support at any one speed puts it."""
    m = jeffcott()
    ks = shaft_stiffness()

    def f(w):
        k = support(w)[0]
        return 1.0 / (1.0 / ks + 1.0 / (2.0 * k)) / MD - w * w

    from scipy.optimize import brentq

    w_crit = brentq(f, 10.0, 1200.0)
    speeds = np.linspace(max(10.0, w_crit - 80), w_crit + 80, 1601)
    r = unbalance_response(m, speeds)
    (s, _), = r.peaks("2", "x")
    # damped peak of a single-DOF system lies slightly above ω_n; light damping here
    assert s == pytest.approx(w_crit, rel=5e-3)
    frozen = unbalance_response(m.at_speed(300.0), speeds)
    (s_frozen, _), = frozen.peaks("2", "x")
    assert abs(s_frozen - w_crit) > 10 * abs(s - w_crit)


def test_outside_the_table_is_refused_or_held():
    m = jeffcott(outside="refuse")
    with pytest.raises(SpeedOutOfRangeError, match=r"bearing 'a'.*1300 rad/s.*0\.\.1200"):
        complex_modes(m, 1300.0)
    with pytest.raises(SpeedOutOfRangeError):
        unbalance_response(m, np.linspace(1000, 1300, 4))
    held = jeffcott(outside="hold")
    a = complex_modes(held, 1300.0).natural_frequency_rad_s
    b = complex_modes(held.at_speed(1200.0), 1300.0).natural_frequency_rad_s
    np.testing.assert_allclose(a, b, rtol=1e-12)
    assert held.at_speed(1300.0).bearing("a").K[0, 0] == pytest.approx(support(1200.0)[0])


def test_pchip_is_monotone_and_exact_at_the_points():
    speeds = np.array([100.0, 200.0, 300.0, 400.0, 600.0])
    vals = np.zeros((5, 8))
    vals[:, 0] = [1e8, 1.1e8, 3e8, 3.05e8, 3.1e8]  # a steep step, then level
    vals[:, 1] = [-2e7, 0.0, 5e7, 5e7, 5e7]  # changes sign, then flat
    t = CoefficientTable("t", speeds, vals)
    np.testing.assert_allclose(t.coefficients(speeds), vals)
    fine = np.linspace(100, 600, 2001)
    v = t.coefficients(fine)
    assert np.all(np.diff(v[:, 0]) >= -1e-6) and np.all(np.diff(v[:, 1]) >= -1e-6)
    assert v[:, 1].max() <= 5e7 * (1 + 1e-12)  # no overshoot on the flat part
    lin = CoefficientTable("t", speeds, vals, "linear")
    assert lin.coefficients(250.0)[0] == pytest.approx(0.5 * (1.1e8 + 3e8))
    # derivatives against differences
    for tab in (t, lin):
        for w in (150.0, 333.0, 550.0):
            h = 1e-3
            fd = (tab.coefficients(w + h) - tab.coefficients(w - h)) / (2 * h)
            np.testing.assert_allclose(tab.derivative(w), fd, rtol=1e-5, atol=1e-3)


def base(bearing):
    return {
        "materials": {"m": {"youngs_modulus_pa": 2e11, "density_kg_m3": 7850}},
        "shafts": [{"material": "m", "segments": [{"length_m": 1.0, "od_m": 0.1}]}],
        "bearings": [{"node": 1, "kxx": 1e8, "kyy": 1e8}, {"node": 2, **bearing}],
    }


@pytest.mark.parametrize("bearing,match", [
    ({"kxx": 1e8, "table": {"speeds_rad_s": [1, 2]}}, "give the coefficients one way"),
    ({"table": {"speeds_rad_s": [100]}}, r"bearings\[1\]\.table\.speeds_rad_s: a table needs "
                                         "two speeds"),
    ({"table": {"speeds_rad_s": [100, 50]}}, "strictly increasing"),
    ({"table": {"speeds_rad_s": [0, 50], "kxx": [1e8]}}, r"table\.kxx: 1 values for 2 speeds"),
    ({"table": {"speeds_rad_s": [0, 50], "kyy": [1e8, -1]}},
     r"table\.kyy\[1\]: direct coefficients must be >= 0"),
    ({"table": {"speeds_rad_s": [0, 50], "kxx": [1e8, "x"]}}, r"table\.kxx\[1\]: expected"),
    ({"table": {"speeds_rad_s": [0, 50], "interpolation": "cubic"}}, "pchip"),
    ({"table": {"speeds_rad_s": [0, 50], "outside": "extrapolate"}}, "refuse.*hold"),
    ({"table": {"speeds_rad_s": [0, 50], "kxz": 1}}, r"unknown key 'kxz'"),
    ({"fluid_film": {"radius_m": 0.05, "length_m": 0.04, "clearance_m": 0.06,
                     "viscosity_pa_s": 0.03, "speeds_rad_s": [100, 200]}},
     "clearance .* not smaller than the journal radius"),
    ({"fluid_film": {"radius_m": 0.05, "length_m": 0.04, "clearance_m": 1e-4,
                     "viscosity_pa_s": 0.03, "speeds_rad_s": [0, 200]}}, r"must be > 0"),
    ({"fluid_film": {"radius_m": 0.05, "length_m": 0.04, "clearance_m": 1e-4,
                     "viscosity_pa_s": 0.03, "speeds_rad_s": {"from": 10, "to": 5,
                                                              "count": 3}}}, "must exceed"),
    ({"fluid_film": {"radius_m": 0.05, "length_m": 0.04, "clearance_m": 1e-4,
                     "viscosity_pa_s": 0.03, "speeds_rad_s": [100, 200],
                     "load_direction_deg": 90}}, "give load_n with it"),
])
def test_bad_tables_are_refused_with_the_entry_named(bearing, match):
    with pytest.raises(RotorFileError, match=match):
        build_model(parse_rotor_dict(base(bearing), "bad.yaml"))


def test_film_without_load_is_refused():
    film = {"radius_m": 0.05, "length_m": 0.04, "clearance_m": 1e-4, "viscosity_pa_s": 0.03,
            "speeds_rad_s": [100, 200]}
    data = base({"fluid_film": film})
    data["gravity"] = {"acceleration_m_s2": 0.0}
    with pytest.raises(RotorFileError, match=r"bearings\[1\]\.fluid_film.*no static load"):
        build_model(parse_rotor_dict(data, "bad.yaml"))


# --- the generated film table ---------------------------------------------------------
FILM = {"radius_m": 0.1125, "length_m": 0.09, "clearance_m": 1.7e-4, "viscosity_pa_s": 0.04}


@pytest.fixture(scope="module")
def film_two_span(two_span):
    raw = copy.deepcopy(two_span_raw())
    raw["bearings"][3] = {"name": "right_outboard", "node": 29, "fluid_film": {
        **FILM, "speeds_rad_s": {"from": 200.0, "to": 1000.0, "count": 9}}}
    return build_model(parse_rotor_dict(raw, "film"))


def two_span_raw():
    from rotor_twin.io.rotor_file import yaml_load
    from rotor_twin.paths import default_case

    return yaml_load(default_case().read_text())


def test_film_table_is_the_nonlinear_film_linearised_at_the_static_equilibrium(
        film_two_span):
    """At each table speed: the journal's position is where the film's own force (the
    fault kernel, a separate implementation) holds the rest of the rotor, hanging under
    its weight on its other bearings, in equilibrium; the table's coefficients are that
    kernel's Jacobians there."""
    from rotor_twin.analysis.static import static_analysis

    m = film_two_span
    tab = m.bearing("right_outboard").table
    assert tab.origin == "fluid_film"
    rest = m.without_bearings(["right_outboard"])
    jd = np.array([m.dof_index(29, "x"), m.dof_index(29, "y")])
    inner = np.setdiff1d(np.arange(m.n_dof), jd)
    fg = m.gravity_load()
    for k, w in enumerate(tab.speeds_rad_s):
        p = tab.info["journal_position_m"][k]
        load = tab.info["static_load_n"][k]
        o = make_fault(m, "o", "oil_film", {"bearing": "right_outboard", **FILM,
                                            "load_n": 0.0})
        f, J, Jd = o.evaluate(p[None], np.zeros((1, 2)), 0.0, w)
        # the rotor with the journal held at p: the force it needs there is the film's
        K = rest.K
        q = np.zeros(m.n_dof)
        q[jd] = p
        q[inner] = np.linalg.solve(K[np.ix_(inner, inner)], fg[inner] - K[np.ix_(inner, jd)] @ p)
        need = fg[jd] - K[jd] @ q
        np.testing.assert_allclose(f[0], need, rtol=1e-8, atol=1e-8 * load)
        assert -f[0][1] == pytest.approx(load, rel=0.01)  # mostly the weight share
        Kt, Ct = tab.matrices(w)
        np.testing.assert_allclose(Kt, J[0], rtol=1e-9, atol=1e-9 * np.abs(J[0]).max())
        np.testing.assert_allclose(Ct, Jd[0], rtol=1e-9, atol=1e-9 * np.abs(Jd[0]).max())
        # and the static analysis of the rotor at that speed reacts the same load there
        st = static_analysis(m, speed_rad_s=w)
        assert st.reaction("right_outboard")[1] == pytest.approx(load, rel=2e-3)
    # more speed, less eccentricity
    assert np.all(np.diff(tab.info["eccentricity_ratio"]) < 0)


def test_film_table_with_typed_load_matches_the_fault_linearisation(two_span):
    raw = two_span_raw()
    raw["bearings"][3] = {"name": "right_outboard", "node": 29, "fluid_film": {
        **FILM, "load_n": 16000.0, "speeds_rad_s": [300.0, 500.0, 700.0]}}
    m = build_model(parse_rotor_dict(raw, "film"))
    tab = m.bearing("right_outboard").table
    o = make_fault(m, "o", "oil_film", {"bearing": "right_outboard", **FILM, "load_n": 16000.0})
    for w in (300.0, 500.0, 700.0):
        K, C = o.linearised(w)
        Kt, Ct = tab.matrices(w)
        np.testing.assert_allclose(Kt, K, rtol=1e-9, atol=1e-9 * np.abs(K).max())
        np.testing.assert_allclose(Ct, C, rtol=1e-9, atol=1e-9 * np.abs(C).max())


# the shaft is nearly massless (ρ = 1 kg/m³): its few retained modes are far above what
# the step resolves, harmless for average-acceleration Newmark (unconditionally stable)
@pytest.mark.filterwarnings("ignore::rotor_twin.errors.TimeStepWarning")
def test_time_domain_at_constant_speed_uses_the_bearings_at_that_speed():
    """Newmark on the Jeffcott rotor at a constant speed: the steady orbit is the closed
    form with the support at that speed; after a ramp the integrator has followed the
    tables to the new speed (tests/model/test_speed_following.py: the same for the twin)."""
    from rotor_twin.errors import UserError
    from rotor_twin.solvers.time_response import simulate

    m = jeffcott()
    w = 640.0
    ks = shaft_stiffness()
    k, c = support(w)
    Z_eq = 1.0 / (1.0 / ks + 1.0 / (2.0 * (k + 1j * w * c)))
    X = MD * ECC * w**2 / (Z_eq - MD * w**2)
    T = 2 * np.pi / w
    r = simulate(m, w, 300 * T, nodes=["2"], n_modes=None, steps_per_rev=200)
    sel = r.t > r.t[-1] - 150 * T + 1e-12  # whole periods: the 1× line by projection
    X_nm = 2 * np.mean(r.outputs[sel, 0] * np.exp(-1j * w * r.t[sel]))
    assert abs(X_nm) == pytest.approx(abs(X), rel=1e-2)
    # ramp 300 -> 640 rad/s in 0.17 s, then 150 periods at 640: the same closed form
    r = simulate(m, 300.0, 0.17 + 300 * T, ramp_to=w, ramp_rate=2000.0, nodes=["2"],
                 n_modes=2, steps_per_rev=200)
    sel = r.t > r.t[-1] - 150 * T + 1e-12
    X_nm = 2 * np.mean(r.outputs[sel, 0] * np.exp(-1j * r.theta[sel, 0]))
    assert abs(X_nm) == pytest.approx(abs(X), rel=1e-2)
    with pytest.raises(UserError, match="reference method runs speed-dependent bearings"):
        simulate(m, 300.0, 0.1, ramp_to=400.0, ramp_rate=100.0, method="reference")
    with pytest.raises(SpeedOutOfRangeError, match="outside its coefficient table"):
        simulate(m, 300.0, 0.1, ramp_to=1300.0, ramp_rate=100.0)
