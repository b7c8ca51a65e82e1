"""Global assembly of the finite-element rotor model.

``build_model(description)`` turns a validated :class:`RotorDescription` into
a :class:`RotorModel` holding M, K, C and one gyroscopic matrix per rotor
(per unit speed of that rotor), plus unbalances, probes and bearings.
See docs/conventions.md for DOF order and the equation of motion.
"""

from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from rotor_twin.errors import RotorFileError, UserError
from rotor_twin.model.bearings import CoefficientTable, SpeedDependentSupports
from rotor_twin.model.description import DiagnosisSpec, FaultSpec, RotorDescription
from rotor_twin.model.elements import Material, bearing_block, disk_matrices, shaft_element


class FreeRotorError(UserError, ValueError):
    """An analysis that needs supports asked of a free-free rotor."""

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
    od_end_m: float | None = None  # tapered element: diameters at node j
    id_end_m: float | None = None

    @property
    def dofs(self) -> np.ndarray:
        return np.r_[4 * self.node_i : 4 * self.node_i + 4, 4 * self.node_j : 4 * self.node_j + 4]

    @property
    def tapered(self) -> bool:
        return self.od_end_m is not None or self.id_end_m is not None

    def diameters(self, xi: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Outer and inner diameter (m) at ξ = (z − z_i)/L along the element."""
        xi = np.asarray(xi, dtype=float)
        od2 = self.od_m if self.od_end_m is None else self.od_end_m
        id2 = self.id_m if self.id_end_m is None else self.id_end_m
        return self.od_m + (od2 - self.od_m) * xi, self.id_m + (id2 - self.id_m) * xi


@dataclass(frozen=True)
class Bearing:
    """A linear bearing to ground (``node_j is None``) or between two nodes.

    With a coefficient ``table`` (speed-dependent), ``K`` and ``C`` are its values at
    the model's ``bearing_speed_rad_s``; :meth:`RotorModel.at_speed` evaluates them at
    any speed. ``rotor`` is the rotor whose spin speed the table is indexed by (the
    one owning ``node_i``)."""

    name: str
    node_i: int
    node_j: int | None
    K: np.ndarray  # 2x2 on (x, y)
    C: np.ndarray  # 2x2
    table: CoefficientTable | None = field(default=None, repr=False)
    rotor: int = 0

    @property
    def speed_dependent(self) -> bool:
        return self.table is not None

    def at_speed(self, journal_speed: float) -> Bearing:
        """The constant bearing this one is at a journal speed (rad/s)."""
        if self.table is None:
            return self
        K, C = self.table.matrices(journal_speed)
        return dataclasses.replace(self, K=K, C=C, table=None)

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
    diagnosis: DiagnosisSpec = field(default_factory=DiagnosisSpec)
    M_shaft: np.ndarray | None = field(default=None, repr=False)  # shaft elements' mass only
    alpha0_mass: str = "all"  # "all": alpha0·M; "shaft": alpha0·M_shaft
    gravity_m_s2: np.ndarray = field(default_factory=lambda: np.array([0.0, -9.80665]))
    held: bool = True  # False: a free-free rotor (no supports; modes only)
    bearing_speed_rad_s: float | None = None  # reference speed of K, C (table bearings)
    # constant-coefficient models at recent speeds (at_speed); never copied to a new model
    _speed_models: OrderedDict = field(init=False, default_factory=OrderedDict, repr=False,
                                       compare=False)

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
        return self._with_bearings(keep, self.bearing_speed_rad_s
                                   if any(b.table is not None for b in keep) else None)

    def _with_bearings(self, bearings: list[Bearing], bearing_speed: float | None
                       ) -> RotorModel:
        Kb, Cb = _bearing_matrices(bearings, self.n_dof)
        K = self.K_shaft + Kb
        C = _rayleigh(self.alpha0, self.beta0, self.rayleigh_mass, self.K_shaft, Kb,
                      self.damping_include_bearings) + Cb
        return self._replace(K=K, C=C, K_bearing=Kb, C_bearing=Cb, bearings=bearings,
                             bearing_speed_rad_s=bearing_speed)

    def _replace(self, **changes) -> RotorModel:
        """A copy with some fields changed: a new instance, whose cached properties
        (sparse, dof_names, supports, the per-speed models) are computed afresh."""
        return dataclasses.replace(self, **changes)

    @property
    def rayleigh_mass(self) -> np.ndarray:
        """The mass matrix alpha0 multiplies (all, or the shaft elements' only)."""
        return self.M_shaft if self.alpha0_mass == "shaft" and self.M_shaft is not None \
            else self.M

    # --- speed-dependent bearings ------------------------------------------
    @property
    def speed_dependent(self) -> bool:
        """True if a bearing's coefficients depend on speed (a table)."""
        return any(b.table is not None for b in self.bearings)

    def at_speed(self, speed_ref: float) -> RotorModel:
        """The model with every table bearing evaluated at reference speed ``speed_ref``
        (rad/s; each at the speed of the rotor owning its node): a constant-coefficient
        model, exact at that speed. Without tables: the model itself. Cached per speed.
        Raises :class:`SpeedOutOfRangeError` outside a table that refuses it."""
        if not self.speed_dependent:
            return self
        key = float(speed_ref)
        cache = self._speed_models
        hit = cache.get(key)
        if hit is not None:
            cache.move_to_end(key)
            return hit
        bearings = [b.at_speed(abs(self.speed_ratios[b.rotor]) * key) for b in self.bearings]
        out = self._with_bearings(bearings, None)
        cache[key] = out
        if len(cache) > 64:
            cache.popitem(last=False)
        return out

    @cached_property
    def supports(self) -> SpeedDependentSupports | None:
        """The table bearings as a small block on their DOFs (None without tables):
        ``K(Ω) = K + P ΔK(Ω) Pᵀ`` (see :class:`SpeedDependentSupports`)."""
        tabs = [b for b in self.bearings if b.table is not None]
        if not tabs:
            return None
        dofs = np.unique(np.concatenate([b.dofs for b in tabs]))
        where = {int(d): k for k, d in enumerate(dofs)}
        entries = []
        r = len(dofs)
        K, C = np.zeros((r, r)), np.zeros((r, r))
        for b in tabs:
            loc = np.array([where[int(d)] for d in b.dofs])
            two = b.node_j is not None
            entries.append((b.table, loc, two, abs(float(self.speed_ratios[b.rotor]))))
            K[np.ix_(loc, loc)] += b.block("K")
            C[np.ix_(loc, loc)] += b.block("C")
        beta = self.beta0 if self.damping_include_bearings else 0.0
        return SpeedDependentSupports(dofs, entries, K, C + beta * K, beta,
                                      float(self.bearing_speed_rad_s or 0.0))

    def check_speeds(self, speeds_ref) -> None:
        """Raise :class:`SpeedOutOfRangeError` if a reference speed leaves a bearing
        table that refuses it (nothing to check without tables)."""
        if self.supports is not None:
            self.supports.check(speeds_ref)

    # --- gravity and supports ----------------------------------------------
    def gravity_load(self, gravity_m_s2: np.ndarray | None = None) -> np.ndarray:
        """Nodal forces (N, n_dof) of the weight: the consistent mass matrix times the
        uniform acceleration field (shaft elements' distributed weight with its
        consistent end moments, disks' weight at their nodes)."""
        g = self.gravity_m_s2 if gravity_m_s2 is None else np.asarray(gravity_m_s2, float)
        a = np.zeros(self.n_dof)
        a[0::4], a[1::4] = g[0], g[1]
        return self.M @ a

    def static_deflection(self, speed_ref: float | None = None,
                          force: np.ndarray | None = None) -> np.ndarray:
        """Static deflection (m, rad; n_dof) under gravity (or ``force``, N) on the
        bearings at reference speed ``speed_ref`` (default: the file's default speed;
        it matters only for speed-dependent bearings): ``K(Ω) q = f``."""
        self.require_held("a static analysis")
        m = self.at_speed(self.default_speed_rad_s if speed_ref is None else speed_ref)
        f = m.gravity_load() if force is None else np.asarray(force, dtype=float)
        return np.linalg.solve(m.K, f)

    def bearing_reactions(self, q: np.ndarray, speed_ref: float | None = None
                          ) -> dict[str, np.ndarray]:
        """Force (N, x and y) each bearing exerts on the shaft at its ``node`` for a
        deflection ``q`` (the stiffness part: a static load); an inter-shaft bearing
        pushes its ``node2`` with the opposite force."""
        m = self.at_speed(self.default_speed_rad_s if speed_ref is None else speed_ref)
        out = {}
        for b in m.bearings:
            d = 4 * b.node_i + np.arange(2)
            rel = q[d] - (q[4 * b.node_j + np.arange(2)] if b.node_j is not None else 0.0)
            out[b.name] = -b.K @ rel
        return out

    def require_held(self, what: str) -> None:
        """Refuse ``what`` on a free-free rotor (it needs supports)."""
        if not self.held:
            raise FreeRotorError(
                f"{self.name} is a free-free rotor (no bearings): {what} needs supports; "
                "its modes (rotor-twin modes / campbell) are available")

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
    """``alpha0 M + beta0 K_shaft (+ beta0 K_bearing)``; ``M`` is the mass alpha0 takes."""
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
    pending: list[tuple] = []  # (label, seg, i, j, rotor, L, od, id, mat, od_end, id_end)
    for shaft in desc.shafts:
        r = rotor_index[shaft.rotor]
        zc = shaft.z_start_m
        user_to_index[shaft.first_node] = len(labels)
        labels.append(str(shaft.first_node))
        z.append(zc)
        node_rot.append(r)
        for k, seg in enumerate(shaft.segments):
            le = seg.length_m / seg.subdivide
            od2 = seg.od_m if seg.od_end_m is None else seg.od_end_m
            id2 = seg.id_m if seg.id_end_m is None else seg.id_end_m
            for s in range(seg.subdivide):
                i = len(labels) - 1
                zc += le
                last = s == seg.subdivide - 1
                labels.append(str(seg.node_j) if last else f"{seg.node_i}.{s + 1}")
                z.append(zc)
                node_rot.append(r)
                a0, a1 = s / seg.subdivide, (s + 1) / seg.subdivide
                if seg.tapered:  # linear diameters over the segment, split exactly
                    dims = (seg.od_m + (od2 - seg.od_m) * a0, seg.id_m + (id2 - seg.id_m) * a0,
                            seg.od_m + (od2 - seg.od_m) * a1, seg.id_m + (id2 - seg.id_m) * a1)
                else:
                    dims = (seg.od_m, seg.id_m, None, None)
                pending.append((seg.label, k, i, i + 1, r, le, dims[0], dims[1],
                                materials[seg.material], dims[2], dims[3]))
            user_to_index[seg.node_j] = len(labels) - 1

    n_nodes = len(labels)
    n = 4 * n_nodes
    n_rot = len(desc.rotors)
    M = np.zeros((n, n))
    K_shaft = np.zeros((n, n))
    G = np.zeros((n_rot, n, n))
    elements: list[ShaftElement] = []
    for label, seg, i, j, r, L, od, idm, mat, od2, id2 in pending:
        e = shaft_element(L, od, idm, mat, od_end=od2, id_end=id2)
        el = ShaftElement(label, seg, i, j, r, L, od, idm, mat, e.M, e.K, e.G, e.K_plane,
                          od2, id2)
        d = el.dofs
        M[np.ix_(d, d)] += e.M
        K_shaft[np.ix_(d, d)] += e.K
        G[r][np.ix_(d, d)] += e.G
        elements.append(el)
    M_shaft = M.copy()

    for dsk in desc.disks:
        i = user_to_index[dsk.node]
        Md, Gd = disk_matrices(dsk.mass_kg, dsk.polar_kg_m2, dsk.diametral_kg_m2)
        d = np.arange(4 * i, 4 * i + 4)
        M[np.ix_(d, d)] += Md
        G[node_rot[i]][np.ix_(d, d)] += Gd

    ratios = np.array([r.speed_ratio for r in desc.rotors])
    g_rad = math.radians(desc.gravity_direction_deg)
    gravity = desc.gravity_m_s2 * np.array([math.cos(g_rad), math.sin(g_rad)])
    gravity[np.abs(gravity) < 1e-15 * max(desc.gravity_m_s2, 1.0)] = 0.0
    has_tables = any(b.table is not None or b.fluid_film is not None for b in desc.bearings)
    ref_speed = desc.speed_default_rad_s if has_tables else None

    bearings: list[Bearing] = []
    films = []
    for b in desc.bearings:
        i = user_to_index[b.node]
        j = None if b.node2 is None else user_to_index[b.node2]
        table = None
        if b.table is not None:
            t = b.table
            table = CoefficientTable(b.name, np.array(t.speeds_rad_s), np.array(t.values),
                                     t.interpolation, t.outside)
        bearings.append(Bearing(b.name, i, j, bearing_block(*b.k), bearing_block(*b.c),
                                table, node_rot[i]))
        if b.fluid_film is not None:
            films.append((len(bearings) - 1, b))
    if films:
        from rotor_twin.model.fluid_film import film_tables

        tabs = film_tables(desc, [(k, bearings[k], spec.fluid_film) for k, spec in films],
                           bearings, M, K_shaft, gravity, ratios)
        for k, tab in tabs.items():
            bearings[k] = dataclasses.replace(bearings[k], table=tab)
    # tables: K, C at the default speed (each clamped into its table's range)
    for k, b in enumerate(bearings):
        if b.table is not None:
            lo, hi = b.table.speed_range
            w = float(np.clip(abs(ratios[b.rotor]) * ref_speed, lo, hi))  # journal speed
            Kb, Cb = b.table.matrices(w)
            bearings[k] = dataclasses.replace(b, K=Kb, C=Cb)
    K_bearing, C_bearing = _bearing_matrices(bearings, n)
    K = K_shaft + K_bearing
    M_alpha = M_shaft if desc.damping_alpha0_mass == "shaft" else M
    C = _rayleigh(desc.damping_alpha0, desc.damping_beta0, M_alpha, K_shaft, K_bearing,
                  desc.damping_include_bearings) + C_bearing

    held = bool(desc.bearings)
    if held:  # held by the direct terms (cross-coupling neither holds nor frees a rotor)
        direct = [dataclasses.replace(b, K=np.diag(np.diag(b.K))) for b in bearings]
        _check_supported(K_shaft + _bearing_matrices(direct, n)[0], desc, labels)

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
        speed_ratios=ratios,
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
        diagnosis=desc.diagnosis,
        M_shaft=M_shaft,
        alpha0_mass=desc.damping_alpha0_mass,
        gravity_m_s2=gravity,
        held=held,
        bearing_speed_rad_s=ref_speed,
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
            "a supported shaft, at two stations at least (a rotor file without bearings "
            "describes a free-free rotor: modes only)",
        )
