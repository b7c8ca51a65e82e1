"""Several twins from one launch: a fleet file, one node set per machine, supervised together.

A fleet file lists the machines; each runs the twin's node set in its own namespace
(:func:`rotor_twin.nodes.launch.launch`, one per machine, all in one ROS graph), with its
own rotor file, params file, scenario and run folder (bag and logs)::

    params: twin.yaml              # defaults for every machine (any machine key but namespace)
    machines:
      - namespace: pump_1
        rotor_file: two_span.yaml
        scenario: default
      - namespace: pump_2
        rotor_file: two_span_fluid_film.yaml
        duration_s: 10.0

Machine keys: ``namespace`` (required, unique), ``params`` (ROS 2 params file),
``rotor_file`` (set on every node that reads one), ``scenario`` (a file, or ``default``) or
``duration_s``, ``mode`` (fast | realtime), ``foxglove_port`` (with ``--foxglove``;
default 8765 + the machine's index). Relative paths are looked up beside the fleet file,
then as :func:`~rotor_twin.nodes.common.resolve_config` does. Everything is checked before
anything starts; a bad entry is one line naming the file, the machine and the key.

Supervision: the machines' launchers run in threads of this process, each with its own
stop request. A machine whose launch fails (a node died, or stopped making progress) is
reported by name, and the others are stopped cleanly at once (producers first, recorder
last: every bag closed complete). SIGINT/SIGTERM stop all of them the same way.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import yaml

from rotor_twin.errors import UserError
from rotor_twin.io.yaml_reader import (
    TextFileError,
    clip,
    describe_yaml_error,
    load_yaml,
    read_text,
)
from rotor_twin.nodes.launch import (
    LaunchError,
    LaunchResult,
    check_params_file,
    launch,
    rotor_file_parameters,
)
from rotor_twin.nodes.scenario import Scenario, ScenarioError, load_scenario
from rotor_twin.nodes.supervisor import child_env, fmt_duration

__all__ = ["FleetError", "FleetResult", "Machine", "load_fleet", "run_fleet"]

MACHINE_KEYS = {"namespace", "params", "rotor_file", "scenario", "duration_s", "mode",
                "foxglove_port"}
TOP_KEYS = (MACHINE_KEYS - {"namespace"}) | {"machines"}
#: A fleet runs four processes per machine on this host; beyond this a list is a mistake.
MAX_MACHINES = 32
FOXGLOVE_BASE_PORT = 8765


class FleetError(UserError, ValueError):
    """A fleet file is malformed; the message names the file, the machine and the key."""


@dataclass(frozen=True)
class Machine:
    """One machine of a fleet: its namespace and what its node set runs."""

    namespace: str  # normalised: /pump_1
    params: Path
    rotor_file: Path | None = None
    scenario: Scenario | None = None
    duration_s: float | None = None
    mode: str | None = None
    foxglove_port: int = FOXGLOVE_BASE_PORT

    @property
    def name(self) -> str:
        """The machine's name: its namespace without the leading slash (the hardware_id
        of its diagnostics, the ``machine`` field of its messages)."""
        return self.namespace.strip("/")

    @property
    def folder(self) -> str:
        """Its run folder's name inside the fleet's output folder."""
        return self.name.replace("/", "_")

    def parameters(self, foxglove: bool) -> dict[str, dict[str, object]]:
        params = rotor_file_parameters(self.rotor_file) if self.rotor_file else {}
        if foxglove:
            params.setdefault("foxglove_bridge", {})["port"] = self.foxglove_port
        return params


def load_fleet(path: str | Path, foxglove: bool = False) -> list[Machine]:
    """Read and check a fleet file (every file it names exists and reads; with
    ``foxglove``, every bridge has a port of its own); one :class:`FleetError` line for
    the first problem."""
    from rotor_twin.io.rotor_file import load_rotor_file
    from rotor_twin.nodes.common import normalize_namespace

    src = str(path)
    try:
        data = load_yaml(read_text(path, what="fleet file"))
    except TextFileError as exc:
        raise FleetError(f"{src}: {exc.problem}") from None
    except yaml.YAMLError as exc:
        where, problem = describe_yaml_error(exc)
        raise FleetError(f"{src}: {where}: {problem}") from None
    if not isinstance(data, dict) or "machines" not in data:
        raise FleetError(f"{src}: expected a mapping with 'machines' (a list of "
                         "{namespace: NAME, rotor_file: FILE, scenario: FILE, ...})")
    _keys(data, src, TOP_KEYS)
    raw = data["machines"]
    if not isinstance(raw, list) or not raw:
        raise FleetError(f"{src}: machines: expected a non-empty list")
    if len(raw) > MAX_MACHINES:
        raise FleetError(f"{src}: machines: {len(raw)} machines are more than the limit of "
                         f"{MAX_MACHINES}")
    base = Path(src).parent
    defaults = {k: v for k, v in data.items() if k != "machines"}
    machines: list[Machine] = []
    folders: dict[str, tuple[str, str]] = {}  # run folder -> (where, namespace)
    ports: dict[int, str] = {}  # Foxglove port -> where
    for i, entry in enumerate(raw):
        where = f"{src}: machines[{i}]"
        if not isinstance(entry, dict) or "namespace" not in entry:
            raise FleetError(f"{where}: expected a mapping with a namespace")
        try:
            ns = normalize_namespace(_text(entry["namespace"], f"{where}.namespace"))
        except ValueError as exc:
            raise FleetError(f"{where}.namespace: {exc}") from None
        if ns == "/":
            raise FleetError(f"{where}.namespace: give each machine a name")
        where = f"{where} ({ns.strip('/')})"
        _keys(entry, where, MACHINE_KEYS)
        run_keys = {"scenario", "duration_s"}
        if run_keys <= entry.keys():
            raise FleetError(f"{where}: give either scenario or duration_s, not both")
        if run_keys <= defaults.keys():
            raise FleetError(f"{src}: give either scenario or duration_s, not both")
        # a machine's own scenario or duration replaces the fleet's default of either
        merged = {k: v for k, v in defaults.items()
                  if not (k in run_keys and run_keys & entry.keys())} | entry
        params = _file(merged.get("params", "twin.yaml"), base, f"{where}.params",
                       "params file")
        try:
            check_params_file(params)
        except UserError as exc:
            raise FleetError(f"{where}.params: {exc}") from None
        rotor = None
        if "rotor_file" in merged:
            rotor = _file(merged["rotor_file"], base, f"{where}.rotor_file", "rotor file")
            try:
                load_rotor_file(rotor)
            except UserError as exc:
                raise FleetError(f"{where}.rotor_file: {exc}") from None
        scenario = None
        if "scenario" in merged:
            name = _text(merged["scenario"], f"{where}.scenario")
            name = "scenario_default.yaml" if name == "default" else name
            try:
                scenario = load_scenario(_file(name, base, f"{where}.scenario",
                                               "scenario file"))
            except ScenarioError as exc:
                raise FleetError(f"{where}.scenario: {exc}") from None
        duration = None
        if "duration_s" in merged:
            duration = merged["duration_s"]
            if isinstance(duration, bool) or not isinstance(duration, (int, float)) or \
                    not (math.isfinite(duration) and duration > 0):
                raise FleetError(f"{where}.duration_s: expected a positive number of "
                                 f"seconds, got {clip(repr(duration))}")
            duration = float(duration)
        mode = merged.get("mode")
        if mode is not None and mode not in ("fast", "realtime"):
            raise FleetError(f"{where}.mode: expected fast or realtime, got "
                             f"{clip(repr(mode))}")
        port = merged.get("foxglove_port", FOXGLOVE_BASE_PORT + i)
        if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
            raise FleetError(f"{where}.foxglove_port: expected a port 0..65535 (0: any "
                             f"free one), got {clip(repr(port))}")
        m = Machine(ns, params, rotor, scenario, duration, mode, port)
        if m.folder in folders:
            first, other = folders[m.folder]
            what = f"namespace {ns} is given twice" if other == ns else \
                f"run folder {m.folder!r} is also {other}'s"
            raise FleetError(f"{where}: {what} (first at {first})")
        folders[m.folder] = (where, ns)
        if foxglove and port:
            if port in ports:
                raise FleetError(f"{where}.foxglove_port: {port} is taken by {ports[port]}")
            ports[port] = where
        machines.append(m)
    return machines


def _n(k: int, noun: str) -> str:
    return f"{k} {noun}" + ("" if k == 1 else "s")


def _keys(d: dict, where: str, allowed: set[str]) -> None:
    unknown = sorted(str(k) for k in d if k not in allowed)
    if unknown:
        raise FleetError(f"{where}: unknown key {clip(unknown[0])!r} (allowed: "
                         f"{', '.join(sorted(allowed))})")


def _text(v: Any, where: str) -> str:
    if not isinstance(v, str) or not v.strip():
        raise FleetError(f"{where}: expected a name, got {clip(repr(v))}")
    return v


def _file(v: Any, base: Path, where: str, what: str) -> Path:
    """A file a fleet names: beside the fleet file, else as ``resolve_config`` finds it."""
    from rotor_twin.nodes.common import resolve_config

    name = _text(v, where)
    p = Path(name).expanduser()
    if not p.is_absolute() and (base / p).is_file():
        return (base / p).resolve()
    try:
        return resolve_config(name, name, what).resolve()
    except FileNotFoundError as exc:
        raise FleetError(f"{where}: {exc}") from None


@dataclass
class FleetResult:
    """What each machine's run did; the first machine that failed and why."""

    machines: list[Machine]
    output_dir: Path
    results: dict[str, LaunchResult] = field(default_factory=dict)
    errors: dict[str, LaunchError] = field(default_factory=dict)
    failed_first: str | None = None  # the machine whose failure stopped the others
    signalled: bool = False  # SIGINT/SIGTERM
    wall_time_s: float = 0.0

    def summary(self, machine_summary: Callable[[LaunchResult], str] = LaunchResult.summary
                ) -> str:
        """A line per machine, then each machine's own summary (``machine_summary``)."""
        lines = [f"fleet: {len(self.machines)} machines in one ROS graph, "
                 f"{fmt_duration(self.wall_time_s)} wall; runs in {self.output_dir}"]
        for m in self.machines:
            lines.append(f"  {m.name:12s} {self._state(m)}")
        for m in self.machines:
            res = self.results.get(m.name)
            lines.append("")
            lines.append(f"== {m.name} ({m.namespace}) ==")
            if m.name in self.errors:
                lines.append(f"error: {self.errors[m.name]}")
            elif res is not None:
                lines.append(machine_summary(res))
        return "\n".join(lines)

    def _state(self, m: Machine) -> str:
        res = self.results.get(m.name)
        if m.name in self.errors:
            first = str(self.errors[m.name]).splitlines()[0]
            return f"FAILED: {first}"
        if res is None:
            return "did not run"
        bag = f"bag {res.bag_dir}" + (" (truncated)" if res.truncated else "")
        if res.interrupted:
            why = f"{self.failed_first} failed" if self.failed_first else "interrupted"
            return f"stopped ({why}) at t = {res.sim_time_s:.2f} s simulated; {bag}"
        refused = sum(1 for s in res.steps if not s[2])
        raised = sum(1 for f in res.fault_flags if f.active)
        return (f"ok: {res.sim_time_s:.2f} s simulated, {_n(len(res.predictions), 'prediction')}"
                f", {_n(raised, 'fault flag')} raised"
                + (f", {refused} steps REFUSED" if refused else "") + f"; {bag}")

    @property
    def status(self) -> int:
        """Exit status: 1 if a machine failed or refused a step, 130 if interrupted."""
        if self.errors:
            return 1
        if self.signalled:
            return 130
        refused = any(not s[2] for r in self.results.values() for s in r.steps)
        return 1 if refused else 0


def run_fleet(machines: list[Machine], *, output_dir: Path | None = None,
              mode: str | None = None, foxglove: bool = False,
              progress: Callable[[str], None] = print) -> FleetResult:
    """Run every machine's node set at once in one ROS graph, each in its namespace with
    its run folder ``<output>/<machine>`` (bag, logs); return when all have stopped.
    ``mode`` overrides each machine's. The first machine to fail stops the others."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ")
    out = Path(output_dir or Path("runs") / f"fleet_{stamp}")
    result = FleetResult(machines, out)
    child_env()  # one ROS_DOMAIN_ID for the fleet, fixed before the threads read it
    stops = {m.name: threading.Event() for m in machines}
    lock = threading.Lock()

    def stop_all(*_: object) -> None:
        for ev in stops.values():
            ev.set()

    def on_signal(*_: object) -> None:
        result.signalled = True
        stop_all()

    def one(m: Machine) -> None:
        try:
            result.results[m.name] = launch(
                m.params, output_dir=out / m.folder, duration_s=m.duration_s,
                scenario=m.scenario, mode=mode or m.mode, namespace=m.namespace,
                foxglove=foxglove, parameters=m.parameters(foxglove), stop=stops[m.name],
                progress=lambda s: progress(f"{m.name}: {s}"))
            return
        except LaunchError as exc:
            result.errors[m.name] = exc
            if exc.result is not None:
                result.results[m.name] = exc.result
        except BaseException as exc:  # a launcher bug: still stop the others, then raise
            result.errors[m.name] = exc  # type: ignore[assignment]
        with lock:
            if result.failed_first is None and not result.signalled:
                result.failed_first = m.name
                progress(f"{m.name} failed: {str(result.errors[m.name]).splitlines()[0]}; "
                         "stopping the other machines")
        stop_all()

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    t0 = time.monotonic()
    threads = [threading.Thread(target=one, args=(m,), name=f"twin-{m.name}")
               for m in machines]
    try:
        for t in threads:
            t.start()
        for t in threads:
            while t.is_alive():
                t.join(timeout=0.2)
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
    result.wall_time_s = time.monotonic() - t0
    for err in result.errors.values():
        if not isinstance(err, LaunchError):
            raise err
    return result
