"""Unbalance response of Jeffcott-like rotors against closed forms.

A disk at midspan of a light, symmetric shaft: its translation decouples from
tilt, so the shaft is a spring k = 1/(L³/48EI + L/4κGA + 1/2k_b) (bending,
shear and the two bearings in series) and x = u Ω² e^{iφ}/(k − mΩ² + icΩ).
"""

from __future__ import annotations

import numpy as np
import pytest
from rotor_twin.analysis.unbalance import major_semi_axis, unbalance_response
from rotor_twin.io.rotor_file import parse_rotor_dict
from rotor_twin.model.assembly import build_model

E, NU, L, OD, KB = 2.0e11, 0.3, 0.8, 0.03, 5.0e7


def shaft_k() -> float:
    A, Iz = np.pi / 4 * OD**2, np.pi / 64 * OD**4
    kGA = 6 * (1 + NU) / (7 + 6 * NU) * E / (2 * (1 + NU)) * A
    return 1.0 / (L**3 / (48 * E * Iz) + L / (4 * kGA) + 1.0 / (2 * KB))


def jeffcott_shaft(name: str, rotor: str, first: int, mass: float, damper: float,
                   mr: float, phase_deg: float):
    shaft = {"name": name, "rotor": rotor, "first_node": first, "material": "light",
             "segments": [{"length_m": L / 2, "od_m": OD, "subdivide": 3},
                          {"length_m": L / 2, "od_m": OD, "subdivide": 3}]}
    disk = {"node": first + 1, "mass_kg": mass, "polar_kg_m2": 0.02, "diametral_kg_m2": 0.01}
    bearings = [{"name": f"{name}_a", "node": first, "kxx": KB, "kyy": KB},
                {"name": f"{name}_b", "node": first + 2, "kxx": KB, "kyy": KB},
                {"name": f"{name}_damper", "node": first + 1, "cxx": damper, "cyy": damper}]
    unb = {"node": first + 1, "mr_kg_m": mr, "phase_deg": phase_deg}
    return shaft, disk, bearings, unb


def build(parts, rotors, extra_bearings=()):
    data = {"materials": {"light": {"youngs_modulus_pa": E, "density_kg_m3": 1.0,
                                    "poisson": NU}},
            "rotors": rotors, "shafts": [], "disks": [], "bearings": [], "unbalances": [],
            "speed": {"max_rad_s": 5000.0}}
    for s, d, b, u in parts:
        data["shafts"].append(s)
        data["disks"].append(d)
        data["bearings"] += b
        data["unbalances"].append(u)
    data["bearings"] += list(extra_bearings)
    return build_model(parse_rotor_dict(data, "jeffcott"))


@pytest.mark.parametrize("method", ["modal", "direct"])
def test_single_jeffcott_amplitude_and_phase(method):
    m, c, u, ph = 12.0, 150.0, 2e-4, 30.0
    model = build([jeffcott_shaft("s", "r", 1, m, c, u, ph)], [{"name": "r"}])
    k = shaft_k()
    wn = np.sqrt(k / m)
    speeds = np.linspace(0.0, 3 * wn, 301)
    res = unbalance_response(model, speeds, method=method)
    assert res.method == method
    X, Y = res.component(2)
    ref = u * speeds**2 * np.exp(1j * np.radians(ph)) / (k - m * speeds**2 + 1j * c * speeds)
    amp_ref = u * speeds**2 / np.sqrt((k - m * speeds**2) ** 2 + (c * speeds) ** 2)
    np.testing.assert_allclose(np.abs(X), amp_ref, rtol=1e-3, atol=1e-3 * amp_ref.max())
    np.testing.assert_allclose(X, ref, rtol=1e-3, atol=1e-3 * amp_ref.max())
    np.testing.assert_allclose(Y, -1j * ref, rtol=1e-3, atol=1e-3 * amp_ref.max())  # forward
    assert np.allclose(res.amplitude(2, "major"), np.abs(X), rtol=1e-9)
    # the peak of a Jeffcott rotor: Ω = ωn / sqrt(1 − 2ζ²)
    zeta = c / (2 * np.sqrt(k * m))
    (s_pk, a_pk), = res.peaks(2, "x")
    assert s_pk == pytest.approx(wn / np.sqrt(1 - 2 * zeta**2), rel=2e-3)
    assert a_pk == pytest.approx(u / m / (2 * zeta * np.sqrt(1 - zeta**2)), rel=2e-3)


def test_two_rotors_each_at_its_own_speed_through_a_coupling_spring():
    """Two Jeffcotts (ratios 1 and 1.4) joined disk-to-disk by a spring k_c; each rotor's
    component solves the 2-DOF lumped system at that rotor's own speed."""
    m1, m2, c1, c2, u1, u2, kc = 10.0, 6.0, 80.0, 60.0, 1e-4, 3e-4, 2.0e5
    model = build([jeffcott_shaft("a", "inner", 1, m1, c1, u1, 0.0),
                   jeffcott_shaft("b", "outer", 10, m2, c2, u2, 45.0)],
                  [{"name": "inner", "speed_ratio": 1.0}, {"name": "outer", "speed_ratio": 1.4}],
                  [{"name": "link", "node": 2, "node2": 11, "kxx": kc, "kyy": kc}])
    k = shaft_k()
    speeds = np.linspace(10.0, 2.0 * np.sqrt(k / m1), 200)
    res = unbalance_response(model, speeds)
    for j, (ratio, force_dof, u, ph) in enumerate([(1.0, 0, u1, 0.0), (1.4, 1, u2, 45.0)]):
        w = ratio * speeds
        Z = np.zeros((len(speeds), 2, 2), dtype=complex)
        Z[:, 0, 0] = k + kc - m1 * w**2 + 1j * c1 * w
        Z[:, 1, 1] = k + kc - m2 * w**2 + 1j * c2 * w
        Z[:, 0, 1] = Z[:, 1, 0] = -kc
        f = np.zeros((len(speeds), 2), dtype=complex)
        f[:, force_dof] = u * w**2 * np.exp(1j * np.radians(ph))
        ref = np.linalg.solve(Z, f[..., None])[..., 0]
        for dof, node in enumerate((2, 11)):
            X, Y = res.component(node, rotor=j)
            scale = np.abs(ref[:, dof]).max()
            np.testing.assert_allclose(X, ref[:, dof], rtol=2e-3, atol=2e-3 * scale)
            np.testing.assert_allclose(Y, -1j * ref[:, dof], rtol=2e-3, atol=2e-3 * scale)
    # the combination's amplitude is the sum of the two components
    a = res.amplitude(11, "major")
    parts = sum(major_semi_axis(*res.component(11, rotor=j)) for j in range(2))
    np.testing.assert_allclose(a, parts)


def test_major_semi_axis_of_an_ellipse():
    # x = 3 cos t, y = 1 sin t -> major 3; rotated by 30 degrees it stays 3
    X, Y = np.array([3.0]), np.array([-1j])
    assert major_semi_axis(X, Y)[0] == pytest.approx(3.0)
    c, s = np.cos(0.5), np.sin(0.5)
    assert major_semi_axis(c * X - s * Y, s * X + c * Y)[0] == pytest.approx(3.0)
