"""Linear analyses of a rotor on speed-dependent bearings against the same rotor rebuilt
at each speed with constant coefficients (typed into a rotor file there), and the
undamped-frequency pairing of damped modes."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from rotor_twin.analysis.campbell import campbell
from rotor_twin.analysis.modes import complex_modes
from rotor_twin.analysis.unbalance import unbalance_response
from rotor_twin.io.rotor_file import parse_rotor_dict, yaml_load
from rotor_twin.model.assembly import build_model
from rotor_twin.model.bearings import COEFFICIENT_NAMES
from rotor_twin.paths import default_case

SPEEDS = np.array([100.0, 250.0, 400.0, 550.0, 700.0, 850.0, 1000.0])


def raw():
    return yaml_load(default_case().read_text())


def table_values():
    """A cross-coupled bearing whose coefficients change strongly with speed (a fluid-film
    bearing's trend: stiffening, kxy growing, damping falling)."""
    s = SPEEDS / 1000.0
    return {"kxx": 2e8 + 6e8 * s, "kyy": 4e8 + 5e8 * s, "kxy": 1.5e8 * s, "kyx": -2.5e8 * s,
            "cxx": 4e5 * (1.2 - s), "cyy": 5e5 * (1.2 - s), "cxy": -3e4 * s, "cyx": -3e4 * s}


def table_case():
    d = raw()
    d["bearings"][3] = {"name": "right_outboard", "node": 29, "table": {
        "speeds_rad_s": SPEEDS.tolist(), "interpolation": "linear",
        **{k: v.tolist() for k, v in table_values().items()}}}
    return d


def rebuilt_at(speed: float):
    """The rotor with constant coefficients at ``speed``: the table interpolated here,
    independently (np.interp), and typed into a rotor file."""
    d = raw()
    vals = {k: float(np.interp(speed, SPEEDS, v)) for k, v in table_values().items()}
    d["bearings"][3] = {"name": "right_outboard", "node": 29, **vals}
    return build_model(parse_rotor_dict(d, "rebuilt"))


@pytest.fixture(scope="module")
def table_model():
    return build_model(parse_rotor_dict(table_case(), "table"))


def test_campbell_with_a_bearing_table_matches_the_rotor_rebuilt_at_each_speed(table_model):
    speeds = np.linspace(100.0, 1000.0, 10)
    for damped in (False, True):
        cr = campbell(table_model, speeds, n_modes=6, damped=damped, refine=False)
        for i, w in enumerate(speeds):
            ref = complex_modes(rebuilt_at(w), w, damped=damped, with_undamped=False)
            # each tracked mode is one of the rebuilt rotor's modes (tracking keeps a
            # mode's identity through crossings, so the set need not be the lowest six)
            for wn, z in zip(cr.natural_frequency_rad_s[i], cr.damping_ratio[i],
                             strict=True):
                k = int(np.argmin(np.abs(ref.natural_frequency_rad_s - wn)))
                assert ref.natural_frequency_rad_s[k] == pytest.approx(wn, rel=1e-9)
                assert ref.damping_ratio[k] == pytest.approx(z, abs=1e-9)
            np.testing.assert_allclose(np.sort(cr.natural_frequency_rad_s[i])[:4],
                                       ref.natural_frequency_rad_s[:4], rtol=1e-9)


def test_critical_speeds_with_a_bearing_table(table_model):
    """A critical speed: the tracked frequency equals the speed, on the rotor whose
    bearing is at that speed."""
    cr = campbell(table_model, np.linspace(100.0, 1000.0, 19), n_modes=4)
    assert cr.critical_speeds
    for c in cr.critical_speeds:
        res = complex_modes(rebuilt_at(c.speed_rad_s), c.speed_rad_s, damped=False)
        assert np.min(np.abs(res.natural_frequency_rad_s - c.speed_rad_s)) < 1e-5 * c.speed_rad_s


def test_unbalance_with_a_bearing_table_matches_the_rebuilt_rotor(table_model):
    speeds = np.linspace(100.0, 1000.0, 46)
    r = unbalance_response(table_model, speeds)
    assert r.method == "modal"
    for k in (0, 7, 20, 33, 45):
        w = speeds[k]
        ref = unbalance_response(rebuilt_at(w), np.array([w]), method="direct")
        np.testing.assert_allclose(r.response[:, k], ref.response[:, 0], rtol=1e-8,
                                   atol=1e-10 * np.abs(ref.response).max())


def test_undamped_frequencies_pair_with_their_modes_when_damping_is_on():
    """With fully proportional damping (C = β0 K, bearings included) the damped modes at
    rest keep the undamped shapes and |λ| = ω: every mode's undamped frequency must equal
    its own |λ| (mis-paired, degenerate x/y pairs gave a neighbour's frequency)."""
    d = raw()
    d["damping"] = {"beta0": 1e-4, "include_bearings": True}
    m = build_model(parse_rotor_dict(d, "proportional"))
    r = complex_modes(m, 0.0)
    n = min(r.n_modes, 16)
    np.testing.assert_allclose(r.undamped_frequency_rad_s[:n], r.natural_frequency_rad_s[:n],
                               rtol=1e-8)
    # the file's β0 = 1e-3 on the shaft only: each undamped pair appears twice, in order
    m2 = build_model(parse_rotor_dict(raw(), "two_span"))
    r2 = complex_modes(m2, 0.0)
    und = complex_modes(m2, 0.0, damped=False).natural_frequency_rad_s
    np.testing.assert_allclose(r2.undamped_frequency_rad_s[:8], und[:8], rtol=1e-9)


def test_coefficient_names_cover_the_schema():
    assert COEFFICIENT_NAMES == ("kxx", "kxy", "kyx", "kyy", "cxx", "cxy", "cyx", "cyy")
    d = copy.deepcopy(table_case())
    assert set(d["bearings"][3]["table"]) >= set(COEFFICIENT_NAMES)
