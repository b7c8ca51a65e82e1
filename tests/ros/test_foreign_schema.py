"""A bag whose schemas name foreign packages: replay and analysis never import them.

The bag holds probe blocks (so replay and analysis have work to do) plus two hostile topics:
``this/msg/Zen`` (importing ``this`` prints the Zen of Python) and ``trap_pkg/msg/Boom``,
where ``trap_pkg`` is a real importable package on PYTHONPATH that writes a marker file when
imported. Neither import may happen, in-process or in the CLI subprocesses.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import String

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
ZEN_LINE = "Beautiful is better than ugly"


def _probe_blocks(n: int) -> list:
    from array import array

    from rotor_twin_msgs.msg import ProbeBlock

    out = []
    for i in range(n):
        m = ProbeBlock()
        m.header.stamp.sec, m.header.stamp.nanosec = divmod(i * 10_000_000, 10**9)
        m.sample_rate_hz = 10_000.0
        m.probe_names = ["n1_x", "n1_y"]
        m.samples_per_probe = 100
        m.data = array("d", [1e-6 * ((i + k) % 7) for k in range(200)])
        m.speed_rad_s = array("d", [300.0] * 100)
        m.shaft_angle_rad = array("d", [0.03 * (100 * i + k) for k in range(100)])
        m.sequence = i
        out.append(m)
    return out


@pytest.fixture
def trap(tmp_path: Path) -> tuple[Path, Path]:
    """An importable package ``trap_pkg`` whose import leaves a marker file."""
    marker = tmp_path / "IMPORTED"
    pkg = tmp_path / "trap_path" / "trap_pkg"
    (pkg / "msg").mkdir(parents=True)
    (pkg / "__init__.py").write_text(
        f"import pathlib\npathlib.Path({str(marker)!r}).write_text('imported')\n")
    (pkg / "msg" / "__init__.py").write_text("class Boom:\n    pass\n")
    return pkg.parent, marker


@pytest.fixture
def foreign_bag(tmp_path: Path) -> Path:
    from rotor_twin.io.bag_writer import BagWriter
    from rotor_twin.io.msgdef import MessageDefinition

    bag = tmp_path / "foreign"
    text = String(data="hello")
    with BagWriter(bag) as w:
        w.add_topic("/rotor/probes", "rotor_twin_msgs/msg/ProbeBlock",
                    [{"reliability": "reliable", "durability": "volatile"}])
        for name, type_name in (("/zen", "this/msg/Zen"), ("/boom", "trap_pkg/msg/Boom")):
            w.add_topic(name, type_name, [{"reliability": "reliable"}],
                        definition=MessageDefinition(type_name, "ros2msg", "string data\n"),
                        topic_type_hash="")
        for i, m in enumerate(_probe_blocks(100)):
            t = 1_000_000_000 + i * 10_000_000
            w.write("/rotor/probes", serialize_message(m), t)
            if i % 10 == 0:
                w.write("/zen", serialize_message(text), t + 1)
                w.write("/boom", serialize_message(text), t + 2)
    return bag


def _env(trap_path: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(trap_path), str(ROOT / "src" / "rotor_twin"), env.get("PYTHONPATH")) if p)
    return env


def test_trap_is_importable_so_the_checks_below_mean_something(trap, tmp_path):
    trap_path, marker = trap
    subprocess.run([sys.executable, "-c", "import trap_pkg.msg"], env=_env(trap_path),
                   check=True, timeout=60)
    assert marker.exists()


def test_analysis_decodes_foreign_types_from_the_schema_without_importing(
        foreign_bag, trap, monkeypatch, tmp_path):
    from rotor_twin.analysis.recording import load_recording
    from rotor_twin.io.bag_reader import open_bag

    trap_path, marker = trap
    monkeypatch.syspath_prepend(str(trap_path))
    for mod in ("this", "trap_pkg"):
        assert mod not in sys.modules
    rec = load_recording(foreign_bag)
    assert rec.probes is not None and rec.probes.blocks == 100
    assert set(rec.unknown_topics) == {"/zen", "/boom"}
    with open_bag(foreign_bag) as bag:
        decoded = [bag.decode(r) for r in bag.records(["/zen", "/boom"])]
    assert len(decoded) == 20 and {d.data for d in decoded} == {"hello"}  # from the schema text
    assert "this" not in sys.modules and "trap_pkg" not in sys.modules
    assert not marker.exists()

    # the CLI, in a process of its own with trap_pkg importable
    out = subprocess.run([sys.executable, "-m", "rotor_twin.cli.main", "analyze",
                          str(foreign_bag), "--out", str(tmp_path / "report")],
                         env=_env(trap_path), capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert ZEN_LINE not in out.stdout + out.stderr
    assert not marker.exists()


def test_replay_skips_foreign_types_with_one_message_and_imports_nothing(
        foreign_bag, trap, ros_node):
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    from rotor_twin_msgs.msg import ProbeBlock

    trap_path, marker = trap
    got: list = []
    done = threading.Event()

    def on_block(m):
        got.append(m.sequence)
        if len(got) == 100:
            done.set()

    ros_node.create_subscription(ProbeBlock, "/rotor/probes", on_block,
                                 QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE))
    proc = subprocess.Popen(
        [sys.executable, "-m", "rotor_twin.cli.main", "replay", str(foreign_bag), "--rate", "5",
         "--wait-for-subscribers", "30"],
        env=_env(trap_path), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert done.wait(90), f"received {len(got)} of 100 blocks"
        out, _ = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 0, out
    assert got == list(range(100))
    assert ZEN_LINE not in out and not marker.exists()
    skip_lines = [line for line in out.splitlines() if "not replaying" in line]
    assert len(skip_lines) == 1, out
    assert "/zen [this/msg/Zen" in skip_lines[0] and "/boom [trap_pkg/msg/Boom" in skip_lines[0]
    assert "replayed 100 messages" in out
