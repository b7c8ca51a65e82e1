"""Static analysis under gravity: deflection, bearing reactions, shear force and bending
moment along the shaft.

``K(Ω) q = f_g`` with ``f_g = M a_g`` (the consistent mass matrix times the uniform
gravity field: each shaft element's distributed weight with its consistent end moments,
each disk's weight at its node); the bearings at reference speed Ω (speed-dependent ones
take their coefficients there). Gravity's magnitude and direction (in the x–y plane) come
from the rotor file's ``gravity`` section (default 9.80665 m/s² along −y).

Internal forces: per element, ``F_e = K_e q_e − M_e a_g`` are the end forces the rest of
the structure applies to it. On each bending plane (x–z with ``w = x``, y–z with
``w = y``) they give the shear ``V = dM/dz`` and the bending moment ``M = EI w''``
(sagging positive: a beam hanging under its weight between two supports has M > 0 in the
span) at the element ends, ``F_w1 = V(0)``, ``F_ψ1 = −M(0)``, ``F_w2 = −V(L)``,
``F_ψ2 = M(L)``; inside the element ``V' = p``, ``M' = V`` with the distributed weight
``p(z) = ρ A(z) g_w`` integrated exactly (A quadratic in z on a tapered element). Shear
jumps at disks and bearings; the diagrams hold both values there.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rotor_twin.model.assembly import RotorModel
from rotor_twin.model.elements import (
    cowper_shear_coefficient,
    plane_maps,
    section_properties,
    timoshenko_shape_functions,
)

_TX, _TY = plane_maps()


@dataclass
class StaticResults:
    """Static response of a rotor under gravity (SI units).

    ``displacement[i] = (x, y, rx, ry)`` at node i; ``reactions[name]`` the force (N, x and
    y) a bearing exerts on the shaft at its node. Along the shaft (``z_m``, with repeated
    stations where a quantity jumps): ``deflection_m`` (x, y), ``shear_n`` (V_x, V_y) and
    ``moment_n_m`` (M_x, M_y) per bending plane, ``shaft`` the shaft index of each station.
    """

    model_name: str
    speed_rad_s: float
    gravity_m_s2: np.ndarray
    node_labels: list[str]
    node_z: np.ndarray
    displacement: np.ndarray  # (n_nodes, 4)
    reactions: dict[str, np.ndarray]
    bearing_nodes: dict[str, str]
    weight_n: np.ndarray  # total weight (x, y)
    z_m: np.ndarray
    shaft: np.ndarray
    deflection_m: np.ndarray  # (N, 2)
    shear_n: np.ndarray  # (N, 2)
    moment_n_m: np.ndarray  # (N, 2)
    info: dict = field(default_factory=dict)

    def reaction(self, bearing: str) -> np.ndarray:
        """Force (N, x and y) bearing ``bearing`` exerts on the shaft."""
        try:
            return self.reactions[bearing]
        except KeyError:
            raise KeyError(f"no bearing named {bearing!r} (bearings: "
                           f"{', '.join(self.reactions)})") from None

    def deflection(self, node: int | str) -> np.ndarray:
        """(x, y) static deflection (m) at a user node."""
        return self.displacement[self.node_labels.index(str(node)), :2].copy()

    @property
    def max_deflection(self) -> tuple[float, str]:
        """(largest |deflection| in m, node label)."""
        r = np.hypot(self.displacement[:, 0], self.displacement[:, 1])
        i = int(np.argmax(r))
        return float(r[i]), self.node_labels[i]

    @property
    def max_moment(self) -> tuple[float, float]:
        """(largest |bending moment| in N·m, its z in m)."""
        m = np.hypot(self.moment_n_m[:, 0], self.moment_n_m[:, 1])
        i = int(np.argmax(m))
        return float(m[i]), float(self.z_m[i])

    def to_dict(self) -> dict:
        dmax, dnode = self.max_deflection
        mmax, mz = self.max_moment
        return {
            "model": self.model_name,
            "speed_rad_s": self.speed_rad_s,
            "gravity_m_s2": self.gravity_m_s2,
            "weight_n": self.weight_n,
            "reactions": {k: {"node": self.bearing_nodes[k], "fx_n": float(v[0]),
                              "fy_n": float(v[1])} for k, v in self.reactions.items()},
            "max_deflection": {"m": dmax, "node": dnode},
            "max_bending_moment": {"n_m": mmax, "z_m": mz},
            "nodes": [{"node": lab, "z_m": float(z), "x_m": float(d[0]), "y_m": float(d[1]),
                       "rx_rad": float(d[2]), "ry_rad": float(d[3])}
                      for lab, z, d in zip(self.node_labels, self.node_z, self.displacement,
                                           strict=True)],
            "along_shaft": {"z_m": self.z_m, "shaft": self.shaft,
                            "deflection_x_m": self.deflection_m[:, 0],
                            "deflection_y_m": self.deflection_m[:, 1],
                            "shear_x_n": self.shear_n[:, 0], "shear_y_n": self.shear_n[:, 1],
                            "moment_x_n_m": self.moment_n_m[:, 0],
                            "moment_y_n_m": self.moment_n_m[:, 1]},
            **self.info,
        }

    def plot(self, path: str | None = None, title: str | None = None):
        from rotor_twin.plots.linear import plot_static

        return plot_static(self, path=path, title=title)


def _poly_weight(el, rho_g: float):
    """Distributed weight p(ξ) = ρ g A(ξ) as a polynomial in ξ ∈ [0, 1] (exact: A is
    quadratic in ξ for linear diameters)."""
    xi = np.array([0.0, 0.5, 1.0])
    do, di = el.diameters(xi)
    A = section_properties(do, di)[0]
    return np.polynomial.Polynomial.fit(xi, rho_g * A, 2, domain=[0, 1], window=[0, 1])


def static_analysis(model: RotorModel, speed_rad_s: float | None = None, *,
                    gravity_m_s2: np.ndarray | None = None,
                    samples_per_element: int = 6) -> StaticResults:
    """Deflection, reactions, shear and bending moment under gravity.

    ``speed_rad_s``: reference speed for speed-dependent bearings (default the file's
    default speed); ``gravity_m_s2`` (x, y) overrides the file's gravity. Refuses a
    free-free rotor (:class:`FreeRotorError`)."""
    model.require_held("a static analysis")
    w = float(model.default_speed_rad_s if speed_rad_s is None else speed_rad_s)
    g = model.gravity_m_s2 if gravity_m_s2 is None else np.asarray(gravity_m_s2, float)
    m = model.at_speed(w)
    f = m.gravity_load(g)
    q = np.linalg.solve(m.K, f)
    reactions = m.bearing_reactions(q, w)
    weight = np.array([f[0::4].sum(), f[1::4].sum()])

    shaft_of_node = np.full(m.n_nodes, -1)
    sid = -1
    prev_j = None
    zs, sh, defl, V, Mb = [], [], [], [], []
    xi = np.linspace(0.0, 1.0, max(2, samples_per_element))
    for el in m.elements:
        if el.node_i != prev_j:
            sid += 1
        prev_j = el.node_j
        shaft_of_node[[el.node_i, el.node_j]] = sid
        qe = q[el.dofs]
        a = np.zeros(8)
        a[[0, 4]], a[[1, 5]] = g[0], g[1]
        Fe = el.K @ qe - el.M @ a
        L = el.length_m
        # the element's shape functions (shear parameter of its mean section) for the
        # deflection between the nodes
        do_m, di_m = el.diameters(0.5)
        A, I = section_properties(do_m, di_m)  # noqa: E741
        mat = el.material
        kappa = cowper_shear_coefficient(do_m, di_m, mat.poisson)
        phi = 12 * mat.youngs_modulus_pa * I / (kappa * mat.shear_modulus_pa * A * L * L)
        Nw, _, _, _ = timoshenko_shape_functions(xi, L, phi)
        cols_v, cols_m, cols_d = [], [], []
        for T, gk in ((_TX, g[0]), (_TY, g[1])):
            Fp = T @ Fe  # [F_w1, F_ψ1, F_w2, F_ψ2]
            V0, M0 = Fp[0], -Fp[1]
            p = _poly_weight(el, mat.density_kg_m3 * gk)
            P1 = p.integ() * L  # ∫_0^z p dz as a function of ξ (z = ξL)
            P2 = P1.integ() * L
            cols_v.append(V0 + P1(xi))
            cols_m.append(M0 + V0 * xi * L + P2(xi))
            cols_d.append(Nw @ (T @ qe))
        zs.append(m.node_z[el.node_i] + xi * (m.node_z[el.node_j] - m.node_z[el.node_i]))
        sh.append(np.full(len(xi), sid))
        V.append(np.column_stack(cols_v))
        Mb.append(np.column_stack(cols_m))
        defl.append(np.column_stack(cols_d))
    disp = q.reshape(-1, 4)
    return StaticResults(
        model_name=m.name, speed_rad_s=w, gravity_m_s2=np.asarray(g, float),
        node_labels=list(m.node_labels), node_z=np.asarray(m.node_z), displacement=disp,
        reactions=reactions,
        bearing_nodes={b.name: m.node_labels[b.node_i] for b in m.bearings},
        weight_n=weight, z_m=np.concatenate(zs) if zs else np.zeros(0),
        shaft=np.concatenate(sh).astype(int) if sh else np.zeros(0, int),
        deflection_m=np.concatenate(defl) if defl else np.zeros((0, 2)),
        shear_n=np.concatenate(V) if V else np.zeros((0, 2)),
        moment_n_m=np.concatenate(Mb) if Mb else np.zeros((0, 2)),
        info={"speed_dependent_bearings": [b.name for b in model.bearings
                                           if b.table is not None]},
    )
