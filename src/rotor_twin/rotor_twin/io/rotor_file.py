"""Rotor description files (YAML): parsing and validation.

The schema is documented in ``docs/rotor-file.md``. Every user mistake raises
:class:`RotorFileError` naming the file, the entry and what is wrong; callers
(CLI, nodes) print it without a traceback.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from rotor_twin.errors import RotorFileError
from rotor_twin.io.limits import limit, over_limit
from rotor_twin.io.yaml_reader import (
    SafeYamlLoader,
    TextFileError,
    clip,
    describe_yaml_error,
    load_yaml,
    number_problem,
    read_text,
)
from rotor_twin.model.bearings import COEFFICIENT_NAMES, INTERPOLATIONS, OUTSIDE_POLICIES
from rotor_twin.model.description import (
    BearingSpec,
    BearingTableSpec,
    ClearanceSpec,
    DiagnosisSpec,
    DiskSpec,
    FaultSpec,
    FluidFilmSpec,
    MaterialSpec,
    ProbeSpec,
    RotorDescription,
    RotorSpec,
    SegmentSpec,
    ShaftSpec,
    UnbalanceSpec,
)
from rotor_twin.model.plausibility import FAULT_PARAMETERS, check_description

if TYPE_CHECKING:
    from rotor_twin.model.assembly import RotorModel


# The YAML reader (core schema, duplicate keys refused, bounded): rotor_twin.io.yaml_reader.
_Loader = SafeYamlLoader


def yaml_load(text: str) -> Any:
    """Load YAML the way a user writes it (``1e9`` a float, ``0x10`` text), bounded."""
    return load_yaml(text)


_TOP_KEYS = {
    "name",
    "description",
    "materials",
    "rotors",
    "shafts",
    "disks",
    "bearings",
    "damping",
    "unbalances",
    "probes",
    "faults",
    "speed",
    "diagnosis",
    "gravity",
}


class _Checker:
    """Small helpers that raise RotorFileError with the file and entry named."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, entry: str, problem: str) -> None:
        raise RotorFileError(self.source, entry, problem)

    def mapping(self, value: Any, entry: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            self.fail(entry, f"expected a mapping of keys, got {type(value).__name__}")
        return value

    def sequence(self, value: Any, entry: str) -> list[Any]:
        if value is None:
            return []
        if not isinstance(value, list):
            self.fail(entry, f"expected a list, got {type(value).__name__}")
        return value

    def keys(self, d: dict[str, Any], entry: str, allowed: set[str], required: set[str]) -> None:
        unknown = sorted(set(d) - allowed, key=str)
        if unknown:
            self.fail(
                entry,
                f"unknown key{'s' if len(unknown) > 1 else ''} "
                f"{', '.join(repr(clip(str(k))) for k in unknown[:5])}"
                f" (allowed: {', '.join(sorted(allowed))})",
            )
        missing = sorted(required - set(d))
        if missing:
            self.fail(entry, f"missing required key{'s' if len(missing) > 1 else ''} "
                      f"{', '.join(map(repr, missing))}")

    def number(
        self,
        d: dict[str, Any],
        key: str,
        entry: str,
        *,
        default: float | None = None,
        positive: bool = False,
        nonnegative: bool = False,
    ) -> float:
        if key not in d:
            if default is None:
                self.fail(entry, f"missing required key {key!r}")
            return float(default)
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            hint = number_problem(v)
            self.fail(f"{entry}.{key}", f"expected a number, got {clip(repr(v))}"
                      + (f": {hint}" if hint else ""))
        if isinstance(v, int) and abs(v) > 1e300:
            self.fail(f"{entry}.{key}", f"an integer of {len(str(abs(v)))} digits is out of "
                      "range")
        v = float(v)
        if not math.isfinite(v):
            self.fail(f"{entry}.{key}", f"must be finite, got {v!r}")
        if positive and v <= 0:
            self.fail(f"{entry}.{key}", f"must be > 0, got {v!r}")
        if nonnegative and v < 0:
            self.fail(f"{entry}.{key}", f"must be >= 0, got {v!r}")
        return v

    def integer(self, d: dict[str, Any], key: str, entry: str, *, default: int | None = None,
                minimum: int | None = None, maximum: str = "node_number") -> int:
        """An integer >= ``minimum`` and within the limit ``maximum`` (rotor_twin.io.limits)."""
        if key not in d:
            if default is None:
                self.fail(entry, f"missing required key {key!r}")
            return int(default)
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, int):
            hint = number_problem(v)
            self.fail(f"{entry}.{key}", f"expected an integer, got {clip(repr(v))}"
                      + (f": {hint}" if hint else ""))
        if minimum is not None and v < minimum:
            self.fail(f"{entry}.{key}", f"must be >= {minimum}, got {clip(str(v))}")
        problem = over_limit(maximum, v) if maximum else ""
        if problem:
            self.fail(f"{entry}.{key}", problem)
        return int(v)

    def string(self, d: dict[str, Any], key: str, entry: str, default: str | None = None) -> str:
        if key not in d:
            if default is None:
                self.fail(entry, f"missing required key {key!r}")
            return default
        v = d[key]
        if not isinstance(v, str) or not v:
            self.fail(f"{entry}.{key}", f"expected a non-empty string, got {clip(repr(v))}")
        return v

    def label(self, d: dict[str, Any], key: str, entry: str, default: str) -> str:
        """A name or a description: text (a number is taken as its text), not a list,
        a mapping, a boolean or nothing."""
        if key not in d:
            return default
        v = d[key]
        if isinstance(v, bool) or not isinstance(v, (str, int, float)) or v == "":
            self.fail(f"{entry}.{key}" if entry != "top level" else key,
                      f"expected a name (text), got {clip(repr(v))}")
        return str(v)

    def angle(self, d: dict[str, Any], base: str, entry: str, default: float = 0.0) -> float:
        """Angle given as ``<base>_deg`` or ``<base>_rad``; returns radians."""
        has_deg, has_rad = f"{base}_deg" in d, f"{base}_rad" in d
        if has_deg and has_rad:
            self.fail(entry, f"give either {base}_deg or {base}_rad, not both")
        if has_deg:
            return math.radians(self.number(d, f"{base}_deg", entry))
        if has_rad:
            return self.number(d, f"{base}_rad", entry)
        return default


def load_rotor_file(path: str | Path) -> RotorDescription:
    """Read and validate a rotor YAML file."""
    source = str(path)
    try:
        text = read_text(path, what="rotor file")
    except TextFileError as exc:
        raise RotorFileError(source, "file", exc.problem) from None
    return parse_rotor_text(text, source)


def parse_rotor_text(text: str, source: str = "<string>") -> RotorDescription:
    """Parse rotor YAML text; ``source`` names it in error messages."""
    size = len(text.encode("utf-8", "surrogatepass"))
    if size > limit("file_bytes"):
        raise RotorFileError(source, "file", over_limit("file_bytes", size))
    try:
        data = yaml_load(text)
    except yaml.YAMLError as exc:
        where, problem = describe_yaml_error(exc)
        raise RotorFileError(source, where, problem) from None
    if data is None:
        raise RotorFileError(source, "file", "holds no YAML document (only comments or "
                             "blank lines)")
    return parse_rotor_dict(data, source)


#: Entries counted before they are parsed: (path in the file, limit).
_COUNTED = (("materials", "materials"), ("rotors", "rotors"), ("shafts", "shafts"),
            ("disks", "disks"), ("bearings", "bearings"), ("unbalances", "unbalances"),
            ("probes", "probes"), ("faults", "faults"))


def _check_counts(data: Any, source: str) -> None:
    """Refuse entry counts above their limits before anything is parsed."""
    if not isinstance(data, dict):
        return
    for key, name in _COUNTED:
        v = data.get(key)
        if isinstance(v, (list, dict)) and len(v) > limit(name):
            raise RotorFileError(source, key, over_limit(name, len(v)))
    shafts = data.get("shafts")
    for i, s in enumerate(shafts if isinstance(shafts, list) else []):
        segs = s.get("segments") if isinstance(s, dict) else None
        if isinstance(segs, list) and len(segs) > limit("segments"):
            raise RotorFileError(source, f"shafts[{i}].segments",
                                 over_limit("segments", len(segs)))


def _check_size(desc: RotorDescription) -> None:
    """The model's size (elements, DOFs) within its limits, before anything is built."""
    elements = sum(seg.subdivide for s in desc.shafts for seg in s.segments)
    if elements > limit("elements"):
        worst = max((seg for s in desc.shafts for seg in s.segments), key=lambda g: g.subdivide)
        raise RotorFileError(desc.source, "shafts", over_limit("elements", elements)
                             + f" (largest subdivide: {worst.subdivide} at {worst.entry})")
    dof = 4 * sum(1 + sum(seg.subdivide for seg in s.segments) for s in desc.shafts)
    if dof > limit("dof"):
        raise RotorFileError(desc.source, "shafts", over_limit("dof", dof))


def parse_rotor_dict(data: Any, source: str = "<dict>") -> RotorDescription:
    """Validate a rotor description already loaded from YAML: its entries, the limits on
    its size (rotor_twin.io.limits) and the plausibility of its values
    (rotor_twin.model.plausibility: the impossible refused, the unusual warned about)."""
    _check_counts(data, source)
    desc = _parse_rotor_dict(data, source)
    _check_size(desc)
    _check_fault_numbers(desc)
    check_description(desc)
    return desc


def _check_fault_numbers(desc: RotorDescription) -> None:
    """The faults' numeric parameters are numbers (their kinds check the rest when the
    faults are built; this makes every command refuse ``clearance_m: 0x10``)."""
    for f in desc.faults:
        for key, v in f.params.items():
            if key in FAULT_PARAMETERS and v is not None and (
                    isinstance(v, bool) or not isinstance(v, (int, float))):
                hint = number_problem(v)
                raise RotorFileError(desc.source, f"{f.entry}.{key}", f"expected a number, "
                                     f"got {clip(repr(v))}" + (f": {hint}" if hint else ""))


def _parse_rotor_dict(data: Any, source: str = "<dict>") -> RotorDescription:
    """Validate a rotor description already loaded from YAML."""
    ck = _Checker(source)
    data = ck.mapping(data, "top level")
    ck.keys(data, "top level", _TOP_KEYS, {"materials", "shafts"})

    name = ck.label(data, "name", "top level", Path(source).stem)
    description = ck.label(data, "description", "top level", "") \
        if data.get("description") != "" else ""

    materials: dict[str, MaterialSpec] = {}
    mats = ck.mapping(data["materials"], "materials")
    if not mats:
        ck.fail("materials", "at least one material is needed")
    for mname, m in mats.items():
        entry = f"materials.{mname}"
        m = ck.mapping(m, entry)
        ck.keys(m, entry, {"youngs_modulus_pa", "density_kg_m3", "poisson"},
                {"youngs_modulus_pa", "density_kg_m3"})
        nu = ck.number(m, "poisson", entry, default=0.3)
        if not -1.0 < nu < 0.5:
            ck.fail(f"{entry}.poisson", f"must lie in (-1, 0.5), got {nu}")
        materials[str(mname)] = MaterialSpec(
            str(mname),
            ck.number(m, "youngs_modulus_pa", entry, positive=True),
            ck.number(m, "density_kg_m3", entry, positive=True),
            nu,
        )

    rotors: list[RotorSpec] = []
    for i, r in enumerate(ck.sequence(data.get("rotors"), "rotors")):
        entry = f"rotors[{i}]"
        r = ck.mapping(r, entry)
        ck.keys(r, entry, {"name", "speed_ratio"}, {"name"})
        ratio = ck.number(r, "speed_ratio", entry, default=1.0)
        if ratio == 0:
            ck.fail(f"{entry}.speed_ratio", "must not be zero (a shaft that does not spin "
                    "is a stator: model it with bearings)")
        rotors.append(RotorSpec(ck.string(r, "name", entry), ratio))
    if not rotors:
        rotors = [RotorSpec("rotor", 1.0)]
    rotor_names = [r.name for r in rotors]
    if len(set(rotor_names)) != len(rotor_names):
        ck.fail("rotors", "rotor names must be unique")

    shafts: list[ShaftSpec] = []
    node_owner: dict[int, str] = {}
    shaft_list = ck.sequence(data["shafts"], "shafts")
    if not shaft_list:
        ck.fail("shafts", "at least one shaft is needed")
    for s_i, s in enumerate(shaft_list):
        entry = f"shafts[{s_i}]"
        s = ck.mapping(s, entry)
        ck.keys(s, entry, {"name", "rotor", "first_node", "z_start_m", "material", "segments"},
                {"segments"})
        sname = ck.string(s, "name", entry, default=f"shaft{s_i + 1}")
        rotor = ck.string(s, "rotor", entry, default=rotor_names[0])
        if rotor not in rotor_names:
            ck.fail(f"{entry}.rotor",
                    f"unknown rotor {rotor!r} (declared: {', '.join(rotor_names)})")
        first = ck.integer(s, "first_node", entry, default=1, minimum=1)
        z0 = ck.number(s, "z_start_m", entry, default=0.0)
        default_mat = s.get("material")
        segs: list[SegmentSpec] = []
        seg_list = ck.sequence(s["segments"], f"{entry}.segments")
        if not seg_list:
            ck.fail(f"{entry}.segments", "a shaft needs at least one segment")
        for k, seg in enumerate(seg_list):
            se = f"{entry}.segments[{k}]"
            seg = ck.mapping(seg, se)
            ck.keys(seg, se, {"length_m", "od_m", "id_m", "od_end_m", "id_end_m", "material",
                              "subdivide", "label"},
                    {"length_m", "od_m"})
            L = ck.number(seg, "length_m", se, positive=True)
            od = ck.number(seg, "od_m", se, positive=True)
            idm = ck.number(seg, "id_m", se, default=0.0, nonnegative=True)
            od2 = ck.number(seg, "od_end_m", se, default=od, positive=True)
            id2 = ck.number(seg, "id_end_m", se, default=idm, nonnegative=True)
            if idm >= od:
                ck.fail(f"{se}.id_m", f"inner diameter {idm} m must be smaller than the outer "
                        f"diameter {od} m")
            if id2 >= od2:
                ck.fail(f"{se}.id_end_m", f"inner diameter {id2} m at the segment's end must "
                        f"be smaller than the outer diameter there ({od2} m)")
            mat = seg.get("material", default_mat)
            if mat is None:
                ck.fail(se, "no material (give it here or on the shaft)")
            if not isinstance(mat, str) or mat not in materials:
                ck.fail(f"{se}.material", f"unknown material {mat!r} (declared: "
                        f"{', '.join(materials)})")
            sub = ck.integer(seg, "subdivide", se, default=1, minimum=1, maximum="elements")
            label = ck.label(seg, "label", se, f"{sname}:{k + 1}")
            segs.append(SegmentSpec(label, first + k, first + k + 1, L, od, idm, mat, sub, se,
                                    None if od2 == od else od2, None if id2 == idm else id2))
        for n in range(first, first + len(segs) + 1):
            if n in node_owner:
                ck.fail(entry, f"node {n} is already used by shaft {node_owner[n]!r}; "
                        "shafts need distinct node numbers")
            node_owner[n] = sname
        shafts.append(ShaftSpec(sname, rotor, first, z0, tuple(segs)))

    nodes = set(node_owner)

    def node_ref(d: dict[str, Any], key: str, entry: str) -> int:
        n = ck.integer(d, key, entry, minimum=1)
        if n not in nodes:
            ck.fail(f"{entry}.{key}", f"node {n} does not exist (nodes are "
                    f"{min(nodes)}..{max(nodes)})")
        return n

    disks: list[DiskSpec] = []
    for i, dsk in enumerate(ck.sequence(data.get("disks"), "disks")):
        entry = f"disks[{i}]"
        dsk = ck.mapping(dsk, entry)
        ck.keys(dsk, entry, {"node", "mass_kg", "polar_kg_m2", "diametral_kg_m2"},
                {"node", "mass_kg"})
        disks.append(DiskSpec(
            node_ref(dsk, "node", entry),
            ck.number(dsk, "mass_kg", entry, positive=True),
            ck.number(dsk, "polar_kg_m2", entry, default=0.0, nonnegative=True),
            ck.number(dsk, "diametral_kg_m2", entry, default=0.0, nonnegative=True),
            entry,
        ))

    bearings: list[BearingSpec] = []
    bkeys = {"name", "node", "node2", *COEFFICIENT_NAMES, "table", "fluid_film"}
    for i, b in enumerate(ck.sequence(data.get("bearings"), "bearings")):
        entry = f"bearings[{i}]"
        b = ck.mapping(b, entry)
        ck.keys(b, entry, bkeys, {"node"})
        n1 = node_ref(b, "node", entry)
        n2 = node_ref(b, "node2", entry) if "node2" in b and b["node2"] is not None else None
        if n2 == n1:
            ck.fail(f"{entry}.node2", "an inter-shaft bearing needs two different nodes")
        bname = ck.label(b, "name", entry, f"bearing{i + 1}")
        kinds = [key for key in ("table", "fluid_film") if key in b]
        typed = [key for key in COEFFICIENT_NAMES if key in b]
        if len(kinds) > 1 or (kinds and typed):
            ck.fail(entry, "give the coefficients one way: constant kxx..cyy, a table, or a "
                    f"fluid_film (got {', '.join(kinds + typed)})")
        k = tuple(ck.number(b, key, entry, default=0.0) for key in ("kxx", "kxy", "kyx", "kyy"))
        c = tuple(ck.number(b, key, entry, default=0.0) for key in ("cxx", "cxy", "cyx", "cyy"))
        if k[0] < 0 or k[3] < 0 or c[0] < 0 or c[3] < 0:
            ck.fail(entry, "direct stiffness and damping (kxx, kyy, cxx, cyy) must be >= 0")
        table = _bearing_table(ck, b["table"], f"{entry}.table") if "table" in b else None
        film = None
        if "fluid_film" in b:
            if n2 is not None:
                ck.fail(f"{entry}.fluid_film", "a fluid-film bearing supports a journal on "
                        "ground; an inter-shaft bearing takes a table or constants")
            film = _fluid_film(ck, b["fluid_film"], f"{entry}.fluid_film")
        bearings.append(BearingSpec(bname, n1, n2, k, c, entry,  # type: ignore[arg-type]
                                    table=table, fluid_film=film))
    if len({b.name for b in bearings}) != len(bearings):
        ck.fail("bearings", "bearing names must be unique")

    damping = ck.mapping(data.get("damping", {}) or {}, "damping")
    ck.keys(damping, "damping", {"alpha0", "beta0", "include_bearings", "alpha0_mass"}, set())
    alpha0 = ck.number(damping, "alpha0", "damping", default=0.0, nonnegative=True)
    alpha_mass = damping.get("alpha0_mass", "all")
    if alpha_mass not in ("all", "shaft"):
        ck.fail("damping.alpha0_mass", f"expected all (alpha0 multiplies the whole mass "
                f"matrix, disks included) or shaft (the shaft elements' mass only), got "
                f"{alpha_mass!r}")
    beta0 = ck.number(damping, "beta0", "damping", default=0.0, nonnegative=True)
    inc = damping.get("include_bearings", False)
    if not isinstance(inc, bool):
        ck.fail("damping.include_bearings", f"expected true or false, got {inc!r}")

    unbalances: list[UnbalanceSpec] = []
    for i, u in enumerate(ck.sequence(data.get("unbalances"), "unbalances")):
        entry = f"unbalances[{i}]"
        u = ck.mapping(u, entry)
        ck.keys(u, entry, {"node", "mr_kg_m", "phase_deg", "phase_rad"}, {"node", "mr_kg_m"})
        unbalances.append(UnbalanceSpec(
            node_ref(u, "node", entry),
            ck.number(u, "mr_kg_m", entry, nonnegative=True),
            ck.angle(u, "phase", entry),
            entry,
        ))

    probes: list[ProbeSpec] = []
    for i, p in enumerate(ck.sequence(data.get("probes"), "probes")):
        entry = f"probes[{i}]"
        p = ck.mapping(p, entry)
        ck.keys(p, entry, {"name", "node", "angle_deg", "angle_rad"}, {"name", "node"})
        probes.append(ProbeSpec(ck.string(p, "name", entry), node_ref(p, "node", entry),
                                ck.angle(p, "angle", entry), entry))
    if len({p.name for p in probes}) != len(probes):
        ck.fail("probes", "probe names must be unique")

    faults: list[FaultSpec] = []
    fdata = data.get("faults") or {}
    fdata = ck.mapping(fdata, "faults")
    for fname, f in fdata.items():
        entry = f"faults.{fname}"
        f = ck.mapping(f, entry)
        kind = ck.string(f, "kind", entry)
        active = f.get("active", True)
        if not isinstance(active, bool):
            ck.fail(f"{entry}.active", f"expected true or false, got {active!r}")
        params = {k: v for k, v in f.items() if k not in ("kind", "active")}
        for key in ("node", "node2"):
            if key in params:
                node_ref(params, key, entry)
        faults.append(FaultSpec(str(fname), kind, params, active, entry))

    diagnosis = _diagnosis(ck, data.get("diagnosis"), node_ref)

    speed = ck.mapping(data.get("speed", {}) or {}, "speed")
    ck.keys(speed, "speed", {"max_rad_s", "default_rad_s"}, set())
    vmax = ck.number(speed, "max_rad_s", "speed", default=2000.0, positive=True)
    vdef = ck.number(speed, "default_rad_s", "speed", default=min(100.0, vmax), nonnegative=True)
    if vdef > vmax:
        ck.fail("speed.default_rad_s", f"{vdef} rad/s exceeds speed.max_rad_s = {vmax} rad/s")

    gravity = ck.mapping(data.get("gravity", {}) or {}, "gravity")
    ck.keys(gravity, "gravity", {"acceleration_m_s2", "direction_deg"}, set())
    g = ck.number(gravity, "acceleration_m_s2", "gravity", default=9.80665, nonnegative=True)
    g_dir = ck.number(gravity, "direction_deg", "gravity", default=270.0)

    return RotorDescription(
        source=source,
        name=str(name),
        description=description,
        materials=materials,
        rotors=rotors,
        shafts=shafts,
        disks=disks,
        bearings=bearings,
        damping_alpha0=alpha0,
        damping_beta0=beta0,
        damping_include_bearings=inc,
        unbalances=unbalances,
        probes=probes,
        faults=faults,
        speed_max_rad_s=vmax,
        speed_default_rad_s=vdef,
        diagnosis=diagnosis,
        raw=data,
        damping_alpha0_mass=alpha_mass,
        gravity_m_s2=g,
        gravity_direction_deg=g_dir,
    )


def _diagnosis(ck: _Checker, value: Any, node_ref) -> DiagnosisSpec:
    """``diagnosis:`` — rub planes with a known clearance and the crack candidates."""
    if value is None:
        return DiagnosisSpec()
    d = ck.mapping(value, "diagnosis")
    ck.keys(d, "diagnosis", {"clearances", "crack_candidates"}, set())
    clearances = []
    for i, c in enumerate(ck.sequence(d.get("clearances"), "diagnosis.clearances")):
        entry = f"diagnosis.clearances[{i}]"
        c = ck.mapping(c, entry)
        ck.keys(c, entry, {"name", "node", "clearance_m", "contact_stiffness_n_per_m",
                           "friction"}, {"node", "clearance_m"})
        node = node_ref(c, "node", entry)
        opt = {k: ck.number(c, k, entry, positive=k != "friction", nonnegative=True)
               if k in c else None for k in ("contact_stiffness_n_per_m", "friction")}
        clearances.append(ClearanceSpec(ck.string(c, "name", entry, f"clearance_node_{node}"),
                                        node, ck.number(c, "clearance_m", entry, positive=True),
                                        opt["contact_stiffness_n_per_m"], opt["friction"],
                                        entry))
    if len({c.name for c in clearances}) != len(clearances):
        ck.fail("diagnosis.clearances", "names must be unique")
    cracks = d.get("crack_candidates", "all")
    if cracks == "all":
        pairs = None
    else:
        pairs = []
        for i, pr in enumerate(ck.sequence(cracks, "diagnosis.crack_candidates")):
            entry = f"diagnosis.crack_candidates[{i}]"
            if (not isinstance(pr, list) or len(pr) != 2):
                ck.fail(entry, f"expected a pair of node numbers [i, j] of one element "
                        f"(or crack_candidates: all), got {pr!r}")
            a, b = (node_ref({"node": n}, "node", entry) for n in pr)
            pairs.append((min(a, b), max(a, b)))
        pairs = tuple(pairs)
    return DiagnosisSpec(tuple(clearances), pairs)


def _speed_list(ck: _Checker, value: Any, entry: str, *, positive: bool = False
                ) -> tuple[float, ...]:
    """Journal speeds (rad/s): a list, or ``{from, to, count}`` (evenly spaced)."""
    if isinstance(value, dict):
        ck.keys(value, entry, {"from", "to", "count"}, {"from", "to", "count"})
        a = ck.number(value, "from", entry, nonnegative=True)
        b = ck.number(value, "to", entry, positive=True)
        n = ck.integer(value, "count", entry, minimum=2)
        if n > 1000:
            ck.fail(f"{entry}.count", f"at most 1000 speeds, got {n}")
        if b <= a:
            ck.fail(entry, f"'to' ({b} rad/s) must exceed 'from' ({a} rad/s)")
        out = [float(v) for v in np.linspace(a, b, n)]
    else:
        seq = ck.sequence(value, entry)
        out = []
        for j, v in enumerate(seq):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                ck.fail(f"{entry}[{j}]", f"expected a finite number (rad/s), got {v!r}")
            out.append(float(v))
        if len(out) < 2:
            ck.fail(entry, "a table needs two speeds at least (a constant bearing takes "
                    "kxx..cyy)")
        if len(out) > 1000:
            ck.fail(entry, f"at most 1000 speeds, got {len(out)}")
    if any(b <= a for a, b in zip(out, out[1:], strict=False)):
        ck.fail(entry, "speeds must be strictly increasing")
    if out[0] < 0 or (positive and out[0] <= 0):
        ck.fail(entry, f"speeds must be {'> 0' if positive else '>= 0'} rad/s, got {out[0]}")
    return tuple(out)


def _table_options(ck: _Checker, d: dict[str, Any], entry: str) -> tuple[str, str]:
    interp = d.get("interpolation", "pchip")
    if interp not in INTERPOLATIONS:
        ck.fail(f"{entry}.interpolation", f"expected one of {', '.join(INTERPOLATIONS)} "
                f"(pchip: monotone cubic), got {interp!r}")
    outside = d.get("outside", "refuse")
    if outside not in OUTSIDE_POLICIES:
        ck.fail(f"{entry}.outside", f"expected refuse (speeds outside the table are an "
                f"error) or hold (keep the end values), got {outside!r}")
    return interp, outside


def _bearing_table(ck: _Checker, value: Any, entry: str) -> BearingTableSpec:
    """``bearings[i].table``: speeds and the eight coefficients (lists, or one number for a
    coefficient that does not change; absent = 0)."""
    d = ck.mapping(value, entry)
    ck.keys(d, entry, {"speeds_rad_s", *COEFFICIENT_NAMES, "interpolation", "outside"},
            {"speeds_rad_s"})
    speeds = _speed_list(ck, d["speeds_rad_s"], f"{entry}.speeds_rad_s")
    n = len(speeds)
    cols = []
    for key in COEFFICIENT_NAMES:
        v = d.get(key, 0.0)
        if isinstance(v, list):
            if len(v) != n:
                ck.fail(f"{entry}.{key}", f"{len(v)} values for {n} speeds")
            col = []
            for j, x in enumerate(v):
                if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                    ck.fail(f"{entry}.{key}[{j}]", f"expected a finite number, got {x!r}")
                col.append(float(x))
        else:
            col = [ck.number(d, key, entry, default=0.0)] * n
        if key in ("kxx", "kyy", "cxx", "cyy") and min(col) < 0:
            j = int(np.argmin(col))
            ck.fail(f"{entry}.{key}[{j}]", f"direct coefficients must be >= 0, got {col[j]} "
                    f"at {speeds[j]:g} rad/s")
        cols.append(col)
    interp, outside = _table_options(ck, d, entry)
    values = tuple(tuple(cols[k][j] for k in range(8)) for j in range(n))
    return BearingTableSpec(speeds, values, interp, outside)


def _fluid_film(ck: _Checker, value: Any, entry: str) -> FluidFilmSpec:
    """``bearings[i].fluid_film``: a short-bearing film, tabled about its static position."""
    d = ck.mapping(value, entry)
    ck.keys(d, entry, {"radius_m", "length_m", "clearance_m", "viscosity_pa_s", "speeds_rad_s",
                       "load_n", "load_direction_deg", "interpolation", "outside"},
            {"radius_m", "length_m", "clearance_m", "viscosity_pa_s", "speeds_rad_s"})
    R = ck.number(d, "radius_m", entry, positive=True)
    L = ck.number(d, "length_m", entry, positive=True)
    C = ck.number(d, "clearance_m", entry, positive=True)
    if C >= R:
        ck.fail(f"{entry}.clearance_m", f"clearance {C} m is not smaller than the journal "
                f"radius {R} m")
    mu = ck.number(d, "viscosity_pa_s", entry, positive=True)
    speeds = _speed_list(ck, d["speeds_rad_s"], f"{entry}.speeds_rad_s", positive=True)
    load = ck.number(d, "load_n", entry, positive=True) if d.get("load_n") is not None else None
    ldir = (ck.number(d, "load_direction_deg", entry)
            if d.get("load_direction_deg") is not None else None)
    if ldir is not None and load is None:
        ck.fail(f"{entry}.load_direction_deg", "give load_n with it (without load_n the load "
                "and its direction come from the static analysis)")
    interp, outside = _table_options(ck, d, entry)
    return FluidFilmSpec(R, L, C, mu, speeds, load, ldir, interp, outside)


def load_model(path: str | Path) -> RotorModel:
    """Read a rotor file and assemble its model."""
    from rotor_twin.model.assembly import build_model

    desc = load_rotor_file(path)
    try:
        return build_model(desc)
    except RotorFileError:
        raise
    except (ValueError, ArithmeticError) as exc:  # numbers the element formulas cannot take
        raise RotorFileError(desc.source, "shafts", f"the model cannot be assembled: "
                             f"{clip(str(exc), 300)}") from None
