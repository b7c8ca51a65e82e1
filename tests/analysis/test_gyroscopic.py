"""Gyroscopic splitting of an overhung disk on a light cantilever, against the
closed-form frequency equation of a rigid disk on a massless Timoshenko cantilever.

Complex coordinates r = x + iy, φ = ry − i·rx (slopes), whirl e^{iωt}:
  (k11 − mω²)(k22 − I_d ω² + I_p Ω ω) − k12² = 0,
ω > 0 forward, ω < 0 backward. (k_ij) inverts the tip flexibility
[[L³/3EI + L/κGA, L²/2EI], [L²/2EI, L/EI]].
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
from rotor_twin.analysis.campbell import campbell
from rotor_twin.analysis.modes import modes_from_matrices, whirl_index
from rotor_twin.io.rotor_file import parse_rotor_dict
from rotor_twin.model.assembly import build_model

E, NU, L, OD = 2.0e11, 0.3, 0.4, 0.04
MD, ID, IP = 8.0, 0.06, 0.12


def overhung_model():
    data = {
        "materials": {"light": {"youngs_modulus_pa": E, "density_kg_m3": 1.0, "poisson": NU}},
        "shafts": [{"material": "light", "segments": [
            {"length_m": 0.05, "od_m": OD},  # stub 1-2, clamped away below
            {"length_m": L, "od_m": OD, "subdivide": 4}]}],
        "disks": [{"node": 3, "mass_kg": MD, "polar_kg_m2": IP, "diametral_kg_m2": ID}],
        "bearings": [{"node": 1, "kxx": 1e9, "kyy": 1e9}, {"node": 2, "kxx": 1e9, "kyy": 1e9}],
    }
    return build_model(parse_rotor_dict(data, "overhung"))


def clamped(model):
    """Matrices with nodes 1 and 2 removed: node 2 is a clamp."""
    keep = np.arange(8, model.n_dof)
    ix = np.ix_(keep, keep)
    G = model.gyroscopic(1.0)
    return model.M[ix], model.K_shaft[ix], G[ix], [model.dof_names[i] for i in keep]


def analytic_stiffness():
    A = np.pi / 4 * OD**2
    Iz = np.pi / 64 * OD**4
    kappa = 6 * (1 + NU) / (7 + 6 * NU)
    G = E / (2 * (1 + NU))
    flex = np.array([[L**3 / (3 * E * Iz) + L / (kappa * G * A), L**2 / (2 * E * Iz)],
                     [L**2 / (2 * E * Iz), L / (E * Iz)]])
    return np.linalg.inv(flex)


def analytic_whirl(speed: float) -> tuple[np.ndarray, np.ndarray]:
    """(forward, backward) natural frequencies (rad/s, ascending) at spin speed Ω."""
    k = analytic_stiffness()
    a, b, c = k[0, 0], k[1, 1], k[0, 1] ** 2
    roots = np.roots([MD * ID, -MD * IP * speed, -(a * ID + MD * b), a * IP * speed, a * b - c])
    roots = roots[np.abs(roots.imag) < 1e-6 * np.abs(roots)].real
    return np.sort(roots[roots > 0]), np.sort(-roots[roots < 0])


@pytest.mark.parametrize("speed", [0.0, 300.0, 1500.0, 4000.0])
def test_overhung_disk_frequencies_and_whirl(speed):
    M, K, G, names = clamped(overhung_model())
    C = np.zeros_like(M)
    s = speed if speed else 1e-6  # split the x/y pair so whirl is defined
    res = modes_from_matrices(M, C, K, s * G, s, dof_names=names)
    fw, bw = analytic_whirl(speed)
    got_f = res.natural_frequency_rad_s[:4][np.array(res.whirl[:4]) == "forward"]
    got_b = res.natural_frequency_rad_s[:4][np.array(res.whirl[:4]) == "backward"]
    assert len(got_f) == 2 and len(got_b) == 2
    np.testing.assert_allclose(got_f, fw, rtol=2e-4)
    np.testing.assert_allclose(got_b, bw, rtol=2e-4)


def test_forward_rises_backward_falls():
    M, K, G, names = clamped(overhung_model())
    C = np.zeros_like(M)
    f = []
    for s in (100.0, 2000.0):
        r = modes_from_matrices(M, C, K, s * G, s, dof_names=names)
        w = np.array(r.whirl[:2])
        f.append((r.natural_frequency_rad_s[:2][w == "forward"][0],
                  r.natural_frequency_rad_s[:2][w == "backward"][0]))
    assert f[1][0] > f[0][0] * 1.01  # forward up
    assert f[1][1] < f[0][1] * 0.99  # backward down


def test_whirl_index_of_circular_orbits():
    """x = cos ωt, y = sin ωt turns from x toward y: forward (+1); the mirror: −1."""
    shape = np.zeros((8, 2), dtype=complex)
    shape[0::4, 0], shape[1::4, 0] = 1.0, -1j  # forward: Y = −iX
    shape[0::4, 1], shape[1::4, 1] = 1.0, 1j
    np.testing.assert_allclose(whirl_index(shape), [1.0, -1.0])
    t = np.linspace(0, 2 * np.pi, 9)
    x, y = np.real(np.exp(1j * t)), np.real(-1j * np.exp(1j * t))
    assert np.all(np.diff(np.unwrap(np.arctan2(y, x))) > 0)  # angle grows: x toward y


def test_campbell_critical_speeds_match_synchronous_frequency_equation():
    """ω = ±Ω in the frequency equation gives the forward/backward critical speeds:
    (k11 − mΩ²)(k22 + (I_p ∓ I_d)Ω²) − k12² = 0 (quadratic in Ω²)."""
    k = analytic_stiffness()
    a, b, c = k[0, 0], k[1, 1], k[0, 1] ** 2

    def crit(g):  # (a − m x)(b + g x) − c = 0, x = Ω²
        r = np.roots([-MD * g, a * g - MD * b, a * b - c])
        r = r[(np.abs(r.imag) < 1e-9 * np.abs(r)) & (r.real > 0)].real
        return np.sqrt(np.sort(r))

    fwd, bwd = crit(IP - ID), crit(-(IP + ID))
    model = overhung_model()
    # the clamp is a partition of the model's matrices (a copy of the model carries them)
    M, K, G, names = clamped(model)
    sub = copy.copy(model)
    sub.__dict__.update(M=M, K=K, C=np.zeros_like(M), G=G[None], node_labels=model.node_labels[2:],
                        node_z=model.node_z[2:], dof_names=names)
    top = 1.2 * max(fwd.max(), bwd[:1].max())
    cr = campbell(sub, np.linspace(0.0, top, 25), n_modes=4)
    got = {(round(cs.speed_rad_s, 6), cs.whirl) for cs in cr.critical_speeds}
    want = [(w, "forward") for w in fwd if w < top] + [(w, "backward") for w in bwd if w < top]
    assert len(got) == len(want)
    for w, whirl in want:
        match = [s for s, wh in got if wh == whirl and abs(s / w - 1) < 2e-4]
        assert match, (w, whirl, sorted(got))
