"""Undamped critical speed map against a Jeffcott rotor's closed form and against the
Campbell diagram's critical speeds of the rotor rebuilt on springs of that stiffness."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from rotor_twin.analysis.campbell import campbell
from rotor_twin.analysis.critical_map import critical_speed_map
from rotor_twin.io.rotor_file import parse_rotor_dict, yaml_load
from rotor_twin.model.assembly import build_model
from rotor_twin.paths import default_case

E, NU, L, D, MD = 2.0e11, 0.3, 1.0, 0.05, 40.0


def jeffcott():
    return build_model(parse_rotor_dict({
        "materials": {"m": {"youngs_modulus_pa": E, "density_kg_m3": 1.0, "poisson": NU}},
        "shafts": [{"material": "m", "segments": [{"length_m": L / 2, "od_m": D,
                                                   "subdivide": 4}] * 2}],
        "disks": [{"node": 2, "mass_kg": MD, "diametral_kg_m2": 0.2}],
        "bearings": [{"name": "a", "node": 1, "kxx": 1e7, "kyy": 1e7},
                     {"name": "b", "node": 3, "kxx": 1e7, "kyy": 1e7}]}, "jeffcott"))


def test_jeffcott_critical_speed_against_closed_form():
    k = np.logspace(5, 10, 21)
    cm = critical_speed_map(jeffcott(), k, count=1)
    A, I = math.pi * D**2 / 4, math.pi * D**4 / 64  # noqa: E741
    kappa = 6 * (1 + NU) / (7 + 6 * NU)
    ks = 1.0 / (L**3 / (48 * E * I) + L / (4 * kappa * E / (2 * (1 + NU)) * A))
    expected = np.sqrt(1.0 / (1.0 / ks + 1.0 / (2 * k)) / MD)
    np.testing.assert_allclose(cm.critical_speeds_rad_s[:, 0], expected, rtol=2e-4)
    # the file's springs (1e7 N/m, a vertical line) cross the first line at its value
    x = [c for c in cm.crossings if c["mode"] == 1 and c["bearing"] == "a"]
    assert x and x[0]["speed_rad_s"] == pytest.approx(
        math.sqrt(1.0 / (1.0 / ks + 1.0 / 2e7) / MD), rel=2e-3)


def test_map_equals_campbell_critical_speeds_of_the_rebuilt_rotor():
    """Two-span rotor (gyroscopic): at k = 3e8 N/m on all four bearings the map's forward
    critical speeds are the Campbell diagram's forward 1× critical speeds."""
    base = yaml_load(default_case().read_text())
    cm = critical_speed_map(build_model(parse_rotor_dict(base, "two_span")),
                            np.array([1e7, 3e8, 1e10]), count=2)
    d = copy.deepcopy(base)
    for b in d["bearings"]:
        b["kxx"] = b["kyy"] = 3e8
    m = build_model(parse_rotor_dict(d, "rebuilt"))
    cr = campbell(m, np.linspace(0.0, 1000.0, 21), n_modes=6)
    fw = sorted(c.speed_rad_s for c in cr.critical_speeds if c.whirl == "forward")
    np.testing.assert_allclose(cm.critical_speeds_rad_s[1], fw[:2], rtol=1e-6)
    bw = sorted(c.speed_rad_s for c in cr.critical_speeds if c.whirl == "backward")
    np.testing.assert_allclose(cm.backward_rad_s[1, :2], bw[:2], rtol=1e-6)
    # stiffer supports, higher critical speeds
    assert np.all(np.diff(cm.critical_speeds_rad_s[:, 0]) > 0)


def test_speed_dependent_bearing_curve_crossing_is_its_critical_speed():
    """A bearing table's curve (k(Ω), Ω) crosses the map's line where the rotor on that
    bearing runs at its own critical speed (checked with the Campbell diagram of the
    rotor with the table)."""
    d = yaml_load(default_case().read_text())
    speeds = np.linspace(100.0, 1000.0, 10)
    kk = (5e7 + 4e8 * speeds / 1000.0).tolist()
    for b in d["bearings"]:
        b.pop("kxx"), b.pop("kyy")
        b["table"] = {"speeds_rad_s": speeds.tolist(), "kxx": kk, "kyy": kk,
                      "interpolation": "linear"}
    m = build_model(parse_rotor_dict(d, "tables"))
    cm = critical_speed_map(m, np.logspace(7, 10, 121), count=1)
    x = [c for c in cm.crossings if c["mode"] == 1]
    assert len(x) == 8  # four tables, kxx and kyy each (isotropic: all the same)
    assert max(c["speed_rad_s"] for c in x) - min(c["speed_rad_s"] for c in x) < 1e-9
    cr = campbell(m, np.linspace(100.0, 1000.0, 37), n_modes=2)
    fw = min(c.speed_rad_s for c in cr.critical_speeds if c.whirl == "forward")
    assert x[0]["speed_rad_s"] == pytest.approx(fw, rel=2e-3)
