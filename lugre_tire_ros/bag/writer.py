"""Write rosbag2-compatible MCAP files, the way rosbag2 (Jazzy) records them.

The MCAP records are written here (chunks built with NumPy from blocks of message records,
the small records by mcap's record classes), so that a block of messages costs NumPy
operations, not Python objects per message.
"""
from __future__ import annotations

import importlib.util
import os
import struct
import uuid
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np
import yaml
from mcap.data_stream import RecordBuilder
from mcap.exceptions import UnsupportedCompressionError
from mcap.opcode import Opcode
from mcap.records import (Channel, Chunk, ChunkIndex, DataEnd, Footer, Header, Metadata, MetadataIndex, Schema,
                          Statistics, SummaryOffset)
from rclpy.serialization import serialize_message

from .block import CHANNEL_AT, HEAD_SIZE, MESSAGE_HEAD, MESSAGE_OPCODE, PUBLISH_TIME_AT, SEQUENCE_AT, MessageBlock
from .block import ChunkHead, chunk_head, distinct, heads
from .errors import BagError
from .typesupport import message_definition, normalize_type_name, type_name_of

MAGIC = b"\x89MCAP0\r\n"
DEFAULT_COMPRESSION = "zstd" if importlib.util.find_spec("zstandard") else "none"
LIBRARY = "lugre_tire_ros"
METADATA_VERSION = 9  # rosbag2 Jazzy
_COMPRESSIONS = {"zstd": "zstandard", "lz4": "lz4", "none": None}  # name -> module it needs
_MESSAGE_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, length, channel id, entries length
_INFINITE = {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE
OFFERED_QOS = {  # what an rclcpp/rclpy publisher with QoS depth 10 offers
    "history": "keep_last",
    "depth": 10,
    "reliability": "reliable",
    "durability": "volatile",
    "deadline": _INFINITE,
    "lifespan": _INFINITE,
    "liveliness": "automatic",
    "liveliness_lease_duration": _INFINITE,
    "avoid_ros_namespace_conventions": False,
}
_TIME_LIMIT = 2**63  # rosbag2 keeps times as int64 nanoseconds


class _YamlCppDumper(yaml.SafeDumper):
    """PyYAML laid out like yaml-cpp, which rosbag2 uses: indented sequences, ~ and ""."""

    def ignore_aliases(self, data: Any) -> bool:
        return True

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> None:
        return super().increase_indent(flow, False)


_YamlCppDumper.add_representer(
    type(None), lambda dumper, _: dumper.represent_scalar("tag:yaml.org,2002:null", "~")
)
_YamlCppDumper.add_representer(
    str,
    lambda dumper, text: dumper.represent_scalar(
        "tag:yaml.org,2002:str", text, style='"' if text == "" else None
    ),
)


def _dump_yaml(data: Any) -> str:
    return yaml.dump(data, Dumper=_YamlCppDumper, sort_keys=False).rstrip("\n")


OFFERED_QOS_PROFILES = _dump_yaml([OFFERED_QOS])  # channel metadata "offered_qos_profiles"


@dataclass
class _Topic:
    channel_id: int
    type_name: str
    message_count: int = 0


@dataclass
class _OpenChunk:
    """The message records of the chunk being filled: back-to-back record buffers (parts) and,
    per message, its log time, channel id and record size."""

    parts: list = field(default_factory=list)
    log_times: list = field(default_factory=list)
    channels: list = field(default_factory=list)
    sizes: list = field(default_factory=list)
    size: int = 0

    def add(self, records, log_times, channels, sizes) -> None:
        self.parts.append(records)
        self.log_times.append(log_times)
        self.channels.append(channels)
        self.sizes.append(sizes)
        self.size += len(records)


class BagWriter:
    """A rosbag2-compatible MCAP file, which appears at ``path`` only once closed successfully.

    Use as a context manager: on an exception inside the ``with`` block nothing is written.
    """

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        compression: str = DEFAULT_COMPRESSION,
        chunk_size: int = 1024 * 1024,
    ):
        self.path = Path(path)
        if compression not in _COMPRESSIONS:
            raise BagError(self.path, f"unknown compression {compression!r} (zstd, lz4 or none)")
        module = _COMPRESSIONS[compression]
        if module is not None and importlib.util.find_spec(module) is None:
            raise BagError(self.path, str(UnsupportedCompressionError(module)))
        if self.path.is_dir():
            raise BagError(self.path, "is a directory; give the .mcap file to write")
        self._temporary = self.path.with_name(f".{self.path.name}.{uuid.uuid4().hex[:8]}.part")
        try:
            self._stream = self._temporary.open("xb")
        except OSError as exc:
            raise BagError(self.path, f"cannot create ({exc.strerror})") from None
        self._chunk_compression = "" if compression == "none" else compression  # as chunk records name it
        self._chunk_size = chunk_size
        self._schemas: dict[str, Schema] = {}
        self._channels: list[Channel] = []
        self._topics: dict[str, _Topic] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._channel_counts: dict[int, int] = {}
        self._open = _OpenChunk()
        self._loose = _OpenChunk()  # single messages of write(), joined into one part when needed
        self._first_ns = _TIME_LIMIT - 1  # what rosbag2 writes as the start of an empty bag
        self._last_ns = 0
        self._stream.write(MAGIC)
        self._put(Header(profile="ros2", library=LIBRARY))

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self._discard()

    def write(
        self,
        topic: str,
        type_name: str,
        data: bytes,
        log_time_ns: int,
        publish_time_ns: int | None = None,
    ) -> None:
        """Add one CDR-serialized message; publish time defaults to the log time."""
        self._check_open()
        publish_time_ns = log_time_ns if publish_time_ns is None else publish_time_ns
        for stamp in (log_time_ns, publish_time_ns):
            if not isinstance(stamp, int) or not 0 <= stamp < _TIME_LIMIT:
                raise BagError(self.path, f"{topic}: invalid timestamp {stamp!r} (need int ns)")
        entry = self._topic(topic, type_name)
        record = MESSAGE_HEAD.pack(MESSAGE_OPCODE, HEAD_SIZE - 9 + len(data), entry.channel_id, entry.message_count,
                                   log_time_ns, publish_time_ns) + bytes(data)
        self._loose.add(record, log_time_ns, entry.channel_id, len(record))
        entry.message_count += 1
        self._first_ns = min(self._first_ns, log_time_ns)
        self._last_ns = max(self._last_ns, log_time_ns)
        if self._open.size + self._loose.size > self._chunk_size:
            self._finish_chunk()

    def write_message(
        self, topic: str, message: Any, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Serialize a ROS 2 message object and add it."""
        try:
            type_name = type_name_of(message)
        except ValueError as exc:
            raise BagError(self.path, f"{topic}: {exc}") from None
        self.write(topic, type_name, serialize_message(message), log_time_ns, publish_time_ns)

    def write_block(self, block: MessageBlock) -> None:
        """Add the messages of a block, in its order, as write() would one by one (their data and
        publish times unchanged, channels and sequence numbers this file's)."""
        self._check_open()
        if not len(block):
            return
        late = np.flatnonzero((block.log_time_ns < 0) | (block.records[block.offsets + PUBLISH_TIME_AT + 7] >= 0x80))
        if len(late):  # a time of 2**63 ns or later (the int64 log times are negative then)
            head = heads(block.records, block.offsets[late[:1]])
            stamp = next(int(t) for t in (head["log_time"][0], head["publish_time"][0]) if t >= _TIME_LIMIT)
            raise BagError(self.path, f"{block.topics[block.topic[late[0]]]}: invalid timestamp {stamp} (need int ns)")
        channel_of = np.zeros(len(block.topics), dtype=np.int64)
        sequence = np.empty(len(block), dtype=np.int64)
        for topic in distinct(block.topic):
            entry = self._topic(block.topics[topic], block.type_names[topic])
            rows = np.flatnonzero(block.topic == topic)
            channel_of[topic] = entry.channel_id
            sequence[rows] = entry.message_count + np.arange(len(rows))
            entry.message_count += len(rows)
        packed = block.packed()
        channels = channel_of[packed.topic]
        self._first_ns = min(self._first_ns, int(packed.log_time_ns.min()))
        self._last_ns = max(self._last_ns, int(packed.log_time_ns.max()))
        if self._copied(packed, channels, sequence):
            return
        self._join_loose()
        records, offsets = packed.records.copy(), packed.offsets
        records[offsets[:, None] + np.arange(CHANNEL_AT, CHANNEL_AT + 2)] = channels.astype("<u2").view(np.uint8).reshape(-1, 2)
        records[offsets[:, None] + np.arange(SEQUENCE_AT, SEQUENCE_AT + 4)] = (
            sequence.astype("<u4").view(np.uint8).reshape(-1, 4))
        ends = np.cumsum(packed.sizes)
        done = 0  # messages of the block in chunks
        while done < len(packed):
            # a chunk closes after the message that takes it past chunk_size, as mcap's writer does
            base = int(ends[done - 1]) if done else 0
            over = int(np.searchsorted(ends, base + self._chunk_size - self._open.size, side="right"))
            stop = min(over + 1, len(packed))
            self._open.add(records[base:int(ends[stop - 1])], packed.log_time_ns[done:stop], channels[done:stop],
                           packed.sizes[done:stop])
            done = stop
            if self._open.size > self._chunk_size:
                self._finish_chunk()

    def _copied(self, block: MessageBlock, channels: np.ndarray, sequence: np.ndarray) -> bool:
        """Write the block's chunk record as it is, if it has one that is exactly what this writer
        would write for it (compression, channel ids, sequence numbers, time range); whether done."""
        head = None if block.chunk is None else chunk_head(block.chunk)
        if head is None or head.compression.decode() != self._chunk_compression or (
                head.message_start_time, head.message_end_time) != (block.log_time_ns.min(), block.log_time_ns.max()):
            return False
        fields = heads(block.records, block.offsets)
        if not (np.array_equal(fields["channel"], channels) and np.array_equal(fields["sequence"], sequence)):
            return False
        self._finish_chunk()  # anything before it, in its own chunk
        self._put_chunk(block.chunk, head, block.log_time_ns, channels, block.offsets)
        return True

    def close(self) -> None:
        """Write the summary and the rosbag2 metadata record, then move the file into place."""
        if self._stream.closed:
            return
        try:
            self._finish_chunk()
            self._finish()
            self._stream.close()
            os.replace(self._temporary, self.path)
        except BaseException:
            self._discard()
            raise

    def _check_open(self) -> None:
        if self._stream.closed:
            raise BagError(self.path, "the writer is already closed")

    def _discard(self) -> None:
        self._stream.close()
        self._temporary.unlink(missing_ok=True)

    def _put(self, *records) -> int:
        """Write records (mcap record objects or bytes); returns the offset of the first."""
        offset = self._stream.tell()
        builder = RecordBuilder()
        for record in records:
            if isinstance(record, bytes):
                builder.write(record)
            else:
                record.write(builder)
        self._stream.write(builder.end())
        return offset

    def _join_loose(self) -> None:
        """The single messages written so far as one part of the open chunk."""
        loose = self._loose
        if loose.parts:
            self._open.add(np.frombuffer(b"".join(loose.parts), dtype=np.uint8), np.array(loose.log_times),
                           np.array(loose.channels), np.array(loose.sizes))
            self._loose = _OpenChunk()

    def _finish_chunk(self) -> None:
        """Write the open chunk (if it has messages), its message indexes and its chunk index."""
        self._join_loose()
        chunk, self._open = self._open, _OpenChunk()
        if not chunk.parts:
            return
        records = b"".join(part.data if isinstance(part, np.ndarray) else part for part in chunk.parts)
        log_times, channels, sizes = (np.concatenate(values).astype(np.int64)
                                      for values in (chunk.log_times, chunk.channels, chunk.sizes))
        if self._chunk_compression == "zstd":
            import zstandard

            data = zstandard.ZstdCompressor(level=3).compress(records)
        elif self._chunk_compression == "lz4":
            import lz4.frame

            data = lz4.frame.compress(records)
        else:
            data = records
        builder = RecordBuilder()
        Chunk(compression=self._chunk_compression, data=data, message_start_time=int(log_times.min()),
              message_end_time=int(log_times.max()), uncompressed_crc=zlib.crc32(records),
              uncompressed_size=len(records)).write(builder)
        record = builder.end()
        self._put_chunk(record, chunk_head(record), log_times, channels, np.cumsum(sizes) - sizes)

    def _put_chunk(self, record: bytes, head: ChunkHead, log_times: np.ndarray, channels: np.ndarray,
                   offsets: np.ndarray) -> None:
        """Write a chunk record, the message indexes of its messages (log times, channel ids and
        record offsets) and keep its chunk index."""
        start = self._stream.tell()
        self._stream.write(record)
        indexes_start = self._stream.tell()
        index_offsets, indexes = {}, []
        for channel in distinct(channels):
            rows = channels == channel
            entries = np.column_stack((log_times[rows], offsets[rows])).astype("<u8").tobytes()
            index_offsets[channel] = indexes_start + sum(map(len, indexes))
            indexes.append(_MESSAGE_INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + len(entries), channel, len(entries))
                           + entries)
            self._channel_counts[channel] = self._channel_counts.get(channel, 0) + int(rows.sum())
        self._stream.write(b"".join(indexes))
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=head.message_start_time, message_end_time=head.message_end_time,
            chunk_start_offset=start, chunk_length=len(record), message_index_offsets=index_offsets,
            message_index_length=self._stream.tell() - indexes_start, compression=head.compression.decode(),
            compressed_size=head.data_size, uncompressed_size=head.uncompressed_size))

    def _finish(self) -> None:
        """The rosbag2 metadata record, then the summary section and footer (as mcap's writer lays
        them out: schemas, channels, statistics, chunk indexes, attachment and metadata indexes,
        summary offsets)."""
        metadata = Metadata(name="rosbag2", metadata={"serialized_metadata": self._rosbag2_metadata()})
        metadata_start = self._put(metadata)
        metadata_index = MetadataIndex(offset=metadata_start, length=self._stream.tell() - metadata_start,
                                       name="rosbag2")
        self._put(DataEnd(0))
        counts = self._channel_counts
        statistics = Statistics(
            message_count=sum(counts.values()), schema_count=len(self._schemas), channel_count=len(self._channels),
            attachment_count=0, metadata_count=1, chunk_count=len(self._chunk_indexes),
            message_start_time=min((i.message_start_time for i in self._chunk_indexes), default=0),
            message_end_time=max((i.message_end_time for i in self._chunk_indexes), default=0),
            channel_message_counts=counts)
        groups = [(Opcode.SCHEMA, list(self._schemas.values())), (Opcode.CHANNEL, self._channels),
                  (Opcode.STATISTICS, [statistics]), (Opcode.CHUNK_INDEX, self._chunk_indexes),
                  (Opcode.ATTACHMENT_INDEX, []), (Opcode.METADATA_INDEX, [metadata_index])]
        summary_start = self._stream.tell()
        builder, offsets = RecordBuilder(), []
        for opcode, records in groups:
            group_start = builder.count
            for record in records:
                record.write(builder)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + group_start,
                                         group_length=builder.count - group_start))
        offsets_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = builder.end()
        footer_head = struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start, offsets_start)
        self._stream.write(summary)
        self._put(Footer(summary_start=summary_start, summary_offset_start=offsets_start,
                         summary_crc=zlib.crc32(footer_head, zlib.crc32(summary))))
        self._stream.write(MAGIC)

    def _topic(self, topic: str, type_name: str) -> _Topic:
        """The channel of a topic, registering it and its schema on first use."""
        try:
            type_name = normalize_type_name(type_name)
        except ValueError as exc:
            raise BagError(self.path, f"{topic}: {exc}") from None
        entry = self._topics.get(topic)
        if entry is not None:
            if entry.type_name != type_name:
                raise BagError(self.path, f"{topic} has type {entry.type_name}, not {type_name}")
            return entry
        if not topic:
            raise BagError(self.path, "empty topic name")
        schema = self._schemas.get(type_name)
        if schema is None:
            try:
                definition = message_definition(type_name)
            except LookupError as exc:
                raise BagError(self.path, f"{topic}: {exc}") from None
            schema = self._schemas[type_name] = Schema(id=len(self._schemas) + 1, name=type_name,
                                                       encoding="ros2msg", data=definition.encode())
            self._put(schema)
        channel = Channel(id=len(self._channels) + 1, topic=topic, message_encoding="cdr", schema_id=schema.id,
                          metadata={"offered_qos_profiles": OFFERED_QOS_PROFILES, "topic_type_hash": ""})
        self._channels.append(channel)
        self._put(channel)
        entry = self._topics[topic] = _Topic(channel.id, type_name)
        return entry

    def _rosbag2_metadata(self) -> str:
        """The bag metadata YAML rosbag2 stores in the file's "rosbag2" metadata record."""
        count = sum(entry.message_count for entry in self._topics.values())
        start = {"nanoseconds_since_epoch": self._first_ns}
        duration = {"nanoseconds": max(self._last_ns - self._first_ns, 0)}
        return _dump_yaml(
            {
                "version": METADATA_VERSION,
                "storage_identifier": "mcap",
                "duration": duration,
                "starting_time": start,
                "message_count": count,
                "topics_with_message_count": [
                    {
                        "topic_metadata": {
                            "name": topic,
                            "type": entry.type_name,
                            "serialization_format": "cdr",
                            "offered_qos_profiles": [OFFERED_QOS],
                            "type_description_hash": "",
                        },
                        "message_count": entry.message_count,
                    }
                    for topic, entry in self._topics.items()
                ],
                "compression_format": "",
                "compression_mode": "",
                "relative_file_paths": [self.path.name],
                "files": [
                    {
                        "path": self.path.name,
                        "starting_time": start,
                        "duration": duration,
                        "message_count": count,
                    }
                ],
                "custom_data": None,
                "ros_distro": "jazzy",
            }
        )
