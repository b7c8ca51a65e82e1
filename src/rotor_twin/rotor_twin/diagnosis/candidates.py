"""Where the comparator may look for each fault: rub planes, crack elements, oil films.

From the rotor model (its rotor file):

- **rub candidates**: every node with a known radial clearance — each ``rub`` /
  ``partial_rub`` fault of ``faults:`` and each entry of ``diagnosis.clearances``;
- **crack candidates**: the elements of ``diagnosis.crack_candidates`` (node pairs) or, by
  default (``all``), every solid shaft element (a crack of the library needs a solid
  section), plus the elements of the file's ``crack`` faults; the comparator ranks them;
- **oil-film candidates**: each ``oil_film`` fault (the bearing it would replace), with
  its linearised whirl threshold and whirl frequency ratio when they can be found.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rotor_twin.diagnosis.tracker import PlaneSpec
from rotor_twin.errors import RotorFileError
from rotor_twin.model.assembly import RotorModel

#: contact stiffness and friction assumed for a clearance given without them
DEFAULT_CONTACT_STIFFNESS_N_PER_M = 1.0e9
DEFAULT_FRICTION = 0.15


@dataclass(frozen=True)
class RubCandidate:
    name: str
    node: int  # model node index
    label: str  # "node 24"
    clearance_m: float
    contact_stiffness_n_per_m: float
    friction: float
    partial: bool = False  # a stator arc (partial_rub): contact is intermittent by nature


@dataclass(frozen=True)
class CrackCandidate:
    element: int  # index into model.elements
    label: str  # "element 21-22"
    dofs: np.ndarray = field(repr=False)  # the element's 8 global DOFs


@dataclass(frozen=True)
class FilmCandidate:
    name: str  # the oil_film fault's name
    bearing: str
    node: int
    label: str  # "bearing right_outboard"
    threshold_rad_s: float = math.nan  # linearised whirl onset
    whirl_ratio: float = math.nan  # whirl frequency / speed there


@dataclass(frozen=True)
class Candidates:
    rubs: tuple[RubCandidate, ...]
    cracks: tuple[CrackCandidate, ...]
    films: tuple[FilmCandidate, ...]

    def rub_at(self, node: int) -> RubCandidate | None:
        for r in self.rubs:
            if r.node == node:
                return r
        return None


def element_label(model: RotorModel, e: int) -> str:
    el = model.elements[e]
    return f"element {model.node_labels[el.node_i]}-{model.node_labels[el.node_j]}"


def _element_of(model: RotorModel, a: int, b: int, entry: str) -> int:
    for e, el in enumerate(model.elements):
        if {el.node_i, el.node_j} == {a, b}:
            return e
    raise RotorFileError(model.source, entry, f"nodes {model.node_labels[a]} and "
                         f"{model.node_labels[b]} are not the two ends of one shaft element")


def candidates_from_model(model: RotorModel, film_thresholds: bool = True) -> Candidates:
    """The rub, crack and oil-film candidates the rotor file names (see module doc)."""
    rubs: dict[int, RubCandidate] = {}
    cracks: dict[int, CrackCandidate] = {}
    films: list[FilmCandidate] = []

    def add_crack(e: int) -> None:
        el = model.elements[e]
        if el.id_m > 0:
            return
        dofs = el.dofs
        cracks[e] = CrackCandidate(e, element_label(model, e), dofs)

    for spec in model.fault_specs:
        p = spec.params
        if spec.kind in ("rub", "partial_rub") and "node" in p and "clearance_m" in p:
            node = model.node_index(p["node"])
            rubs.setdefault(node, RubCandidate(
                spec.name, node, f"node {model.node_labels[node]}", float(p["clearance_m"]),
                float(p.get("contact_stiffness_n_per_m", DEFAULT_CONTACT_STIFFNESS_N_PER_M)),
                float(p.get("friction", DEFAULT_FRICTION)), spec.kind == "partial_rub"))
        elif spec.kind == "crack":
            if "nodes" in p:
                a, b = (model.node_index(n) for n in p["nodes"])
                add_crack(_element_of(model, a, b, f"{spec.entry}.nodes"))
        elif spec.kind == "oil_film" and "bearing" in p:
            try:
                b = model.bearing(str(p["bearing"]))
            except KeyError:
                continue
            films.append(FilmCandidate(spec.name, b.name, int(b.node_i),
                                       f"bearing {b.name}"))
    for c in model.diagnosis.clearances:
        node = model.node_index(c.node)
        rubs.setdefault(node, RubCandidate(
            c.name, node, f"node {model.node_labels[node]}", c.clearance_m,
            c.contact_stiffness_n_per_m or DEFAULT_CONTACT_STIFFNESS_N_PER_M,
            DEFAULT_FRICTION if c.friction is None else c.friction))
    if model.diagnosis.crack_candidates is None:
        for e in range(len(model.elements)):
            add_crack(e)
    else:
        for i, (a, b) in enumerate(model.diagnosis.crack_candidates):
            e = _element_of(model, model.node_index(a), model.node_index(b),
                            f"diagnosis.crack_candidates[{i}]")
            if model.elements[e].id_m > 0:
                raise RotorFileError(model.source, f"diagnosis.crack_candidates[{i}]",
                                     f"{element_label(model, e)} is hollow; the crack "
                                     "model needs a solid section")
            add_crack(e)
    if film_thresholds:
        films = [with_threshold(model, f) for f in films]
    return Candidates(tuple(rubs[k] for k in sorted(rubs)),
                      tuple(cracks[k] for k in sorted(cracks)), tuple(films))


def with_threshold(model: RotorModel, film: FilmCandidate) -> FilmCandidate:
    """The film's linearised whirl onset and frequency ratio (NaN when none is found
    below the model's maximum speed)."""
    from dataclasses import replace

    from rotor_twin.faults import registry
    from rotor_twin.faults.oil_whirl import whirl_threshold

    try:
        oil = registry.build_faults(model, [film.name], {film.name: {"active": True}})[0]
        lin = model.without_bearings([film.bearing])
        th, ratio = whirl_threshold(lin, oil, 0.05 * model.max_speed_rad_s,
                                    model.max_speed_rad_s, n_grid=12, xtol=0.5)
    except (ValueError, RotorFileError):
        return film
    return replace(film, threshold_rad_s=th, whirl_ratio=ratio)


def measurement_planes(model: RotorModel) -> list[PlaneSpec]:
    """The comparator's measurement planes: one per node with two probes at different
    angles (the first such pair), carrying the node's known clearance (a rub candidate of
    the rotor file) for the contact fraction. The node and the offline study both use it."""
    clearance = {c.node: c.clearance_m
                 for c in candidates_from_model(model, film_thresholds=False).rubs}
    planes, seen = [], set()
    for i, a in enumerate(model.probes):
        if a.node in seen:
            continue
        for j in range(i + 1, len(model.probes)):
            b = model.probes[j]
            if b.node == a.node and abs(math.sin(b.angle_rad - a.angle_rad)) > 0.5:
                planes.append(PlaneSpec(f"node {model.node_labels[a.node]}", i, j, a.angle_rad,
                                        b.angle_rad, clearance.get(a.node), a.node))
                seen.add(a.node)
                break
    if not planes:
        raise RotorFileError(model.source, "probes", "the comparator needs two probes at one "
                             "node (at different angles) to form a measurement plane")
    return planes
