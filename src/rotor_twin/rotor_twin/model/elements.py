"""Element matrices: Timoshenko shaft element, rigid disk, linear bearing.

DOF order per node is ``x, y, rx, ry`` (see docs/conventions.md), with
``ry = dx/dz`` and ``rx = -dy/dz``. A shaft element has 8 DOFs: node i then
node j. The planar Timoshenko matrices below act on ``[w1, phi1, w2, phi2]``
with ``phi = dw/dz``; the x-z plane uses ``[x, ry]`` and the y-z plane
``[y, -rx]``.

References: Friswell, Penny, Garvey, Lees, *Dynamics of Rotating Machines*
(CUP 2010), ch. 5; Nelson & McVaugh (1976); Cowper (1966) for the shear
coefficient.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Material:
    """Isotropic elastic material (SI units)."""

    name: str
    youngs_modulus_pa: float
    density_kg_m3: float
    poisson: float = 0.3

    @property
    def shear_modulus_pa(self) -> float:
        return self.youngs_modulus_pa / (2.0 * (1.0 + self.poisson))


def section_properties(od: float, id_: float) -> tuple[float, float]:
    """Area (m²) and second moment of area (m⁴) of a (hollow) circular section."""
    area = np.pi / 4.0 * (od**2 - id_**2)
    inertia = np.pi / 64.0 * (od**4 - id_**4)
    return area, inertia


def cowper_shear_coefficient(od: float, id_: float, poisson: float) -> float:
    """Cowper's shear coefficient for a solid or hollow circular section."""
    m = id_ / od
    m2 = m * m
    nu = poisson
    return 6.0 * (1.0 + nu) * (1.0 + m2) ** 2 / (
        (7.0 + 6.0 * nu) * (1.0 + m2) ** 2 + (20.0 + 12.0 * nu) * m2
    )


def _planar_matrices(
    length: float, od: float, id_: float, material: Material, shear: bool = True
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Planar Timoshenko matrices on ``[w1, phi1, w2, phi2]``.

    Returns (translational mass, rotary inertia, bending stiffness).
    """
    check_element_inputs(length, od, id_, material)
    with np.errstate(all="ignore"):  # in float64: overflow is inf, found below, not raised
        mt, mr, kb = _planar_terms(np.float64(length), np.float64(od), np.float64(id_),
                                   material, shear)
    if not (np.isfinite(mt).all() and np.isfinite(mr).all() and np.isfinite(kb).all()):
        raise ValueError(f"shaft element of length {length:g} m, diameters {od:g}/{id_:g} m, "
                         f"E {material.youngs_modulus_pa:g} Pa, density "
                         f"{material.density_kg_m3:g} kg/m^3: its matrices overflow")
    return mt, mr, kb


def check_element_inputs(length: float, od: float, id_: float, material: Material) -> None:
    """ValueError unless the element's numbers are finite, positive and 0 <= id < od."""
    values = (length, od, material.youngs_modulus_pa, material.density_kg_m3)
    if not all(np.isfinite(v) and v > 0 for v in values) or not (0 <= id_ < od):
        raise ValueError(f"shaft element needs finite length, diameter, E and density > 0 "
                         f"and 0 <= id < od; got length {length!r} m, od {od!r} m, id "
                         f"{id_!r} m, E {material.youngs_modulus_pa!r} Pa, density "
                         f"{material.density_kg_m3!r} kg/m^3")
    if not -1.0 < material.poisson < 0.5:
        raise ValueError(f"Poisson's ratio must lie in (-1, 0.5), got {material.poisson!r}")


def _planar_terms(L, od, id_, material: Material, shear: bool):
    E, rho = np.float64(material.youngs_modulus_pa), np.float64(material.density_kg_m3)
    A, I = section_properties(od, id_)  # noqa: E741 - I is the second moment of area
    if shear:
        kappa = cowper_shear_coefficient(od, id_, material.poisson)
        phi = 12.0 * E * I / (kappa * material.shear_modulus_pa * A * L * L)
    else:
        phi = 0.0
    p = phi
    d = (1.0 + p) ** 2

    m1 = 13 / 35 + 7 * p / 10 + p * p / 3
    m2 = (11 / 210 + 11 * p / 120 + p * p / 24) * L
    m3 = 9 / 70 + 3 * p / 10 + p * p / 6
    m4 = (13 / 420 + 3 * p / 40 + p * p / 24) * L
    m5 = (1 / 105 + p / 60 + p * p / 120) * L * L
    m6 = (1 / 140 + p / 60 + p * p / 120) * L * L
    mt = (rho * A * L / d) * np.array(
        [
            [m1, m2, m3, -m4],
            [m2, m5, m4, -m6],
            [m3, m4, m1, -m2],
            [-m4, -m6, -m2, m5],
        ]
    )

    r1 = 6 / 5
    r2 = (1 / 10 - p / 2) * L
    r3 = (2 / 15 + p / 6 + p * p / 3) * L * L
    r4 = (-1 / 30 - p / 6 + p * p / 6) * L * L
    mr = (rho * I / (d * L)) * np.array(
        [
            [r1, r2, -r1, r2],
            [r2, r3, -r2, r4],
            [-r1, -r2, r1, -r2],
            [r2, r4, -r2, r3],
        ]
    )

    k = E * I / ((1.0 + p) * L**3)
    kb = k * np.array(
        [
            [12, 6 * L, -12, 6 * L],
            [6 * L, (4 + p) * L * L, -6 * L, (2 - p) * L * L],
            [-12, -6 * L, 12, -6 * L],
            [6 * L, (2 - p) * L * L, -6 * L, (4 + p) * L * L],
        ]
    )
    return mt, mr, kb


# Maps from the 8 element DOFs to the planar coordinates of each plane.
_TX = np.zeros((4, 8))
_TX[0, 0] = 1.0  # x1
_TX[1, 3] = 1.0  # ry1
_TX[2, 4] = 1.0  # x2
_TX[3, 7] = 1.0  # ry2
_TY = np.zeros((4, 8))
_TY[0, 1] = 1.0  # y1
_TY[1, 2] = -1.0  # -rx1
_TY[2, 5] = 1.0  # y2
_TY[3, 6] = -1.0  # -rx2


def plane_maps() -> tuple[np.ndarray, np.ndarray]:
    """Maps (4x8) from element DOFs to the x-z plane ``[x1, ry1, x2, ry2]``
    and the y-z plane ``[y1, -rx1, y2, -rx2]`` coordinates."""
    return _TX.copy(), _TY.copy()


@dataclass(frozen=True)
class ShaftElementMatrices:
    """8x8 matrices of one shaft element (element DOFs ``x,y,rx,ry`` of node i, then j).

    ``G`` is the gyroscopic matrix per unit spin speed (skew-symmetric), so the
    element contributes ``Ω G q'`` to the equations of motion.
    ``K_plane`` is the planar bending stiffness (4x4) used by the crack model.
    """

    M: np.ndarray
    K: np.ndarray
    G: np.ndarray
    K_plane: np.ndarray


def shaft_element(
    length: float,
    od: float,
    id_: float,
    material: Material,
    *,
    shear: bool = True,
    rotary_inertia: bool = True,
    gyroscopic: bool = True,
    od_end: float | None = None,
    id_end: float | None = None,
) -> ShaftElementMatrices:
    """Timoshenko shaft element with rotary inertia and gyroscopics; with ``od_end`` /
    ``id_end`` (diameters at node j) a tapered element (linear diameters, numerically
    integrated section properties)."""
    od2 = od if od_end is None else od_end
    id2 = id_ if id_end is None else id_end
    if od2 == od and id2 == id_:
        mt, mr, kb = _planar_matrices(length, od, id_, material, shear=shear)
    else:
        mt, mr, kb = _planar_matrices_tapered(length, (od, od2), (id_, id2), material,
                                              shear=shear)
    tx, ty = _TX, _TY
    m_plane = mt + mr if rotary_inertia else mt
    M = tx.T @ m_plane @ tx + ty.T @ m_plane @ ty
    K = tx.T @ kb @ tx + ty.T @ kb @ ty
    # Polar inertia per length is twice the diametral one for a circular
    # section: G = (Ip/Id) (Txᵀ R Ty − Tyᵀ R Tx), with R the rotary inertia.
    G = 2.0 * (tx.T @ mr @ ty - ty.T @ mr @ tx) if gyroscopic else np.zeros((8, 8))
    return ShaftElementMatrices(M=M, K=K, G=G, K_plane=kb)


def timoshenko_shape_functions(xi: np.ndarray, length: float, phi: float
                               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Interdependent Timoshenko shape functions on ``[w1, phi1, w2, phi2]`` at ξ = z/L.

    Returns (N_w, N_psi, dN_w/dz, dN_psi/dz), each [len(xi), 4]: deflection ``w = N_w q``
    and section rotation ``ψ = N_psi q`` that solve the uniform Timoshenko beam's static
    equations exactly (shear parameter ``phi = 12 EI/(κ G A L²)``), so the shear strain
    ``w' − ψ`` is constant along the element (Friswell et al. 2010, §5.4.4).
    """
    x = np.asarray(xi, dtype=float)[:, None]
    L, p = length, phi
    d = 1.0 + p
    one = np.ones_like(x)
    Nw = np.hstack([1 - 3 * x**2 + 2 * x**3 + p * (1 - x),
                    L * (x - 2 * x**2 + x**3 + p * (x - x**2) / 2),
                    3 * x**2 - 2 * x**3 + p * x,
                    L * (-x**2 + x**3 + p * (-x + x**2) / 2)]) / d
    dNw = np.hstack([-6 * x + 6 * x**2 - p * one,
                     L * (1 - 4 * x + 3 * x**2 + p * (1 - 2 * x) / 2),
                     6 * x - 6 * x**2 + p * one,
                     L * (-2 * x + 3 * x**2 + p * (-1 + 2 * x) / 2)]) / (d * L)
    Np = np.hstack([6 * (-x + x**2) / L,
                    1 - 4 * x + 3 * x**2 + p * (1 - x),
                    6 * (x - x**2) / L,
                    -2 * x + 3 * x**2 + p * x]) / d
    dNp = np.hstack([6 * (-1 + 2 * x) / L**2 * one,
                     (-4 + 6 * x - p * one) / L,
                     6 * (1 - 2 * x) / L**2 * one,
                     (-2 + 6 * x + p * one) / L]) / d
    return Nw, Np, dNw, dNp


#: Gauss–Legendre points for the tapered element's integrals (exact for polynomial
#: integrands up to degree 23; the shear coefficient varies smoothly).
TAPER_GAUSS_POINTS = 12


def _planar_matrices_tapered(length: float, od: tuple[float, float], id_: tuple[float, float],
                             material: Material, shear: bool = True
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Planar matrices of a tapered Timoshenko element (outer and inner diameters linear in
    z from node i to node j), by Gauss quadrature of the varying section properties.

    Stiffness: from the element's exact flexibility. With node i held and end loads
    (V, M) at node j the section forces are V(z) = V, M(z) = M + V (L − z), so

        F = ∫ [[(L−z)²/EI + 1/κGA, (L−z)/EI], [(L−z)/EI, 1/EI]] dz,

    ``K_jj = F⁻¹`` and the other blocks follow from the element's equilibrium. This is
    the exact static stiffness of the varying beam (no assumed deflection shape, no
    shear locking: the interdependent shapes of a uniform beam fit a tapered one only
    to O(h²) in shear). Mass and rotary inertia: ∫ρA N_wᵀN_w and ∫ρI N_ψᵀN_ψ with the
    Timoshenko shape functions at the element's mean shear parameter. Uniform sections
    give the closed-form matrices of :func:`_planar_matrices` (to rounding)."""
    L = length
    E, rho, Gs = material.youngs_modulus_pa, material.density_kg_m3, material.shear_modulus_pa
    xg, wg = np.polynomial.legendre.leggauss(TAPER_GAUSS_POINTS)
    xi = 0.5 * (xg + 1.0)
    wq = 0.5 * wg * L  # ∫_0^L f dz = Σ wq f(z_k)
    do = od[0] + (od[1] - od[0]) * xi
    di = id_[0] + (id_[1] - id_[0]) * xi
    A, I = section_properties(do, di)  # noqa: E741 - I is the second moment of area
    if shear:
        kappa = np.array([cowper_shear_coefficient(a, b, material.poisson)
                          for a, b in zip(do, di, strict=True)])
        kGA = kappa * Gs * A
        phi = 12.0 * E * float(wq @ I) / (float(wq @ kGA) * L * L)
    else:
        kGA, phi = None, 0.0
    Nw, Np, _, _ = timoshenko_shape_functions(xi, L, phi)
    mt = np.einsum("k,ki,kj->ij", wq * rho * A, Nw, Nw)
    mr = np.einsum("k,ki,kj->ij", wq * rho * I, Np, Np)
    arm = L * (1.0 - xi)  # L − z
    fb = wq / (E * I)
    F = np.array([[fb @ arm**2 + (wq @ (1.0 / kGA) if shear else 0.0), fb @ arm],
                  [fb @ arm, fb.sum()]])
    T = np.array([[-1.0, 0.0], [-L, -1.0], [1.0, 0.0], [0.0, 1.0]])  # (V, M) at j -> all
    kb = T @ np.linalg.solve(F, T.T)
    return mt, mr, 0.5 * (kb + kb.T)


def disk_matrices(
    mass_kg: float, polar_kg_m2: float, diametral_kg_m2: float
) -> tuple[np.ndarray, np.ndarray]:
    """Rigid disk: 4x4 mass matrix and gyroscopic matrix per unit speed.

    Spin angular momentum ``Ip Ω (ry, -rx, 1)`` gives
    ``Id rx'' + Ip Ω ry' = Mx`` and ``Id ry'' - Ip Ω rx' = My``.
    """
    M = np.diag([mass_kg, mass_kg, diametral_kg_m2, diametral_kg_m2])
    G = np.zeros((4, 4))
    G[2, 3] = polar_kg_m2
    G[3, 2] = -polar_kg_m2
    return M, G


def disk_from_geometry(
    width_m: float, od_m: float, id_m: float, density_kg_m3: float
) -> tuple[float, float, float]:
    """Mass, polar and diametral inertia of a uniform annular disk."""
    m = density_kg_m3 * np.pi / 4.0 * (od_m**2 - id_m**2) * width_m
    ip = m / 8.0 * (od_m**2 + id_m**2)
    idiam = ip / 2.0 + m * width_m**2 / 12.0
    return m, ip, idiam


def bearing_block(kxx: float, kxy: float, kyx: float, kyy: float) -> np.ndarray:
    """2x2 block on (x, y): force on the journal = -block @ [x, y]."""
    return np.array([[kxx, kxy], [kyx, kyy]], dtype=float)
