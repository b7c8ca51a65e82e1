"""Repair a bag cut off by a crash or a full disk: summary, chunk index, metadata.yaml.

A writer killed mid-run (SIGKILL, power loss, ENOSPC) leaves MCAP files without the
summary section and footer that seeking readers (``mcap``'s ``SeekingReader``, rosbags,
rosbag2) need, and a ``metadata.yaml`` that lags behind. :func:`reindex_bag` does what
``ros2 bag reindex`` does for rosbag2:

* every ``.mcap`` file of the bag is checked; a complete one (valid footer and summary) is
  left as it is;
* a cut-off one is scanned record by record up to its last intact record (chunks are
  decompressed and CRC-checked; a damaged or incomplete record ends the scan). The intact
  bytes are kept verbatim, and a fresh ``"rosbag2"`` metadata record, DataEnd, summary
  (schemas, channels, statistics, chunk / metadata / attachment indexes, summary offsets)
  and footer are appended;
* ``metadata.yaml`` is rewritten from what the files hold (counts, times, files, topics
  with their recorded QoS and type hashes), keeping ``custom_data`` and ``ros_distro``.

Nothing readable is lost: by default the repaired file is written beside the original and
moved over it atomically (``keep_original`` keeps the original as ``<name>.orig``, a hard
link, so it costs no space); ``in_place`` instead cuts only the unreadable tail off the file
and appends the index, which needs just the index's size in free space (for a full disk).
A tail that is not an intact record (half a chunk) cannot be decoded by any reader; it is
dropped and reported in bytes.

:func:`repair_for_tools` is what the twin's tools (``analyze``, ``replay``, the launcher)
call on every bag they open: it does nothing for a sound bag (a cheap check of footers and
counts) and repairs a cut-off one, saying so in one line.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import io
import os
import re
import shutil
import struct
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

import yaml
from mcap.data_stream import ReadDataStream, RecordBuilder
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Message,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.stream_reader import breakup_chunk

__all__ = [
    "MAGIC",
    "FileRepair",
    "FileScan",
    "ReindexError",
    "ReindexReport",
    "bag_files",
    "needs_reindex",
    "reindex_bag",
    "repair_for_tools",
    "scan_file",
]

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
_FOOTER_RECORD = 1 + 8 + 20
_SUMMARY_OPCODES = frozenset({
    Opcode.FOOTER, Opcode.CHUNK_INDEX, Opcode.ATTACHMENT_INDEX, Opcode.METADATA_INDEX,
    Opcode.STATISTICS, Opcode.SUMMARY_OFFSET,
})
_EMPTY_START_NS = 2**63 - 1
_NO_SPACE = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
_WRITER_RESERVE = ".rotor_twin_reserve"  # bag_writer's disk-space reserve


class ReindexError(Exception):
    """A bag could not be repaired; the message says which file and why (nothing changed)."""


@dataclass
class FileScan:
    """What an MCAP file holds up to its last intact record (see :func:`scan_file`)."""

    path: Path
    size: int
    data_end: int = len(MAGIC)  # bytes [0, data_end) are intact data-section records
    has_header: bool = False
    profile: str = "ros2"
    library: str = ""
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    chunk_indexes: list[ChunkIndex] = field(default_factory=list)
    metadata_indexes: list[MetadataIndex] = field(default_factory=list)
    attachment_indexes: list[AttachmentIndex] = field(default_factory=list)
    channel_counts: dict[int, int] = field(default_factory=dict)
    loose_messages: list[Message] = field(default_factory=list)
    message_count: int = 0
    start_ns: int = 0
    end_ns: int = 0
    complete: bool = False  # has a footer and the closing magic after the data
    problem: str = ""  # why the scan stopped before the end ("" = it did not)
    damaged: bool = False  # stopped at a whole record that does not parse (not a cut-off)

    @property
    def dropped_bytes(self) -> int:
        """Bytes after the intact data (unreadable tail, or an old summary when complete)."""
        return self.size - self.data_end

    def _count(self, message: Message) -> None:
        self.channel_counts[message.channel_id] = self.channel_counts.get(message.channel_id, 0) + 1
        if self.message_count == 0:
            self.start_ns = self.end_ns = message.log_time
        else:
            self.start_ns = min(self.start_ns, message.log_time)
            self.end_ns = max(self.end_ns, message.log_time)
        self.message_count += 1


def _record_name(opcode: int) -> str:
    try:
        return Opcode(opcode).name.lower().replace("_", " ")
    except ValueError:
        return f"record (opcode {opcode:#x})"


def scan_file(path: str | os.PathLike[str], *, keep_loose: bool = False) -> FileScan:
    """Walk the records of an MCAP file from the start up to the first damaged one.

    Chunks are decompressed and their CRC checked, message index records are attached to
    the chunk they follow (and dropped from the index unless they cover every channel of
    the chunk). Stops at DataEnd, at the summary, at a record that runs past the end of the
    file or does not parse. ``keep_loose`` keeps messages written outside chunks (for
    reading). Raises :class:`ReindexError` when the file is not MCAP at all.
    """
    path = Path(path)
    with open(path, "rb") as stream:
        size = os.fstat(stream.fileno()).st_size
        head = stream.read(len(MAGIC))
        if len(head) < len(MAGIC) and MAGIC.startswith(head):
            # created, then cut off before the magic was complete: an empty MCAP file
            return FileScan(path=path, size=size, data_end=0,
                            problem="ends before the MCAP magic bytes (nothing was written)")
        if head != MAGIC:
            raise ReindexError(f"{path}: not an MCAP file (no MCAP magic bytes at the start)")
        scan = FileScan(path=path, size=size)
        _walk(stream, scan, keep_loose)
    return scan


def _walk(stream: BinaryIO, scan: FileScan, keep_loose: bool) -> None:
    size = scan.size
    pos = len(MAGIC)
    # the chunk whose message indexes may follow: (index, channels in it, next offset)
    open_chunk: tuple[ChunkIndex, set[int], int] | None = None

    def close_chunk() -> None:
        nonlocal open_chunk
        if open_chunk is not None:
            index, channels, _ = open_chunk
            if set(index.message_index_offsets) != channels:  # incomplete: no message index
                index.message_index_offsets = {}
                index.message_index_length = 0
            open_chunk = None

    while True:
        stream.seek(pos)
        head = stream.read(9)
        if not head:
            scan.problem = "ends without summary or footer (not closed by its writer)"
            break
        if len(head) < 9:
            scan.problem = f"cut off inside a record header at byte {pos}"
            break
        opcode, length = struct.unpack("<BQ", head)
        end = pos + 9 + length
        if end > size:
            scan.problem = f"cut off inside a {_record_name(opcode)} at byte {pos}"
            break
        if opcode in _SUMMARY_OPCODES or opcode == Opcode.DATA_END:
            if opcode == Opcode.DATA_END:
                scan.complete = _closed_properly(stream, size)
            else:
                scan.problem = f"summary records without DataEnd at byte {pos}"
            break
        if opcode != Opcode.MESSAGE_INDEX:
            close_chunk()
        body = stream.read(length)
        try:
            rs = ReadDataStream(io.BytesIO(body))
            if opcode == Opcode.HEADER:
                header = Header.read(rs)
                scan.has_header = True
                scan.profile, scan.library = header.profile, header.library
            elif opcode == Opcode.SCHEMA:
                schema = Schema.read(rs)
                scan.schemas[schema.id] = schema
            elif opcode == Opcode.CHANNEL:
                channel = Channel.read(rs)
                scan.channels[channel.id] = channel
            elif opcode == Opcode.CHUNK:
                open_chunk = _read_chunk(rs, scan, pos, end)
            elif opcode == Opcode.MESSAGE_INDEX:
                if open_chunk is not None and open_chunk[2] == pos:
                    index, channels, _ = open_chunk
                    mi = MessageIndex.read(rs)
                    index.message_index_offsets[mi.channel_id] = pos
                    index.message_index_length += 9 + length
                    open_chunk = (index, channels, end)
            elif opcode == Opcode.MESSAGE:
                message = Message.read(rs, length)
                scan._count(message)
                if keep_loose:
                    scan.loose_messages.append(message)
            elif opcode == Opcode.METADATA:
                meta = Metadata.read(rs)
                scan.metadata_indexes.append(MetadataIndex(offset=pos, length=9 + length,
                                                           name=meta.name))
            elif opcode == Opcode.ATTACHMENT:
                att = Attachment.read(rs)
                scan.attachment_indexes.append(AttachmentIndex(
                    offset=pos, length=9 + length, log_time=att.log_time,
                    create_time=att.create_time, data_size=len(att.data), name=att.name,
                    media_type=att.media_type))
            # other opcodes: records this reader does not know; kept as they are
        except Exception as exc:  # noqa: BLE001 (a damaged record ends the intact part)
            scan.problem = f"has a damaged {_record_name(opcode)} at byte {pos}: {exc}"
            scan.damaged = True
            break
        pos = scan.data_end = end
    close_chunk()


def _read_chunk(rs: ReadDataStream, scan: FileScan, pos: int,
                end: int) -> tuple[ChunkIndex, set[int], int]:
    chunk = Chunk.read(rs)
    records = breakup_chunk(chunk, validate_crc=chunk.uncompressed_crc != 0)
    channels: set[int] = set()
    for rec in records:
        if isinstance(rec, Schema):
            scan.schemas.setdefault(rec.id, rec)
        elif isinstance(rec, Channel):
            scan.channels.setdefault(rec.id, rec)
        elif isinstance(rec, Message):
            scan._count(rec)
            channels.add(rec.channel_id)
    index = ChunkIndex(
        message_start_time=chunk.message_start_time,
        message_end_time=chunk.message_end_time,
        chunk_start_offset=pos,
        chunk_length=end - pos,
        message_index_offsets={},
        message_index_length=0,
        compression=chunk.compression,
        compressed_size=len(chunk.data),
        uncompressed_size=chunk.uncompressed_size,
    )
    scan.chunk_indexes.append(index)
    return index, channels, end


def _closed_properly(stream: BinaryIO, size: int) -> bool:
    if size < 2 * len(MAGIC) + _FOOTER_RECORD:
        return False
    stream.seek(size - len(MAGIC))
    if stream.read(len(MAGIC)) != MAGIC:
        return False
    stream.seek(size - len(MAGIC) - _FOOTER_RECORD)
    return stream.read(1) == bytes([Opcode.FOOTER])


def has_valid_summary(path: Path) -> bool:
    """True if the file ends with footer and magic and its summary (statistics, chunk
    indexes for a chunked file) can be read: every seeking reader opens it."""
    try:
        with open(path, "rb") as stream:
            size = os.fstat(stream.fileno()).st_size
            if stream.read(len(MAGIC)) != MAGIC or not _closed_properly(stream, size):
                return False
            stream.seek(0)
            summary = SeekingReader(stream).get_summary()
    except Exception:  # noqa: BLE001 (anything unreadable means: repair it)
        return False
    if summary is None or summary.statistics is None:
        return False
    return not (summary.statistics.message_count > 0 and not summary.chunk_indexes
                and summary.statistics.chunk_count > 0)


# ------------------------------------------------------------------ writing the index


def _statistics(scan: FileScan, extra_metadata: int) -> Statistics:
    return Statistics(
        message_count=scan.message_count,
        schema_count=len(scan.schemas),
        channel_count=len(scan.channels),
        attachment_count=len(scan.attachment_indexes),
        metadata_count=len(scan.metadata_indexes) + extra_metadata,
        chunk_count=len(scan.chunk_indexes),
        message_start_time=scan.start_ns if scan.message_count else 0,
        message_end_time=scan.end_ns if scan.message_count else 0,
        channel_message_counts=dict(scan.channel_counts),
    )


def index_tail(scan: FileScan, rosbag2_metadata: str | None, library: str) -> bytes:
    """The bytes to append at ``scan.data_end``: [Header,] ["rosbag2" metadata,] DataEnd,
    summary, summary offsets, footer, magic."""
    prefix = MAGIC if scan.data_end == 0 else b""
    at = scan.data_end + len(prefix)
    data = RecordBuilder()
    if not scan.has_header:  # cut off before (or inside) the header record
        Header(profile=scan.profile, library=library).write(data)
    metadata_indexes = list(scan.metadata_indexes)
    if rosbag2_metadata is not None:
        start = data.count
        Metadata(name="rosbag2", metadata={"serialized_metadata": rosbag2_metadata}).write(data)
        metadata_indexes.append(MetadataIndex(offset=at + start, length=data.count - start,
                                              name="rosbag2"))
    DataEnd(data_section_crc=0).write(data)
    summary_start = at + data.count

    summary = RecordBuilder()
    offsets: list[SummaryOffset] = []

    def group(opcode: Opcode, records: list[Any]) -> None:
        if not records:
            return
        first = summary.count
        for r in records:
            r.write(summary)
        offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + first,
                                     group_length=summary.count - first))

    group(Opcode.SCHEMA, [scan.schemas[k] for k in sorted(scan.schemas)])
    group(Opcode.CHANNEL, [scan.channels[k] for k in sorted(scan.channels)])
    group(Opcode.STATISTICS,
          [_statistics(scan, extra_metadata=0 if rosbag2_metadata is None else 1)])
    group(Opcode.CHUNK_INDEX, sorted(scan.chunk_indexes, key=lambda c: c.chunk_start_offset))
    group(Opcode.ATTACHMENT_INDEX, list(scan.attachment_indexes))
    group(Opcode.METADATA_INDEX, metadata_indexes)
    summary_offset_start = summary_start + summary.count
    for o in offsets:
        o.write(summary)
    summary_bytes = summary.end()
    crc = zlib.crc32(summary_bytes)
    crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start,
                                 summary_offset_start), crc)
    footer = RecordBuilder()
    Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
           summary_crc=crc).write(footer)
    return prefix + bytes(data.end()) + bytes(summary_bytes) + bytes(footer.end()) + MAGIC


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


def _summary_scan(path: Path) -> FileScan:
    """A complete file's content from its summary (no need to read the data)."""
    with open(path, "rb") as stream:
        size = os.fstat(stream.fileno()).st_size
        summary = SeekingReader(stream).get_summary()
    assert summary is not None and summary.statistics is not None
    st = summary.statistics
    scan = FileScan(path=path, size=size, data_end=size, has_header=True, complete=True)
    scan.schemas = dict(summary.schemas)
    scan.channels = dict(summary.channels)
    scan.chunk_indexes = list(summary.chunk_indexes)
    scan.channel_counts = dict(st.channel_message_counts)
    scan.message_count = st.message_count
    scan.start_ns, scan.end_ns = st.message_start_time, st.message_end_time
    return scan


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
    runs out.
    """
    from rotor_twin.io.bag_writer import LIBRARY, dump_yaml

    if in_place and keep_original:
        raise ReindexError("in_place and keep_original exclude each other (in place, the "
                           "original is the file being repaired)")
    t0 = time.perf_counter()
    path = Path(path)
    files, old = bag_files(path)
    ours = _check_not_being_written(path)
    scans = [(_summary_scan(f) if has_valid_summary(f) else scan_file(f)) for f in files]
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


def _metadata_differs(old: dict[str, Any], new: dict[str, Any]) -> bool:
    def key(m: dict[str, Any]) -> Any:
        files = [(f.get("path"), f.get("message_count")) for f in m.get("files") or []
                 if isinstance(f, dict)]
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
        meta = _bag_metadata([_summary_scan(f) for f in files], old)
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
    except (ReindexError, OSError) as exc:
        say(f"note: {path}: {why}; could not repair it ({exc}); reading it as it is")
        return None
    say(f"note: repaired {path} ({why}): {report.message_count} messages in "
        f"{report.chunks} chunks indexed in {report.seconds:.2f} s (rotor-twin reindex)")
    return report
