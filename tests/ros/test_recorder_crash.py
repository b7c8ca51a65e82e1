"""The recorder node killed mid-run, and on a disk that fills up: every block stays readable.

The recorder and a block source (``block_source.py``: ProbeBlocks with the integrator's QoS,
no compiled kernels to wait for) run as separate processes on the test's own domain. The
blocks' own sequence numbers (0, 1, ...) are the expectation: the bag must hold an unbroken
run of them from 0, read by the mcap library's seeking reader and by rosbags, which both
need the summary, chunk index and metadata.yaml.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "config" / "twin.yaml"
PROBES = "/rotor/probes"


def seeking_sequences(bag: Path) -> list[int]:
    """ProbeBlock sequence numbers via mcap's SeekingReader (summary + chunk index needed)."""
    from mcap.reader import SeekingReader
    from mcap_ros2.decoder import DecoderFactory

    seqs: list[int] = []
    for f in sorted(bag.glob("*.mcap")):
        with open(f, "rb") as fh:
            reader = SeekingReader(fh, validate_crcs=True, decoder_factories=[DecoderFactory()])
            for _, _, _, msg in reader.iter_decoded_messages(topics=[PROBES],
                                                             log_time_order=True):
                seqs.append(int(msg.sequence))
    return seqs


def rosbags_sequences(bag: Path) -> list[int]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    seqs: list[int] = []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [c for c in reader.connections if c.topic == PROBES]
        for conn, _, raw in reader.messages(connections=conns):
            seqs.append(int(reader.deserialize(raw, conn.msgtype).sequence))
    return seqs


def own_sequences(bag: Path) -> list[int]:
    from rotor_twin.io.bag_reader import open_bag

    with open_bag(bag) as b:
        return [int(b.decode(m).sequence) for m in b.messages([PROBES])]


def yaml_count(bag: Path, topic: str = PROBES) -> int:
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return {t["topic_metadata"]["name"]: t["message_count"]
            for t in info["topics_with_message_count"]}.get(topic, 0)


class Source:
    """``block_source.py`` in a process of its own; ``stop()`` closes its stdin."""

    def __init__(self, log: Path, rate: float) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).with_name("block_source.py")), PROBES,
             str(rate)], stdin=subprocess.PIPE, stdout=open(log, "wb"),
            stderr=subprocess.STDOUT, start_new_session=True)

    def stop(self) -> None:
        if self.proc.poll() is None:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
            try:
                self.proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


def start_pair(nodes, tmp_path: Path, bag_dir: Path, rate: float):
    rec = nodes.start("recorder", tmp_path / "recorder.log", f"bag_dir:={bag_dir}",
                      f"topics:=['{PROBES}']", "use_sim_time:=false", params_file=CONFIG)
    return rec, Source(tmp_path / "source.log", rate)


def test_sigkilled_recorder_bag_is_whole_after_reindex(tmp_path, recorder_domain,
                                                        node_processes, capsys):
    nodes = node_processes
    bag = tmp_path / "bag"
    rec, source = start_pair(nodes, tmp_path, bag, rate=100.0)  # 1.6 MB/s
    try:
        mcap = bag / "bag_0.mcap"
        nodes.wait(lambda: mcap.exists() and mcap.stat().st_size > 6_000_000, 240,
                   "the recorder to write chunks")
        os.killpg(rec.pid, signal.SIGKILL)
        rec.wait(timeout=10)
    finally:
        source.stop()
        nodes.stop(rec)
    assert rec.returncode == -signal.SIGKILL

    readable = own_sequences(bag)  # the project's reader scans the cut-off file
    assert readable == list(range(len(readable))) and len(readable) > 100
    said = yaml_count(bag)  # written as it goes: close to what survived
    with pytest.raises(Exception):  # noqa: B017 (the libraries' own errors)
        seeking_sequences(bag)
    with pytest.raises(Exception):  # noqa: B017
        rosbags_sequences(bag)

    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "rotor_twin.cli.main", "reindex", str(bag)],
                         capture_output=True, text=True, timeout=300)
    wall = time.perf_counter() - t0
    assert out.returncode == 0, out.stderr
    assert seeking_sequences(bag) == readable
    assert rosbags_sequences(bag) == readable
    assert yaml_count(bag) == len(readable)
    assert 0 <= len(readable) - said <= 100  # one chunk (1 MiB, ~65 blocks) at most behind
    with capsys.disabled():
        print(f"\nSIGKILL: metadata.yaml said {said} blocks, {len(readable)} readable; "
              f"reindex (CLI, {wall:.2f} s wall incl. start-up):\n{out.stdout}")


def test_recorder_on_a_full_disk_stops_with_one_line_and_a_readable_bag(
        tmp_path, recorder_domain, node_processes, small_disk, capsys):
    nodes = node_processes
    disk = small_disk(3 * 1024)
    bag = disk / "bag"
    log = tmp_path / "recorder.log"
    rec, source = start_pair(nodes, tmp_path, bag, rate=100.0)
    try:
        nodes.wait(lambda: rec.poll() is not None, 240, "the recorder to stop on a full disk")
    finally:
        source.stop()
    assert rec.returncode == 1, log.read_text()[-3000:]
    lines = [ln for ln in log.read_text().splitlines() if "no space left" in ln]
    assert len(lines) == 1 and "[ERROR]" in lines[0] and "Traceback" not in log.read_text()
    assert "closed and indexed" in lines[0]

    seqs = seeking_sequences(bag)  # no reindex needed: the recorder indexed it
    assert seqs == list(range(len(seqs))) and len(seqs) > 100
    assert rosbags_sequences(bag) == seqs
    assert yaml_count(bag) == len(seqs)
    with capsys.disabled():
        print(f"\nfull disk ({disk}, 3 MB): {len(seqs)} blocks readable; recorder said:\n"
              f"{lines[0]}")
