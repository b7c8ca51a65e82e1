"""Write rosbag2-compatible MCAP bag directories without rosbag2.

Layout and records follow rosbag2's MCAP storage plugin (Jazzy), so ``ros2 bag``,
Foxglove, rosbags and the ``mcap`` tools read the result:

* ``<bag_dir>/<name>_<i>.mcap`` (``name`` = the directory's name), profile ``ros2``;
* one ``ros2msg`` schema per type with the full definition text (:mod:`.msgdef`);
* one ``cdr`` channel per topic with ``offered_qos_profiles`` (YAML string, version 9
  policy names) and ``topic_type_hash`` metadata;
* messages with ``log_time`` = receive time, ``publish_time`` = source time;
* a ``"rosbag2"`` metadata record and ``<bag_dir>/metadata.yaml`` (version 9).

Crash safety: chunks are closed after ``chunk_size`` bytes or ``chunk_interval_s`` of
log time (and on :meth:`BagWriter.poll` after that much wall time), then handed to the
OS in one piece, so a SIGKILLed writer leaves every complete chunk readable.
``metadata.yaml`` is rewritten (temp file + rename) after every chunk (at most every
``metadata_interval_s``), on new topics, splits and at close, and counts only what is in
complete chunks: after a crash it describes what survived, up to the last chunk or so.
``rotor-twin reindex`` (:mod:`rotor_twin.io.reindex`) makes such a bag whole again.

A full disk (ENOSPC, quota, file size limit) stops the writer with
:class:`BagFullError`, one line that says what is left: the file is cut back to its last
complete record, a reserve of disk space held for this moment (a hidden file in the bag
directory, grown with the index it has to cover) is released, and the file is indexed in
place, so the bag stays readable by every reader with everything written before.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any, Self

import yaml
from mcap import __version__ as _mcap_version
from mcap.writer import CompressionType
from mcap.writer import Writer as _McapWriter

from rotor_twin import __version__ as _rotor_twin_version
from rotor_twin.errors import RotorTwinError, UserError
from rotor_twin.io.msgdef import MessageDefinition, message_definition, type_hash

__all__ = [
    "QOS_DEFAULTS",
    "BagExistsError",
    "BagFullError",
    "BagWriteError",
    "BagWriter",
    "FileStats",
    "TopicInfo",
    "TopicStats",
    "bag_metadata",
    "dump_qos_profiles",
    "dump_yaml",
    "normalize_qos_profile",
]

LIBRARY = f"rotor_twin {_rotor_twin_version} (mcap-python {_mcap_version})"
METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
_INFINITE = {"sec": 9223372036, "nsec": 854775807}
_EMPTY_START_NS = 2**63 - 1  # rosbag2's time_point::max() for a bag without messages
_RECORD_OVERHEAD = 31  # opcode, length, channel id, sequence, two times, data length
_NO_SPACE = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
_RESERVE_BASE = 256 * 1024  # disk space held back for indexing after ENOSPC, bytes
_RESERVE_PER_CHUNK = 256  # chunk index + message index offsets, generously
_RESERVE_NAME = ".rotor_twin_reserve"

#: A rosbag2 v9 QoS profile with every key, as the graph reports an unknown publisher.
QOS_DEFAULTS: dict[str, Any] = {
    "history": "unknown",
    "depth": 0,
    "reliability": "reliable",
    "durability": "volatile",
    "deadline": dict(_INFINITE),
    "lifespan": dict(_INFINITE),
    "liveliness": "automatic",
    "liveliness_lease_duration": dict(_INFINITE),
    "avoid_ros_namespace_conventions": False,
}


class BagExistsError(UserError, FileExistsError):
    """The bag directory already exists; bags are never overwritten."""


class BagWriteError(RotorTwinError, OSError):
    """Writing the bag failed (an OS error); the message says what is left of the bag."""


class BagFullError(BagWriteError):
    """No space left (ENOSPC, quota or file size limit): recording stopped, bag readable."""


class _Dumper(yaml.SafeDumper):
    """YAML dumper that writes ``None`` as ``~`` like yaml-cpp does in rosbag2 files."""


_Dumper.add_representer(
    type(None), lambda dumper, _value: dumper.represent_scalar("tag:yaml.org,2002:null", "~")
)


def dump_yaml(data: Any) -> str:
    """YAML as rosbag2 writes it (key order kept, ``~`` for None)."""
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False)


_dump = dump_yaml


def normalize_qos_profile(profile: dict[str, Any]) -> dict[str, Any]:
    """Complete a QoS dict with rosbag2 v9 defaults and lower-case string policy names."""
    unknown = set(profile) - set(QOS_DEFAULTS)
    if unknown:
        raise ValueError(f"unknown QoS keys {sorted(unknown)}; expected {list(QOS_DEFAULTS)}")
    out: dict[str, Any] = {}
    for key, default in QOS_DEFAULTS.items():
        value = profile.get(key, default)
        if isinstance(default, dict):
            value = {"sec": int(value["sec"]), "nsec": int(value["nsec"])}
        elif isinstance(default, str):
            value = str(value).lower()
        elif isinstance(default, bool):
            value = bool(value)
        else:
            value = int(value)
        out[key] = value
    return out


def dump_qos_profiles(profiles: list[dict[str, Any]]) -> str:
    """The channel-metadata form of ``offered_qos_profiles``: a YAML string of a sequence."""
    return _dump([normalize_qos_profile(p) for p in profiles])


@dataclass
class TopicInfo:
    """A topic registered in the bag (returned by :meth:`BagWriter.add_topic`)."""

    name: str
    type_name: str
    qos_profiles: list[dict[str, Any]]
    definition: MessageDefinition
    type_hash: str
    message_count: int = 0
    next_sequence: int = 0
    channel_id: int = field(default=0, repr=False)
    committed_count: int = field(default=0, repr=False)  # messages in complete chunks


@dataclass
class FileStats:
    """One ``.mcap`` file of a bag as metadata.yaml lists it."""

    path: str
    start_ns: int = _EMPTY_START_NS
    end_ns: int = 0
    message_count: int = 0


@dataclass
class TopicStats:
    """One topic as metadata.yaml lists it."""

    name: str
    type_name: str
    qos_profiles: list[dict[str, Any]]
    type_hash: str
    message_count: int = 0
    serialization_format: str = "cdr"


def bag_metadata(files: list[FileStats], topics: list[TopicStats]) -> dict[str, Any]:
    """rosbag2's ``BagMetadata`` (version 9, without the top-level wrapper)."""
    counted = [f for f in files if f.message_count > 0]
    start = min((f.start_ns for f in counted), default=_EMPTY_START_NS)
    end = max((f.end_ns for f in counted), default=0)
    return {
        "version": METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": end - start if counted else 0},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f.message_count for f in files),
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type_name,
                    "serialization_format": t.serialization_format,
                    "offered_qos_profiles": [dict(p) for p in t.qos_profiles],
                    "type_description_hash": t.type_hash,
                },
                "message_count": t.message_count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f.path for f in files],
        "files": [
            {
                "path": f.path,
                "starting_time": {
                    "nanoseconds_since_epoch": f.start_ns if f.message_count else _EMPTY_START_NS
                },
                "duration": {"nanoseconds": f.end_ns - f.start_ns if f.message_count else 0},
                "message_count": f.message_count,
            }
            for f in files
        ],
        "custom_data": None,
        "ros_distro": ROS_DISTRO,
    }


@dataclass
class _FileInfo:
    path: str
    start_ns: int = _EMPTY_START_NS
    end_ns: int = 0
    message_count: int = 0
    bytes_written: int = 0
    committed: FileStats | None = None  # what is in complete chunks (metadata.yaml)
    chunks: int = 0


class _BagFile:
    """The ``.mcap`` file being written, as the MCAP writer's output stream.

    Bytes are buffered and handed to the OS only in :meth:`flush` (the writer calls it once
    per chunk), in a loop that survives short writes. When a write fails the file is cut
    back to ``committed``, the end of the last complete flush, so it always ends at a
    record boundary."""

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o644)
        self._buf = bytearray()
        self.committed = 0

    def write(self, data: bytes) -> int:
        self._buf += data
        return len(data)

    def tell(self) -> int:
        return self.committed + len(self._buf)

    def flush(self) -> None:
        done = 0
        try:
            with memoryview(self._buf) as view:
                while done < len(view):
                    done += os.write(self._fd, view[done:])
        except OSError:
            with contextlib.suppress(OSError):
                os.ftruncate(self._fd, self.committed)
            self._buf = bytearray()  # (a traceback may still hold a view of the old one)
            raise
        self.committed += done
        self._buf = bytearray()

    def fsync(self) -> None:
        os.fsync(self._fd)

    def close(self) -> None:
        if self._fd >= 0:
            fd, self._fd = self._fd, -1
            os.close(fd)


class _Reserve:
    """Disk space held back in the bag directory so that a full disk still leaves room
    to index the bag and rewrite metadata.yaml (released when that moment comes). Its
    exclusive lock marks the bag as being written (see :mod:`rotor_twin.io.reindex`)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.size = 0
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_CLOEXEC, 0o600)
        # held while writing: tells reindex the bag is live (the kernel drops it on death)
        fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)

    def ensure(self, size: int) -> None:
        if size <= self.size or self._fd < 0:
            return
        try:
            os.posix_fallocate(self._fd, 0, size)
        except OSError as exc:
            if exc.errno not in (errno.EOPNOTSUPP, errno.EINVAL):
                raise
            os.pwrite(self._fd, b"\0" * (size - self.size), self.size)
            os.fsync(self._fd)
        self.size = size

    def release(self, keep_marker: bool = False) -> None:
        """Give the space back; ``keep_marker`` leaves the empty, unlocked file, which tells
        reindex that the bag's writer is gone (so it need not wait to be sure)."""
        if self._fd >= 0:
            fd, self._fd = self._fd, -1
            if keep_marker:
                with contextlib.suppress(OSError):
                    os.ftruncate(fd, 0)
            os.close(fd)
        if not keep_marker:
            self.path.unlink(missing_ok=True)


def _unique_dir(path: Path) -> Path:
    i = 1
    while True:
        candidate = path.with_name(f"{path.name}_{i}")
        if not candidate.exists():
            return candidate
        i += 1


class BagWriter:
    """Write a rosbag2-layout MCAP bag directory (see the module docstring).

    ``compression``: ``"zstd"`` (default), ``"lz4"`` or ``"none"`` (MCAP chunk compression;
    metadata.yaml keeps ``compression_format: ""`` as rosbag2 does for storage-level
    compression). ``split_size_bytes`` / ``split_duration_s`` start a new ``_<i>.mcap``
    file when exceeded. ``if_exists="error"`` refuses an existing ``bag_dir``;
    ``"rename"`` picks ``<bag_dir>_1``, ``_2``... instead. Thread-safe.

    An OS error while writing (a full disk: :class:`BagFullError`) closes the writer
    and raises :class:`BagWriteError` from the call that hit it; what was written before
    stays readable and indexed (see the module docstring). Later calls raise it again.
    """

    def __init__(
        self,
        bag_dir: str | os.PathLike[str],
        *,
        compression: str = "zstd",
        chunk_size: int = 1024 * 1024,
        chunk_interval_s: float = 1.0,
        split_size_bytes: int | None = None,
        split_duration_s: float | None = None,
        metadata_interval_s: float = 0.0,
        if_exists: str = "error",
        fsync: bool = False,
    ) -> None:
        compressions = {
            "zstd": CompressionType.ZSTD,
            "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE,
            "": CompressionType.NONE,
        }
        if compression not in compressions:
            raise ValueError(f"compression must be one of zstd, lz4, none; got {compression!r}")
        if if_exists not in ("error", "rename"):
            raise ValueError(f"if_exists must be 'error' or 'rename', got {if_exists!r}")
        if chunk_size <= 0 or chunk_interval_s <= 0:
            raise ValueError("chunk_size and chunk_interval_s must be positive")
        if split_size_bytes is not None and split_size_bytes <= 0:
            raise ValueError("split_size_bytes must be positive or None")
        if split_duration_s is not None and split_duration_s <= 0:
            raise ValueError("split_duration_s must be positive or None")

        path = Path(bag_dir)
        if path.exists():
            if if_exists == "error":
                raise BagExistsError(
                    f"bag directory {str(path)!r} already exists; refusing to overwrite it "
                    "(choose another name or remove it)"
                )
            path = _unique_dir(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            path.mkdir()
        except FileExistsError as exc:  # created by someone else meanwhile
            raise BagExistsError(f"bag directory {str(path)!r} already exists") from exc

        self.path: Path = path
        self._compression = compressions[compression]
        self._chunk_size = int(chunk_size)
        self._chunk_interval_ns = int(chunk_interval_s * 1e9)
        self._split_size = split_size_bytes
        self._split_duration_ns = None if split_duration_s is None else int(split_duration_s * 1e9)
        self._metadata_interval_s = metadata_interval_s
        self._fsync = fsync
        self._lock = threading.RLock()
        self._topics: dict[str, TopicInfo] = {}
        self._files: list[_FileInfo] = []
        self._stream: _BagFile | None = None
        self._mcap: _McapWriter | None = None
        self._chunk_bytes = 0
        self._chunk_start_log_ns: int | None = None
        self._chunk_start_wall = 0.0
        self._last_metadata_wall = 0.0
        self._metadata_dirty = False
        self._metadata_bytes = 0
        self._closed = False
        self._error: BagWriteError | None = None
        try:
            self._reserve = _Reserve(path / _RESERVE_NAME)
            self._reserve.ensure(_RESERVE_BASE)
            self._open_file()
        except OSError as exc:
            self._fail(exc, "starting the bag")

    # ------------------------------------------------------------------ public API

    @property
    def message_count(self) -> int:
        """Messages written so far (all files; the open chunk included)."""
        return sum(f.message_count for f in self._files)

    @property
    def bytes_written(self) -> int:
        """Bytes handed to the OS so far (all files; the open chunk not included)."""
        with self._lock:
            done = sum(f.bytes_written for f in self._files[:-1])
            current = self._stream.committed if self._stream is not None else 0
            return done + current

    @property
    def current_file(self) -> Path:
        """The ``.mcap`` file being written."""
        return self.path / self._files[-1].path

    @property
    def files(self) -> list[Path]:
        """All ``.mcap`` files of the bag, in order."""
        return [self.path / f.path for f in self._files]

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """Registered topics by name."""
        return dict(self._topics)

    @property
    def error(self) -> BagWriteError | None:
        """The write error that closed the writer, if any."""
        return self._error

    def add_topic(
        self,
        name: str,
        type_name: str,
        qos_profiles: list[dict[str, Any]] | None = None,
        *,
        definition: MessageDefinition | None = None,
        topic_type_hash: str | None = None,
    ) -> TopicInfo:
        """Register ``name`` with ``type_name`` (``pkg/msg/Name``) and its offered QoS profiles.

        The schema text and type hash are looked up from the installed ``share/`` files
        unless given (raises :class:`~rotor_twin.io.msgdef.MessageDefinitionError` if absent).
        Registering the same topic again with the same type returns the existing handle.
        """
        with self._lock, self._guard("registering a topic"):
            existing = self._topics.get(name)
            if existing is not None:
                if existing.type_name != type_name:
                    raise ValueError(
                        f"topic {name!r} already registered with type {existing.type_name!r}, "
                        f"not {type_name!r}"
                    )
                return existing
            info = TopicInfo(
                name=name,
                type_name=type_name,
                qos_profiles=[normalize_qos_profile(p) for p in (qos_profiles or [])],
                definition=definition or message_definition(type_name),
                type_hash=topic_type_hash if topic_type_hash is not None else type_hash(type_name),
            )
            self._topics[name] = info
            self._register(info)
            self._write_metadata_yaml()
            return info

    def write(
        self,
        topic: str | TopicInfo,
        cdr_bytes: bytes,
        log_time_ns: int,
        publish_time_ns: int | None = None,
        sequence: int | None = None,
    ) -> None:
        """Append one serialized (CDR) message; ``log_time_ns`` is the receive time.

        ``publish_time_ns`` defaults to ``log_time_ns``; ``sequence`` defaults to a
        per-topic counter (0, 1, ...) that continues across split files.
        """
        with self._lock, self._guard("writing a message"):
            name = topic.name if isinstance(topic, TopicInfo) else topic
            info = self._topics.get(name)
            if info is None:
                raise KeyError(f"topic {name!r} was not added with add_topic()")
            log_time_ns = int(log_time_ns)
            self._maybe_split(log_time_ns)
            if sequence is None:
                sequence = info.next_sequence
            info.next_sequence = sequence + 1
            assert self._mcap is not None
            self._mcap.add_message(
                channel_id=info.channel_id,
                log_time=log_time_ns,
                data=bytes(cdr_bytes),
                publish_time=log_time_ns if publish_time_ns is None else int(publish_time_ns),
                sequence=sequence & 0xFFFFFFFF,
            )
            info.message_count += 1
            current = self._files[-1]
            current.message_count += 1
            current.start_ns = min(current.start_ns, log_time_ns)
            current.end_ns = max(current.end_ns, log_time_ns)
            self._metadata_dirty = True
            if self._chunk_start_log_ns is None:
                self._chunk_start_log_ns = log_time_ns
                self._chunk_start_wall = time.monotonic()
            self._chunk_bytes += len(cdr_bytes) + _RECORD_OVERHEAD
            if (
                self._chunk_bytes >= self._chunk_size
                or abs(log_time_ns - self._chunk_start_log_ns) >= self._chunk_interval_ns
            ):
                self._flush_chunk()

    def poll(self) -> None:
        """Close the open chunk if it is older than ``chunk_interval_s`` wall time; call often.

        Lets a recorder bound data loss on a crash even when messages stop arriving.
        """
        with self._lock:
            if self._closed:
                if self._error is not None:
                    raise self._error
                return
            with self._guard("writing a chunk"):
                now = time.monotonic()
                if (
                    self._chunk_start_log_ns is not None
                    and now - self._chunk_start_wall >= self._chunk_interval_ns / 1e9
                ):
                    self._flush_chunk()

    def flush(self) -> None:
        """Close the open chunk, hand all data to the OS and rewrite metadata.yaml."""
        with self._lock, self._guard("flushing"):
            self._flush_chunk(force_metadata=True)

    def close(self) -> None:
        """Finish the current file (summary, footer, final ``"rosbag2"`` record) and metadata.yaml.

        Idempotent; after a write error it does nothing (the bag was closed then).
        """
        with self._lock:
            if self._closed:
                return
            with self._guard("closing the bag"):
                self._close_file()
                self._closed = True
                self._write_metadata_yaml()
                self._reserve.release()

    @property
    def closed(self) -> bool:
        """True once :meth:`close` has run (or a write error closed the writer)."""
        return self._closed

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def metadata(self) -> dict[str, Any]:
        """The bag metadata as rosbag2's ``BagMetadata`` (without the top-level wrapper).

        Counts what is in complete chunks (all of it once closed)."""
        with self._lock:
            files = [f.committed or FileStats(path=f.path) for f in self._files]
            topics = [
                TopicStats(name=t.name, type_name=t.type_name, qos_profiles=t.qos_profiles,
                           type_hash=t.type_hash, message_count=t.committed_count)
                for t in self._topics.values()
            ]
            return bag_metadata(files, topics)

    # ------------------------------------------------------------------ internals

    @contextlib.contextmanager
    def _guard(self, doing: str) -> Iterator[None]:
        """Refuse a closed writer; turn an OS error into a closed, indexed bag + BagWriteError."""
        if self._closed:
            if self._error is not None:
                raise self._error
            raise ValueError(f"bag {str(self.path)!r} is closed")
        try:
            yield
        except BagWriteError:
            raise
        except OSError as exc:
            self._fail(exc, doing)

    def _fail(self, exc: OSError, doing: str) -> None:
        """Stop writing after an OS error: cut, release the reserve, index, say what is left."""
        self._closed = True
        lost = sum(f.message_count - (f.committed.message_count if f.committed else 0)
                   for f in self._files)
        if self._stream is not None:
            self._stream.close()
            self._stream = None
        self._mcap = None
        reserve = getattr(self, "_reserve", None)
        if reserve is not None:
            reserve.release(keep_marker=True)  # reindex removes it
        what = "no space left" if exc.errno in _NO_SPACE else "write error"
        where = self.current_file if self._files else self.path
        if not any(f.message_count for f in self._files):
            cls = BagFullError if exc.errno in _NO_SPACE else BagWriteError
            self._error = cls(f"{what} ({exc.strerror}) {doing} to {where}: nothing recorded")
            self._error.errno = exc.errno
            raise self._error from exc
        try:
            from rotor_twin.io.reindex import reindex_bag

            report = reindex_bag(self.path, in_place=True, quiet_s=0.0)
            left = (f"the bag is closed and indexed with the {report.message_count} messages "
                    f"written before")
        except Exception as err:  # noqa: BLE001 (the bag stays readable by rotor_twin anyway)
            left = (f"the bag is readable up to its last complete chunk; run `rotor-twin "
                    f"reindex {self.path}` once the disk has room ({err})")
        if lost:
            left += f"; {lost} messages of the unfinished chunk are lost"
        cls = BagFullError if exc.errno in _NO_SPACE else BagWriteError
        self._error = cls(f"{what} ({exc.strerror}) {doing} to {where}: recording stopped; "
                          f"{left}")
        self._error.errno = exc.errno  # (given apart, so the message has no "[Errno n]")
        raise self._error from exc

    def _open_file(self) -> None:
        name = f"{self.path.name}_{len(self._files)}.mcap"
        stream = _BagFile(self.path / name)
        self._stream = stream
        self._files.append(_FileInfo(path=name, committed=FileStats(path=name)))
        self._mcap = _McapWriter(
            stream,  # type: ignore[arg-type] (write/tell/flush is all it uses)
            chunk_size=2**62,  # chunks are closed here, see _flush_chunk
            compression=self._compression,
        )
        self._mcap.start(profile="ros2", library=LIBRARY)
        self._schema_ids: dict[str, int] = {}
        for info in self._topics.values():
            self._register(info)
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": _dump(self.metadata())})
        self._chunk_bytes = 0
        self._chunk_start_log_ns = None
        stream.flush()
        self._write_metadata_yaml()

    def _register(self, info: TopicInfo) -> None:
        assert self._mcap is not None
        schema_id = self._schema_ids.get(info.type_name)
        if schema_id is None:
            d = info.definition
            schema_id = self._mcap.register_schema(
                name=info.type_name, encoding=d.encoding, data=d.text.encode("utf-8")
            )
            self._schema_ids[info.type_name] = schema_id
        info.channel_id = self._mcap.register_channel(
            topic=info.name,
            message_encoding="cdr",
            schema_id=schema_id,
            metadata={
                "offered_qos_profiles": dump_qos_profiles(info.qos_profiles),
                "topic_type_hash": info.type_hash,
            },
        )

    def _commit(self) -> None:
        """Everything written so far is on disk: count it in metadata.yaml."""
        current = self._files[-1]
        current.committed = FileStats(path=current.path, start_ns=current.start_ns,
                                      end_ns=current.end_ns, message_count=current.message_count)
        for info in self._topics.values():
            info.committed_count = info.message_count

    def _flush_chunk(self, force_metadata: bool = False) -> None:
        if self._mcap is None or self._stream is None:
            return
        had_chunk = self._chunk_start_log_ns is not None
        self._mcap.flush()  # finalizes the chunk (if it has messages) and flushes the stream
        if self._fsync:
            self._stream.fsync()
        self._chunk_bytes = 0
        self._chunk_start_log_ns = None
        self._commit()
        if had_chunk:
            self._files[-1].chunks += 1
            self._reserve.ensure(self._reserve_needed())
        now = time.monotonic()
        if force_metadata or (self._metadata_dirty
                              and now - self._last_metadata_wall >= self._metadata_interval_s):
            self._write_metadata_yaml()

    def _reserve_needed(self) -> int:
        schemas = sum(len(t.definition.text) for t in self._topics.values())
        return (_RESERVE_BASE + _RESERVE_PER_CHUNK * self._files[-1].chunks + schemas
                + 4 * self._metadata_bytes)

    def set_split(self, size_bytes: int | None, duration_s: float | None) -> None:
        """Change the split limits while recording (None: no limit); the next message
        checks them against the current file."""
        if size_bytes is not None and size_bytes <= 0:
            raise ValueError("split_size_bytes must be positive or None")
        if duration_s is not None and duration_s <= 0:
            raise ValueError("split_duration_s must be positive or None")
        self._split_size = size_bytes
        self._split_duration_ns = None if duration_s is None else int(duration_s * 1e9)

    def _maybe_split(self, log_time_ns: int) -> None:
        current = self._files[-1]
        if current.message_count == 0:
            return
        assert self._stream is not None
        too_big = (
            self._split_size is not None
            and self._stream.tell() + self._chunk_bytes >= self._split_size
        )
        too_long = (
            self._split_duration_ns is not None
            and log_time_ns - current.start_ns >= self._split_duration_ns
        )
        if too_big or too_long:
            self._close_file()
            self._open_file()

    def _close_file(self) -> None:
        if self._mcap is None or self._stream is None:
            return
        self._mcap.flush()
        self._commit()
        self._mcap.add_metadata("rosbag2", {"serialized_metadata": _dump(self.metadata())})
        self._mcap.finish()
        self._stream.flush()
        self._files[-1].bytes_written = self._stream.committed
        if self._fsync:
            self._stream.fsync()
        self._stream.close()
        self._stream = None
        self._mcap = None

    def _write_metadata_yaml(self) -> None:
        text = _dump({"rosbag2_bagfile_information": self.metadata()})
        target = self.path / "metadata.yaml"
        tmp = self.path / ".metadata.yaml.tmp"
        try:
            with open(tmp, "w", encoding="utf-8") as fh:
                fh.write(text)
                fh.flush()
                if self._fsync:
                    os.fsync(fh.fileno())
            os.replace(tmp, target)
        except OSError:
            tmp.unlink(missing_ok=True)
            raise
        self._metadata_bytes = len(text)
        self._last_metadata_wall = time.monotonic()
        self._metadata_dirty = False
