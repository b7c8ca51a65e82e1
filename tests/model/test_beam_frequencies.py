"""Natural frequencies of uniform beams against Euler–Bernoulli and Timoshenko theory.

Pinned and clamped ends are imposed by removing DOFs (partitioning), so no
bearing stiffness enters. The Timoshenko reference is the exact frequency
equation of a simply supported beam, solved here as a quadratic in ω².
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla
from rotor_twin.io.rotor_file import parse_rotor_dict
from rotor_twin.model.assembly import build_model
from rotor_twin.model.elements import Material, shaft_element

E, RHO, NU = 2.1e11, 7800.0, 0.3


def _kappa(od: float, id_: float) -> float:
    """Cowper (1966) shear coefficient of a hollow circle (typed in independently)."""
    m2 = (id_ / od) ** 2
    return 6 * (1 + NU) * (1 + m2) ** 2 / ((7 + 6 * NU) * (1 + m2) ** 2 + (20 + 12 * NU) * m2)


def _section(od: float, id_: float) -> tuple[float, float]:
    return np.pi / 4 * (od**2 - id_**2), np.pi / 64 * (od**4 - id_**4)


def timoshenko_ss(n: int, L: float, od: float, id_: float) -> float:
    """Bending-branch root of the Timoshenko frequency equation, simply supported, mode n:
    (κGA k² − ρAω²)(EI k² + κGA − ρIω²) − (κGA k)² = 0 with k = nπ/L."""
    A, Iz = _section(od, id_)
    kGA = _kappa(od, id_) * E / (2 * (1 + NU)) * A
    k = n * np.pi / L
    # a ω⁴ + b ω² + c = 0
    a = RHO * A * RHO * Iz
    b = -(kGA * k * k * RHO * Iz + RHO * A * (E * Iz * k * k + kGA))
    c = kGA * k * k * (E * Iz * k * k + kGA) - (kGA * k) ** 2
    w2 = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
    return float(np.sqrt(w2))


def euler_bernoulli_ss(n: int, L: float, od: float, id_: float) -> float:
    A, Iz = _section(od, id_)
    return (n * np.pi / L) ** 2 * np.sqrt(E * Iz / (RHO * A))


def beam_model(L: float, od: float, id_: float, n_el: int):
    data = {
        "materials": {"steel": {"youngs_modulus_pa": E, "density_kg_m3": RHO, "poisson": NU}},
        "shafts": [{"material": "steel",
                    "segments": [{"length_m": L, "od_m": od, "id_m": id_, "subdivide": n_el}]}],
        "bearings": [{"node": 1, "kxx": 1e9, "kyy": 1e9}, {"node": 2, "kxx": 1e9, "kyy": 1e9}],
    }
    return build_model(parse_rotor_dict(data, "beam"))


def pinned_frequencies(M: np.ndarray, K: np.ndarray, n_nodes: int, count: int) -> np.ndarray:
    """Distinct natural frequencies with x, y of both end nodes removed."""
    drop = [0, 1, 4 * (n_nodes - 1), 4 * (n_nodes - 1) + 1]
    keep = np.setdiff1d(np.arange(4 * n_nodes), drop)
    w2 = sla.eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True)
    return np.sqrt(w2[: 2 * count : 2])  # x/y pairs


@pytest.mark.parametrize("id_", [0.0, 0.07])
def test_timoshenko_simply_supported_converges(id_):
    """Thick beam (L/D = 8): FE converges to the exact Timoshenko frequencies (< 0.1 %)."""
    L, od = 0.8, 0.1
    ref = np.array([timoshenko_ss(n, L, od, id_) for n in (1, 2, 3)])
    errs = []
    for n_el in (4, 10, 40):
        model = beam_model(L, od, id_, n_el)
        # the bearings act only on the removed DOFs, so K_shaft = partitioned K
        w = pinned_frequencies(model.M, model.K_shaft, model.n_nodes, 3)
        errs.append(np.abs(w / ref - 1))
    assert np.all(errs[-1] < 1e-3)
    assert np.all(errs[0] >= errs[1]) and np.all(errs[1] >= errs[2])
    # shear and rotary inertia matter here: the EB value is clearly higher
    eb = np.array([euler_bernoulli_ss(n, L, od, id_) for n in (1, 2, 3)])
    assert np.all(eb / ref - 1 > 0.01)


def _assemble_plane(L: float, od: float, id_: float, n_el: int, **flags):
    """Global M, K of a uniform beam from the 8x8 element (both planes)."""
    mat = Material("steel", E, RHO, NU)
    n = 4 * (n_el + 1)
    M = np.zeros((n, n))
    K = np.zeros((n, n))
    for e in range(n_el):
        el = shaft_element(L / n_el, od, id_, mat, **flags)
        d = np.r_[4 * e : 4 * e + 8]
        M[np.ix_(d, d)] += el.M
        K[np.ix_(d, d)] += el.K
    return M, K


def test_euler_bernoulli_simply_supported():
    """Slender beam, shear and rotary inertia off: classical (nπ/L)² √(EI/ρA)."""
    L, od, n_el = 2.0, 0.05, 40
    M, K = _assemble_plane(L, od, 0.0, n_el, shear=False, rotary_inertia=False)
    w = pinned_frequencies(M, K, n_el + 1, 3)
    ref = np.array([euler_bernoulli_ss(n, L, od, 0.0) for n in (1, 2, 3)])
    np.testing.assert_allclose(w, ref, rtol=1e-4)


def test_euler_bernoulli_cantilever():
    """Clamped–free: ω = (βL)² √(EI/ρA L⁴), βL = 1.87510, 4.69409, 7.85476."""
    L, od, n_el = 1.5, 0.04, 30
    M, K = _assemble_plane(L, od, 0.0, n_el, shear=False, rotary_inertia=False)
    keep = np.arange(4, 4 * (n_el + 1))
    w2 = sla.eigh(K[np.ix_(keep, keep)], M[np.ix_(keep, keep)], eigvals_only=True)
    w = np.sqrt(w2[:6:2])
    A, Iz = _section(od, 0.0)
    ref = np.array([1.875104, 4.694091, 7.854757]) ** 2 * np.sqrt(E * Iz / (RHO * A * L**4))
    np.testing.assert_allclose(w, ref, rtol=1e-4)
