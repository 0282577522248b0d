"""Read rosbag2 MCAP bags: a .mcap file, a rosbag2 bag directory or a directory of .mcap files."""
from __future__ import annotations

import contextlib
import functools
import os
import re
import struct
import zlib
from collections import Counter
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, replace
from operator import attrgetter
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Channel, Chunk, ChunkIndex, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from rclpy.serialization import deserialize_message

from .block import HEAD_SIZE, MESSAGE_OPCODE, BagMessage, MessageBlock, chunk_head, concatenate, heads
from .block import pack_messages
from .errors import BagError
from .typesupport import message_class, normalize_type_name

try:
    import zstandard
except ImportError:  # mcap then reports zstd chunks as unsupported
    zstandard = None
try:
    import lz4.frame as lz4_frame
except ImportError:
    lz4_frame = None

MAGIC = b"\x89MCAP0\r\n"
MESSAGE_ENCODING = "cdr"
SCHEMA_ENCODINGS = ("ros2msg", "ros2idl")
_RECORD_HEAD = struct.Struct("<BQ")  # opcode, length
_FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary start, summary offset start, CRC
_MESSAGE_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, length, channel id, entries length
_LOOKALIKES = {
    b"version https://git-lfs": "a Git LFS pointer; fetch the file with `git lfs pull`",
    b"SQLite format 3\0": "a SQLite rosbag2 file; convert it with `ros2 bag convert`",
    b"#ROSBAG V2.0": "a ROS 1 bag",
}


@dataclass(frozen=True)
class TopicInfo:
    """A topic of a bag, summed over its files."""

    name: str
    type_name: str
    message_count: int
    message_encoding: str
    schema_encoding: str
    offered_qos_profiles: str


def open_bag(path: str | os.PathLike) -> BagReader:
    """Open a .mcap file, a rosbag2 bag directory or a directory of .mcap files."""
    return BagReader(path)


class BagReader:
    """The messages of a bag in log-time order, merged over its (split) files.

    Damage the reader can work around (a file cut short, a broken summary section) is reported
    in ``warnings``; everything else raises BagError.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.warnings: list[str] = []
        self.files = _bag_files(self.path)
        self._files = [_McapFile(file, self.warnings) for file in self.files]
        streams: dict[tuple[str, str], int] = {}  # (topic, type name) -> index of the blocks' topics
        for file in self._files:
            for channel_id, channel in file.channels.items():
                key = (channel.topic, file.type_names[channel_id])
                file.topic_of[channel_id] = streams.setdefault(key, len(streams))
        self._topic_names = tuple(topic for topic, _ in streams)
        self._type_names = tuple(type_name for _, type_name in streams)

    def topics(self) -> list[TopicInfo]:
        """Every topic of the bag, with or without messages, in order of first appearance."""
        found: dict[str, TopicInfo] = {}
        for file in self._files:
            for channel_id, channel in file.channels.items():
                count = file.counts.get(channel_id, 0)
                known = found.get(channel.topic)
                if known is None:
                    schema = file.schemas.get(channel.schema_id)
                    found[channel.topic] = TopicInfo(
                        name=channel.topic,
                        type_name=file.type_names[channel_id],
                        message_count=count,
                        message_encoding=channel.message_encoding,
                        schema_encoding=schema.encoding if schema else "",
                        offered_qos_profiles=channel.metadata.get("offered_qos_profiles", ""),
                    )
                else:
                    total = known.message_count + count
                    found[channel.topic] = replace(known, message_count=total)
        return list(found.values())

    def messages(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[BagMessage]:
        """Messages with start_ns <= log time < end_ns, of the given topics (default all).

        Topics are checked at once: an unknown topic, or one not in CDR with a ROS 2 schema,
        raises BagError before anything is read.
        """
        blocks = self.blocks(topics, start_ns, end_ns)
        return (message for block in blocks for message in block.messages())

    def blocks(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[MessageBlock]:
        """The messages of messages(), in blocks (about one chunk each), checked the same way."""
        if isinstance(topics, str):
            topics = [topics]
        wanted = None if topics is None else set(topics)
        self._check(wanted)
        keep = None if wanted is None else np.array([name in wanted for name in self._topic_names], dtype=bool)

        def selected(block: MessageBlock) -> np.ndarray:
            mask = np.ones(len(block), dtype=bool) if keep is None else keep[block.topic]
            if start_ns is not None:
                mask &= block.log_time_ns >= start_ns
            if end_ns is not None:
                mask &= block.log_time_ns < end_ns
            return mask

        segments = [segment for rank, file in enumerate(self._files)
                    for segment in file.segments(rank, self._topic_names, self._type_names, wanted, start_ns, end_ns)]
        return _merged(segments, selected)

    def deserialize(self, message: BagMessage) -> Any:
        """The ROS 2 message object of a BagMessage."""
        try:
            return deserialize_message(message.data, message_class(message.type_name))
        except (LookupError, ValueError, RuntimeError) as exc:
            raise BagError(
                self.path,
                f"cannot deserialize the {message.topic} message at log time "
                f"{message.log_time_ns} ns as {message.type_name or 'an unknown type'}: {exc}",
            ) from None

    def _check(self, wanted: set[str] | None) -> None:
        present = {channel.topic for file in self._files for channel in file.channels.values()}
        missing = sorted((wanted or set()) - present)
        if missing:
            raise BagError(
                self.path, f"no topic {', '.join(missing)} (topics: {', '.join(sorted(present))})"
            )
        for file in self._files:
            for channel in file.channels.values():
                if wanted is None or channel.topic in wanted:
                    file.check_channel(channel)


@dataclass(frozen=True)
class _Segment:
    """Messages of a bag read together: a chunk, or all the messages of a file without chunk indexes.

    start: log time (ns) no message of it is before; rank: (file number, byte offset), which
    orders messages of equal log time (as mcap's reader and a merge of the files do);
    load() -> the block of its messages in record order, each within [start, end]."""

    path: Path
    start: int
    end: int
    rank: tuple[int, int]
    load: Callable[[], MessageBlock]


def _merged(segments: list[_Segment], selected: Callable[[MessageBlock], np.ndarray]) -> Iterator[MessageBlock]:
    """The selected messages of the segments in log-time order, ties in (rank, record) order.

    Segments are loaded in (start, rank) order; messages before the next segment's start, or
    at it but of a lower rank, are final.
    Pending messages are kept as runs, each ordered and before the next; a loaded segment that
    does not come after them all is merged with them (copying their records)."""
    ranks = {segment.rank: number for number, segment in enumerate(sorted(segments, key=attrgetter("rank")))}
    segments = sorted(segments, key=lambda segment: (segment.start, segment.rank))
    runs: list[tuple[MessageBlock, np.ndarray, np.ndarray]] = []   # (block, rank, record number)
    for i, segment in enumerate(segments):
        block = segment.load()
        if len(block) and (int(block.log_time_ns.min()) < segment.start or int(block.log_time_ns.max()) > segment.end):
            raise BagError(segment.path, f"the messages of the chunk at byte {segment.rank[1]} are outside "
                                         f"the log-time range of its chunk index")
        rows = np.flatnonzero(selected(block))
        block = block if len(rows) == len(block) else block.take(rows)
        if len(block):
            loaded = _ordered((block, np.full(len(block), ranks[segment.rank]), rows))
            if runs and _key(runs[-1], -1) >= _key(loaded, 0):
                loaded, runs = _ordered(tuple(map(_joined, zip(*runs, loaded)))), []
            runs.append(loaded)
        after = segments[i + 1] if i + 1 < len(segments) else None
        kept = []
        for block, rank, record in runs:
            cut = len(block) if after is None else _before(block.log_time_ns, rank, after.start, ranks[after.rank])
            if cut:
                yield block.rows(0, cut)
            if cut < len(block):
                kept.append((block.rows(cut, len(block)), rank[cut:], record[cut:]))
        runs = kept


def _before(log_ns: np.ndarray, rank: np.ndarray, start: int, start_rank: int) -> int:
    """How many of the ordered messages come before (start, start_rank)."""
    lo, hi = np.searchsorted(log_ns, [start, start + 1])
    return int(lo + np.searchsorted(rank[lo:hi], start_rank))


def _key(run, row: int) -> tuple[int, int, int]:
    return int(run[0].log_time_ns[row]), int(run[1][row]), int(run[2][row])


def _joined(parts):
    """Blocks concatenated, or arrays."""
    return concatenate(parts) if isinstance(parts[0], MessageBlock) else np.concatenate(parts)


def _ordered(run):
    """A (block, rank, record number) run ordered by (log time, rank, record number)."""
    block, rank, record = run
    log_ns = block.log_time_ns
    later, tied = log_ns[1:] > log_ns[:-1], log_ns[1:] == log_ns[:-1]
    after = (rank[1:] > rank[:-1]) | ((rank[1:] == rank[:-1]) & (record[1:] > record[:-1]))
    if np.all(later | (tied & after)):
        return run
    order = np.lexsort((record, rank, log_ns))
    return block.take(order), rank[order], record[order]


class _McapFile:
    """One MCAP file of a bag: its schemas, channels and message counts."""

    def __init__(self, path: Path, warnings: list[str]):
        self.path = path
        self._recovered: list[Message] | None = None  # the messages, if read by a linear scan
        self._chunk_indexes: list[ChunkIndex] = []
        size, damaged = _sniff(path)
        summary = None
        if not damaged:
            try:
                summary = _read_summary(path, size)
            except Exception:  # a damaged summary section is worked around by a linear scan
                damaged = True
        if summary is not None and summary.statistics is not None:
            self.schemas, self.channels = summary.schemas, summary.channels
            self.counts = dict(summary.statistics.channel_message_counts)
            self._chunk_indexes = summary.chunk_indexes
        else:
            self.schemas, self.channels, self._recovered, complete = _scan(path, size)
            self.counts = dict(Counter(message.channel_id for message in self._recovered))
            count = len(self._recovered)
            if not complete and count == 0:
                raise BagError(path, "truncated before the first complete message")
            if not complete:
                warnings.append(f"{path}: truncated after {count} messages; recovered them")
            elif damaged:
                warnings.append(
                    f"{path}: summary section truncated or damaged; "
                    f"read all {count} messages by a linear scan"
                )
        self.type_names = {
            channel_id: _type_name(self.schemas.get(channel.schema_id))
            for channel_id, channel in self.channels.items()
        }
        # channel id -> index of the blocks' topics (set by BagReader), -1 for an undeclared one
        self.topic_of = np.full(max(self.channels, default=0) + 1, -1, dtype=np.int64)

    def check_channel(self, channel: Channel) -> None:
        """Raise BagError unless the channel holds CDR messages with a ROS 2 schema."""
        if channel.message_encoding != MESSAGE_ENCODING:
            raise BagError(
                self.path,
                f"topic {channel.topic} has message encoding {channel.message_encoding!r}; "
                f"only {MESSAGE_ENCODING!r} is supported",
            )
        schema = self.schemas.get(channel.schema_id)
        if schema is None or schema.encoding not in SCHEMA_ENCODINGS:
            encoding = "no schema" if schema is None else f"schema encoding {schema.encoding!r}"
            raise BagError(
                self.path,
                f"topic {channel.topic} has {encoding}; "
                f"expected one of {', '.join(SCHEMA_ENCODINGS)}",
            )

    def segments(self, rank: int, topics: Sequence[str], type_names: Sequence[str], wanted: set[str] | None,
                 start_ns: int | None, end_ns: int | None) -> list[_Segment]:
        """The file's chunks that may hold wanted messages in [start_ns, end_ns), or all its
        messages as one segment if it has no chunk indexes (read through mcap, or recovered)."""
        if self._chunk_indexes:
            return [_Segment(self.path, index.message_start_time, index.message_end_time,
                             (rank, index.chunk_start_offset),
                             functools.partial(self._chunk_block, index, topics, type_names))
                    for index in self._chunk_indexes if self._may_hold(index, wanted, start_ns, end_ns)]
        if self._recovered is None:
            with self.path.open("rb") as stream, _corruption_as_bag_error(self.path):
                reader = SeekingReader(stream, validate_crcs=True)
                messages = [message for _, _, message in reader.iter_messages(log_time_order=True)]
        else:
            messages = self._recovered
        if not messages:
            return []
        block = self._pack(messages, topics, type_names)
        log_ns = block.log_time_ns
        return [_Segment(self.path, int(log_ns.min()), int(log_ns.max()), (rank, 0), lambda: block)]

    def _may_hold(self, index: ChunkIndex, wanted: set[str] | None, start_ns: int | None, end_ns: int | None) -> bool:
        if (start_ns is not None and index.message_end_time < start_ns) or (
                end_ns is not None and index.message_start_time >= end_ns):
            return False
        return wanted is None or not index.message_index_offsets or any(
            self.channels[channel_id].topic in wanted
            for channel_id in index.message_index_offsets if channel_id in self.channels)

    def _chunk_block(self, index: ChunkIndex, topics: Sequence[str], type_names: Sequence[str]) -> MessageBlock:
        """The messages of a chunk in record order: parsed here from its records, located by the
        message indexes where they agree with the records; read by mcap if anything is off (which
        then reports the damage, or reads what it accepts)."""
        with self.path.open("rb") as stream:
            stream.seek(index.chunk_start_offset)
            raw = stream.read(index.chunk_length + index.message_index_length)
            chunk = raw[:index.chunk_length]
            records = _chunk_records(chunk)
            found = None if records is None else _message_records(records, _index_hints(raw, index))
            if found is None:
                with _corruption_as_bag_error(self.path):
                    stream.seek(index.chunk_start_offset + 9)
                    chunk = Chunk.read(ReadDataStream(stream))
                    messages = [r for r in breakup_chunk(chunk, validate_crc=True) if isinstance(r, Message)]
                return self._pack(messages, topics, type_names)
        offsets, head = found
        sizes = head["length"].astype(np.int64) + _RECORD_HEAD.size
        whole = len(offsets) and offsets[0] == 0 and np.array_equal(offsets[1:], offsets[:-1] + sizes[:-1]) and (
            int(offsets[-1] + sizes[-1]) == len(records))
        return MessageBlock(topics, type_names, self._topics_of(head["channel"].astype(np.int64)),
                            head["log_time"].astype(np.int64), offsets, sizes, records, chunk if whole else None)

    def _pack(self, messages: list[Message], topics: Sequence[str], type_names: Sequence[str]) -> MessageBlock:
        block = pack_messages(messages, topics, type_names, lambda channel_id: -1)
        channels = np.array([message.channel_id for message in messages], dtype=np.int64)
        return replace(block, topic=self._topics_of(channels))

    def _topics_of(self, channel_ids: np.ndarray) -> np.ndarray:
        """The blocks' topic index of each channel id; BagError for an undeclared channel."""
        topic = np.where(channel_ids < len(self.topic_of),
                         self.topic_of[np.minimum(channel_ids, len(self.topic_of) - 1)], -1)
        if len(topic) and topic.min() < 0:
            raise BagError(self.path, f"message on undeclared channel {int(channel_ids[topic < 0][0])}")
        return topic


class _Prefix:
    """The first ``size`` bytes of a binary stream."""

    def __init__(self, stream: Any, size: int):
        self._stream = stream
        self.remaining = size

    def read(self, n: int = -1) -> bytes:
        data = self._stream.read(self.remaining if n < 0 else min(n, self.remaining))
        self.remaining -= len(data)
        return data


@contextlib.contextmanager
def _corruption_as_bag_error(path: Path) -> Iterator[None]:
    """Turn whatever the mcap library raises on corrupt bytes into one BagError."""
    try:
        yield
    except BagError:
        raise
    except Exception as exc:  # mcap, zstandard and lz4 raise many unrelated types
        detail = ": ".join(filter(None, (type(exc).__name__, str(exc))))
        raise BagError(path, f"corrupt MCAP data ({detail})") from None


def _chunk_records(chunk: bytes) -> np.ndarray | None:
    """The records of a chunk record, decompressed and CRC-checked, or None if anything is off
    (mcap then reads the chunk, to report the damage its way)."""
    head = chunk_head(chunk)
    if head is None:
        return None
    data = memoryview(chunk)[head.data_at:]
    try:
        if head.compression == b"zstd" and zstandard is not None:
            records = zstandard.decompress(data, head.uncompressed_size)
        elif head.compression == b"lz4" and lz4_frame is not None:
            records = lz4_frame.decompress(data)
        elif head.compression == b"":
            records = bytes(data)
        else:
            return None
    except Exception:  # noqa: BLE001 - corrupt data: mcap reports it
        return None
    if len(records) != head.uncompressed_size or (head.uncompressed_crc and zlib.crc32(records) != head.uncompressed_crc):
        return None
    return np.frombuffer(records, dtype=np.uint8)


def _index_hints(raw: bytes, index: ChunkIndex) -> np.ndarray | None:
    """The record offsets the chunk's message index records give (sorted), None without them or
    if they are malformed. raw: the chunk record then its message indexes."""
    found = []
    for position in index.message_index_offsets.values():
        at = position - index.chunk_start_offset
        if at < index.chunk_length or at + _MESSAGE_INDEX_HEAD.size > len(raw):
            return None
        opcode, length, _, entries = _MESSAGE_INDEX_HEAD.unpack_from(raw, at)
        start = at + _MESSAGE_INDEX_HEAD.size
        if opcode != Opcode.MESSAGE_INDEX or entries % 16 or length != 6 + entries or start + entries > len(raw):
            return None
        found.append(np.frombuffer(raw, dtype="<u8", count=entries // 8, offset=start)[1::2])
    if not found:
        return None
    hints = np.sort(np.concatenate(found))
    if len(hints) and (hints[-1] >= 2**62 or np.any(hints[1:] == hints[:-1])):
        return None
    return hints.astype(np.int64)


def _message_records(records: np.ndarray, hints: np.ndarray | None) -> tuple[np.ndarray, np.ndarray] | None:
    """(offsets, heads) of the message records of a chunk's records, or None if they do not parse.

    The hints (message index offsets) are used if they account for every message: each is a
    message record and the bytes between them hold only other records; else a linear walk."""
    if hints is not None:
        found = _checked_hints(records, hints)
        if found is not None:
            return found
    walked = _walk(records, 0, len(records))
    if walked is None:
        return None
    offsets = np.array(walked, dtype=np.int64)
    return offsets, heads(records, offsets)


def _checked_hints(records: np.ndarray, hints: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    size = len(records)
    if len(hints) and hints[-1] + HEAD_SIZE > size:
        return None
    head = heads(records, hints)
    lengths = head["length"].astype(np.int64)
    if np.any(head["opcode"] != MESSAGE_OPCODE) or np.any((lengths < HEAD_SIZE - _RECORD_HEAD.size) | (lengths > size)):
        return None
    before, after = np.concatenate(([0], hints + lengths + _RECORD_HEAD.size)), np.concatenate((hints, [size]))
    if np.any(before > after):
        return None
    for gap in np.flatnonzero(before < after):
        walked = _walk(records, int(before[gap]), int(after[gap]))
        if walked is None or walked:  # unparseable, or a message the index misses
            return None
    return hints, head


def _walk(records: np.ndarray, position: int, end: int) -> list[int] | None:
    """The offsets of the message records from position to end, or None if a record does not
    end by end."""
    offsets = []
    while position < end:
        if position + _RECORD_HEAD.size > end:
            return None
        opcode, length = _RECORD_HEAD.unpack_from(records, position)
        size = _RECORD_HEAD.size + length
        if position + size > end or (opcode == MESSAGE_OPCODE and size < HEAD_SIZE):
            return None
        if opcode == MESSAGE_OPCODE:
            offsets.append(position)
        position += size
    return offsets


def _read_summary(path: Path, size: int) -> Any:
    """The summary section, None if the file has none; raises if it fails its CRC or parse."""
    footer_start = size - len(MAGIC) - _FOOTER.size
    with path.open("rb") as stream:
        stream.seek(footer_start)
        footer = stream.read(_FOOTER.size)
        opcode, _, summary_start, _, crc = _FOOTER.unpack(footer)
        if opcode != Opcode.FOOTER:
            raise ValueError("no footer record")
        if crc:
            stream.seek(summary_start or footer_start)
            section = stream.read(footer_start - stream.tell())
            if zlib.crc32(footer[:-4], zlib.crc32(section)) != crc:
                raise ValueError("summary CRC mismatch")
        stream.seek(0)
        return SeekingReader(stream, validate_crcs=True).get_summary()


def _scan(
    path: Path, size: int
) -> tuple[dict[int, Schema], dict[int, Channel], list[Message], bool]:
    """Read a file front to back, stopping cleanly where it was cut short.

    Returns its schemas, channels and messages (in log-time order), and whether its data
    section is complete.
    """
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    with path.open("rb") as stream, _corruption_as_bag_error(path):
        end, complete = _data_section_end(stream, size)
        stream.seek(0)
        prefix = _Prefix(stream, end)
        try:
            for record in StreamReader(prefix, validate_crcs=True).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    if record.channel_id not in channels:
                        raise BagError(path, f"message on undeclared channel {record.channel_id}")
                    messages.append(record)
        except EndOfFile:
            if prefix.remaining:  # ran out inside a record that fitted in the file
                raise
    messages.sort(key=attrgetter("log_time"))
    return schemas, channels, messages, complete


def _bag_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagError(path, "no such file or directory")
    metadata = path / "metadata.yaml"
    if metadata.is_file():
        return _files_from_metadata(metadata)
    files = sorted(path.glob("*.mcap"), key=_natural_key)
    if not files:
        raise BagError(path, "no metadata.yaml and no .mcap files in this directory")
    return files


def _files_from_metadata(metadata: Path) -> list[Path]:
    """The files of a rosbag2 bag directory, in the order its metadata.yaml lists them."""
    try:
        document = yaml.safe_load(metadata.read_text(encoding="utf-8"))
    except (OSError, ValueError, yaml.YAMLError) as exc:
        raise BagError(metadata, f"unreadable ({exc})") from None
    info = document.get("rosbag2_bagfile_information") if isinstance(document, dict) else None
    names = info.get("relative_file_paths") if isinstance(info, dict) else None
    if not isinstance(names, list) or not names:
        raise BagError(metadata, "not rosbag2 bag metadata (no relative_file_paths)")
    storage = info.get("storage_identifier", "mcap")
    if storage != "mcap":
        raise BagError(metadata, f"storage {storage!r} is not supported, only 'mcap'")
    files = []
    for name in map(str, names):
        file = metadata.parent / name
        if not file.is_file():  # old rosbag2 versions prefixed the bag directory name
            file = metadata.parent / Path(name).name
        if not file.is_file():
            raise BagError(metadata, f"lists {name}, which does not exist")
        files.append(file)
    return files


def _natural_key(path: Path) -> list[Any]:
    """Sort key putting bag_2.mcap before bag_10.mcap."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.name)]


def _sniff(path: Path) -> tuple[int, bool]:
    """The file's size and whether it is cut short (no closing magic); BagError if not MCAP."""
    try:
        with path.open("rb") as stream:
            head = stream.read(64)
            size = stream.seek(0, os.SEEK_END)
            stream.seek(max(size - len(MAGIC), 0))
            tail = stream.read()
    except OSError as exc:
        raise BagError(path, f"cannot read ({exc.strerror})") from None
    if size == 0:
        raise BagError(path, "empty file")
    if not head.startswith(MAGIC):
        raise BagError(path, "not an MCAP file" + _looks_like(head))
    return size, size <= len(MAGIC) or tail != MAGIC


def _looks_like(head: bytes) -> str:
    """" (looks like ...)" for a recognisable non-MCAP file start, else ""."""
    for start, what in _LOOKALIKES.items():
        if head.startswith(start):
            return f" (looks like {what})"
    if all(32 <= byte < 127 or byte in b"\t\r\n" for byte in head):
        return " (looks like a text file)"
    return ""


def _data_section_end(stream: Any, size: int) -> tuple[int, bool]:
    """The offset past the last complete data-section record, and whether DataEnd was reached."""
    position = len(MAGIC)
    while True:
        stream.seek(position)
        head = stream.read(_RECORD_HEAD.size)
        if len(head) < _RECORD_HEAD.size:
            return position, False
        opcode, length = _RECORD_HEAD.unpack(head)
        end = position + _RECORD_HEAD.size + length
        if end > size:
            return position, False
        position = end
        if opcode == Opcode.DATA_END:
            return position, True


def _type_name(schema: Schema | None) -> str:
    """The normalized type name of a schema; its raw name if it is not a ROS 2 type name."""
    if schema is None:
        return ""
    try:
        return normalize_type_name(schema.name)
    except ValueError:
        return schema.name
