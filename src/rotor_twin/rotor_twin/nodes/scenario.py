"""Scripted scenarios for the twin (ROS-free): a YAML list of timed steps.

    name: default
    mode: fast                 # integrator mode while the scenario runs
    max_real_time_factor: 0.0
    initial_speed_rad_s: 300.0 # optional
    steps:
      - {at_s: 0.5, set_speed: {target_rad_s: 400.0, ramp_rad_s2: 100.0}}
      - {at_s: 5.0, fault: {name: rub, action: inject}}
      - {at_s: 13.0, stop: true}

``at_s`` is simulated time (s). Steps run in file order; times must not decrease.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from rotor_twin.errors import UserError
from rotor_twin.io.yaml_reader import (
    TextFileError,
    clip,
    describe_yaml_error,
    load_yaml,
    number_problem,
    parse_parameter,
    read_text,
)

ACTIONS = ("set_speed", "fault", "stop")


class ScenarioError(UserError, ValueError):
    """A scenario file is malformed; the message names the file and the entry."""


@dataclass(frozen=True)
class Step:
    at_s: float
    action: str  # set_speed | fault | stop
    args: dict[str, Any] = field(default_factory=dict)

    def describe(self) -> str:
        if self.action == "set_speed":
            return f"set speed {self.args['target_rad_s']:g} rad/s"
        if self.action == "fault":
            return f"{self.args['action']} fault {self.args['name']}"
        return "stop"


@dataclass(frozen=True)
class Scenario:
    name: str
    source: str
    mode: str
    max_real_time_factor: float
    initial_speed_rad_s: float | None
    steps: list[Step]

    @property
    def end_s(self) -> float:
        return self.steps[-1].at_s if self.steps else 0.0


MAX_STEPS = 10_000  # a scenario scripts a run, not every block of it
MAX_TIME_S = 1e7  # simulated seconds (116 days): beyond it a step never comes


def _number(v: Any, where: str, *, lo: float | None = None, hi: float | None = None) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        hint = number_problem(v)
        raise ScenarioError(f"{where}: expected a number, got {clip(repr(v))}"
                            + (f": {hint}" if hint else ""))
    if isinstance(v, int) and abs(v) > 1e300 or not math.isfinite(float(v)):
        raise ScenarioError(f"{where}: expected a finite number, got {clip(repr(v))}")
    v = float(v)
    if lo is not None and v < lo or hi is not None and v > hi:
        span = f">= {lo:g}" if hi is None else f"<= {hi:g}" if lo is None else \
            f"between {lo:g} and {hi:g}"
        raise ScenarioError(f"{where}: must be {span}, got {v:g}")
    return v


def _keys(d: dict, where: str, allowed: set[str]) -> None:
    unknown = sorted((str(k) for k in d if k not in allowed), key=str)
    if unknown:
        raise ScenarioError(f"{where}: unknown key {clip(unknown[0])!r} (allowed: "
                            f"{', '.join(sorted(allowed))})")


def load_scenario(path: str | Path) -> Scenario:
    """Read and check a scenario file."""
    src = str(path)
    try:
        text = read_text(path, what="scenario file")
    except TextFileError as exc:
        raise ScenarioError(f"{src}: {exc.problem}") from None
    try:
        data = load_yaml(text)
    except yaml.YAMLError as exc:
        where, problem = describe_yaml_error(exc)
        raise ScenarioError(f"{src}: {where}: {problem}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{src}: expected a mapping with 'steps'")
    _keys(data, src, {"name", "mode", "max_real_time_factor", "initial_speed_rad_s", "steps"})
    mode = data.get("mode", "fast")
    if mode not in ("fast", "realtime"):
        raise ScenarioError(f"{src}: mode: expected fast or realtime, got {clip(repr(mode))}")
    rtf = _number(data.get("max_real_time_factor", 0.0), f"{src}: max_real_time_factor", lo=0)
    speed0 = data.get("initial_speed_rad_s")
    speed0 = None if speed0 is None else _number(speed0, f"{src}: initial_speed_rad_s", lo=0)
    raw = data.get("steps")
    if not isinstance(raw, list) or not raw:
        raise ScenarioError(f"{src}: steps: expected a non-empty list")
    if len(raw) > MAX_STEPS:
        raise ScenarioError(f"{src}: steps: {len(raw)} steps are more than the limit of "
                            f"{MAX_STEPS}")
    steps: list[Step] = []
    last = 0.0
    for i, s in enumerate(raw):
        where = f"{src}: steps[{i}]"
        if not isinstance(s, dict) or "at_s" not in s:
            raise ScenarioError(f"{where}: expected a mapping with at_s and one action")
        at = _number(s["at_s"], f"{where}.at_s", lo=0.0, hi=MAX_TIME_S)
        if at < last:
            raise ScenarioError(f"{where}.at_s: {at:g} s is before the previous step ({last:g} s)")
        last = at
        acts = [k for k in s if k != "at_s"]
        if len(acts) != 1 or acts[0] not in ACTIONS:
            raise ScenarioError(f"{where}: expected exactly one of {', '.join(ACTIONS)}, "
                                f"got {clip(', '.join(map(str, acts)) or 'none')}")
        act, args = acts[0], s[acts[0]]
        if act == "stop":
            if args is not True:
                raise ScenarioError(f"{where}.stop: write stop: true")
            steps.append(Step(at, "stop"))
            continue
        if not isinstance(args, dict):
            raise ScenarioError(f"{where}.{act}: expected a mapping")
        if act == "set_speed":
            _keys(args, f"{where}.set_speed", {"target_rad_s", "ramp_rad_s2"})
            if "target_rad_s" not in args:
                raise ScenarioError(f"{where}.set_speed: missing target_rad_s")
            args = {"target_rad_s": _number(args["target_rad_s"], f"{where}.set_speed."
                                            "target_rad_s", lo=0.0),
                    "ramp_rad_s2": _number(args.get("ramp_rad_s2", 0.0),
                                           f"{where}.set_speed.ramp_rad_s2", lo=0.0)}
        else:
            _keys(args, f"{where}.fault", {"name", "action", "kind", "parameters"})
            name, action = args.get("name"), args.get("action")
            if not isinstance(name, str) or not name.strip() or action not in (
                    "inject", "change", "clear"):
                raise ScenarioError(f"{where}.fault: needs a name and an action "
                                    "(inject|change|clear)")
            kind = args.get("kind", "")
            if not isinstance(kind, str):
                raise ScenarioError(f"{where}.fault.kind: expected a fault kind, got "
                                    f"{clip(repr(kind))}")
            params = args.get("parameters") or {}
            if not isinstance(params, dict):
                raise ScenarioError(f"{where}.fault.parameters: expected a mapping")
            texts = {}
            for k, v in params.items():
                text = str(v).lower() if isinstance(v, bool) else str(v)
                try:
                    parse_parameter(text)
                except ValueError as exc:
                    raise ScenarioError(f"{where}.fault.parameters.{clip(str(k))}: "
                                        f"{exc}") from None
                texts[str(k)] = text
            args = {"name": name, "action": action, "kind": kind, "parameters": texts}
        steps.append(Step(at, act, args))
    return Scenario(clip(str(data.get("name", Path(path).stem))), src, mode, rtf, speed0, steps)
