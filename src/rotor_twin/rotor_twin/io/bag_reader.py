"""Read rosbag2 MCAP bags (ours or other tools'), including files cut off by a crash.

:func:`open_bag` accepts a bag directory (with or without ``metadata.yaml``) or one
``.mcap`` file and iterates ``(topic, type_name, log_time_ns, cdr_bytes)`` in log-time
order across split files. Complete files are read through their summary (chunk
indexes); a file without a footer/summary (the writer was killed) is scanned record by
record and read up to its last complete chunk, and the bag reports ``truncated`` with a
message instead of raising. :func:`decode` turns CDR bytes into a message object with
rclpy for types of allow-listed packages (:data:`rotor_twin.io.msgdef.TRUSTED_PACKAGES`)
whose local definition matches, else from the schema text embedded in the bag
(mcap_ros2's dynamic decoder), so bags decode without the project's (or anyone's) message
packages, and a type name in a bag never makes the reader import the module it names.
No rclpy is required.
"""

from __future__ import annotations

import heapq
import io
import os
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO, NamedTuple, Self

import yaml
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import breakup_chunk

from rotor_twin.errors import UserError
from rotor_twin.io import msgdef
from rotor_twin.io.mcap_scan import scan_file

__all__ = [
    "Bag",
    "BagError",
    "BagMessage",
    "BagRecord",
    "DecodeError",
    "TopicSummary",
    "decode",
    "open_bag",
]

_MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
_FOOTER_LEN = 1 + 8 + 20


class BagError(UserError):
    """The path is not a readable bag; the message names the path and the problem."""


class DecodeError(BagError):
    """A message could not be decoded (no importable type and no usable schema)."""


class BagMessage(NamedTuple):
    """One message as stored: CDR bytes with the topic, type and receive time."""

    topic: str
    type_name: str
    log_time_ns: int
    data: bytes


@dataclass(frozen=True)
class BagRecord:
    """A message with everything MCAP stores about it (for decoding and checks)."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    sequence: int
    data: bytes
    schema_encoding: str
    schema_text: str
    type_hash: str
    file: Path


@dataclass
class TopicSummary:
    """A topic in the bag: its type, message count and recorded QoS / type hash."""

    name: str
    type_name: str
    message_count: int
    offered_qos_profiles: str = ""
    type_hash: str = ""
    schema_encoding: str = ""


@dataclass
class _Chunk:
    offset: int  # of the record's opcode byte
    start_ns: int
    order: int


@dataclass
class _File:
    path: Path
    stream: BinaryIO
    chunks: list[_Chunk] = field(default_factory=list)
    loose: list[Message] = field(default_factory=list)
    channels: dict[int, Channel] = field(default_factory=dict)
    schemas: dict[int, Schema] = field(default_factory=dict)
    counts: dict[int, int] = field(default_factory=dict)
    truncated: bool = False
    problem: str = ""


def _natural_key(path: Path) -> list[Any]:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", path.name)]


def _read_exact(stream: BinaryIO, n: int) -> bytes:
    data = stream.read(n)
    return data if len(data) == n else b""


def _chunk_records(chunk: Chunk) -> list[Any]:
    return breakup_chunk(chunk, validate_crc=chunk.uncompressed_crc != 0)


def _open_file(path: Path, *, part_of_bag: bool = False) -> _File:
    try:
        stream: BinaryIO = open(path, "rb")  # noqa: SIM115 - closed by Bag.close
    except OSError as exc:
        raise BagError(f"{path}: cannot open: {exc.strerror}") from exc
    size = os.fstat(stream.fileno()).st_size
    head = stream.read(len(_MAGIC))
    if head != _MAGIC and not (part_of_bag and _MAGIC.startswith(head)):
        stream.close()
        what = "empty file" if size == 0 else "no MCAP magic bytes at the start"
        raise BagError(f"{path}: not an MCAP file ({what})")
    f = _File(path=path, stream=stream)
    if head != _MAGIC:  # a split file created, then cut off before its first bytes
        f.truncated = True
        f.problem = f"{path.name}: cut off before the MCAP magic bytes; no messages"
    elif not _index_from_summary(f, size):
        _index_by_scan(f)
    return f


def _index_from_summary(f: _File, size: int) -> bool:
    """Use the summary's chunk indexes when the file is complete; False means 'scan'."""
    if size < 2 * len(_MAGIC) + _FOOTER_LEN:
        return False
    f.stream.seek(-len(_MAGIC), io.SEEK_END)
    if f.stream.read(len(_MAGIC)) != _MAGIC:
        return False
    try:
        f.stream.seek(0)
        summary = SeekingReader(f.stream).get_summary()
    except Exception:  # noqa: BLE001 (a damaged summary just means: scan the records)
        return False
    if summary is None or summary.statistics is None:
        return False
    stats = summary.statistics
    if stats.message_count > 0 and not summary.chunk_indexes:
        return False  # unchunked file: messages are only found by scanning
    f.channels = dict(summary.channels)
    f.schemas = dict(summary.schemas)
    f.counts = dict(stats.channel_message_counts)
    f.chunks = [
        _Chunk(offset=ci.chunk_start_offset, start_ns=ci.message_start_time, order=i)
        for i, ci in enumerate(sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset))
    ]
    return True


def _index_by_scan(f: _File) -> None:
    """Walk the records from the start (:func:`rotor_twin.io.mcap_scan.scan_file`) up to the
    end of the data or the first damaged record."""
    scan = scan_file(f.path, keep_loose=True)
    f.schemas, f.channels = scan.schemas, scan.channels
    f.counts = dict(scan.channel_counts)
    f.loose = scan.loose_messages
    f.chunks = [_Chunk(offset=ci.chunk_start_offset, start_ns=ci.message_start_time, order=i)
                for i, ci in enumerate(scan.chunk_indexes)]
    if scan.complete:
        return  # complete file, just not indexed (or with a damaged summary)
    f.truncated = True
    f.problem = (
        f"{f.path.name}: {scan.problem}; read {len(f.chunks)} complete chunks, "
        f"{scan.message_count} messages (bytes {scan.data_end}..{scan.size} unreadable or "
        "missing); `rotor-twin reindex` repairs it"
    )


def _bag_files(path: Path) -> tuple[list[Path], dict[str, Any] | None]:
    if not path.exists():
        raise BagError(f"{path}: does not exist")
    if path.is_file():
        return [path], None
    if not path.is_dir():
        raise BagError(f"{path}: neither a file nor a directory")
    meta_path = path / "metadata.yaml"
    if meta_path.is_file():
        try:
            doc = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
            info = doc["rosbag2_bagfile_information"]
            rel = [str(p) for p in info["relative_file_paths"]]
        except Exception as exc:
            raise BagError(f"{meta_path}: not valid rosbag2 metadata ({exc})") from exc
        storage = info.get("storage_identifier", "mcap")
        if storage != "mcap":
            raise BagError(f"{path}: storage {storage!r} is not supported (only mcap)")
        if info.get("compression_mode"):
            raise BagError(
                f"{path}: file-compressed bags ({info.get('compression_format')}) are not "
                "supported; decompress the files first"
            )
        files = [path / r for r in rel]
        missing = [str(p) for p in files if not p.is_file()]
        if missing:
            raise BagError(f"{path}: metadata.yaml lists files that do not exist: {missing}")
        if files:
            return files, info
    files = sorted(path.glob("*.mcap"), key=_natural_key)
    if not files:
        raise BagError(f"{path}: not a bag (no metadata.yaml and no .mcap files)")
    return files, None


class Bag:
    """An open bag: iterate it for :class:`BagMessage` tuples in log-time order.

    ``truncated`` is True when a file ended without footer or with a damaged last chunk;
    ``truncation_message`` then says which file, where and how much was read.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        paths, self.metadata = _bag_files(self.path)
        self._files: list[_File] = []
        try:
            for p in paths:
                self._files.append(_open_file(p, part_of_bag=self.path.is_dir()))
            if all(f.truncated for f in self._files) and self.message_count == 0:
                # cut off before a single chunk or message was complete: nothing in it
                # is data, and reading it as an empty recording would be an answer
                raise BagError(f"{self.path}: not a bag, nothing recoverable: "
                               f"{self._files[0].problem.split(';')[0]} (no complete "
                               "chunk or message in it)")
        except BaseException:
            self.close()
            raise

    @property
    def files(self) -> list[Path]:
        """The ``.mcap`` files read, in order."""
        return [f.path for f in self._files]

    @property
    def truncated(self) -> bool:
        """True if any file was cut off (read up to its last complete chunk)."""
        return any(f.truncated for f in self._files)

    @property
    def truncation_message(self) -> str | None:
        """What was cut off and how much could be read, or None."""
        problems = [f.problem for f in self._files if f.truncated]
        return "; ".join(problems) if problems else None

    @property
    def message_count(self) -> int:
        """Messages readable in the bag."""
        return sum(sum(f.counts.values()) for f in self._files)

    def topics(self) -> dict[str, TopicSummary]:
        """Topics by name with type, readable message count and recorded channel metadata."""
        out: dict[str, TopicSummary] = {}
        for f in self._files:
            for cid, ch in f.channels.items():
                schema = f.schemas.get(ch.schema_id)
                entry = out.get(ch.topic)
                if entry is None:
                    entry = out[ch.topic] = TopicSummary(
                        name=ch.topic,
                        type_name=schema.name if schema else "",
                        message_count=0,
                        offered_qos_profiles=ch.metadata.get("offered_qos_profiles", ""),
                        type_hash=ch.metadata.get("topic_type_hash", ""),
                        schema_encoding=schema.encoding if schema else "",
                    )
                entry.message_count += f.counts.get(cid, 0)
        return out

    def _chunk_messages(self, f: _File, chunk: _Chunk) -> list[Message]:
        f.stream.seek(chunk.offset)
        head = _read_exact(f.stream, 9)
        if not head or head[0] != Opcode.CHUNK:
            raise BagError(f"{f.path}: no chunk at byte {chunk.offset} (corrupt index)")
        try:
            record = Chunk.read(ReadDataStream(f.stream))
            records = _chunk_records(record)
        except Exception as exc:
            raise BagError(f"{f.path}: chunk at byte {chunk.offset} is damaged: {exc}") from exc
        for rec in records:  # chunks may (re)define schemas and channels
            if isinstance(rec, Schema):
                f.schemas.setdefault(rec.id, rec)
            elif isinstance(rec, Channel):
                f.channels.setdefault(rec.id, rec)
        return [r for r in records if isinstance(r, Message)]

    def records(self, topics: Iterable[str] | None = None) -> Iterator[BagRecord]:
        """All messages (optionally of ``topics``) with full details, in log-time order."""
        wanted = None if topics is None else set(topics)
        # heap keys: (time, file, chunk, kind, index); kind 0 = unexpanded chunk, 1 = message
        heap: list[tuple[int, int, int, int, int, Any]] = []
        for fi, f in enumerate(self._files):
            for chunk in f.chunks:
                heap.append((chunk.start_ns, fi, chunk.order, 0, 0, chunk))
            for i, msg in enumerate(f.loose):
                heap.append((msg.log_time, fi, -1, 1, i, msg))
        heapq.heapify(heap)
        while heap:
            _, fi, order, kind, _, item = heapq.heappop(heap)
            f = self._files[fi]
            if kind == 0:
                for i, msg in enumerate(self._chunk_messages(f, item)):
                    heapq.heappush(heap, (msg.log_time, fi, order, 1, i, msg))
                continue
            channel = f.channels.get(item.channel_id)
            if channel is None:
                raise BagError(f"{f.path}: message on unknown channel {item.channel_id}")
            if wanted is not None and channel.topic not in wanted:
                continue
            schema = f.schemas.get(channel.schema_id)
            yield BagRecord(
                topic=channel.topic,
                type_name=schema.name if schema else "",
                log_time_ns=item.log_time,
                publish_time_ns=item.publish_time,
                sequence=item.sequence,
                data=item.data,
                schema_encoding=schema.encoding if schema else "",
                schema_text=schema.data.decode("utf-8", "replace") if schema else "",
                type_hash=channel.metadata.get("topic_type_hash", ""),
                file=f.path,
            )

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[BagMessage]:
        """``(topic, type_name, log_time_ns, cdr_bytes)`` in log-time order."""
        for r in self.records(topics):
            yield BagMessage(r.topic, r.type_name, r.log_time_ns, r.data)

    def __iter__(self) -> Iterator[BagMessage]:
        return self.messages()

    def decode(self, message: BagRecord | BagMessage) -> Any:
        """Decode a message of this bag (uses the embedded schema when the type is missing)."""
        if isinstance(message, BagRecord):
            return decode(
                message.type_name,
                message.data,
                schema_text=message.schema_text,
                schema_encoding=message.schema_encoding,
                type_hash=message.type_hash,
            )
        summary = self.topics().get(message.topic)
        schema_text, encoding = "", ""
        for f in self._files:
            for ch in f.channels.values():
                if ch.topic == message.topic and ch.schema_id in f.schemas:
                    s = f.schemas[ch.schema_id]
                    schema_text, encoding = s.data.decode("utf-8", "replace"), s.encoding
                    break
            if schema_text:
                break
        return decode(
            message.type_name,
            message.data,
            schema_text=schema_text or None,
            schema_encoding=encoding or "ros2msg",
            type_hash=summary.type_hash if summary else None,
        )

    def close(self) -> None:
        """Close the files."""
        for f in self._files:
            f.stream.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def open_bag(path: str | os.PathLike[str]) -> Bag:
    """Open a bag directory (with or without metadata.yaml) or a single ``.mcap`` file.

    Raises :class:`BagError` naming the path when it is not a bag, or when it was cut
    off before any message was complete (nothing recoverable); a cut-off file is
    otherwise not an error (see :attr:`Bag.truncated`).
    """
    return Bag(path)


# ---------------------------------------------------------------------- decoding


@lru_cache(maxsize=256)
def _rclpy_type(type_name: str) -> Any:
    try:
        cls = msgdef.message_class(type_name)
        from rclpy.serialization import deserialize_message  # noqa: F401
    except Exception:  # noqa: BLE001 (not importable here: use the dynamic decoder)
        return None
    return cls


@lru_cache(maxsize=256)
def _local_hash(type_name: str) -> str | None:
    try:
        return msgdef.type_hash(type_name)
    except msgdef.MessageDefinitionError:
        return None


@lru_cache(maxsize=256)
def _dynamic_decoder(type_name: str, schema_text: str) -> Any:
    from mcap_ros2.decoder import DecoderFactory

    schema = Schema(id=1, name=type_name, encoding="ros2msg", data=schema_text.encode("utf-8"))
    try:
        decoder = DecoderFactory().decoder_for("cdr", schema)
    except Exception as exc:
        raise DecodeError(f"cannot parse the schema of {type_name!r}: {exc}") from exc
    if decoder is None:
        raise DecodeError(f"no decoder for {type_name!r}")
    return decoder


@lru_cache(maxsize=64)
def _same_schema(type_name: str, schema_text: str | None) -> bool:
    """Without a type hash: whether the bag's schema is the installed definition (an older
    definition of the type, e.g. a FaultReport recorded before its ``severity`` field, is
    decoded by its own schema, not by the installed class)."""
    if not schema_text:
        return True
    try:
        local = msgdef.full_text(type_name)
    except msgdef.MessageDefinitionError:
        return True
    mine, theirs = _definition_shape(local), _definition_shape(schema_text)
    return mine[""] == theirs[""] and all(mine[k] == theirs[k] for k in mine.keys() & theirs.keys())


def _definition_shape(text: str) -> dict[str, tuple[str, ...]]:
    """A ros2msg definition's fields and constants per type (``""``: the root type), as
    writers differ in what they keep: comments, blank lines, package prefixes of field
    types (``DiagnosticStatus`` or ``diagnostic_msgs/DiagnosticStatus``), spaces around a
    constant's ``=``, the order of the dependencies."""
    blocks: dict[str, tuple[str, ...]] = {}
    for i, block in enumerate(re.split(r"^=+\s*$", text, flags=re.M)):
        lines = [ln.strip() for ln in block.splitlines()]
        key = ""
        if i and lines and (first := next((ln for ln in lines if ln), "")).startswith("MSG:"):
            key = first[4:].strip().rsplit("/", 1)[-1]
            lines.remove(first)
        shape = []
        for ln in lines:
            typ, _, rest = ln.partition(" ")
            if not typ or typ.startswith("#"):
                continue
            rest = rest.strip()
            if not (typ == "string" and "=" in rest.split("#", 1)[0]):
                rest = rest.split("#", 1)[0].strip()  # a string constant keeps its '#'
            name, eq, value = rest.partition("=")
            field_type = typ.rsplit("/", 1)[-1]
            shape.append(f"{field_type} {name.strip()}{eq}{value.strip()}")
        blocks[key] = tuple(shape)
    return blocks


def decode(
    type_name: str,
    cdr: bytes,
    *,
    schema_text: str | None = None,
    schema_encoding: str = "ros2msg",
    type_hash: str | None = None,
) -> Any:
    """Decode CDR bytes of ``type_name``.

    Uses rclpy's ``deserialize_message`` when the type belongs to an allow-listed package
    and is installed (and its local RIHS01 hash matches ``type_hash`` if given; no other
    module is ever imported), else mcap_ros2's dynamic decoder
    from ``schema_text`` (the bag's embedded ``ros2msg`` schema) or, lacking that, from
    the local ``.msg`` files. Raises :class:`DecodeError` when neither works.
    """
    cls = _rclpy_type(type_name)
    if cls is not None and (_local_hash(type_name) in (None, type_hash) if type_hash
                            else _same_schema(type_name, schema_text)):
        from rclpy.serialization import deserialize_message

        return deserialize_message(cdr, cls)
    if not schema_text:
        try:
            definition = msgdef.message_definition(type_name)
        except msgdef.MessageDefinitionError as exc:
            raise DecodeError(
                f"cannot decode {type_name!r}: type not importable and no schema ({exc})"
            ) from exc
        schema_text, schema_encoding = definition.text, definition.encoding
    if schema_encoding != "ros2msg":
        raise DecodeError(
            f"cannot decode {type_name!r}: schema encoding {schema_encoding!r} is not supported "
            "by the dynamic decoder (only ros2msg)"
        )
    decoder = _dynamic_decoder(type_name, schema_text)
    try:
        return decoder(bytes(cdr))
    except Exception as exc:
        raise DecodeError(f"cannot decode a {type_name!r} message: {exc}") from exc
