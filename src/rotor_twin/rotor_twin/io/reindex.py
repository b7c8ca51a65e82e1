"""Repair a bag cut off by a crash or a full disk: summary, chunk index, metadata.yaml.

A writer killed mid-run (SIGKILL, power loss, ENOSPC) leaves MCAP files without the
summary section and footer that seeking readers (``mcap``'s ``SeekingReader``, rosbags,
rosbag2) need, and a ``metadata.yaml`` that lags behind. :func:`reindex_bag` does what
``ros2 bag reindex`` does for rosbag2:

* every ``.mcap`` file of the bag is checked; a complete one (valid footer and summary) is
  left as it is;
* a cut-off one is scanned record by record up to its last intact record
  (:mod:`rotor_twin.io.mcap_scan`: chunks are decompressed and CRC-checked; a damaged or
  incomplete record ends the scan). The intact bytes are kept verbatim, and a fresh
  ``"rosbag2"`` metadata record, DataEnd, summary (schemas, channels, statistics, chunk /
  metadata / attachment indexes, summary offsets) and footer are appended;
* ``metadata.yaml`` is rewritten from what the files hold (counts, times, files, topics
  with their recorded QoS and type hashes), keeping ``custom_data`` and ``ros_distro``.

Nothing readable is lost: by default the repaired file is written beside the original and
moved over it atomically (``keep_original`` keeps the original as ``<name>.orig``, a hard
link, so it costs no space); ``in_place`` instead cuts only the unreadable tail off the file
and appends the index, which needs just the index's size in free space (for a full disk).
A tail that is not an intact record (half a chunk) cannot be decoded by any reader; it is
dropped and reported in bytes. Damage in the middle of a file always keeps the original.
A bag a live rotor_twin writer holds is refused (see :func:`reindex_bag`).

:func:`repair_for_tools` is what the twin's tools (``analyze``, ``replay``, the launcher)
call on every bag they open: it does nothing for a sound bag (a cheap check of footers and
counts) and repairs a cut-off one, saying so in one line.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import re
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from rotor_twin.errors import UserError
from rotor_twin.io.mcap_scan import (
    FileScan,
    NotMcapError,
    has_valid_summary,
    index_tail,
    scan_file,
    summary_scan,
)

__all__ = [
    "FileRepair",
    "NothingRecoverableError",
    "ReindexError",
    "ReindexReport",
    "bag_files",
    "needs_reindex",
    "nothing_recoverable",
    "reindex_bag",
    "repair_for_tools",
]

_NO_SPACE = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
_WRITER_RESERVE = ".rotor_twin_reserve"  # bag_writer's disk-space reserve


class ReindexError(UserError):
    """A bag could not be repaired; the message says which file and why (nothing changed)."""


class NothingRecoverableError(ReindexError):
    """Every file of the bag was cut off before a single message was complete (an empty
    file, a cut inside the magic bytes or the header): there is nothing to index, and
    indexing it would turn nothing into an empty bag."""


def nothing_recoverable(path: Path, scans: list[FileScan]) -> str:
    """Why the bag at ``path`` holds nothing recoverable ('' when it holds something, or
    is complete): every file cut off, none with a complete message."""
    if not scans or any(s.complete or s.message_count for s in scans):
        return ""
    first = scans[0]
    return (f"{path}: not a bag, nothing recoverable: {first.path.name}: {first.problem} "
            "(no complete chunk or message in it)")


# ------------------------------------------------------------------ bags


@dataclass
class FileRepair:
    """What reindexing did to one file."""

    path: Path
    status: str  # "complete" (left as it was) or "repaired"
    messages: int
    chunks: int
    dropped_bytes: int = 0  # unreadable tail cut off
    problem: str = ""
    original: Path | None = None  # kept copy (keep_original)

    def describe(self) -> str:
        if self.status == "complete":
            return f"{self.path.name}: complete, {self.messages} messages in {self.chunks} chunks"
        out = (f"{self.path.name}: repaired, {self.messages} messages in {self.chunks} chunks "
               f"recovered")
        if self.problem:
            out += f"; it {self.problem}"
        if self.dropped_bytes:
            out += f"; {self.dropped_bytes} bytes after the last intact record dropped"
        if self.original is not None:
            out += f"; original kept as {self.original.name}"
        return out


@dataclass
class ReindexReport:
    """Result of :func:`reindex_bag`: per-file outcomes, metadata.yaml, time taken."""

    path: Path
    files: list[FileRepair]
    metadata_written: bool
    metadata_before: int | None  # message count metadata.yaml said before (None: absent)
    message_count: int
    seconds: float

    @property
    def repaired(self) -> list[FileRepair]:
        return [f for f in self.files if f.status == "repaired"]

    @property
    def chunks(self) -> int:
        return sum(f.chunks for f in self.files)

    def describe(self) -> str:
        lines = [f.describe() for f in self.files]
        if self.metadata_written:
            before = ("absent" if self.metadata_before is None
                      else f"said {self.metadata_before} messages")
            lines.append(f"metadata.yaml: rewritten ({before}, now {self.message_count})")
        elif self.path.is_dir():
            lines.append(f"metadata.yaml: already right ({self.message_count} messages)")
        lines.append(f"{self.message_count} messages in {self.chunks} chunks, "
                     f"{len(self.repaired)} file(s) repaired, in {self.seconds:.2f} s")
        return "\n".join(lines)


def _natural_key(path: Path) -> list[Any]:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", path.name)]


def _load_metadata_yaml(bag_dir: Path) -> dict[str, Any] | None:
    path = bag_dir / "metadata.yaml"
    if not path.is_file():
        return None
    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
        info = doc["rosbag2_bagfile_information"]
        if not isinstance(info, dict):
            return None
        return info
    except Exception:  # noqa: BLE001 (unreadable metadata is rebuilt, not trusted)
        return None


def bag_files(path: Path) -> tuple[list[Path], dict[str, Any] | None]:
    """The ``.mcap`` files of a bag (directory or one file) and its metadata.yaml, if valid.

    A directory's files are those metadata.yaml lists that exist plus any other ``*.mcap``
    in it (a split file the crash left unlisted), in natural order."""
    if not path.exists():
        raise ReindexError(f"{path}: does not exist")
    if path.is_file():
        return [path], None
    info = _load_metadata_yaml(path)
    listed: list[Path] = []
    if info is not None:
        storage = info.get("storage_identifier", "mcap")
        if storage != "mcap":
            raise ReindexError(f"{path}: storage {storage!r} is not supported (only mcap)")
        if info.get("compression_mode"):
            raise ReindexError(f"{path}: file-compressed bags are not supported; "
                               "decompress the files first")
        for rel in info.get("relative_file_paths") or []:
            p = path / str(rel)
            if p.is_file() and p.parent == path and p not in listed:
                listed.append(p)
    extra = [p for p in sorted(path.glob("*.mcap"), key=_natural_key) if p not in listed]
    files = listed + extra
    if not files:
        raise ReindexError(f"{path}: not a bag (no .mcap files)")
    return files, info


def _qos_list(text: str) -> list[dict[str, Any]]:
    from rotor_twin.io.bag_writer import normalize_qos_profile

    try:
        offers = yaml.safe_load(text) if text else []
    except yaml.YAMLError:
        return []
    out = []
    for o in offers if isinstance(offers, list) else []:
        if isinstance(o, dict):
            try:
                out.append(normalize_qos_profile(o))
            except (ValueError, TypeError, KeyError):
                out.append(o)
    return out


def _bag_metadata(scans: list[FileScan], old: dict[str, Any] | None) -> dict[str, Any]:
    from rotor_twin.io.bag_writer import FileStats, TopicStats, bag_metadata

    topics: dict[str, TopicStats] = {}
    files: list[FileStats] = []
    for scan in scans:
        files.append(FileStats(path=scan.path.name, start_ns=scan.start_ns, end_ns=scan.end_ns,
                               message_count=scan.message_count))
        for cid, ch in sorted(scan.channels.items()):
            schema = scan.schemas.get(ch.schema_id)
            entry = topics.get(ch.topic)
            if entry is None:
                entry = topics[ch.topic] = TopicStats(
                    name=ch.topic, type_name=schema.name if schema else "",
                    serialization_format=ch.message_encoding or "cdr",
                    qos_profiles=_qos_list(ch.metadata.get("offered_qos_profiles", "")),
                    type_hash=ch.metadata.get("topic_type_hash", ""))
            entry.message_count += scan.channel_counts.get(cid, 0)
    meta = bag_metadata(files, list(topics.values()))
    if old:
        for key in ("custom_data", "ros_distro"):
            if old.get(key):
                meta[key] = old[key]
    return meta


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _no_space(path: Path, exc: OSError, needed: int, in_place_needed: int) -> ReindexError:
    return ReindexError(
        f"{path}: not enough free space for the repaired copy ({exc.strerror}; it needs "
        f"{needed / 1e6:.1f} MB); nothing was changed. Free some space, or repair the file "
        f"itself with --in-place (needs {in_place_needed / 1e3:.0f} kB)")


def _repair_file(scan: FileScan, tail: bytes, *, in_place: bool,
                 keep_original: bool) -> Path | None:
    path = scan.path
    if in_place:
        with open(path, "r+b") as fh:
            fh.truncate(scan.data_end)  # only the unreadable tail (or an old broken summary)
            try:
                fh.seek(scan.data_end)
                fh.write(tail)
                fh.flush()
                os.fsync(fh.fileno())
            except OSError as exc:
                with contextlib.suppress(OSError):  # back to the intact records alone
                    fh.truncate(scan.data_end)
                raise ReindexError(f"{path}: cannot append the index ({exc.strerror}); the "
                                   "file holds its intact records, as before") from None
        return None
    tmp = path.with_name(f".{path.name}.reindex")
    try:
        with open(path, "rb") as src, open(tmp, "wb") as dst:
            remaining = scan.data_end
            while remaining > 0:
                block = src.read(min(remaining, 8 << 20))
                if not block:
                    raise ReindexError(f"{path}: changed while being repaired")
                dst.write(block)
                remaining -= len(block)
            dst.write(tail)
            dst.flush()
            os.fsync(dst.fileno())
        original = None
        if keep_original:
            original = path.with_name(path.name + ".orig")
            i = 1
            while original.exists():
                original = path.with_name(f"{path.name}.orig{i}")
                i += 1
            try:
                os.link(path, original)
            except OSError:
                shutil.copy2(path, original)
        os.replace(tmp, path)
        return original
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        if exc.errno in _NO_SPACE:
            raise _no_space(path, exc, scan.data_end + len(tail), len(tail)) from None
        raise ReindexError(f"{path}: cannot write the repaired file: {exc}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _check_not_being_written(path: Path) -> bool:
    """Refuse a bag that a rotor_twin writer is still appending to (repairing it would
    fork the file); True if it was written by one that died.

    A BagWriter holds an exclusive lock on its reserve file while it writes (the kernel
    drops it when the writer dies): locked means live, unlocked means a dead writer's
    leftover (removed once the bag is repaired). Without that file (another tool's bag,
    or ours closed), the caller judges by the files' age."""
    reserve = path / _WRITER_RESERVE if path.is_dir() else None
    if reserve is not None and reserve.exists():
        fd = os.open(reserve, os.O_RDONLY | os.O_CLOEXEC)
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                raise ReindexError(f"{path}: is being recorded (a running rotor_twin writer "
                                   "holds it); stop the recorder first") from None
        finally:
            os.close(fd)
        return True
    return False


def reindex_bag(path: str | os.PathLike[str], *, in_place: bool = False,
                keep_original: bool = False, quiet_s: float = 5.0) -> ReindexReport:
    """Repair every cut-off file of a bag (directory or one ``.mcap``) and its metadata.yaml.

    See the module docstring. Refuses a bag a writer may still be appending to: one a
    live rotor_twin writer holds, or (another tool's) one whose cut-off files changed less
    than ``quiet_s`` ago (0 skips that test). Raises :class:`ReindexError` (nothing
    changed in the file it names) when a file is not MCAP, cannot be written, or space
    runs out; :class:`NothingRecoverableError` when no file holds a complete message
    (an empty file, or one cut inside its magic bytes or header).
    """
    from rotor_twin.io.bag_writer import LIBRARY, dump_yaml

    if in_place and keep_original:
        raise ReindexError("in_place and keep_original exclude each other (in place, the "
                           "original is the file being repaired)")
    t0 = time.perf_counter()
    path = Path(path)
    files, old = bag_files(path)
    ours = _check_not_being_written(path)
    scans = [(summary_scan(f) if has_valid_summary(f) else _scan(f)) for f in files]
    if why := nothing_recoverable(path, scans):
        raise NothingRecoverableError(why)
    cut = [s.path for s in scans if not (s.complete and s.data_end == s.size)]
    if cut and not ours and quiet_s > 0:
        age = time.time() - max(f.stat().st_mtime for f in cut)
        if age < quiet_s:
            raise ReindexError(f"{path}: changed {age:.1f} s ago, a writer may still be "
                               f"appending to it; wait until it has stopped (or force it)")
    meta = _bag_metadata(scans, old)
    results: list[FileRepair] = []
    for scan in scans:
        if scan.complete and scan.data_end == scan.size:
            results.append(FileRepair(scan.path, "complete", scan.message_count,
                                      len(scan.chunk_indexes)))
            continue
        if scan.damaged and in_place:
            raise ReindexError(f"{scan.path}: {scan.problem}; not repaired in place (what "
                               "follows the damage would be cut off): run without --in-place")
        tail = index_tail(scan, dump_yaml(meta), LIBRARY)
        # damage in the middle (not a cut-off end): what follows it is kept in the original
        original = _repair_file(scan, tail, in_place=in_place,
                                keep_original=keep_original or scan.damaged)
        results.append(FileRepair(scan.path, "repaired", scan.message_count,
                                  len(scan.chunk_indexes), scan.dropped_bytes, scan.problem,
                                  original))
    written = False
    before = None if old is None else int(old.get("message_count", 0) or 0)
    if path.is_dir():
        if old is None or _metadata_differs(old, meta):
            try:
                _write_atomic(path / "metadata.yaml",
                              dump_yaml({"rosbag2_bagfile_information": meta}).encode())
            except OSError as exc:
                raise ReindexError(f"{path / 'metadata.yaml'}: cannot write it: {exc}") from None
            written = True
    if path.is_dir():  # what a dead writer left besides the files
        for leftover in (_WRITER_RESERVE, ".metadata.yaml.tmp"):
            (path / leftover).unlink(missing_ok=True)
    return ReindexReport(path, results, written, before, int(meta["message_count"]),
                         time.perf_counter() - t0)


def _scan(path: Path) -> FileScan:
    try:
        return scan_file(path)
    except NotMcapError as exc:
        raise ReindexError(str(exc)) from None


def _metadata_differs(old: dict[str, Any], new: dict[str, Any]) -> bool:
    """True if ``old`` miscounts what the files hold (an older layout is not a reason)."""
    with_files = "files" in old  # (rosbag2 metadata before version 5 has no "files")

    def key(m: dict[str, Any]) -> Any:
        files = [(f.get("path"), f.get("message_count")) for f in m.get("files") or []
                 if isinstance(f, dict)] if with_files else []
        topics = sorted((t.get("topic_metadata", {}).get("name"), t.get("message_count"))
                        for t in m.get("topics_with_message_count") or [] if isinstance(t, dict))
        return (m.get("message_count"), list(m.get("relative_file_paths") or []), files, topics)

    return key(old) != key(new)


def needs_reindex(path: str | os.PathLike[str]) -> str:
    """Why the bag needs :func:`reindex_bag` ("" = it does not). Reads footers and
    summaries only, so it is cheap on a sound bag."""
    path = Path(path)
    try:
        files, old = bag_files(path)
    except ReindexError:
        return ""  # not a bag: the reader will say so
    broken = [f.name for f in files if not has_valid_summary(f)]
    if broken:
        return f"{', '.join(broken)} cut off (no summary/footer)"
    if path.is_dir():
        if old is None:
            return "metadata.yaml missing or unreadable"
        meta = _bag_metadata([summary_scan(f) for f in files], old)
        if _metadata_differs(old, meta):
            return (f"metadata.yaml is stale (says {old.get('message_count')} messages, "
                    f"the files hold {meta['message_count']})")
    return ""


def repair_for_tools(path: str | os.PathLike[str],
                     say: Callable[[str], None] = print) -> ReindexReport | None:
    """Repair a cut-off bag before a tool reads it; one line about what was done.

    A sound bag is left alone (None). When the repair is not possible (read-only medium,
    no space) the tool reads the bag as it is (up to its last complete chunk)."""
    why = needs_reindex(path)
    if not why:
        return None
    try:
        report = reindex_bag(path, quiet_s=30.0)
    except NothingRecoverableError:
        return None  # the reader refuses it, saying so in its one line
    except (ReindexError, OSError) as exc:
        reason = str(exc).removeprefix(f"{path}: ")
        say(f"note: {path}: {why}; not repaired ({reason}); reading it as it is")
        return None
    say(f"note: repaired {path} ({why}): {report.message_count} messages in "
        f"{report.chunks} chunks indexed in {report.seconds:.2f} s (rotor-twin reindex)")
    return report

