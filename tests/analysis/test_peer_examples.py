"""The peer's Friswell examples (Friswell et al., Dynamics of Rotating Machines, §5.9, as
ROSS 2.3.0 builds them in its tests/test_examples.py) rebuilt in our rotor files, against
the natural frequencies its tests assert; and the undamped frequency each damped mode is
paired with, on example 1 with β0 = 1e-3 (issue 11: it gave 716.79 and 6270 rad/s where
86.66 and 716.79 are right)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rotor_twin.analysis.modes import complex_modes
from rotor_twin.io.rotor_file import parse_rotor_dict
from rotor_twin.model.assembly import build_model

# ROSS's steel: E = 211 GPa, G = 81.2 GPa, ρ = 7810 kg/m³
E, G, RHO = 211e9, 81.2e9, 7810.0
STEEL = {"steel": {"youngs_modulus_pa": E, "density_kg_m3": RHO, "poisson": E / (2 * G) - 1}}
RPM4000 = 4000 * math.pi / 30


def disk(node: int, od: float, width: float = 0.07, bore: float = 0.05) -> dict:
    """A disk from its geometry, typed in from the cylinder's formulas."""
    m = RHO * math.pi / 4 * (od**2 - bore**2) * width
    ip = m * (od**2 + bore**2) / 8
    return {"node": node, "mass_kg": m, "polar_kg_m2": ip,
            "diametral_kg_m2": ip / 2 + m * width**2 / 12}


def example(disks: list[dict], bearings: list[dict], n_el: int = 6, damping=None):
    data = {"materials": STEEL,
            "shafts": [{"material": "steel", "segments": [
                {"length_m": 1.5 / n_el, "od_m": 0.05}] * n_el}],
            "disks": disks, "bearings": bearings}
    if damping:
        data["damping"] = damping
    return build_model(parse_rotor_dict(data, "friswell"))


def bearing(node: int, **k) -> dict:
    return {"node": node, **k}


def example1(n_el: int = 6, damping=None):
    """5.9.1: disks at 0.5 and 1.0 m, isotropic bearings 1 MN/m at the ends."""
    return example([disk(n_el // 3 + 1, 0.28), disk(2 * n_el // 3 + 1, 0.35)],
                   [bearing(1, kxx=1e6, kyy=1e6), bearing(n_el + 1, kxx=1e6, kyy=1e6)],
                   n_el, damping)


def test_example1_isotropic():
    r = complex_modes(example1(), 0.0, damped=False)
    np.testing.assert_allclose(r.natural_frequency_rad_s[:6],
                               [86.66, 86.66, 274.31, 274.31, 716.78, 716.78], atol=0.01)
    r = complex_modes(example1(), RPM4000, damped=False)
    np.testing.assert_allclose(r.natural_frequency_rad_s[:6],
                               [85.39, 87.80, 251.78, 294.71, 600.18, 827.08], atol=0.01)


def test_example2_overhung():
    """5.9.9: bearings 10 MN/m at 0 and 1 m, the disk on the overhang's tip."""
    m = example([disk(7, 0.35)], [bearing(1, kxx=10e6, kyy=10e6),
                                  bearing(5, kxx=10e6, kyy=10e6)])
    np.testing.assert_allclose(complex_modes(m, 0.0, damped=False).natural_frequency_rad_s[:6],
                               [90.14, 90.14, 630.73, 630.73, 830.43, 830.43], atol=0.01)
    np.testing.assert_allclose(
        complex_modes(m, RPM4000, damped=False).natural_frequency_rad_s[:6],
        [76.19, 103.91, 565.99, 634.23, 647.75, 1174.2], atol=0.01)


@pytest.mark.parametrize("n_el", [6, 48])
def test_example3_anisotropic(n_el):
    """5.9.2: disks at 0.5 and 1.0 m, kxx = 1 MN/m, kyy = 0.8 MN/m. The figures are the
    6-element model's (0.01 rad/s here); the peer's test runs 48 elements at 0.1 %."""
    m = example([disk(n_el // 3 + 1, 0.28), disk(2 * n_el // 3 + 1, 0.35)],
                [bearing(1, kxx=1e6, kyy=8e5), bearing(n_el + 1, kxx=1e6, kyy=8e5)],
                n_el=n_el)
    tol = {"atol": 0.01} if n_el == 6 else {"rtol": 1e-3}
    np.testing.assert_allclose(complex_modes(m, 0.0, damped=False).natural_frequency_rad_s[:6],
                               [82.65, 86.66, 254.52, 274.31, 679.49, 716.79], **tol)
    np.testing.assert_allclose(
        complex_modes(m, RPM4000, damped=False).natural_frequency_rad_s[:6],
        [82.33, 86.86, 239.64, 287.25, 583.49, 806.89], **tol)


def test_example4_damped_bearings():
    """5.9.5: bearing damping 3 kN·s/m; natural and damped frequencies (Hz, 1 % as the
    peer's test)."""
    m = example([disk(3, 0.28), disk(5, 0.35)],
                [bearing(1, kxx=1e6, kyy=1e6, cxx=3e3, cyy=3e3),
                 bearing(7, kxx=1e6, kyy=1e6, cxx=3e3, cyy=3e3)])
    r = complex_modes(m, 0.0)
    hz = 2 * math.pi
    np.testing.assert_allclose(r.natural_frequency_rad_s[:6] / hz,
                               [13.91, 13.91, 48.18, 48.18, 137.06, 137.06], rtol=1e-2)
    np.testing.assert_allclose(r.damped_frequency_rad_s[:6] / hz,
                               [13.89, 13.89, 46.54, 46.54, 103.22, 103.22], rtol=1e-2)


def test_example1_damped_modes_pair_with_their_own_undamped_frequencies():
    """β0 = 1e-3 s on the shaft: the damped modes at rest sit next to the undamped pairs
    86.66, 274.31, 716.78 rad/s, and each is paired with its own; the mis-pairing gave
    the next pair's frequency (716.79, 6270)."""
    m = example1(damping={"beta0": 1e-3})
    r = complex_modes(m, 0.0)
    und = [86.66, 86.66, 274.31, 274.31, 716.78, 716.78]
    np.testing.assert_allclose(r.undamped_frequency_rad_s[:6], und, atol=0.01)
    # the damped modes are the undamped ones, lightly shifted: pairing by frequency is
    # unambiguous here (an independent check of the subspace pairing)
    assert np.all(np.abs(r.natural_frequency_rad_s[:6] / und - 1) < 0.1)
    assert r.damping_ratio[0] < r.damping_ratio[2] < r.damping_ratio[4] < 1


@pytest.mark.parametrize("speed", [0.0, RPM4000])
def test_example1_converges_with_the_mesh(speed):
    """The 6-element figures are within 0.2 % of a 48-element mesh (the peer's tests use
    both meshes against the same book figures)."""
    a = complex_modes(example1(6), speed, damped=False).natural_frequency_rad_s[:6]
    b = complex_modes(example1(48), speed, damped=False).natural_frequency_rad_s[:6]
    np.testing.assert_allclose(a, b, rtol=2e-3)
