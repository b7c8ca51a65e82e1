"""Fleet files (``rotor-twin launch --fleet FILE``): the example reads as documented, and a
bad file is refused before anything starts, in one line naming the file, the machine and
the key (exit status 2, no run folder created). No ROS graph is needed for these."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config"
EXAMPLE = CONFIG / "fleet_two_machines.yaml"


def _write(tmp_path: Path, data: object, name: str = "fleet.yaml") -> Path:
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data, sort_keys=False))
    return path


def _fleet(*machines: dict, **top: object) -> dict:
    return {**top, "machines": list(machines)}


def test_the_example_fleet_reads_as_its_comments_say():
    from rotor_twin.nodes.fleet import FOXGLOVE_BASE_PORT, load_fleet
    from rotor_twin.nodes.scenario import load_scenario

    text = yaml.safe_load(EXAMPLE.read_text())
    machines = load_fleet(EXAMPLE, foxglove=True)
    assert [m.namespace for m in machines] == ["/" + e["namespace"] for e in text["machines"]]
    assert len(machines) == 2 and len({m.rotor_file for m in machines}) == 2
    for m, entry in zip(machines, text["machines"], strict=True):
        assert m.rotor_file == (CONFIG / entry["rotor_file"]).resolve()
        assert m.params == (CONFIG / text["params"]).resolve()
        # every node that reads a rotor file is pointed at the machine's
        params = m.parameters(foxglove=True)
        assert {p["rotor_file"] for p in params.values()} == {str(m.rotor_file)}
        assert "recorder" not in params
    one, two = machines
    assert one.scenario == load_scenario(CONFIG / "scenario_default.yaml")
    assert one.duration_s is None
    assert two.scenario is None and two.duration_s == text["machines"][1]["duration_s"]
    assert two.mode == "fast"
    # each bridge its own port, by index
    assert [m.foxglove_port for m in machines] == [FOXGLOVE_BASE_PORT, FOXGLOVE_BASE_PORT + 1]


def test_a_machine_default_and_its_own_run_keys_combine(tmp_path):
    """A machine's own duration replaces the fleet's default scenario (not both)."""
    from rotor_twin.nodes.fleet import load_fleet

    path = _write(tmp_path, _fleet({"namespace": "a"}, {"namespace": "plant/b",
                                                        "duration_s": 2},
                                   scenario="default", rotor_file="two_span.yaml"))
    a, b = load_fleet(path)
    assert a.scenario is not None and a.duration_s is None
    assert b.scenario is None and b.duration_s == 2.0
    assert b.namespace == "/plant/b" and b.folder == "plant_b"
    assert a.rotor_file == b.rotor_file == (CONFIG / "two_span.yaml").resolve()


BAD = {  # case -> (fleet file contents, what the one line must contain besides the file)
    "bad YAML": ("machines:\n  - {namespace: m1, rotor_file: [two_span.yaml\n",
                 ["line"]),
    "not a mapping": ("- namespace: m1\n", ["expected a mapping with 'machines'"]),
    "no machines": (_fleet(), ["machines: expected a non-empty list"]),
    "missing namespace": (_fleet({"namespace": "m1"}, {"rotor_file": "two_span.yaml"}),
                          ["machines[1]", "expected a mapping with a namespace"]),
    "unknown key": (_fleet({"namespace": "m1", "rotorfile": "two_span.yaml"}),
                    ["machines[0] (m1)", "unknown key 'rotorfile'"]),
    "unknown rotor file": (_fleet({"namespace": "m1"},
                                  {"namespace": "m2", "rotor_file": "no_such_rotor.yaml"}),
                           ["machines[1] (m2).rotor_file", "'no_such_rotor.yaml' not found"]),
    "duplicate namespace": (_fleet({"namespace": "m1"}, {"namespace": "/m1/"}),
                            ["machines[1] (m1)", "namespace /m1 is given twice",
                             "first at", "machines[0] (m1)"]),
    "not a ROS name": (_fleet({"namespace": "1st"}),
                       ["machines[0].namespace", "not a ROS name"]),
    "scenario and duration": (_fleet({"namespace": "m1", "scenario": "default",
                                      "duration_s": 3.0}),
                              ["machines[0] (m1)", "either scenario or duration_s"]),
    "bad duration": (_fleet({"namespace": "m1", "duration_s": -1}),
                     ["machines[0] (m1).duration_s", "positive number"]),
    "bad mode": (_fleet({"namespace": "m1", "mode": "slow"}),
                 ["machines[0] (m1).mode", "fast or realtime"]),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_fleet_file_is_one_line_naming_the_file_and_entry(tmp_path, case):
    from rotor_twin.errors import UserError
    from rotor_twin.nodes.fleet import FleetError, load_fleet

    contents, expected = BAD[case]
    path = _write(tmp_path, contents)
    with pytest.raises(FleetError) as info:
        load_fleet(path)
    msg = str(info.value)
    assert isinstance(info.value, UserError)
    assert msg.startswith(f"{path}: ") and "\n" not in msg, msg
    for part in expected:
        assert part in msg, (part, msg)


def test_a_malformed_rotor_file_is_named_with_its_own_problem(tmp_path):
    from rotor_twin.nodes.fleet import FleetError, load_fleet

    data = yaml.safe_load((CONFIG / "two_span.yaml").read_text())
    data["bearings"][0]["node"] = 999  # a node the shaft does not have
    rotor = _write(tmp_path, data, "broken_rotor.yaml")
    path = _write(tmp_path, _fleet({"namespace": "m1"}, {"namespace": "m2",
                                                        "rotor_file": rotor.name}))
    with pytest.raises(FleetError) as info:
        load_fleet(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: machines[1] (m2).rotor_file: {rotor}"), msg
    assert "999" in msg and "\n" not in msg, msg


def test_two_bridges_on_one_port_are_refused_with_foxglove_only(tmp_path):
    from rotor_twin.nodes.fleet import FleetError, load_fleet

    path = _write(tmp_path, _fleet({"namespace": "m1"}, {"namespace": "m2"},
                                   foxglove_port=9000))
    assert len(load_fleet(path)) == 2  # no bridges: the port is not used
    with pytest.raises(FleetError, match=r"machines\[1\] \(m2\)\.foxglove_port: 9000 is "
                                         r"taken by .*machines\[0\] \(m1\)"):
        load_fleet(path, foxglove=True)


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.run([sys.executable, "-m", "rotor_twin.cli.main", "launch", *args],
                          cwd=cwd, env=env, capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("case", ["unknown rotor file", "duplicate namespace", "bad YAML"])
def test_the_cli_refuses_a_bad_fleet_with_status_2_and_starts_nothing(tmp_path, case):
    contents, expected = BAD[case]
    path = _write(tmp_path, contents)
    out = tmp_path / "runs"
    p = _cli("--fleet", str(path), "--output", str(out), cwd=tmp_path)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        f"rotor-twin launch: error: {path}: "), p.stderr
    assert all(part in lines[0] for part in expected), lines[0]
    assert p.stdout == "" and not out.exists()


def test_the_cli_wants_per_machine_settings_in_the_fleet_file(tmp_path):
    p = _cli("--fleet", str(EXAMPLE), "--scenario", "default", "--namespace", "x",
             cwd=tmp_path)
    assert p.returncode == 2
    assert p.stderr.strip() == ("rotor-twin launch: error: --fleet: give --scenario and "
                                "--namespace in the fleet file (per machine), not on the "
                                "command line"), p.stderr
