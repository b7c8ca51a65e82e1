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


def _number(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ScenarioError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def load_scenario(path: str | Path) -> Scenario:
    """Read and check a scenario file."""
    src = str(path)
    try:
        data = yaml.safe_load(Path(path).read_text())
    except OSError as exc:
        raise ScenarioError(f"{src}: cannot read scenario file ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{src}: not valid YAML ({exc})") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"{src}: expected a mapping with 'steps'")
    unknown = set(data) - {"name", "mode", "max_real_time_factor", "initial_speed_rad_s",
                           "steps"}
    if unknown:
        raise ScenarioError(f"{src}: unknown key {sorted(unknown)[0]!r}")
    mode = data.get("mode", "fast")
    if mode not in ("fast", "realtime"):
        raise ScenarioError(f"{src}: mode: expected fast or realtime, got {mode!r}")
    rtf = _number(data.get("max_real_time_factor", 0.0), f"{src}: max_real_time_factor")
    speed0 = data.get("initial_speed_rad_s")
    speed0 = None if speed0 is None else _number(speed0, f"{src}: initial_speed_rad_s")
    raw = data.get("steps")
    if not isinstance(raw, list) or not raw:
        raise ScenarioError(f"{src}: steps: expected a non-empty list")
    steps: list[Step] = []
    last = 0.0
    for i, s in enumerate(raw):
        where = f"{src}: steps[{i}]"
        if not isinstance(s, dict) or "at_s" not in s:
            raise ScenarioError(f"{where}: expected a mapping with at_s and one action")
        at = _number(s["at_s"], f"{where}.at_s")
        if at < last:
            raise ScenarioError(f"{where}.at_s: {at:g} s is before the previous step ({last:g} s)")
        last = at
        acts = [k for k in s if k != "at_s"]
        if len(acts) != 1 or acts[0] not in ACTIONS:
            raise ScenarioError(f"{where}: expected exactly one of {', '.join(ACTIONS)}, "
                                f"got {acts}")
        act, args = acts[0], s[acts[0]]
        if act == "stop":
            steps.append(Step(at, "stop"))
            continue
        if not isinstance(args, dict):
            raise ScenarioError(f"{where}.{act}: expected a mapping")
        if act == "set_speed":
            args = {"target_rad_s": _number(args.get("target_rad_s"), f"{where}.set_speed."
                                            "target_rad_s"),
                    "ramp_rad_s2": _number(args.get("ramp_rad_s2", 0.0),
                                           f"{where}.set_speed.ramp_rad_s2")}
        else:
            if not args.get("name") or args.get("action") not in ("inject", "change", "clear"):
                raise ScenarioError(f"{where}.fault: needs name and action "
                                    "(inject|change|clear)")
            params = args.get("parameters") or {}
            if not isinstance(params, dict):
                raise ScenarioError(f"{where}.fault.parameters: expected a mapping")
            args = {"name": str(args["name"]), "action": args["action"],
                    "kind": str(args.get("kind", "")),
                    "parameters": {str(k): str(v).lower() if isinstance(v, bool) else str(v)
                                   for k, v in params.items()}}
        steps.append(Step(at, act, args))
    return Scenario(str(data.get("name", Path(path).stem)), src, mode, rtf, speed0, steps)
