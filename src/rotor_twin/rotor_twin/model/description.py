"""A rotor described as plain data: what a rotor file says, validated, in SI units.

``rotor_twin.io.rotor_file`` parses YAML into these records; ``rotor_twin.model.assembly``
builds the finite-element model from them. Neither needs the other.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class MaterialSpec:
    name: str
    youngs_modulus_pa: float
    density_kg_m3: float
    poisson: float


@dataclass(frozen=True)
class SegmentSpec:
    """One shaft segment from node ``node_i`` to ``node_j`` (user numbers)."""

    label: str
    node_i: int
    node_j: int
    length_m: float
    od_m: float
    id_m: float
    material: str
    subdivide: int
    entry: str


@dataclass(frozen=True)
class ShaftSpec:
    name: str
    rotor: str
    first_node: int
    z_start_m: float
    segments: tuple[SegmentSpec, ...]


@dataclass(frozen=True)
class DiskSpec:
    node: int
    mass_kg: float
    polar_kg_m2: float
    diametral_kg_m2: float
    entry: str


@dataclass(frozen=True)
class BearingSpec:
    name: str
    node: int
    node2: int | None  # None: to ground
    k: tuple[float, float, float, float]  # kxx, kxy, kyx, kyy (N/m)
    c: tuple[float, float, float, float]  # cxx, cxy, cyx, cyy (N·s/m)
    entry: str


@dataclass(frozen=True)
class UnbalanceSpec:
    node: int
    mr_kg_m: float
    phase_rad: float
    entry: str


@dataclass(frozen=True)
class ProbeSpec:
    name: str
    node: int
    angle_rad: float
    entry: str


@dataclass(frozen=True)
class FaultSpec:
    """A malfunction declared in the file; its parameters are checked by
    ``rotor_twin.faults`` when the model is built."""

    name: str
    kind: str
    params: dict[str, Any]
    active: bool
    entry: str


@dataclass(frozen=True)
class ClearanceSpec:
    """A plane with a known radial clearance (a seal): a rub candidate for diagnosis."""

    name: str
    node: int
    clearance_m: float
    contact_stiffness_n_per_m: float | None
    friction: float | None
    entry: str


@dataclass(frozen=True)
class DiagnosisSpec:
    """What the comparator may suspect (``diagnosis:``): extra rub planes and the
    elements that may crack (None: every solid shaft element, ranked)."""

    clearances: tuple[ClearanceSpec, ...] = ()
    crack_candidates: tuple[tuple[int, int], ...] | None = None


@dataclass(frozen=True)
class RotorSpec:
    name: str
    speed_ratio: float


@dataclass
class RotorDescription:
    """Everything a rotor file says, validated, in SI units."""

    source: str
    name: str
    description: str
    materials: dict[str, MaterialSpec]
    rotors: list[RotorSpec]
    shafts: list[ShaftSpec]
    disks: list[DiskSpec]
    bearings: list[BearingSpec]
    damping_alpha0: float
    damping_beta0: float
    damping_include_bearings: bool
    unbalances: list[UnbalanceSpec]
    probes: list[ProbeSpec]
    faults: list[FaultSpec]
    speed_max_rad_s: float
    speed_default_rad_s: float
    diagnosis: DiagnosisSpec = field(default_factory=DiagnosisSpec)
    raw: dict[str, Any] = field(repr=False, default_factory=dict)
