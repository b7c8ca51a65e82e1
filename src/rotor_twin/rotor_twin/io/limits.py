"""Limits on what an input may ask for, each named, with its reason and how to raise it.

A rotor file or a scenario is read in bounded time and memory: the file's size, the YAML
nesting depth and alias expansion, the counts of each kind of entry and the model's size
(DOF budget: the matrices are dense, so memory grows as N² and eigen-solves as N³) are
checked before anything expensive runs. A limit a real model could need more of is raised
with an environment variable ``ROTOR_TWIN_MAX_<NAME>`` (e.g. ``ROTOR_TWIN_MAX_DOF=4000``);
the message says which. The defaults are documented in ``docs/rotor-file.md``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from rotor_twin.errors import UserError


@dataclass(frozen=True)
class Limit:
    """One limit: its default, what it counts and why it exists."""

    name: str
    default: int
    what: str  # "rotor file size (bytes)"
    why: str  # why the limit is there, for the message
    raisable: bool = True  # may a real model need more? (then the message says how)

    @property
    def env(self) -> str:
        return f"ROTOR_TWIN_MAX_{self.name.upper()}"


LIMITS: dict[str, Limit] = {lim.name: lim for lim in (
    Limit("file_bytes", 1024 * 1024, "input file size (bytes)",
          "a rotor file of the largest real machine is some 100 kB; reading YAML costs "
          "up to 1 s per 100 kB on a busy machine"),
    Limit("yaml_depth", 32, "YAML nesting depth",
          "a rotor file nests 6 levels deep", raisable=False),
    Limit("yaml_values", 30_000, "YAML values after expanding aliases",
          "a detailed rotor file holds a few thousand; aliases that expand to more are an "
          "alias bomb ('billion laughs')"),
    Limit("yaml_aliases", 10_000, "YAML alias uses (*name)",
          "a rotor file reuses an anchor a few dozen times at most"),
    Limit("dof", 600, "degrees of freedom of the model (4 per node)",
          "the matrices are dense: an eigen-solve grows as N^3 (850 DOF took over a minute "
          "for the modes on a busy 2-core machine; the paper's rotors have 56 and 120)"),
    Limit("elements", 500, "shaft elements (segments times their subdivide)",
          "a detailed turbine-generator train needs some 300"),
    Limit("shafts", 64, "shafts", "a machine has a few shafts"),
    Limit("segments", 500, "shaft segments of one shaft", "see elements"),
    Limit("materials", 256, "materials", "a machine uses a few materials"),
    Limit("rotors", 16, "rotors (speed groups)", "an engine has up to three spools"),
    Limit("disks", 2000, "disks", "a disk sits on a node; a few per node at most"),
    Limit("bearings", 500, "bearings and seals",
          "a long train has some 20 bearings and as many seals"),
    Limit("unbalances", 2000, "unbalances", "a few per disk at most"),
    Limit("probes", 256, "probes", "every probe is published 100 times a second"),
    Limit("faults", 64, "faults",
          "every fault adds Newton iterations to every time step"),
    Limit("node_number", 1_000_000, "user node number", "node numbers count nodes",
          raisable=False),
    Limit("time_steps", 20_000_000, "time steps of one simulation",
          "a reduced two-span model steps some 1e5 times a second on a busy machine, and "
          "every step's response is kept: 2e7 steps is minutes and gigabytes"),
    Limit("table_rows", 1000, "rows of a speed table", "a bearing table has some 10-50 speeds"),
)}


def limit(name: str) -> int:
    """The value of limit ``name``: its default, or ``ROTOR_TWIN_MAX_<NAME>`` if set."""
    lim = LIMITS[name]
    text = os.environ.get(lim.env, "").strip()
    if not text or not lim.raisable:
        return lim.default
    try:
        value = int(text)
    except ValueError:
        raise UserError(f"{lim.env}={text[:40]!r}: expected a whole number (the limit on "
                        f"the {lim.what}; default {lim.default})") from None
    if value < 1:
        raise UserError(f"{lim.env}={value}: must be >= 1")
    return value


def over_limit(name: str, value: int) -> str:
    """The problem text for ``value`` above limit ``name`` ('' if within it)."""
    lim, cap = LIMITS[name], limit(name)
    if value <= cap:
        return ""
    text = f"{lim.what}: {value}, more than the limit of {cap} ({lim.why})"
    if lim.raisable:
        text += f"; if the model really needs more, set {lim.env}={value}"
    return text
