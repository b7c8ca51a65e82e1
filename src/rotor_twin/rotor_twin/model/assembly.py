"""Global assembly of the finite-element rotor model.

``build_model(description)`` turns a validated :class:`RotorDescription` into
a :class:`RotorModel` holding M, K, C and one gyroscopic matrix per rotor
(per unit speed of that rotor), plus unbalances, probes and bearings.
See docs/conventions.md for DOF order and the equation of motion.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from rotor_twin.errors import RotorFileError
from rotor_twin.model.description import FaultSpec, RotorDescription
from rotor_twin.model.elements import Material, bearing_block, disk_matrices, shaft_element

DOF_NAMES = ("x", "y", "rx", "ry")


@dataclass(frozen=True)
class ShaftElement:
    """One assembled shaft element (after subdivision)."""

    label: str  # segment label, e.g. "shaft1:16" or "coupling"
    segment: int  # index of the user segment it came from (within its shaft)
    node_i: int  # 0-based global node index
    node_j: int
    rotor: int
    length_m: float
    od_m: float
    id_m: float
    material: Material
    M: np.ndarray = field(repr=False)
    K: np.ndarray = field(repr=False)
    G: np.ndarray = field(repr=False)
    K_plane: np.ndarray = field(repr=False)

    @property
    def dofs(self) -> np.ndarray:
        return np.r_[4 * self.node_i : 4 * self.node_i + 4, 4 * self.node_j : 4 * self.node_j + 4]


@dataclass(frozen=True)
class Bearing:
    """A linear bearing to ground (``node_j is None``) or between two nodes."""

    name: str
    node_i: int
    node_j: int | None
    K: np.ndarray  # 2x2 on (x, y)
    C: np.ndarray  # 2x2

    @property
    def dofs(self) -> np.ndarray:
        d = [4 * self.node_i, 4 * self.node_i + 1]
        if self.node_j is not None:
            d += [4 * self.node_j, 4 * self.node_j + 1]
        return np.array(d)

    def block(self, which: str = "K") -> np.ndarray:
        """Matrix on ``self.dofs`` (2x2 to ground, 4x4 between two nodes)."""
        b = self.K if which == "K" else self.C
        if self.node_j is None:
            return b.copy()
        return np.block([[b, -b], [-b, b]])


@dataclass(frozen=True)
class Probe:
    """A proximity probe measuring displacement along ``angle_rad`` from x."""

    name: str
    node: int  # 0-based
    angle_rad: float

    @property
    def direction(self) -> np.ndarray:
        return np.array([np.cos(self.angle_rad), np.sin(self.angle_rad)])


@dataclass
class RotorModel:
    """Assembled linear rotor model (SI units).

    Equation of motion: ``M q'' + (C + Σ_j Ω_j G[j]) q' + K q = f``,
    ``Ω_j = speed_ratios[j] * Ω_ref``.
    """

    name: str
    source: str
    node_labels: list[str]
    node_z: np.ndarray
    node_rotor: np.ndarray
    rotor_names: list[str]
    speed_ratios: np.ndarray
    M: np.ndarray
    K: np.ndarray
    C: np.ndarray
    G: np.ndarray  # [n_rotors, n, n]
    K_shaft: np.ndarray
    K_bearing: np.ndarray
    C_bearing: np.ndarray
    alpha0: float
    beta0: float
    damping_include_bearings: bool
    elements: list[ShaftElement]
    bearings: list[Bearing]
    unbalance: np.ndarray  # rows: node (0-based), m·r (kg·m), phase (rad), rotor index
    probes: list[Probe]
    fault_specs: list[FaultSpec]
    max_speed_rad_s: float
    default_speed_rad_s: float

    # --- sizes and names ------------------------------------------------
    @property
    def n_nodes(self) -> int:
        return len(self.node_labels)

    @property
    def n_dof(self) -> int:
        return 4 * self.n_nodes

    @property
    def n_rotors(self) -> int:
        return len(self.rotor_names)

    @cached_property
    def dof_names(self) -> list[str]:
        return [f"{lab}:{d}" for lab in self.node_labels for d in DOF_NAMES]

    def node_index(self, node: int | str) -> int:
        """0-based index of a user node number (1-based, as in the file)."""
        key = str(node)
        try:
            return self.node_labels.index(key)
        except ValueError:
            raise KeyError(f"node {node} does not exist in {self.name} "
                           f"(nodes {self.node_labels[0]}..{self.node_labels[-1]})") from None

    def dof_index(self, node: int | str, direction: str) -> int:
        """Global DOF index of ``direction`` (x, y, rx, ry) at a user node."""
        return 4 * self.node_index(node) + DOF_NAMES.index(direction)

    def speeds(self, speed_ref: float) -> np.ndarray:
        """Spin speed of every rotor (rad/s) for a reference speed."""
        return self.speed_ratios * speed_ref

    # --- matrices -------------------------------------------------------
    def gyroscopic(self, speed_ref: float) -> np.ndarray:
        """Σ_j Ω_j G_j for a reference speed (n×n)."""
        return np.tensordot(self.speeds(speed_ref), self.G, axes=1)

    def damping_with_gyroscopic(self, speed_ref: float) -> np.ndarray:
        return self.C + self.gyroscopic(speed_ref)

    @cached_property
    def sparse(self) -> dict[str, sp.csr_matrix]:
        """CSR copies of M, K, C and each G (keys "M", "K", "C", "G0", "G1", ...)."""
        out = {k: sp.csr_matrix(getattr(self, k)) for k in ("M", "K", "C")}
        for j in range(self.n_rotors):
            out[f"G{j}"] = sp.csr_matrix(self.G[j])
        return out

    def unbalance_vectors(self) -> np.ndarray:
        """Complex unbalance shape per rotor, ``U[j]`` (n,), such that the
        steady force of rotor j is ``Re(Ω_j² U[j] e^{iΩ_j t})``."""
        U = np.zeros((self.n_rotors, self.n_dof), dtype=complex)
        for node, mr, phase, rotor in self.unbalance:
            n, r = int(node), int(rotor)
            a = mr * np.exp(1j * phase)
            U[r, 4 * n] += a
            U[r, 4 * n + 1] += -1j * a
        return U

    def unbalance_force(
        self, theta: np.ndarray, theta_dot: np.ndarray, theta_ddot: np.ndarray
    ) -> np.ndarray:
        """Unbalance force (n,) for each rotor's angle, speed and acceleration
        (arrays of length n_rotors)."""
        f = np.zeros(self.n_dof)
        for node, mr, phase, rotor in self.unbalance:
            n, r = int(node), int(rotor)
            a = theta[r] + phase
            w2, wd = theta_dot[r] ** 2, theta_ddot[r]
            f[4 * n] += mr * (w2 * np.cos(a) + wd * np.sin(a))
            f[4 * n + 1] += mr * (w2 * np.sin(a) - wd * np.cos(a))
        return f

    def probe_matrix(self, probes: list[Probe] | None = None) -> np.ndarray:
        """Rows map q to probe readings (m): ``reading = P @ q``."""
        probes = self.probes if probes is None else probes
        P = np.zeros((len(probes), self.n_dof))
        for i, p in enumerate(probes):
            P[i, 4 * p.node] = np.cos(p.angle_rad)
            P[i, 4 * p.node + 1] = np.sin(p.angle_rad)
        return P

    def bearing(self, name: str) -> Bearing:
        for b in self.bearings:
            if b.name == name:
                return b
        raise KeyError(f"no bearing named {name!r} in {self.name} "
                       f"(bearings: {', '.join(b.name for b in self.bearings)})")

    def without_bearings(self, names: list[str]) -> RotorModel:
        """A copy with the named linear bearings removed (e.g. replaced by an
        oil film). Rayleigh damping is recomputed consistently."""
        keep = [b for b in self.bearings if b.name not in names]
        for n in names:
            self.bearing(n)
        Kb, Cb = _bearing_matrices(keep, self.n_dof)
        K = self.K_shaft + Kb
        C = _rayleigh(self.alpha0, self.beta0, self.M, self.K_shaft, Kb,
                      self.damping_include_bearings) + Cb
        # a new instance: its cached properties (sparse, dof_names) are computed afresh
        return dataclasses.replace(self, K=K, C=C, K_bearing=Kb, C_bearing=Cb, bearings=keep)

    @property
    def total_mass_kg(self) -> float:
        ex = np.zeros(self.n_dof)
        ex[0::4] = 1.0
        return float(ex @ self.M @ ex)


def _bearing_matrices(bearings: list[Bearing], n: int) -> tuple[np.ndarray, np.ndarray]:
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    for b in bearings:
        d = b.dofs
        K[np.ix_(d, d)] += b.block("K")
        C[np.ix_(d, d)] += b.block("C")
    return K, C


def _rayleigh(alpha0, beta0, M, K_shaft, K_bearing, include_bearings) -> np.ndarray:
    K_ref = K_shaft + K_bearing if include_bearings else K_shaft
    return alpha0 * M + beta0 * K_ref


def build_model(desc: RotorDescription) -> RotorModel:
    """Assemble the FE model of a validated rotor description."""
    rotor_index = {r.name: i for i, r in enumerate(desc.rotors)}
    materials = {
        k: Material(k, m.youngs_modulus_pa, m.density_kg_m3, m.poisson)
        for k, m in desc.materials.items()
    }

    labels: list[str] = []
    z: list[float] = []
    node_rot: list[int] = []
    user_to_index: dict[int, int] = {}
    pending: list[tuple] = []  # (label, seg, i, j, rotor, L, od, id, mat)
    for shaft in desc.shafts:
        r = rotor_index[shaft.rotor]
        zc = shaft.z_start_m
        user_to_index[shaft.first_node] = len(labels)
        labels.append(str(shaft.first_node))
        z.append(zc)
        node_rot.append(r)
        for k, seg in enumerate(shaft.segments):
            le = seg.length_m / seg.subdivide
            for s in range(seg.subdivide):
                i = len(labels) - 1
                zc += le
                last = s == seg.subdivide - 1
                labels.append(str(seg.node_j) if last else f"{seg.node_i}.{s + 1}")
                z.append(zc)
                node_rot.append(r)
                pending.append((seg.label, k, i, i + 1, r, le, seg.od_m, seg.id_m,
                                materials[seg.material]))
            user_to_index[seg.node_j] = len(labels) - 1

    n_nodes = len(labels)
    n = 4 * n_nodes
    n_rot = len(desc.rotors)
    M = np.zeros((n, n))
    K_shaft = np.zeros((n, n))
    G = np.zeros((n_rot, n, n))
    elements: list[ShaftElement] = []
    for label, seg, i, j, r, L, od, idm, mat in pending:
        e = shaft_element(L, od, idm, mat)
        el = ShaftElement(label, seg, i, j, r, L, od, idm, mat, e.M, e.K, e.G, e.K_plane)
        d = el.dofs
        M[np.ix_(d, d)] += e.M
        K_shaft[np.ix_(d, d)] += e.K
        G[r][np.ix_(d, d)] += e.G
        elements.append(el)

    for dsk in desc.disks:
        i = user_to_index[dsk.node]
        Md, Gd = disk_matrices(dsk.mass_kg, dsk.polar_kg_m2, dsk.diametral_kg_m2)
        d = np.arange(4 * i, 4 * i + 4)
        M[np.ix_(d, d)] += Md
        G[node_rot[i]][np.ix_(d, d)] += Gd

    bearings = [
        Bearing(
            b.name,
            user_to_index[b.node],
            None if b.node2 is None else user_to_index[b.node2],
            bearing_block(*b.k),
            bearing_block(*b.c),
        )
        for b in desc.bearings
    ]
    K_bearing, C_bearing = _bearing_matrices(bearings, n)
    K = K_shaft + K_bearing
    C = _rayleigh(desc.damping_alpha0, desc.damping_beta0, M, K_shaft, K_bearing,
                  desc.damping_include_bearings) + C_bearing

    _check_supported(K, desc, labels)

    unb = np.array(
        [[user_to_index[u.node], u.mr_kg_m, u.phase_rad, node_rot[user_to_index[u.node]]]
         for u in desc.unbalances],
        dtype=float,
    ).reshape(-1, 4)
    probes = [Probe(p.name, user_to_index[p.node], p.angle_rad) for p in desc.probes]

    return RotorModel(
        name=desc.name,
        source=desc.source,
        node_labels=labels,
        node_z=np.array(z),
        node_rotor=np.array(node_rot, dtype=int),
        rotor_names=[r.name for r in desc.rotors],
        speed_ratios=np.array([r.speed_ratio for r in desc.rotors]),
        M=M,
        K=K,
        C=C,
        G=G,
        K_shaft=K_shaft,
        K_bearing=K_bearing,
        C_bearing=C_bearing,
        alpha0=desc.damping_alpha0,
        beta0=desc.damping_beta0,
        damping_include_bearings=desc.damping_include_bearings,
        elements=elements,
        bearings=bearings,
        unbalance=unb,
        probes=probes,
        fault_specs=list(desc.faults),
        max_speed_rad_s=desc.speed_max_rad_s,
        default_speed_rad_s=desc.speed_default_rad_s,
    )


def _check_supported(K: np.ndarray, desc: RotorDescription, labels: list[str]) -> None:
    """Refuse a rotor whose stiffness is singular (it floats on its bearings)."""
    scale = np.sqrt(np.abs(np.diag(K))) + 1e-300
    Ks = K / scale[:, None] / scale[None, :]
    try:
        sla.cholesky(Ks, lower=True)
        w = sla.eigvalsh(Ks, subset_by_index=[0, 0])[0]
        ok = w > 1e-11
    except (sla.LinAlgError, ValueError):
        ok = False
    if not ok:
        w, v = sla.eigh(Ks, subset_by_index=[0, 0])
        mode = np.abs(v[:, 0])
        node = labels[int(np.argmax(mode.reshape(-1, 4).sum(axis=1)))]
        raise RotorFileError(
            desc.source,
            "bearings",
            "the rotor is not held: its stiffness matrix is singular (a rigid-body motion "
            f"is free, largest at node {node}); each shaft needs bearings to ground, or to "
            "a supported shaft, at two stations at least",
        )
