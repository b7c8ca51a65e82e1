"""open_bag on crashed, damaged, foreign and non-bag inputs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from mcap.records import Message
from mcap.stream_reader import StreamReader
from rclpy.serialization import serialize_message
from rotor_twin.io.bag_reader import BagError, decode, open_bag
from rotor_twin.io.bag_writer import BagWriter
from std_msgs.msg import String

PKG_ROOT = Path(__file__).resolve().parents[2] / "src" / "rotor_twin"


def subprocess_env() -> dict[str, str]:
    """Child environment: this package importable, ROS settings inherited."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(PKG_ROOT), env.get("PYTHONPATH")) if p)
    return env


WRITER_SCRIPT = textwrap.dedent(
    """
    import sys, time
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rotor_twin.io.bag_writer import BagWriter

    w = BagWriter(sys.argv[1], chunk_size=4096)
    w.add_topic("/chatter", "std_msgs/msg/String")
    w.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
    flushed = w.bytes_written
    i = 0
    t0 = time.time_ns()
    while True:  # until SIGKILLed
        t = t0 + i * 1000
        w.write("/chatter", serialize_message(String(data=f"seq {i}")), t)
        d = DiagnosticArray(status=[DiagnosticStatus(
            level=DiagnosticStatus.OK, name="w", values=[KeyValue(key="seq", value=str(i))])])
        w.write("/diagnostics", serialize_message(d), t + 1)
        if w.bytes_written != flushed:  # a chunk reached the OS: report the last seq in it
            flushed = w.bytes_written
            print(i, flush=True)
        i += 1
    """
)


def _seq(topic: str, msg: object) -> int:
    if topic == "/chatter":
        return int(msg.data.split()[1])  # type: ignore[attr-defined]
    return int(msg.status[0].values[0].value)  # type: ignore[attr-defined]


def test_sigkill_leaves_readable_bag(tmp_path: Path) -> None:
    bag = tmp_path / "killed"
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER_SCRIPT, str(bag)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=subprocess_env(),
    )
    try:
        assert proc.stdout is not None
        last_flushed = -1
        for _ in range(20):  # 20 complete chunks reported by the writer
            line = proc.stdout.readline()
            assert line, f"writer died early: {proc.stderr.read() if proc.stderr else ''}"
            last_flushed = int(line)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL

    mcap_file = bag / "killed_0.mcap"
    with open_bag(bag) as b:
        assert b.truncated
        assert b.truncation_message and "killed_0.mcap" in b.truncation_message
        by_topic: dict[str, list[int]] = {"/chatter": [], "/diagnostics": []}
        for rec in b.records():
            by_topic[rec.topic].append(_seq(rec.topic, b.decode(rec)))
            assert rec.sequence == by_topic[rec.topic][-1]  # MCAP sequence = payload seq
        assert {k: len(v) for k, v in by_topic.items()} == {
            k: v.message_count for k, v in b.topics().items()
        }
    for seqs in by_topic.values():
        assert seqs == list(range(len(seqs)))  # no gaps from the start up to the cut
        assert len(seqs) >= last_flushed  # everything in complete chunks survived

    # The mcap library's non-seeking stream reader gets the same messages until the cut.
    streamed = 0
    stream_error: Exception | None = None
    with open(mcap_file, "rb") as fh:
        try:
            for record in StreamReader(fh).records:
                if isinstance(record, Message):
                    streamed += 1
        except Exception as exc:  # noqa: BLE001 (it stops at the cut with an error of its own)
            stream_error = exc
    assert stream_error is not None  # no footer: the stream reader must notice
    assert streamed >= sum(len(v) for v in by_topic.values())
    assert streamed >= 2 * last_flushed


def test_truncated_file_reports_flag(tmp_path: Path) -> None:
    bag = tmp_path / "full"
    with BagWriter(bag, chunk_size=2048) as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        for i in range(2000):
            w.write("/chatter", serialize_message(String(data=f"seq {i}")), 1_000 + i)
    data = (bag / "full_0.mcap").read_bytes()
    for cut in (len(data) - 5, len(data) // 2, len(data) // 3 + 7):
        cut_file = tmp_path / f"cut_{cut}.mcap"
        cut_file.write_bytes(data[:cut])
        with open_bag(cut_file) as b:
            assert b.truncated, cut
            assert "cut_" in (b.truncation_message or "")
            texts = [b.decode(m).data for m in b]
        assert texts == [f"seq {i}" for i in range(len(texts))]
        assert 0 < len(texts) <= 2000
    with open_bag(bag) as b:
        assert not b.truncated and b.truncation_message is None


def test_not_a_bag_is_a_clear_error(tmp_path: Path) -> None:
    junk = tmp_path / "notes.txt"
    junk.write_text("hello, not an mcap file\n")
    with pytest.raises(BagError, match=r"notes\.txt.*not an MCAP file"):
        open_bag(junk)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(BagError, match="empty file"):
        open_bag(empty)
    with pytest.raises(BagError, match="does not exist"):
        open_bag(tmp_path / "missing")
    (tmp_path / "emptydir").mkdir()
    with pytest.raises(BagError, match="not a bag"):
        open_bag(tmp_path / "emptydir")
    bad_meta = tmp_path / "badmeta"
    bad_meta.mkdir()
    (bad_meta / "metadata.yaml").write_text("just: text\n")
    with pytest.raises(BagError, match="not valid rosbag2 metadata"):
        open_bag(bad_meta)


def test_directory_without_metadata_yaml(tmp_path: Path) -> None:
    bag = tmp_path / "nometa"
    with BagWriter(bag, split_size_bytes=4096, chunk_size=1024) as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        for i in range(1000):
            w.write("/chatter", serialize_message(String(data=f"seq {i}")), 10 + i)
    (bag / "metadata.yaml").unlink()
    with open_bag(bag) as b:
        assert len(b.files) > 2
        assert [b.decode(m).data for m in b] == [f"seq {i}" for i in range(1000)]


def test_reads_rosbags_writer_bag(tmp_path: Path) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    string_t = store.types["std_msgs/msg/String"]
    diag_t = store.types["diagnostic_msgs/msg/DiagnosticArray"]
    status_t = store.types["diagnostic_msgs/msg/DiagnosticStatus"]
    header_t = store.types["std_msgs/msg/Header"]
    time_t = store.types["builtin_interfaces/msg/Time"]
    bag = tmp_path / "foreign"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c1 = w.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        c2 = w.add_connection(
            "/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", typestore=store
        )
        for i in range(50):
            text = string_t(data=f"x{i}")
            w.write(c1, 100 + 2 * i, store.serialize_cdr(text, string_t.__msgtype__))
            arr = diag_t(
                header=header_t(stamp=time_t(sec=i, nanosec=0), frame_id="f"),
                status=[status_t(level=2, name="n", message="m", hardware_id="h", values=[])],
            )
            w.write(c2, 101 + 2 * i, store.serialize_cdr(arr, diag_t.__msgtype__))
    with open_bag(bag) as b:
        assert not b.truncated
        topics = b.topics()
        assert topics["/chatter"].type_name == "std_msgs/msg/String"
        assert topics["/chatter"].message_count == 50
        msgs = list(b)
        assert len(msgs) == 100
        assert [m.log_time_ns for m in msgs] == list(range(100, 200))
        assert b.decode(msgs[0]).data == "x0"
        assert b.decode(msgs[1]).status[0].level == b"\x02"


def test_decode_falls_back_to_embedded_schema() -> None:
    cdr = serialize_message(String(data="hi"))
    schema = "string data\n"
    # A type no Python package provides: only the embedded schema can decode it.
    msg = decode("nowhere_msgs/msg/Text", cdr, schema_text=schema)
    assert msg.data == "hi"
    # A type hash that does not match the local type forces the schema path too.
    msg = decode("std_msgs/msg/String", cdr, schema_text=schema, type_hash="RIHS01_other")
    assert not isinstance(msg, String) and msg.data == "hi"
    assert isinstance(decode("std_msgs/msg/String", cdr), String)
    with pytest.raises(BagError, match="nowhere_msgs/msg/Text"):
        decode("nowhere_msgs/msg/Text", cdr)
