"""A study file (YAML): the rotor, the solver per case, the parameters and how to sample them.

::

    rotor: two_span.yaml            # path (relative to the study file) or a built-in name
    solver: harmonic_balance        # or newmark, or diagnosis (rotor_twin.studies.detection)
    faults: [rub]                   # rotor-file faults switched on in every case
    harmonics: 3                    # HB: harmonics per base frequency
    stability: true                 # HB: Floquet stability of each solution
    nodes: [24, 8]                  # output nodes (default: the probe nodes)
    newmark: {duration_s: 0.5, steps_per_rev: 64, n_modes: 12, revolutions: 10}
    sampling: {method: grid}        # grid | lhs | sobol (with n:, seed:)
    parameters:
      - {path: speed, from: 300, to: 600, n: 16}                  # reference speed (rad/s)
      - {path: faults.rub.clearance_m, from: 4.0e-5, to: 1.2e-4, n: 10}
      - {path: faults.rub.contact_stiffness_n_per_m, from: 5e8, to: 2e9, n: 4, log: true}
      - {path: unbalances.2.mr_kg_m, values: [0.02, 0.04]}
      - {path: bearings.left_drive_end.kxx, from: 1e8, to: 2e8}

``path``: ``speed`` or a dotted path into the rotor file; list items by index or by their
``name``. Grids take ``n`` points (or ``values``); LHS and Sobol draw ``sampling.n`` points in
the ``from``–``to`` box (``log: true``: uniform in log). Cases are numbered in a fixed order,
so a study always means the same cases (and can be resumed).
"""

from __future__ import annotations

import copy
import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rotor_twin.errors import UserError
from rotor_twin.io.rotor_file import parse_rotor_dict, yaml_load
from rotor_twin.paths import default_case

SOLVERS = ("harmonic_balance", "newmark", "diagnosis")
METHODS = ("grid", "lhs", "sobol")


class StudyError(UserError):
    """A study file that cannot be run: what is wrong and where."""


@dataclass(frozen=True)
class Parameter:
    path: str
    low: float | None
    high: float | None
    n: int | None
    values: tuple[float, ...] | None
    log: bool

    @property
    def column(self) -> str:
        """Column name in the results table."""
        return "p_" + self.path.replace(".", "_")

    def grid(self) -> np.ndarray:
        if self.values is not None:
            return np.asarray(self.values, dtype=float)
        if self.log:
            return np.geomspace(self.low, self.high, self.n)
        return np.linspace(self.low, self.high, self.n)

    def scale(self, u: np.ndarray) -> np.ndarray:
        """Map unit-interval samples into the parameter's range."""
        if self.values is not None:
            v = np.asarray(self.values, dtype=float)
            return v[np.minimum((u * len(v)).astype(int), len(v) - 1)]
        if self.log:
            return np.exp(np.log(self.low) + u * (np.log(self.high) - np.log(self.low)))
        return self.low + u * (self.high - self.low)


@dataclass
class Study:
    """A parsed study: the rotor file as data, the solver settings and the cases."""

    source: str
    name: str
    rotor_source: str
    rotor_raw: dict[str, Any]
    solver: str
    faults: list[str]
    harmonics: int
    stability: bool
    nodes: list[str]
    newmark: dict[str, Any]
    method: str
    n_samples: int | None
    seed: int
    parameters: list[Parameter]
    cases: np.ndarray = field(repr=False)  # [n_cases, n_parameters]
    diagnosis: dict[str, Any] = field(default_factory=dict)

    @property
    def n_cases(self) -> int:
        return int(self.cases.shape[0])

    def settings(self) -> dict[str, Any]:
        """Everything a worker needs for a case (plain data, picklable)."""
        return {"rotor_raw": self.rotor_raw, "rotor_source": self.rotor_source,
                "solver": self.solver, "faults": self.faults, "harmonics": self.harmonics,
                "stability": self.stability, "nodes": self.nodes, "newmark": self.newmark,
                "diagnosis": self.diagnosis,
                "paths": [p.path for p in self.parameters],
                "columns": [p.column for p in self.parameters]}

    def fingerprint(self) -> str:
        """Hash of what defines the cases' results: a resumed study must match it."""
        import hashlib
        import json

        blob = json.dumps({"settings": self.settings(), "cases": self.cases.tolist()},
                          sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _num(d: dict, key: str, where: str, default: Any = None) -> float | None:
    v = d.get(key, default)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v):
        raise StudyError(f"{where}: {key} must be a finite number, got {v!r}")
    return float(v)


def _parameter(d: Any, where: str) -> Parameter:
    if not isinstance(d, dict):
        raise StudyError(f"{where}: must be a mapping with path: and from:/to: or values:")
    unknown = set(d) - {"path", "from", "to", "n", "values", "log"}
    if unknown:
        raise StudyError(f"{where}: unknown keys {sorted(unknown)}")
    path = d.get("path")
    if not isinstance(path, str) or not path:
        raise StudyError(f"{where}: path: must name a rotor-file value or 'speed'")
    log = bool(d.get("log", False))
    if "values" in d:
        vals = d["values"]
        if not isinstance(vals, list) or not vals:
            raise StudyError(f"{where} ({path}): values: must be a non-empty list")
        out = tuple(_num({"v": v}, "v", f"{where} ({path}) values") for v in vals)
        return Parameter(path, None, None, None, out, log)
    lo, hi = _num(d, "from", f"{where} ({path})"), _num(d, "to", f"{where} ({path})")
    if lo is None or hi is None:
        raise StudyError(f"{where} ({path}): give from: and to: (or values:)")
    if not hi > lo:
        raise StudyError(f"{where} ({path}): to: ({hi:g}) must be above from: ({lo:g})")
    if log and lo <= 0:
        raise StudyError(f"{where} ({path}): log: true needs from: > 0")
    n = d.get("n")
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise StudyError(f"{where} ({path}): n: must be a positive integer, got {n!r}")
    return Parameter(path, lo, hi, n, None, log)


def set_value(raw: dict[str, Any], path: str, value: float) -> None:
    """Set a dotted path of the rotor file's data (list items by index or by name)."""
    keys = path.split(".")
    node: Any = raw
    for i, k in enumerate(keys):
        last = i == len(keys) - 1
        where = ".".join(keys[: i + 1])
        if isinstance(node, list):
            item = None
            if k.lstrip("-").isdigit() and -len(node) <= int(k) < len(node):
                item = int(k)
            else:
                names = [e.get("name") if isinstance(e, dict) else None for e in node]
                if k in names:
                    item = names.index(k)
            if item is None:
                raise StudyError(f"parameter {path}: {where}: no list item {k!r}")
            if last:
                node[item] = value
                return
            node = node[item]
        elif isinstance(node, dict):
            if last:
                if k not in node and not isinstance(node.get(k, 0.0), (int, float)):
                    raise StudyError(f"parameter {path}: {where} is not a number")
                node[k] = value
                return
            if k not in node:
                raise StudyError(f"parameter {path}: {where} is not in the rotor file")
            node = node[k]
        else:
            raise StudyError(f"parameter {path}: {'.'.join(keys[:i])} is not a mapping or list")


def sample(parameters: list[Parameter], method: str, n: int | None, seed: int) -> np.ndarray:
    """The case table [n_cases, n_parameters] in a fixed order."""
    if not parameters:
        return np.zeros((1, 0))
    if method == "grid":
        grids = []
        for p in parameters:
            if p.values is None and p.n is None:
                raise StudyError(f"parameter {p.path}: a grid needs n: (or values:)")
            grids.append(p.grid())
        return np.array(list(itertools.product(*grids)), dtype=float)
    from scipy.stats import qmc

    if not n or n < 1:
        raise StudyError(f"sampling: {method} needs n: (the number of cases)")
    d = len(parameters)
    if method == "lhs":
        u = qmc.LatinHypercube(d=d, seed=seed).random(n)
    else:
        u = qmc.Sobol(d=d, scramble=True, seed=seed).random(n)
    return np.column_stack([p.scale(u[:, j]) for j, p in enumerate(parameters)])


def resolve_rotor(ref: str, base: Path) -> Path:
    p = Path(ref)
    for cand in ((base / p) if not p.is_absolute() else p, p):
        if cand.is_file():
            return cand
    try:
        cand = default_case(ref)
    except Exception:  # noqa: BLE001 - any failure means: not a built-in name
        cand = None
    if cand is not None and Path(cand).is_file():
        return Path(cand)
    raise StudyError(f"rotor: {ref!r} is neither a file (relative to {base}) nor a "
                     f"built-in rotor file")


def parse_study(data: Any, source: str = "<study>", base: Path | None = None) -> Study:
    """Validate a study (parsed YAML) and draw its cases."""
    if not isinstance(data, dict):
        raise StudyError(f"{source}: a study file is a mapping (rotor:, parameters:, ...)")
    allowed = {"name", "rotor", "solver", "faults", "harmonics", "stability", "nodes",
               "newmark", "diagnosis", "sampling", "parameters"}
    unknown = set(data) - allowed
    if unknown:
        raise StudyError(f"{source}: unknown keys {sorted(unknown)} (allowed: {sorted(allowed)})")
    base = base or Path(".")
    if not isinstance(data.get("rotor"), str):
        raise StudyError(f"{source}: rotor: must name a rotor file")
    rotor_path = resolve_rotor(data["rotor"], base)
    rotor_raw = yaml_load(rotor_path.read_text())
    solver = data.get("solver", "harmonic_balance")
    if solver not in SOLVERS:
        raise StudyError(f"{source}: solver: must be one of {SOLVERS}, got {solver!r}")
    faults = data.get("faults", [])
    if isinstance(faults, str):
        faults = [faults]
    if not isinstance(faults, list) or not all(isinstance(f, str) for f in faults):
        raise StudyError(f"{source}: faults: must be a list of rotor-file fault names")
    file_faults = (rotor_raw.get("faults") or {})
    for f in faults:
        if f not in file_faults:
            raise StudyError(f"{source}: faults: {f!r} is not a fault of {rotor_path.name} "
                             f"(faults: {', '.join(file_faults) or 'none'})")
    if solver == "harmonic_balance" and not faults:
        raise StudyError(f"{source}: harmonic balance needs at least one fault (faults:)")
    diagnosis = _diagnosis_settings(data.get("diagnosis"), solver, faults, source)
    harmonics = data.get("harmonics", 3)
    if isinstance(harmonics, bool) or not isinstance(harmonics, int) or harmonics < 1:
        raise StudyError(f"{source}: harmonics: must be a positive integer")
    sampling = data.get("sampling", {}) or {}
    if not isinstance(sampling, dict):
        raise StudyError(f"{source}: sampling: must be a mapping (method:, n:, seed:)")
    method = sampling.get("method", "grid")
    if method not in METHODS:
        raise StudyError(f"{source}: sampling.method must be one of {METHODS}, got {method!r}")
    seed = sampling.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise StudyError(f"{source}: sampling.seed must be an integer")
    params_in = data.get("parameters")
    if not isinstance(params_in, list) or not params_in:
        raise StudyError(f"{source}: parameters: must be a non-empty list")
    parameters = [_parameter(p, f"{source}: parameters[{i}]") for i, p in enumerate(params_in)]
    if len({p.path for p in parameters}) != len(parameters):
        raise StudyError(f"{source}: parameters: a path is given twice")
    newmark = {"duration_s": 0.5, "steps_per_rev": 64, "n_modes": None, "revolutions": 10,
               **(data.get("newmark") or {})}
    cases = sample(parameters, method, sampling.get("n"), seed)
    # every path must apply and give a valid rotor and faults: checked on the first and
    # the last case (a failure in between is that case's error row)
    for k in sorted({0, len(cases) - 1}):
        desc = _check_case(rotor_raw, rotor_path, parameters, cases[k], faults, k)
    nodes = [str(n) for n in (data.get("nodes") or [])]
    if not nodes:
        nodes = sorted({str(pr.node) for pr in desc.probes}, key=int) or ["1"]
    return Study(source=source, name=str(data.get("name", Path(source).stem)),
                 rotor_source=str(rotor_path), rotor_raw=rotor_raw, solver=solver,
                 faults=faults, harmonics=harmonics, stability=bool(data.get("stability", True)),
                 nodes=nodes, newmark=newmark, method=method, n_samples=sampling.get("n"),
                 seed=seed, parameters=parameters, cases=cases, diagnosis=diagnosis)


def _diagnosis_settings(d: Any, solver: str, faults: list[str], source: str) -> dict[str, Any]:
    """The ``diagnosis:`` settings of a detection study (keys and defaults in
    :mod:`rotor_twin.studies.detection`)."""
    from rotor_twin.studies.detection import DEFAULTS

    if solver != "diagnosis":
        if d:
            raise StudyError(f"{source}: diagnosis: is for solver: diagnosis")
        return {}
    if len(faults) != 1:
        raise StudyError(f"{source}: solver: diagnosis injects one fault: faults: [NAME]")
    d = d or {}
    if not isinstance(d, dict):
        raise StudyError(f"{source}: diagnosis: must be a mapping")
    unknown = set(d) - set(DEFAULTS)
    if unknown:
        raise StudyError(f"{source}: diagnosis: unknown keys {sorted(unknown)} "
                         f"(allowed: {sorted(DEFAULTS)})")
    out = dict(DEFAULTS)
    for k, v in d.items():
        out[k] = _num(d, k, f"{source}: diagnosis")
        if out[k] < 0 or (k not in ("noise_m", "seed") and out[k] == 0):
            raise StudyError(f"{source}: diagnosis.{k} must be positive, got {v!r}")
    return out


def _check_case(rotor_raw, rotor_path, parameters, values, faults, k):
    from rotor_twin.faults.resolve import resolve_faults
    from rotor_twin.model.assembly import build_model

    trial = copy.deepcopy(rotor_raw)
    for p, v in zip(parameters, values, strict=True):
        if p.path != "speed":
            set_value(trial, p.path, float(v))
    try:
        desc = parse_rotor_dict(trial, f"{rotor_path} (case {k})")
        model = build_model(desc)
        resolve_faults(model, faults)
    except UserError as exc:
        raise StudyError(f"case {k} of the study: {exc}") from None
    for p, v in zip(parameters, values, strict=True):
        if p.path == "speed" and not 0 < v <= model.max_speed_rad_s:
            raise StudyError(f"case {k}: speed {v:g} rad/s is outside (0, "
                             f"speed.max_rad_s = {model.max_speed_rad_s:g}]")
    return desc


def load_study(path: str | Path) -> Study:
    p = Path(path)
    if not p.is_file():
        raise StudyError(f"study file {str(p)!r} does not exist")
    return parse_study(yaml_load(p.read_text()), str(p), p.parent)
