"""DDS stays on loopback: every socket of the twin's node set is bound to 127.0.0.1.

The node processes apply the package's Fast DDS profile themselves (rotor_twin.nodes.loopback);
their open sockets are read from /proc. A negative control (one node with
``ROTOR_TWIN_DDS_PROFILE=default``, i.e. plain ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``)
shows the check sees sockets on other interfaces when they are there.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from socket_list import open_sockets

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "twin.yaml"
NODE_SET = ("integrator", "steady_state", "comparator", "recorder")


def _wait_for_nodes(ros_node, nodes, names, procs, logs) -> None:
    def up() -> bool:
        for p, log in zip(procs, logs, strict=True):
            if p.poll() is not None:
                raise AssertionError(f"{log.name} exited: {log.read_text()[-2000:]}")
        return set(names) <= set(ros_node.get_node_names())

    nodes.wait(up, 120.0, f"nodes {names} in the graph")


def test_node_set_binds_only_loopback(ros_node, tmp_path, node_processes, capsys):
    nodes = node_processes
    nodes.params_file = CONFIG
    procs, logs = [], []
    for name in NODE_SET:
        extra = [f"bag_dir:={tmp_path / 'bag'}"] if name == "recorder" else []
        logs.append(tmp_path / f"{name}.log")
        procs.append(nodes.start(name, logs[-1], *extra))
    _wait_for_nodes(ros_node, nodes, NODE_SET, procs, logs)
    report = []
    for name, proc in zip(NODE_SET, procs, strict=True):
        socks = open_sockets(proc.pid)
        report.append(f"{name} (pid {proc.pid}): " + ", ".join(map(str, socks)))
        assert any(s.proto == "udp" for s in socks), f"{name}: no DDS socket found: {socks}"
        exposed = [str(s) for s in socks if not s.loopback]
        assert not exposed, f"{name} has sockets off loopback: {exposed}"
    with capsys.disabled():
        print("\nsockets of the node set:\n  " + "\n  ".join(report))


def test_check_sees_sockets_off_loopback_without_the_profile(ros_node, tmp_path,
                                                             node_processes, monkeypatch):
    """Negative control: the default (LOCALHOST) configuration binds 0.0.0.0."""
    monkeypatch.setenv("ROTOR_TWIN_DDS_PROFILE", "default")
    monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE", raising=False)
    log = tmp_path / "recorder.log"
    proc = node_processes.start("recorder", log, f"bag_dir:={tmp_path / 'bag'}",
                                params_file=CONFIG)
    _wait_for_nodes(ros_node, node_processes, ["recorder"], [proc], [log])
    socks = open_sockets(proc.pid)
    assert [s for s in socks if not s.loopback], socks


def test_launcher_children_get_the_profile(monkeypatch):
    from rotor_twin.nodes import launch, loopback

    monkeypatch.delenv("FASTRTPS_DEFAULT_PROFILES_FILE", raising=False)
    monkeypatch.delenv("ROTOR_TWIN_DDS_PROFILE", raising=False)
    env = launch.child_env()
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(loopback.profile_path())
    assert env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    # this process keeps its own settings (tests insist on LOCALHOST)
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_bad_profile_choice_is_one_clear_line(tmp_path):
    env = dict(os.environ, ROTOR_TWIN_DDS_PROFILE="lan")
    proc = subprocess.run([sys.executable, "-m", "rotor_twin.nodes.recorder"], env=env,
                          capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode != 0
    assert "ROTOR_TWIN_DDS_PROFILE='lan'" in proc.stderr and "Traceback" not in proc.stderr


def test_discovery_stays_localhost_without_the_profile_file(monkeypatch, tmp_path):
    """A missing profile never widens discovery: LOCALHOST is kept."""
    from rotor_twin.nodes import loopback

    monkeypatch.setattr(loopback, "profile_path", lambda: tmp_path / "absent.xml")
    env = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    assert loopback.loopback_env(env) == {}
    assert loopback.apply_loopback_profile(env) is False
    assert env == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
