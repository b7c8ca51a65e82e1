"""What an MCAP file holds up to its last intact record, and the index to append to it.

A writer killed mid-run leaves an MCAP file without DataEnd, summary and footer; it may
end inside a record. :func:`scan_file` walks the records from the start (chunks
decompressed and CRC-checked) up to the first one that is cut off or damaged and collects
what a summary needs: schemas, channels, chunk indexes with their message index offsets,
metadata and attachment indexes, per-channel counts and times. :func:`index_tail` builds
the bytes that make the intact part a complete file ([Header,] a ``"rosbag2"`` metadata
record, DataEnd, summary, summary offsets, footer, magic), following the MCAP
specification. Used by :mod:`rotor_twin.io.reindex` (repair) and
:mod:`rotor_twin.io.bag_reader` (reading a cut-off file).
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, BinaryIO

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

from rotor_twin.errors import UserError

__all__ = [
    "MAGIC",
    "FileScan",
    "NotMcapError",
    "has_valid_summary",
    "index_tail",
    "scan_file",
    "summary_scan",
]

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
_FOOTER_RECORD = 1 + 8 + 20
_SUMMARY_OPCODES = frozenset({
    Opcode.FOOTER, Opcode.CHUNK_INDEX, Opcode.ATTACHMENT_INDEX, Opcode.METADATA_INDEX,
    Opcode.STATISTICS, Opcode.SUMMARY_OFFSET,
})


class NotMcapError(UserError, ValueError):
    """The file does not start with the MCAP magic bytes."""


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
    reading). Raises :class:`NotMcapError` when the file is not MCAP at all.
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
            raise NotMcapError(f"{path}: not an MCAP file (no MCAP magic bytes at the start)")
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



def summary_scan(path: Path) -> FileScan:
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
