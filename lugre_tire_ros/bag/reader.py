"""Read rosbag2 MCAP bags: a .mcap file, a rosbag2 bag directory or a directory of .mcap files.

A file with a summary is read chunk by chunk; a chunk whose message indexes agree with its
records is decoded in columns (bag.block). Everything else (no chunk indexes, a damaged or cut
file, a chunk whose indexes disagree) is read by mcap's StreamReader, in _library_records.
Every chunk is inflated here, to at most MAX_CHUNK_BYTES, and refused where a record's opcode is 0
(memory stays bounded for any file). Damage worked around (stated sizes that disagree with the
bytes, among others) is a line in warnings; anything else raises BagError.
Guides: doc/offline.md, doc/inputs.md (files).
"""

from __future__ import annotations

import contextlib
import functools
import io
import os
import re
import struct
import zlib
from collections import Counter
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, replace
from operator import attrgetter
from pathlib import Path
from typing import Any

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile, UnsupportedCompressionError
from mcap.opcode import Opcode
from mcap.reader import FOOTER_SIZE, SeekingReader
from mcap.records import Channel, Chunk, ChunkIndex, DataEnd, Header, Message, Schema
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap.summary import Summary

from .block import (
    HEAD,
    MAGIC,
    MESSAGE_INDEX_HEAD,
    RECORD_PREFIX,
    BagMessage,
    MessageBlock,
    concatenate,
    from_messages,
    heads,
    ordered,
)
from .errors import BagError
from .typesupport import message_class, normalize_type_name

#: The most a chunk may inflate to, bytes: 256 MiB, over 300 times rosbag2's default chunk
#: (768 KiB) and the mcap writers' (1 MiB; this package's), room for a chunk of camera images,
#: and the memory one chunk may take however small its compressed bytes (a chunk of zeros
#: inflates some 30 000 times).
MAX_CHUNK_BYTES = 256 * 1024 * 1024
MESSAGE_ENCODING = "cdr"
SCHEMA_ENCODINGS = ("ros2msg", "ros2idl")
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
    """The messages of a bag in log-time order, merged over its (split) files; ``warnings``
    holds a line for each file read despite damage."""

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.warnings: list[str] = []
        self.files = _bag_files(self.path)
        self._files = [_McapFile(file, self.warnings) for file in self.files]
        streams: dict[tuple[str, str], int] = {}  # (topic, type name) -> topic index of the blocks
        for file in self._files:
            for channel_id, channel in file.channels.items():
                file.topic_of[channel_id] = streams.setdefault(
                    (channel.topic, file.type_names[channel_id]), len(streams)
                )
        self._topic_names = tuple(topic for topic, _ in streams)
        for file in self._files:
            file.topics, file.topic_types = (
                self._topic_names,
                tuple(type_name for _, type_name in streams),
            )

    def topics(self) -> list[TopicInfo]:
        """Every topic of the bag, with or without messages, in order of first appearance."""
        found: dict[str, TopicInfo] = {}
        for file in self._files:
            for channel_id, channel in file.channels.items():
                schema = file.schemas.get(channel.schema_id)
                known = found.get(channel.topic) or TopicInfo(
                    channel.topic,
                    file.type_names[channel_id],
                    0,
                    channel.message_encoding,
                    schema.encoding if schema else "",
                    channel.metadata.get("offered_qos_profiles", ""),
                )
                count = known.message_count + file.counts.get(channel_id, 0)
                found[channel.topic] = replace(known, message_count=count)
        return list(found.values())

    def messages(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[BagMessage]:
        """Messages with start_ns <= log time < end_ns, of the given topics
        (default all). Topics are checked at once: an unknown one, or one not CDR with a
        ROS 2 schema, raises BagError."""
        return (
            message
            for block in self.blocks(topics, start_ns, end_ns)
            for message in block.messages()
        )

    def blocks(
        self,
        topics: Iterable[str] | None = None,
        start_ns: int | None = None,
        end_ns: int | None = None,
    ) -> Iterator[MessageBlock]:
        """The messages of messages(), in blocks (about a chunk each), checked the same way."""
        wanted = None if topics is None else {topics} if isinstance(topics, str) else set(topics)
        present = {channel.topic for file in self._files for channel in file.channels.values()}
        if (wanted or set()) - present:
            raise BagError(
                self.path,
                f"no topic {', '.join(sorted(wanted - present))} "
                f"(topics: {', '.join(sorted(present))})",
            )
        for file in self._files:
            for channel in file.channels.values():
                if wanted is None or channel.topic in wanted:
                    file.check_channel(channel)
        keep = np.array(
            [wanted is None or name in wanted for name in self._topic_names], dtype=bool
        )
        low, high = (
            (-1 if start_ns is None else start_ns),
            (np.iinfo(np.int64).max if end_ns is None else end_ns),
        )

        def selected(block: MessageBlock) -> np.ndarray:
            return keep[block.topic] & (block.log_time_ns >= low) & (block.log_time_ns < high)

        segments = [
            segment
            for rank, file in enumerate(self._files)
            for segment in file.segments(rank, wanted, start_ns, end_ns)
        ]
        return _merged(segments, selected)

    def deserialize(self, message: BagMessage) -> Any:
        """The ROS 2 message object of a BagMessage."""
        from rclpy.serialization import deserialize_message

        try:
            return deserialize_message(message.data, message_class(message.type_name))
        except (LookupError, ValueError, RuntimeError) as exc:
            raise BagError(
                self.path,
                f"cannot deserialize the {message.topic} message at log time "
                f"{message.log_time_ns} ns as {message.type_name or 'an unknown type'}: {exc}",
            ) from None


@dataclass(frozen=True)
class _Segment:
    """Messages read together (a chunk, or a file read by the library): start, end: their
    log-time range (ns); rank: (file number, byte offset), which orders messages of equal log
    time as mcap's reader and a merge of the files do; load(): their block, in record order."""

    path: Path
    start: int
    end: int
    rank: tuple[int, int]
    load: Callable[[], MessageBlock]


def _merged(
    segments: list[_Segment], selected: Callable[[MessageBlock], np.ndarray]
) -> Iterator[MessageBlock]:
    """The selected messages of the segments in log-time order, ties in (rank, record) order:
    segments loaded in (start, rank) order, the pending (ordered) messages before the next one's
    start, or at it but of a lower rank, are final (only overlapping segments leave any)."""
    queue = sorted(
        (segment.start, number, segment)
        for number, segment in enumerate(sorted(segments, key=attrgetter("rank")))
    )
    pending = None  # (block, key: rank number << 32 | record number), ordered
    for i, (_, number, segment) in enumerate(queue):
        block = segment.load()
        if len(block) and (
            int(block.log_time_ns.min()) < segment.start
            or int(block.log_time_ns.max()) > segment.end
        ):
            raise BagError(
                segment.path,
                f"the messages of the chunk at byte {segment.rank[1]} are outside "
                f"the log-time range of its chunk index",
            )
        rows = np.flatnonzero(selected(block))
        block, key = block if len(rows) == len(block) else block.take(rows), number << 32 | rows
        if pending is not None:
            block, key = concatenate([pending[0], block]), np.concatenate([pending[1], key])
        block, key = ordered(block, key)
        cut = len(block)
        if i + 1 < len(queue):  # before the next segment's (start, rank)
            start, after = queue[i + 1][0], queue[i + 1][1] << 32
            cut = int(
                np.count_nonzero(
                    (block.log_time_ns < start) | ((block.log_time_ns == start) & (key < after))
                )
            )
        if cut:
            yield block.rows(0, cut)
        pending = block.rows(cut, len(block)), key[cut:]


class _McapFile:
    """One MCAP file of a bag: its schemas, channels and message counts, and how to read it.
    BagReader fills topic_of (channel id -> the blocks' topic index, -1 if undeclared) and sets
    topics and topic_types, the blocks' topic and type name tables."""

    def __init__(self, path: Path, warnings: list[str]):
        self.path = path
        self.warnings = warnings
        size, closed, header_intact = _sniff(path)
        summary, damage = (
            _read_summary(path, size) if closed else (None, "summary missing or truncated")
        )
        self._messages: list[Message] | None = None  # all of them, if read by the library
        self._chunk_indexes: list[ChunkIndex] = []
        if summary is not None:
            self.schemas, self.channels = summary.schemas, summary.channels
            self.counts = dict(summary.statistics.channel_message_counts)
            self._chunk_indexes = summary.chunk_indexes
        else:
            with path.open("rb") as stream, _corruption_as_bag_error(path):
                messages, self.schemas, self.channels, complete = _library_records(
                    stream, skip_magic=False, chunk_contents=self.chunk_contents
                )
            self._messages = sorted(messages, key=attrgetter("log_time"))
            self.counts = dict(Counter(message.channel_id for message in messages))
            if not complete and not messages:
                raise BagError(path, "truncated before the first complete message")
            if not complete or damage:
                warnings.append(
                    f"{path}: truncated after {len(messages)} messages; recovered them"
                    if not complete
                    else f"{path}: {damage}; read {len(messages)} messages from the data section"
                )
        if not header_intact:
            warnings.append(
                f"{path}: header record damaged (its profile and library unknown); read "
                "on without it"
            )
        self.type_names = {
            channel_id: _type_name(self.schemas.get(channel.schema_id))
            for channel_id, channel in self.channels.items()
        }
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

    def segments(
        self, rank: int, wanted: set[str] | None, start_ns: int | None, end_ns: int | None
    ) -> list[_Segment]:
        """The file's chunks that may hold wanted messages in [start_ns, end_ns), or all its
        messages as one segment if the library read them."""
        if self._messages is not None:
            block = self._block(self._messages)
            return (
                [
                    _Segment(
                        self.path,
                        int(block.log_time_ns.min()),
                        int(block.log_time_ns.max()),
                        (rank, 0),
                        lambda: block,
                    )
                ]
                if self._messages
                else []
            )
        return [
            _Segment(
                self.path,
                index.message_start_time,
                index.message_end_time,
                (rank, index.chunk_start_offset),
                functools.partial(self._chunk_block, index),
            )
            for index in self._chunk_indexes
            if (start_ns is None or index.message_end_time >= start_ns)
            and (end_ns is None or index.message_start_time < end_ns)
            and (
                wanted is None
                or not index.message_index_offsets
                or any(
                    self.channels[channel_id].topic in wanted
                    for channel_id in index.message_index_offsets
                    if channel_id in self.channels
                )
            )
        ]

    def _chunk_block(self, index: ChunkIndex) -> MessageBlock:
        """The messages of a chunk in record order: in columns where its message indexes agree
        with its records, else read by the library (which also reports damage)."""
        with self.path.open("rb") as stream, _corruption_as_bag_error(self.path):
            available = max(0, self.path.stat().st_size - index.chunk_start_offset)
            stated = index.chunk_length + index.message_index_length
            if stated > available:
                self.warn(
                    f"the chunk at byte {index.chunk_start_offset} states {stated} bytes with "
                    f"its indexes, the file has {available} after it; read what is there"
                )
            stream.seek(index.chunk_start_offset)
            raw = stream.read(min(stated, available))
            chunk = Chunk.read(ReadDataStream(io.BytesIO(raw[RECORD_PREFIX : index.chunk_length])))
            records = np.frombuffer(
                self.inflated(chunk, f"the chunk at byte {index.chunk_start_offset}"),
                dtype=np.uint8,
            )
            indexed = _indexed_messages(records, raw, index)
            if indexed is None:
                return self._block(
                    self.chunk_records(
                        records.tobytes(), f"the chunk at byte {index.chunk_start_offset}"
                    )[0]
                )
        offsets, head = indexed
        return MessageBlock(
            self.topics,
            self.topic_types,
            self._topics_of(head["channel_id"].astype(np.int64)),
            head["log_time"].astype(np.int64),
            offsets,
            head["length"].astype(np.int64) + RECORD_PREFIX,
            records,
        )

    def warn(self, problem: str) -> None:
        """A line in the bag's warnings, once per file and problem."""
        line = f"{self.path}: {problem}"
        if line not in self.warnings:
            self.warnings.append(line)

    def chunk_contents(self, chunk: Chunk):
        """_library_records of a chunk of a file read without its summary (bounded as inflated and
        chunk_records bound it)."""
        where = f"a chunk of {chunk.message_start_time}-{chunk.message_end_time} ns"
        return self.chunk_records(self.inflated(chunk, where), where)

    def inflated(self, chunk: Chunk, where: str) -> bytes:
        """A chunk's records, inflated to at most MAX_CHUNK_BYTES (BagError beyond) and
        refused at once if their first record's opcode is 0 (no MCAP record has it; zeros are
        what a bomb inflates to); a warning where the chunk's stated uncompressed size
        disagrees with its bytes."""
        if chunk.compression == "zstd":
            import zstandard

            reader = zstandard.ZstdDecompressor().stream_reader(io.BytesIO(chunk.data))
            read = reader.read
        elif chunk.compression == "lz4":
            import lz4.frame

            decompressor = lz4.frame.LZ4FrameDecompressor()
            unread = [chunk.data]

            def read(size: int) -> bytes:
                if decompressor.eof:
                    return b""
                data = unread.pop() if unread else b""
                return decompressor.decompress(data, max_length=size)
        elif chunk.compression == "":
            read = io.BytesIO(chunk.data).read
        else:
            raise UnsupportedCompressionError(chunk.compression)
        parts = [read(1)]
        if parts[0] == b"\0":
            raise BagError(
                self.path,
                f"{where} begins with record opcode 0, which no MCAP record has; refused unread",
            )
        size = 1
        while size <= MAX_CHUNK_BYTES:
            part = read(min(1 << 22, MAX_CHUNK_BYTES + 1 - size))
            if not part:
                break
            parts.append(part)
            size += len(part)
        if size > MAX_CHUNK_BYTES:
            raise BagError(
                self.path,
                f"{where} inflates past {MAX_CHUNK_BYTES >> 20} MiB, the most "
                "a chunk may (bag.reader.MAX_CHUNK_BYTES)",
            )
        data = b"".join(parts)
        if len(data) != chunk.uncompressed_size:
            self.warn(
                f"{where} states {chunk.uncompressed_size} bytes uncompressed, its data "
                f"inflate to {len(data)}; read those"
            )
        if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
            raise CRCValidationError(
                expected=chunk.uncompressed_crc, actual=zlib.crc32(data), record=chunk
            )
        return data

    def chunk_records(self, records: bytes, where: str):
        """_library_records of a chunk's inflated records, those before the first whose opcode is 0
        (BagError) or whose stated length passes the chunk's end (a warning)."""
        at = 0
        while at + RECORD_PREFIX <= len(records):
            opcode, length = (
                records[at],
                int.from_bytes(records[at + 1 : at + RECORD_PREFIX], "little"),
            )
            if opcode == 0:
                raise BagError(
                    self.path,
                    f"{where} has record opcode 0 at its byte {at}, which no MCAP record has",
                )
            if at + RECORD_PREFIX + length > len(records):
                self.warn(
                    f"a record at byte {at} of {where} states {length} bytes, past the "
                    f"chunk's {len(records)}; read the records before it"
                )
                break
            at += RECORD_PREFIX + length
        return _library_records(io.BytesIO(records[:at]), skip_magic=True)

    def _block(self, messages: list[Message]) -> MessageBlock:
        channels = np.array([message.channel_id for message in messages], dtype=np.int64)
        return from_messages(messages, self.topics, self.topic_types, self._topics_of(channels))

    def _topics_of(self, channel_ids: np.ndarray) -> np.ndarray:
        """The blocks' topic index of each channel id; BagError for an undeclared channel."""
        topic = np.where(
            channel_ids < len(self.topic_of),
            self.topic_of[np.minimum(channel_ids, len(self.topic_of) - 1)],
            -1,
        )
        if len(topic) and topic.min() < 0:
            raise BagError(
                self.path, f"message on undeclared channel {int(channel_ids[topic < 0][0])}"
            )
        return topic


def _indexed_messages(
    records: np.ndarray, raw: bytes, index: ChunkIndex
) -> tuple[np.ndarray, np.ndarray] | None:
    """The offsets and heads of a chunk's message records by its message indexes (raw: the chunk
    record, then its message index records, each MESSAGE_INDEX_HEAD and its entries) if they tile
    the chunk's records exactly, else None (also where other records are in the chunk, such as the
    schemas and channels a C++ writer puts in a bag's first chunks)."""
    found = []
    for position in index.message_index_offsets.values():
        at = position - index.chunk_start_offset
        if at < index.chunk_length or at + MESSAGE_INDEX_HEAD.size > len(raw):
            return None
        entries = MESSAGE_INDEX_HEAD.unpack_from(raw, at)[3]
        if at + MESSAGE_INDEX_HEAD.size + entries > len(raw):
            return None
        found.append(np.frombuffer(raw, "<u8", entries // 8, at + MESSAGE_INDEX_HEAD.size)[1::2])
    offsets = np.sort(np.concatenate(found)) if found else np.zeros(0, dtype=np.uint64)
    if not len(offsets) or offsets[-1] + HEAD.itemsize > len(records):
        return None
    offsets = offsets.astype(np.int64)
    head = heads(records, offsets)
    ends = offsets + head["length"].astype(np.int64) + RECORD_PREFIX
    tiled = offsets[0] == 0 and ends[-1] == len(records) and np.array_equal(ends[:-1], offsets[1:])
    return (
        (offsets, head)
        if tiled
        and np.all(head["opcode"] == Opcode.MESSAGE)
        and np.all(head["length"] >= HEAD.itemsize - RECORD_PREFIX)
        else None
    )


def _library_records(
    stream, skip_magic: bool, chunk_contents: Callable | None = None
) -> tuple[list[Message], dict[int, Schema], dict[int, Channel], bool]:
    """The messages (in record order), schemas and channels of MCAP records read by mcap's
    StreamReader with CRCs checked (a file from its magic, or a chunk's records: skip_magic), up to
    the data section's end or the last complete record, and whether DataEnd was reached; each chunk
    record's by chunk_contents(chunk) (a file's: _McapFile.chunk_contents, which bounds them)."""
    messages, schemas, channels = [], {}, {}
    try:
        for record in StreamReader(
            stream, skip_magic=skip_magic, emit_chunks=True, validate_crcs=True
        ).records:
            if isinstance(record, DataEnd):
                return messages, schemas, channels, True
            if isinstance(record, Chunk) and chunk_contents is not None:
                inner_messages, inner_schemas, inner_channels, _ = chunk_contents(record)
                messages += inner_messages
                schemas.update(inner_schemas)
                channels.update(inner_channels)
            elif isinstance(record, Message):
                messages.append(record)
            elif isinstance(record, (Schema, Channel)):
                (schemas if isinstance(record, Schema) else channels)[record.id] = record
    except EndOfFile:  # a cut file (or a chunk's end)
        pass
    return messages, schemas, channels, False


def _read_summary(path: Path, size: int) -> tuple[Summary | None, str | None]:
    """The summary section by the library, if the footer's CRC of it holds, and the damage if
    not; no summary (nor damage) if it has no statistics, or no chunk indexes for its messages."""
    try:
        with path.open("rb") as stream:
            reader = SeekingReader(stream)
            stream.seek(size - len(MAGIC) - FOOTER_SIZE)
            footer = next(StreamReader(stream, skip_magic=True).records)
            stream.seek(footer.summary_start or size - len(MAGIC) - FOOTER_SIZE)
            # up to the footer's CRC field
            section = stream.read(size - len(MAGIC) - 4 - stream.tell())
            if footer.summary_crc and zlib.crc32(section) != footer.summary_crc:
                raise ValueError("summary CRC mismatch")
            summary = reader.get_summary()
    except Exception:  # noqa: BLE001 - the library raises many types on a damaged summary: scan instead
        return None, "summary damaged"
    statistics = summary and summary.statistics
    return (
        summary if statistics and (summary.chunk_indexes or not statistics.message_count) else None
    ), None


@contextlib.contextmanager
def _corruption_as_bag_error(path: Path) -> Iterator[None]:
    """Turn whatever the mcap library raises on corrupt bytes into one BagError."""
    try:
        yield
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - mcap, zstandard and lz4 raise many unrelated types
        detail = ": ".join(filter(None, (type(exc).__name__, str(exc))))
        raise BagError(path, f"corrupt MCAP data ({detail})") from None


def _bag_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagError(path, "no such file or directory")
    metadata = path / "metadata.yaml"
    if metadata.is_file():
        return _files_from_metadata(metadata)
    files = sorted(
        path.glob("*.mcap"),
        key=lambda file: [
            int(part) if part.isdigit() else part for part in re.split(r"(\d+)", file.name)
        ],
    )
    if not files:
        raise BagError(path, "no metadata.yaml and no .mcap files in this directory")
    return files


def _files_from_metadata(metadata: Path) -> list[Path]:
    """The files of a rosbag2 bag directory, in the order its metadata.yaml lists them."""
    import yaml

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
    for name in map(str, names):  # old rosbag2 versions prefixed the bag directory name
        found = [
            file
            for file in (metadata.parent / name, metadata.parent / Path(name).name)
            if file.is_file()
        ]
        if not found:
            raise BagError(metadata, f"lists {name}, which does not exist")
        files.append(found[0])
    return files


def _sniff(path: Path) -> tuple[int, bool, bool]:
    """The file's size, whether it is closed (ends in the magic) and whether its Header record
    parses; BagError if it is not MCAP."""
    try:
        with path.open("rb") as stream:
            start = stream.read(1 << 16)
            size = stream.seek(0, os.SEEK_END)
            stream.seek(max(size - len(MAGIC), 0))
            tail = stream.read()
    except OSError as exc:
        raise BagError(path, f"cannot read ({exc.strerror})") from None
    if size == 0:
        raise BagError(path, "empty file")
    if not start.startswith(MAGIC):
        raise BagError(path, "not an MCAP file" + _looks_like(start))
    length, at = (
        int.from_bytes(start[len(MAGIC) + 1 : len(MAGIC) + RECORD_PREFIX], "little"),
        len(MAGIC) + RECORD_PREFIX,
    )
    try:
        Header.read(ReadDataStream(io.BytesIO(start[at : at + length])))
        header_intact = start[len(MAGIC)] == Opcode.HEADER and len(start) >= at + length
    except (EndOfFile, UnicodeDecodeError, ValueError, struct.error):
        # struct: cut inside a length prefix
        header_intact = False
    return size, size > len(MAGIC) and tail == MAGIC, header_intact


def _looks_like(start: bytes) -> str:
    """ " (looks like ...)" for a recognisable non-MCAP file start, else ""."""
    for prefix, what in _LOOKALIKES.items():
        if start.startswith(prefix):
            return f" (looks like {what})"
    if all(32 <= byte < 127 or byte in b"\t\r\n" for byte in start):
        return " (looks like a text file)"
    return ""


def _type_name(schema: Schema | None) -> str:
    """The normalized type name of a schema; its raw name if it is not a ROS 2 type name."""
    try:
        return "" if schema is None else normalize_type_name(schema.name)
    except ValueError:
        return schema.name
