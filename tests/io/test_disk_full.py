"""A full disk stops the BagWriter with one clear line and leaves a bag every reader opens.

Three ways to run out of room: a real small disk (a tmpfs mount; needs root), a file size
limit (RLIMIT_FSIZE, EFBIG: the limit also stops the writer's own indexing, so the bag is
left for ``rotor-twin reindex``), and an injected ENOSPC with a short write (no privileges).
"""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml
from mcap.reader import SeekingReader
from rclpy.serialization import serialize_message
from rotor_twin.io import bag_writer
from rotor_twin.io.bag_writer import BagFullError, BagWriter
from rotor_twin.io.mcap_scan import has_valid_summary
from rotor_twin.io.reindex import ReindexError, needs_reindex, reindex_bag
from std_msgs.msg import String

PKG_ROOT = Path(__file__).resolve().parents[2] / "src" / "rotor_twin"


def _payload(i: int) -> bytes:
    return serialize_message(String(data=f"seq {i} " + "x" * 300))


def fill(bag: Path, **kw) -> tuple[int, BagFullError]:
    """Write messages until the writer gives up; (messages handed to it, the error).

    The call that raised counts: its message may have reached the disk (with its chunk)
    before the error came (e.g. from the reserve growing)."""
    w = BagWriter(bag, chunk_size=8192, **kw)
    w.add_topic("/chatter", "std_msgs/msg/String")
    i = 0
    try:
        while True:
            w.write("/chatter", _payload(i), 1_000_000_000 + i * 1000)
            i += 1
            assert i < 10_000_000, "the disk never filled"
    except BagFullError as exc:
        with pytest.raises(BagFullError):  # a closed writer keeps saying why
            w.write("/chatter", _payload(i), 1)
        w.close()  # no-op, no error
        return i + 1, exc


def seeking_seqs(mcap: Path) -> list[int]:
    with open(mcap, "rb") as fh:
        reader = SeekingReader(fh, validate_crcs=True)
        assert reader.get_summary() is not None
        out = []
        for _, _, message in reader.iter_messages(log_time_order=True):
            text = message.data[8:].split(b" ", 2)  # CDR: 4 header + 4 length, then "seq i"
            out.append(int(text[1]))
        return out


def rosbags_count(bag: Path) -> int:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        return sum(1 for _ in reader.messages())


def check_readable(bag: Path, written: int) -> int:
    """Every reader opens the bag as it is; its messages are 0..n-1; returns n."""
    mcap = bag / f"{bag.name}_0.mcap"
    assert has_valid_summary(mcap) and needs_reindex(bag) == ""
    seqs = seeking_seqs(mcap)
    n = len(seqs)
    assert seqs == list(range(n)) and 0 < n <= written
    assert written - n < 30  # at most the unfinished chunk (8 kB, ~25 messages) lost
    assert rosbags_count(bag) == n
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == n
    assert not (bag / ".rotor_twin_reserve").exists()
    return n


def test_real_full_disk(small_disk) -> None:
    disk = small_disk(1024)
    bag = disk / "run"
    written, exc = fill(bag)
    msg = str(exc)
    assert "\n" not in msg and "no space left" in msg and str(bag) in msg
    assert "closed and indexed" in msg
    n = check_readable(bag, written)
    assert f"with the {n} messages" in msg
    assert shutil.disk_usage(disk).used > 0.6 * 1024 * 1024  # the disk was really used


def test_reindex_on_a_full_disk_says_how_to_proceed(small_disk, tmp_path) -> None:
    disk = small_disk(2048)
    bag = disk / "cut"
    with BagWriter(bag, chunk_size=4096) as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        for i in range(2000):
            w.write("/chatter", _payload(i), 1_000 + i)
    mcap = bag / "cut_0.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) * 2 // 3])  # as a crash would leave it
    cut = mcap.read_bytes()
    with open(disk / "filler", "wb") as fh:  # leave ~64 kB: not enough for a copy
        while shutil.disk_usage(disk).free > 64 * 1024:
            fh.write(b"\0" * 16384)
            fh.flush()
    with pytest.raises(ReindexError, match="not enough free space.*--in-place"):
        reindex_bag(bag, quiet_s=0)
    assert mcap.read_bytes() == cut and not list(bag.glob(".*reindex*"))
    report = reindex_bag(bag, in_place=True, quiet_s=0)
    assert report.files[0].status == "repaired"
    seqs = seeking_seqs(mcap)
    assert seqs == list(range(len(seqs))) == list(range(report.message_count))
    assert rosbags_count(bag) == report.message_count > 1000


FSIZE_WRITER = textwrap.dedent(
    """
    import resource, signal, sys
    sys.path.insert(0, sys.argv[2])
    from test_disk_full import fill
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # EFBIG instead of being killed
    limit = int(sys.argv[3])
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    n, exc = fill(__import__("pathlib").Path(sys.argv[1]))
    print(n)
    print(exc)
    """
)


def test_file_size_limit_leaves_a_bag_for_reindex(tmp_path) -> None:
    bag = tmp_path / "limited"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(PKG_ROOT), env.get("PYTHONPATH")) if p)
    out = subprocess.run([sys.executable, "-c", FSIZE_WRITER, str(bag),
                          str(Path(__file__).parent), str(400_000)],
                         capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    written_line, msg = out.stdout.strip().split("\n")
    written = int(written_line)
    assert "no space left" in msg and "File too large" in msg
    mcap = bag / "limited_0.mcap"
    assert mcap.stat().st_size <= 400_000
    if "rotor-twin reindex" in msg:  # the index did not fit under the limit either
        assert not has_valid_summary(mcap)
        reindex_bag(bag)
    check_readable(bag, written)


class _DiskFillsUp:
    """``os`` for bag_writer with a byte budget for writes: a short write, then ENOSPC."""

    def __init__(self, budget: int) -> None:
        self.left = budget

    def __getattr__(self, name: str):
        return getattr(os, name)

    def write(self, fd: int, data) -> int:
        if self.left <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = min(len(data), self.left)
        self.left -= n
        return os.write(fd, data[:n])


def test_injected_enospc_mid_chunk(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(bag_writer, "os", _DiskFillsUp(300_000))
    bag = tmp_path / "injected"
    written, exc = fill(bag)
    assert "no space left" in str(exc) and "closed and indexed" in str(exc)
    assert exc.errno == errno.ENOSPC
    mcap = bag / "injected_0.mcap"
    # the short write was cut back to the last complete chunk before the index was added
    n = check_readable(bag, written)
    assert mcap.stat().st_size < 300_000 + 50_000 and n > 500


def test_no_room_to_start_says_nothing_was_recorded(small_disk) -> None:
    disk = small_disk(64)  # less than the writer's reserve
    with pytest.raises(BagFullError, match="no space left .* starting the bag .*nothing recorded"):
        BagWriter(disk / "bag")
