"""rotor-twin reindex: cut-off bags become whole for the mcap seeking reader and rosbags.

Expectations are independent of the repair code: message counts and per-topic sequences
come from the writer's own payloads (``seq i``), read back by the mcap library's seeking
reader (which needs the summary and chunk index) and by rosbags (which needs
metadata.yaml and the files' footers).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml
from mcap.reader import SeekingReader
from rclpy.serialization import serialize_message
from rotor_twin.io.bag_reader import BagError, open_bag
from rotor_twin.io.bag_writer import BagWriter
from rotor_twin.io.reindex import (
    NothingRecoverableError,
    ReindexError,
    needs_reindex,
    reindex_bag,
)
from std_msgs.msg import String

PKG_ROOT = Path(__file__).resolve().parents[2] / "src" / "rotor_twin"

WRITER = textwrap.dedent(
    """
    import sys
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from rotor_twin.io.bag_writer import BagWriter

    w = BagWriter(sys.argv[1], chunk_size=4096, split_size_bytes=int(sys.argv[2]) or None)
    w.add_topic("/chatter", "std_msgs/msg/String", [{"reliability": "reliable"}])
    w.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")
    i = 0
    while True:  # until SIGKILLed
        t = 1_000_000_000 + i * 1000
        w.write("/chatter", serialize_message(String(data=f"seq {i}")), t)
        d = DiagnosticArray(status=[DiagnosticStatus(name="w",
                                                     values=[KeyValue(key="seq", value=str(i))])])
        w.write("/diagnostics", serialize_message(d), t + 1)
        i += 1
        if i == int(sys.argv[3]):
            print("ready", flush=True)
    """
)


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(PKG_ROOT), env.get("PYTHONPATH")) if p)
    return env


def killed_bag(tmp_path: Path, name: str = "killed", split: int = 0, n: int = 5000) -> Path:
    bag = tmp_path / name
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(bag), str(split), str(n)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())
    try:
        assert proc.stdout is not None and proc.stdout.readline() == "ready\n", (
            proc.stderr.read() if proc.stderr else "")
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    return bag


def _seq(topic: str, msg: object) -> int:
    if topic == "/chatter":
        return int(msg.data.split()[1])  # type: ignore[attr-defined]
    return int(msg.status[0].values[0].value)  # type: ignore[attr-defined]


def seeking_read(files: list[Path]) -> dict[str, list[int]]:
    """Per-topic payload sequence numbers through mcap's SeekingReader (summary needed)."""
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, list[int]] = {}
    for f in files:
        with open(f, "rb") as fh:
            reader = SeekingReader(fh, validate_crcs=True, decoder_factories=[DecoderFactory()])
            assert reader.get_summary() is not None
            for _, channel, _, msg in reader.iter_decoded_messages(log_time_order=True):
                out.setdefault(channel.topic, []).append(_seq(channel.topic, msg))
    return out


def rosbags_read(bag: Path) -> dict[str, list[int]]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    out: dict[str, list[int]] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn, _, raw in reader.messages():
            out.setdefault(conn.topic, []).append(_seq(conn.topic, reader.deserialize(
                raw, conn.msgtype)))
        assert reader.message_count == sum(len(v) for v in out.values())
    return out


def own_read(bag: Path) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    with open_bag(bag) as b:
        for rec in b.records():
            out.setdefault(rec.topic, []).append(_seq(rec.topic, b.decode(rec)))
    return out


def metadata(bag: Path) -> dict:
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def test_sigkilled_writer_bag_opens_everywhere_after_reindex(tmp_path: Path) -> None:
    bag = killed_bag(tmp_path)
    mcap = bag / "killed_0.mcap"
    before = own_read(bag)  # the project's reader scans the cut-off file
    n = sum(len(v) for v in before.values())
    for seqs in before.values():
        assert seqs == list(range(len(seqs))) and len(seqs) >= 4900  # open chunk lost
    # what the issue found: the seeking reader and rosbags cannot open it ...
    with pytest.raises(Exception):  # noqa: B017 (any of the libraries' errors)
        seeking_read([mcap])
    with pytest.raises(Exception):  # noqa: B017
        rosbags_read(bag)
    # ... and metadata.yaml trails, but by at most about one chunk (4 kB, ~70 messages)
    said = metadata(bag)["message_count"]
    assert n - 200 <= said <= n
    original = mcap.read_bytes()

    out = subprocess.run([sys.executable, "-m", "rotor_twin.cli.main", "reindex", str(bag),
                          "--keep-original"], capture_output=True, text=True, env=_env(),
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert f"repaired, {n} messages" in out.stdout
    assert (f"now {n}" if said != n else f"already right ({n} messages)") in out.stdout
    assert (bag / "killed_0.mcap.orig").read_bytes() == original
    assert mcap.read_bytes()[:len(original) - 4096] == original[:len(original) - 4096]

    assert seeking_read([mcap]) == before
    assert rosbags_read(bag) == before
    assert own_read(bag) == before
    meta = metadata(bag)
    assert meta["message_count"] == n and meta["files"][0]["message_count"] == n
    assert {t["topic_metadata"]["name"]: t["message_count"]
            for t in meta["topics_with_message_count"]} == {k: len(v) for k, v in before.items()}
    qos = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
           for t in meta["topics_with_message_count"]}
    assert qos["/chatter"][0]["reliability"] == "reliable"  # recorded offers carried over
    assert not (bag / ".rotor_twin_reserve").exists()
    with open_bag(bag) as b:
        assert not b.truncated
    # a second run finds nothing to do and changes nothing
    assert needs_reindex(bag) == ""
    again = reindex_bag(bag)
    assert not again.repaired and not again.metadata_written


def test_split_bag_with_lost_metadata(tmp_path: Path) -> None:
    bag = killed_bag(tmp_path, "split", split=60_000, n=8000)
    files = sorted(bag.glob("*.mcap"), key=lambda p: int(p.stem.rsplit("_", 1)[1]))
    assert len(files) >= 3
    (bag / "metadata.yaml").unlink()
    before = own_read(bag)
    report = reindex_bag(bag)
    assert [f.status for f in report.files] == ["complete"] * (len(files) - 1) + ["repaired"]
    assert report.metadata_written and report.metadata_before is None
    assert metadata(bag)["relative_file_paths"] == [f.name for f in files]
    assert seeking_read(files) == before == rosbags_read(bag)
    for seqs in before.values():
        assert seqs == list(range(len(seqs)))


def _complete_bag(tmp_path: Path, n: int = 3000) -> Path:
    bag = tmp_path / "full"
    with BagWriter(bag, chunk_size=2048) as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        for i in range(n):
            w.write("/chatter", serialize_message(String(data=f"seq {i}")), 1_000 + i)
    return bag


def _chunk_spans(mcap: Path) -> list[tuple[int, int]]:
    """(offset, length) of each chunk record, in file order, from the file's own summary."""
    with open(mcap, "rb") as fh:
        summary = SeekingReader(fh).get_summary()
    return sorted((c.chunk_start_offset, c.chunk_length) for c in summary.chunk_indexes)


def test_cut_anywhere_keeps_every_complete_chunk(tmp_path: Path) -> None:
    data = (_complete_bag(tmp_path) / "full_0.mcap").read_bytes()
    first_chunk = _chunk_spans(tmp_path / "full" / "full_0.mcap")[0]
    after_first = sum(first_chunk)  # the first chunk whole, nothing after it
    cuts = sorted({3, 8, 20, 200, after_first - 1, after_first, len(data) // 3 + 7,
                   len(data) // 2, len(data) - 200, len(data) - 40, len(data) - 9,
                   len(data) - 1})
    for cut in cuts:
        f = tmp_path / f"cut_{cut}" / "cut_0.mcap"  # a bag directory without metadata.yaml
        f.parent.mkdir()
        f.write_bytes(data[:cut])
        if cut < sum(first_chunk):  # before the first chunk is whole: nothing to recover
            with pytest.raises(BagError, match="not a bag, nothing recoverable"):
                open_bag(f.parent)
            with pytest.raises(NothingRecoverableError, match="nothing recoverable"):
                reindex_bag(f.parent, quiet_s=0)
            assert f.read_bytes() == data[:cut] and not (f.parent / "metadata.yaml").exists()
            continue
        with open_bag(f.parent) as b:
            assert b.truncated
            readable = [int(b.decode(m).data.split()[1]) for m in b]
        report = reindex_bag(f.parent, quiet_s=0)
        assert report.files[0].status == "repaired", cut
        got = seeking_read([f]).get("/chatter", [])
        assert got == readable == list(range(len(readable))), cut
        assert report.message_count == len(readable) > 0
    # the cut inside the summary loses no message at all
    assert report.message_count == 3000


def test_damaged_chunk_keeps_the_original(tmp_path: Path) -> None:
    bag = _complete_bag(tmp_path)
    mcap = bag / "full_0.mcap"
    with open(mcap, "rb") as fh:
        chunks = sorted(SeekingReader(fh).get_summary().chunk_indexes,
                        key=lambda c: c.chunk_start_offset)
    middle = chunks[len(chunks) // 2]
    data = bytearray(mcap.read_bytes())
    data[middle.chunk_start_offset + middle.chunk_length // 2] ^= 0xFF  # inside its data
    data = data[:-300]  # and lose the summary
    mcap.write_bytes(bytes(data))
    with pytest.raises(ReindexError, match="not repaired in place"):
        reindex_bag(bag, in_place=True, quiet_s=0)
    assert mcap.read_bytes() == bytes(data)
    report = reindex_bag(bag, quiet_s=0)
    f = report.files[0]
    assert f.status == "repaired" and "damaged" in f.problem and f.dropped_bytes > 1000
    assert f.original is not None and f.original.read_bytes() == bytes(data)
    got = seeking_read([mcap])["/chatter"]
    assert got == list(range(len(got))) and 0 < len(got) < 3000


def test_live_bag_is_refused_and_not_a_bag_is_clear(tmp_path: Path) -> None:
    w = BagWriter(tmp_path / "live", chunk_size=512)
    w.add_topic("/chatter", "std_msgs/msg/String")
    for i in range(200):
        w.write("/chatter", serialize_message(String(data=f"seq {i}")), 10 + i)
    try:
        assert needs_reindex(tmp_path / "live")  # no footer yet
        with pytest.raises(ReindexError, match="is being recorded"):
            reindex_bag(tmp_path / "live")
    finally:
        w.close()
    assert needs_reindex(tmp_path / "live") == ""
    junk = tmp_path / "junk.mcap"
    junk.write_text("not mcap at all")
    with pytest.raises(ReindexError, match="not an MCAP file"):
        reindex_bag(junk, quiet_s=0)
    out = subprocess.run([sys.executable, "-m", "rotor_twin.cli.main", "reindex", str(junk)],
                         capture_output=True, text=True, env=_env(), timeout=120)
    assert out.returncode == 2 and "junk.mcap" in out.stderr and "Traceback" not in out.stderr


def test_empty_file_left_by_a_split_becomes_an_empty_mcap(tmp_path: Path) -> None:
    bag = _complete_bag(tmp_path, n=100)
    (bag / "full_1.mcap").write_bytes(b"")  # created, killed before the magic was written
    report = reindex_bag(bag, quiet_s=0)
    assert [f.status for f in report.files] == ["complete", "repaired"]
    with open(bag / "full_1.mcap", "rb") as fh:
        assert SeekingReader(fh).get_summary().statistics.message_count == 0
    assert rosbags_read(bag)["/chatter"] == list(range(100))


def test_analyze_repairs_a_cut_off_bag_on_open(tmp_path: Path, capsys) -> None:
    from rotor_twin.cli.main import main

    bag = killed_bag(tmp_path, n=500)
    before = own_read(bag)
    assert main(["analyze", str(bag), "--out", str(tmp_path / "report")]) == 0
    out = capsys.readouterr().out
    assert f"note: repaired {bag}" in out and "cut off" in out
    assert seeking_read([bag / "killed_0.mcap"]) == before == rosbags_read(bag)
