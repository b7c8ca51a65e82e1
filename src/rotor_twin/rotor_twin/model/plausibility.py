"""Physical plausibility of the values in a rotor description.

Every value has two ranges (docs/rotor-file.md, "Plausible values"):

- the **possible** range, from physics: outside it the value cannot describe a machine
  (a solid lighter than air, a shaft stiffer than diamond, a support stiffer than any
  foundation, a centre of mass outside the rotor). Such a value is refused with the file,
  the entry and the range;
- the **usual** range, from engineering practice: outside it the value is legal but rare
  (rubber shafts, blade-loss unbalance, a 20 m shaft piece), which usually means a slip of
  units. Such a value is accepted with an :class:`UnusualValueWarning`.

The same ranges check the fault parameters, in the file and in run-time requests.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

from rotor_twin.errors import RotorFileError
from rotor_twin.model.description import RotorDescription


class UnusualValueWarning(UserWarning):
    """A legal value outside the usual engineering range (often a slip of units)."""


@dataclass(frozen=True)
class Range:
    """Possible ``[lo, hi]`` and usual ``[usual_lo, usual_hi]`` of a quantity (on |value|
    when ``signed``; 0 allowed when ``zero_ok``, meaning "none")."""

    quantity: str
    unit: str
    lo: float
    hi: float
    usual_lo: float
    usual_hi: float
    basis: str
    zero_ok: bool = False
    signed: bool = False

    def judge(self, value: float) -> tuple[str, str]:
        """(problem, note): a refusal, or a warning, or neither ('')."""
        v = abs(value) if self.signed else value
        if v == 0 and self.zero_ok:
            return "", ""
        shown = f"{value:.6g} {self.unit}".rstrip()
        span = f"{'|value| ' if self.signed else ''}{self.lo:g} to {self.hi:g} {self.unit}"
        if not math.isfinite(v) or v < self.lo or v > self.hi:
            zero = "; 0 means none" if self.zero_ok else ""
            return (f"{shown} is not a possible {self.quantity} (possible: {span}{zero}: "
                    f"{self.basis})", "")
        if v < self.usual_lo or v > self.usual_hi:
            return "", (f"{shown} is unusual for a {self.quantity} (usual: "
                        f"{self.usual_lo:g} to {self.usual_hi:g} {self.unit}); check the unit")
        return "", ""


R = Range
RANGES: dict[str, Range] = {
    "youngs_modulus": R("Young's modulus", "Pa", 1e4, 2e12, 1e8, 1.2e12,
                        "gels are softer, no solid is stiffer than diamond (1.2e12)"),
    "density": R("density", "kg/m^3", 1e-3, 2.5e5, 100.0, 23000.0,
                 "a near-massless shaft (Jeffcott idealisation) needs no less; 10 x osmium "
                 "(22 600) is beyond even a smeared density"),
    "poisson": R("Poisson's ratio", "", -0.999, 0.4999, 0.0, 0.4999,
                 "an isotropic solid is stable for -1 < nu < 0.5", zero_ok=True),
    "length": R("segment length", "m", 1e-6, 1000.0, 1e-4, 20.0,
                "below a micrometre a beam element means nothing; 1 km is no shaft piece"),
    "diameter": R("shaft diameter", "m", 1e-5, 100.0, 5e-4, 20.0,
                  "10 um to 100 m: from micro-turbines to the largest hydro rotors"),
    "position": R("axial position", "m", 0.0, 1000.0, 0.0, 200.0,
                  "the longest shaft lines (ships, generator trains) are under 200 m",
                  zero_ok=True, signed=True),
    "shaft_length": R("shaft length", "m", 1e-6, 1000.0, 1e-3, 200.0,
                      "the longest shaft lines (ships, generator trains) are under 200 m"),
    "disk_mass": R("disk mass", "kg", 1e-6, 1e8, 1e-3, 3e6,
                   "a milligram to 100 000 t; the heaviest rotors (hydro) are about 2000 t"),
    "gyration_radius": R("disk radius of gyration sqrt(I/m)", "m", 0.0, 100.0, 0.0, 15.0,
                         "the largest rotors are 20 m across", zero_ok=True),
    "stiffness": R("bearing stiffness", "N/m", 1e-3, 1e13, 1e3, 1e11,
                   "softer than a hair, or stiffer than any foundation (model a rigid "
                   "support with 1e10 to 1e12)", zero_ok=True, signed=True),
    "damping": R("bearing damping", "N s/m", 1e-6, 1e10, 1.0, 1e8,
                 "far beyond any oil film or damper (1e3 to 1e7)", zero_ok=True, signed=True),
    "angle": R("angle", "deg", 0.0, 36000.0, 0.0, 720.0,
               "more than 100 turns is no angle", zero_ok=True, signed=True),
    "max_speed": R("maximum speed", "rad/s", 1e-3, 1e6, 1e-3, 2e5,
                   "the fastest rotating machines (micro-turbines) run at 1e5 rad/s"),
    "speed_ratio": R("speed ratio", "", 1e-3, 1000.0, 0.05, 20.0,
                     "gear and spool ratios are 0.05 to 20", signed=True),
    "alpha0": R("mass-proportional damping alpha0", "1/s", 0.0, 1e5, 0.0, 100.0,
                "beyond 1e5 1/s every mode below 5e4 rad/s is overdamped", zero_ok=True),
    "beta0": R("stiffness-proportional damping beta0", "s", 0.0, 1.0, 0.0, 1e-2,
               "beyond 1 s every mode above 2 rad/s is overdamped", zero_ok=True),
    "gravity": R("gravity", "m/s^2", 0.0, 1e4, 0.0, 30.0,
                 "1000 g is a centrifuge, not a machine's weight", zero_ok=True),
    # fault parameters (by key)
    "clearance": R("clearance", "m", 1e-9, 1.0, 1e-6, 0.02,
                   "seals and bearings have clearances of 10 um to 10 mm", zero_ok=True),
    "contact_stiffness": R("contact stiffness", "N/m", 1e-3, 1e13, 1e4, 1e11,
                           "stiffer than any contact, or softer than a hair"),
    "friction": R("friction coefficient", "", 0.0, 5.0, 0.0, 1.0,
                  "dry metal friction is 0.1 to 1", zero_ok=True),
    "radius": R("radius", "m", 5e-6, 50.0, 2.5e-4, 10.0,
                "10 um to 100 m across, as shaft diameters"),
    "contact_damping": R("contact damping", "N s/m", 0.0, 1e10, 0.0, 1e8,
                         "far beyond any contact", zero_ok=True),
    "velocity_scale": R("velocity scale", "m/s", 0.0, 1e3, 0.0, 10.0,
                        "faster than any surface of a rotor", zero_ok=True),
    "film_length": R("bearing length", "m", 1e-5, 100.0, 1e-3, 2.0,
                     "journal bearings are 1 mm to 2 m long"),
    "viscosity": R("viscosity", "Pa s", 1e-6, 1e3, 1e-5, 2.0,
                   "from gases (2e-5) to cold heavy oil (about 1)"),
    "load": R("load", "N", 0.0, 1e8, 0.0, 2e7,
              "10 000 t on one bearing", zero_ok=True, signed=True),
    "zone_length": R("crack zone length", "m", 1e-6, 1000.0, 1e-4, 20.0,
                     "as a segment length"),
}
del R

#: Fault parameter key -> range (keys not listed are checked by the fault kind only).
FAULT_PARAMETERS: dict[str, str] = {
    "clearance_m": "clearance",
    "contact_stiffness_n_per_m": "contact_stiffness",
    "friction": "friction",
    "radius_m": "radius",
    "contact_damping_n_s_per_m": "contact_damping",
    "friction_velocity_scale_m_per_s": "velocity_scale",
    "length_m": "film_length",
    "viscosity_pa_s": "viscosity",
    "load_n": "load",
    "zone_length_m": "zone_length",
    "angle_offset_deg": "angle",
    "open_direction_deg": "angle",
    "load_direction_deg": "angle",
}


def judge(kind: str, value: Any) -> tuple[str, str]:
    """(problem, note) of ``value`` as a quantity of ``kind`` (a key of :data:`RANGES`);
    non-numbers are left to the type checks."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return "", ""
    try:
        v = float(value)
    except OverflowError:
        v = math.copysign(math.inf, value)
    return RANGES[kind].judge(v)


def fault_parameter_problem(key: str, value: Any) -> tuple[str, str]:
    """(problem, note) of one fault parameter (run-time requests and the file)."""
    kind = FAULT_PARAMETERS.get(key)
    return judge(kind, value) if kind else ("", "")


class _Judge:
    def __init__(self, source: str):
        self.source = source
        self.notes: list[str] = []

    def __call__(self, kind: str, value: Any, entry: str) -> None:
        problem, note = judge(kind, value)
        if problem:
            raise RotorFileError(self.source, entry, problem)
        if note:
            self.notes.append(f"{self.source}: {entry}: {note}")


def check_description(desc: RotorDescription, *, warn: bool = True) -> list[str]:
    """Refuse impossible values (RotorFileError); the notes on unusual ones (also issued
    as :class:`UnusualValueWarning` when ``warn``)."""
    j = _Judge(desc.source)
    for name, m in desc.materials.items():
        e = f"materials.{name}"
        j("youngs_modulus", m.youngs_modulus_pa, f"{e}.youngs_modulus_pa")
        j("density", m.density_kg_m3, f"{e}.density_kg_m3")
        j("poisson", m.poisson, f"{e}.poisson")
    for i, r in enumerate(desc.rotors):
        j("speed_ratio", r.speed_ratio, f"rotors[{i}].speed_ratio")

    rotor_of_node: dict[int, str] = {}
    mass: dict[str, float] = {}
    radius: dict[str, float] = {}
    for s_i, shaft in enumerate(desc.shafts):
        j("position", shaft.z_start_m, f"shafts[{s_i}].z_start_m")
        total = 0.0
        for seg in shaft.segments:
            j("length", seg.length_m, f"{seg.entry}.length_m")
            total += seg.length_m
            ends = [("od_m", seg.od_m, "id_m", seg.id_m)]
            od2, id2 = getattr(seg, "od_end_m", None), getattr(seg, "id_end_m", None)
            if od2 is not None or id2 is not None:  # tapered segment
                ends.append(("od_end_m", seg.od_m if od2 is None else od2,
                             "id_end_m", seg.id_m if id2 is None else id2))
            for okey, od, ikey, idm in ends:
                j("diameter", od, f"{seg.entry}.{okey}")
                wall = (od - idm) / 2
                if idm > 0 and wall < 1e-4 * od:
                    raise RotorFileError(desc.source, f"{seg.entry}.{ikey}", (
                        f"wall of {wall:.3g} m on a {od:g} m tube is not a possible shaft "
                        f"(at least 1e-4 of the diameter: {1e-4 * od:.3g} m)"))
                if idm > 0 and wall < 0.01 * od:
                    j.notes.append(f"{desc.source}: {seg.entry}.{ikey}: a wall of {wall:.3g} "
                                   f"m is unusually thin for a {od:g} m tube (beam theory "
                                   "leaves out its shell modes)")
            od_max = max(e[1] for e in ends)
            le = seg.length_m / max(seg.subdivide, 1)
            if le < 1e-4 * od_max:
                raise RotorFileError(desc.source, f"{seg.entry}.subdivide", (
                    f"elements of {le:.3g} m on a {od_max:g} m diameter are slices thinner "
                    "than 1e-4 of the diameter: their shear stiffness swamps the model; "
                    "use fewer subdivisions"))
            if le < 0.01 * od_max:
                j.notes.append(f"{desc.source}: {seg.entry}: elements of {le:.3g} m are "
                               f"unusually short for a {od_max:g} m diameter")
            mat = desc.materials.get(seg.material)
            if mat is not None:
                area = math.pi / 4 * (seg.od_m ** 2 - seg.id_m ** 2)
                mass[shaft.rotor] = (mass.get(shaft.rotor, 0.0)
                                     + mat.density_kg_m3 * area * seg.length_m)
            radius[shaft.rotor] = max(radius.get(shaft.rotor, 0.0), od_max / 2)
        j("shaft_length", total, f"shafts[{s_i}].segments")
        n0 = shaft.first_node
        for n in range(n0, n0 + len(shaft.segments) + 1):
            rotor_of_node[n] = shaft.rotor

    for dsk in desc.disks:
        j("disk_mass", dsk.mass_kg, f"{dsk.entry}.mass_kg")
        for key, inertia in (("polar_kg_m2", dsk.polar_kg_m2),
                             ("diametral_kg_m2", dsk.diametral_kg_m2)):
            j("gyration_radius", math.sqrt(inertia / dsk.mass_kg), f"{dsk.entry}.{key}")
        if dsk.diametral_kg_m2 > 0 and dsk.polar_kg_m2 > 2.02 * dsk.diametral_kg_m2:
            raise RotorFileError(desc.source, f"{dsk.entry}.polar_kg_m2", (
                f"polar inertia {dsk.polar_kg_m2:g} kg m^2 above twice the diametral one "
                f"({dsk.diametral_kg_m2:g}) is not possible for a rigid body (Ip <= 2 Id; "
                "a thin disk has Ip = 2 Id); give diametral_kg_m2 >= Ip/2, or 0 to leave "
                "it out"))
        rotor = rotor_of_node.get(dsk.node)
        if rotor is not None:
            mass[rotor] = mass.get(rotor, 0.0) + dsk.mass_kg
            radius[rotor] = max(radius.get(rotor, 0.0),
                                math.sqrt(2 * dsk.polar_kg_m2 / dsk.mass_kg))

    for b in desc.bearings:
        for key, v in zip(("kxx", "kxy", "kyx", "kyy"), b.k, strict=True):
            j("stiffness", v, f"{b.entry}.{key}")
        for key, v in zip(("cxx", "cxy", "cyx", "cyy"), b.c, strict=True):
            j("damping", v, f"{b.entry}.{key}")
        _check_bearing_extras(j, b)

    j("alpha0", desc.damping_alpha0, "damping.alpha0")
    j("beta0", desc.damping_beta0, "damping.beta0")

    for u in desc.unbalances:
        j("angle", math.degrees(u.phase_rad), f"{u.entry}.phase")
        rotor = rotor_of_node.get(u.node)
        m, r = mass.get(rotor, 0.0), radius.get(rotor, 0.0)
        if m > 0 and u.mr_kg_m > m * r:
            raise RotorFileError(desc.source, f"{u.entry}.mr_kg_m", (
                f"{u.mr_kg_m:g} kg m is not a possible unbalance: it puts the centre of mass "
                f"of rotor {rotor!r} ({m:.4g} kg) {u.mr_kg_m / m:.3g} m off its axis, "
                f"outside the rotor (radius {r:.3g} m)"))
        if m > 0 and u.mr_kg_m > 1e-3 * m:
            j.notes.append(f"{desc.source}: {u.entry}.mr_kg_m: {u.mr_kg_m:g} kg m puts the "
                           f"centre of mass of rotor {rotor!r} ({m:.4g} kg) "
                           f"{1e3 * u.mr_kg_m / m:.3g} mm off its axis: unusually large "
                           "(blade loss); residual unbalance is micrometres")
    for p in desc.probes:
        j("angle", math.degrees(p.angle_rad), f"{p.entry}.angle")

    j("max_speed", desc.speed_max_rad_s, "speed.max_rad_s")
    raw_speed = desc.raw.get("speed") if isinstance(desc.raw, dict) else None
    if isinstance(raw_speed, dict) and "max_rad_s" in raw_speed and radius:
        rim = desc.speed_max_rad_s * max(
            abs(r.speed_ratio) * radius.get(r.name, 0.0) for r in desc.rotors)
        if rim > 1500.0:
            j.notes.append(f"{desc.source}: speed.max_rad_s: {desc.speed_max_rad_s:g} rad/s "
                           f"gives a rim speed of {rim:.0f} m/s, above the burst speed of "
                           "any rotor material (about 1500 m/s)")

    for f in desc.faults:
        for key, v in f.params.items():
            problem, note = fault_parameter_problem(str(key), v)
            if problem:
                raise RotorFileError(desc.source, f"{f.entry}.{key}", problem)
            if note:
                j.notes.append(f"{desc.source}: {f.entry}.{key}: {note}")

    g = getattr(desc, "gravity_m_s2", None)
    if g is not None:
        j("gravity", g, "gravity.acceleration_m_s2")

    if warn:
        for note in j.notes:
            warnings.warn(UnusualValueWarning(note), stacklevel=2)
    return j.notes


def _check_bearing_extras(j: _Judge, b: Any) -> None:
    """Speed tables and fluid films (when the description has them)."""
    table = getattr(b, "table", None)
    if table is not None:
        names = ("kxx", "kxy", "kyx", "kyy", "cxx", "cxy", "cyx", "cyy")
        for row, speed in zip(table.values, table.speeds_rad_s, strict=False):
            if speed > 0:
                j("max_speed", speed, f"{b.entry}.table.speeds_rad_s")
            for key, v in zip(names, row, strict=False):
                j("stiffness" if key[0] == "k" else "damping", v, f"{b.entry}.table.{key}")
    film = getattr(b, "fluid_film", None)
    if film is not None:
        e = f"{b.entry}.fluid_film"
        j("radius", film.radius_m, f"{e}.radius_m")
        j("film_length", film.length_m, f"{e}.length_m")
        j("clearance", film.clearance_m, f"{e}.clearance_m")
        j("viscosity", film.viscosity_pa_s, f"{e}.viscosity_pa_s")
        if film.load_n is not None:
            j("load", film.load_n, f"{e}.load_n")
