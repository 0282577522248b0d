"""Write rosbag2-compatible MCAP files, the way rosbag2 (Jazzy) records them.

Message records, message indexes and chunks are assembled here with NumPy, so that a block of
messages costs array operations, not Python objects per message; every other record (header,
schemas, channels, chunk records, statistics, summary, footer) is mcap's record class,
serialised by the library.
Guide: doc/offline.md.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import os
import uuid
import zlib
from pathlib import Path
from typing import Any

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.exceptions import UnsupportedCompressionError
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Message,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

from ..errors import output_path_problem
from .block import (
    HEAD,
    MAGIC,
    MESSAGE_INDEX_HEAD,
    RECORD_PREFIX,
    MessageBlock,
    distinct,
    from_messages,
    heads,
)
from .errors import BagError
from .typesupport import message_definition, normalize_type_name, type_hash, type_name_of

# name -> the module compressing it
COMPRESSIONS = {"zstd": "zstandard", "lz4": "lz4.frame", "none": None}
ZSTD_LEVEL = 1  # the mcap C++ writer's default, which rosbag2 records with
DEFAULT_COMPRESSION = "zstd" if importlib.util.find_spec("zstandard") else "none"
LIBRARY = "lugre_tire_ros"
METADATA_VERSION = 9  # rosbag2 Jazzy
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


#: Channel metadata "offered_qos_profiles". YAML is written as JSON (flow style, which rosbag2's
#: yaml-cpp reads): no PyYAML import in a replay.
OFFERED_QOS_PROFILES = json.dumps([OFFERED_QOS])


def _serialised(*records) -> bytes:
    builder = RecordBuilder()
    for record in records:
        record.write(builder)
    return builder.end()


class BagWriter:
    """A rosbag2-compatible MCAP file, which appears at ``path`` only once closed successfully.

    Messages go into chunks in the order written (write them in log-time order for chunks that
    do not overlap in time). Use as a context manager: on an exception inside the ``with`` block
    nothing is written."""

    def __init__(
        self,
        path: str | os.PathLike,
        *,
        compression: str = DEFAULT_COMPRESSION,
        chunk_size: int = 1024 * 1024,
    ):
        self.path = Path(path)
        if compression not in COMPRESSIONS:
            raise BagError(self.path, f"unknown compression {compression!r} (zstd, lz4 or none)")
        try:
            module = COMPRESSIONS[compression] and importlib.import_module(
                COMPRESSIONS[compression]
            )
            self._compress = (
                module.ZstdCompressor(level=ZSTD_LEVEL).compress
                if compression == "zstd"
                else (module and module.compress)
            )
        except ImportError:
            raise BagError(
                self.path, str(UnsupportedCompressionError(COMPRESSIONS[compression]))
            ) from None
        problem = output_path_problem(path)
        if problem:
            raise BagError(path, problem)
        self._temporary = self.path.with_name(f".{self.path.name}.{uuid.uuid4().hex[:8]}.part")
        try:
            self._stream = self._temporary.open("xb")  # the umask's mode, as every output
        except OSError as exc:
            raise BagError(self.path, f"cannot create ({exc.strerror})") from None
        # as chunk records name it
        self._compression = "" if compression == "none" else compression
        self._chunk_size = chunk_size
        self._schemas: dict[str, Schema] = {}
        self._channels: dict[str, Channel] = {}  # by topic
        self._type_names: dict[str, str] = {}  # of each topic
        self._sequences: dict[int, int] = {}  # messages so far, by channel id
        self._chunk_indexes: list[ChunkIndex] = []
        # of the open chunk: records, then their log times, channel ids, sizes
        self._parts: list[tuple] = []
        self._part_bytes = 0
        self._stream.write(MAGIC + _serialised(Header(profile="ros2", library=LIBRARY)))

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *_: object) -> None:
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
    ):
        """Add one CDR-serialized message; publish time defaults to the log time."""
        publish_time_ns = log_time_ns if publish_time_ns is None else publish_time_ns
        for stamp in (log_time_ns, publish_time_ns):
            if not isinstance(stamp, int) or not 0 <= stamp < _TIME_LIMIT:
                raise BagError(self.path, f"{topic}: invalid timestamp {stamp!r} (need int ns)")
        message = Message(
            channel_id=0,
            sequence=0,
            log_time=log_time_ns,
            publish_time=publish_time_ns,
            data=bytes(data),
        )
        self.write_block(
            from_messages([message], [topic], [type_name], np.zeros(1, dtype=np.int64))
        )

    def write_message(
        self, topic: str, message: Any, log_time_ns: int, publish_time_ns: int | None = None
    ) -> None:
        """Serialize a ROS 2 message object and add it."""
        from rclpy.serialization import serialize_message

        try:
            type_name = type_name_of(message)
        except ValueError as exc:
            raise BagError(self.path, f"{topic}: {exc}") from None
        self.write(topic, type_name, serialize_message(message), log_time_ns, publish_time_ns)

    def write_block(self, block: MessageBlock) -> None:
        """Add the messages of a block, in its order, as write() would one by one (their data and
        publish times unchanged, channels and sequence numbers this file's)."""
        if self._stream.closed:
            raise BagError(self.path, "the writer is already closed")
        if not len(block):
            return
        block = block.packed()
        head = heads(block.records, block.offsets)
        late = np.flatnonzero(
            (head["log_time"] >= _TIME_LIMIT) | (head["publish_time"] >= _TIME_LIMIT)
        )
        if len(late):
            stamp = max(int(head["log_time"][late[0]]), int(head["publish_time"][late[0]]))
            raise BagError(
                self.path,
                f"{block.topics[block.topic[late[0]]]}: invalid timestamp {stamp} (need int ns)",
            )
        for topic in distinct(block.topic):
            channel = self._channel(block.topics[topic], block.type_names[topic])
            rows = np.flatnonzero(block.topic == topic)
            head["channel_id"][rows] = channel.id
            head["sequence"][rows] = self._sequences[channel.id] + np.arange(len(rows))
            self._sequences[channel.id] += len(rows)
        records = block.records.copy()
        np.lib.stride_tricks.sliding_window_view(records, HEAD.itemsize, writeable=True)[
            block.offsets
        ] = head.view(np.uint8).reshape(len(head), HEAD.itemsize)
        ends, done = np.cumsum(block.sizes), 0  # done: messages of the block in chunks
        while done < len(block):
            # a chunk closes after the message that takes it past chunk_size, as mcap's writer does
            base = int(ends[done - 1]) if done else 0
            stop = min(
                int(
                    np.searchsorted(ends, base + self._chunk_size - self._part_bytes, side="right")
                )
                + 1,
                len(block),
            )
            self._parts.append(
                (
                    records[base : int(ends[stop - 1])].tobytes(),
                    block.log_time_ns[done:stop],
                    head["channel_id"][done:stop],
                    block.sizes[done:stop],
                )
            )
            self._part_bytes += int(ends[stop - 1]) - base
            if self._part_bytes > self._chunk_size:
                self._finish_chunk()
            done = stop

    def close(self) -> None:
        """Write the summary and the rosbag2 metadata record, then move the file into place."""
        if self._stream.closed:
            return
        try:
            self._finish_chunk()
            self._finish()
            self._stream.close()
            os.replace(self._temporary, self.path)
        except BaseException as exc:
            self._discard()
            if isinstance(exc, OSError):
                raise BagError(self.path, f"cannot write ({exc.strerror})") from None
            raise

    def _discard(self) -> None:
        self._stream.close()
        self._temporary.unlink(missing_ok=True)

    def _finish_chunk(self) -> None:
        """Write the open chunk (if it has messages), then its message indexes; keep its chunk
        index."""
        if not self._parts:
            return
        records, *columns = zip(*self._parts)
        records = b"".join(records)
        log_times, channels, sizes = (
            np.concatenate(column).astype(np.int64) for column in columns
        )
        self._parts, self._part_bytes = [], 0
        data = self._compress(records) if self._compress else records
        first, last = int(log_times.min()), int(log_times.max())
        chunk = _serialised(
            Chunk(
                compression=self._compression,
                data=data,
                message_start_time=first,
                message_end_time=last,
                uncompressed_crc=zlib.crc32(records),
                uncompressed_size=len(records),
            )
        )
        start = self._stream.tell()
        offsets, indexes, index_offsets = np.cumsum(sizes) - sizes, [], {}
        for channel in distinct(channels):
            rows = channels == channel
            entries = np.column_stack((log_times[rows], offsets[rows])).astype("<u8").tobytes()
            index_offsets[channel] = start + len(chunk) + sum(map(len, indexes))
            head = MESSAGE_INDEX_HEAD.pack(
                Opcode.MESSAGE_INDEX,
                MESSAGE_INDEX_HEAD.size - RECORD_PREFIX + len(entries),
                channel,
                len(entries),
            )
            indexes.append(head + entries)
        self._stream.write(chunk + b"".join(indexes))
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=first,
                message_end_time=last,
                chunk_start_offset=start,
                chunk_length=len(chunk),
                message_index_offsets=index_offsets,
                message_index_length=sum(map(len, indexes)),
                compression=self._compression,
                compressed_size=len(data),
                uncompressed_size=len(records),
            )
        )

    def _finish(self) -> None:
        """The rosbag2 metadata record, then the summary section and footer (as mcap's
        writer lays them out: schemas, channels, statistics, chunk indexes, metadata index,
        summary offsets)."""
        metadata = _serialised(
            Metadata(name="rosbag2", metadata={"serialized_metadata": self._rosbag2_metadata()})
        )
        metadata_index = MetadataIndex(
            offset=self._stream.tell(), length=len(metadata), name="rosbag2"
        )
        self._stream.write(metadata + _serialised(DataEnd(0)))
        indexes = self._chunk_indexes
        counts = {channel: count for channel, count in self._sequences.items() if count}
        statistics = Statistics(
            message_count=sum(counts.values()),
            schema_count=len(self._schemas),
            channel_count=len(self._channels),
            attachment_count=0,
            metadata_count=1,
            chunk_count=len(indexes),
            message_start_time=min((index.message_start_time for index in indexes), default=0),
            message_end_time=max((index.message_end_time for index in indexes), default=0),
            channel_message_counts=counts,
        )
        groups = [
            (Opcode.SCHEMA, list(self._schemas.values())),
            (Opcode.CHANNEL, list(self._channels.values())),
            (Opcode.STATISTICS, [statistics]),
            (Opcode.CHUNK_INDEX, indexes),
            (Opcode.METADATA_INDEX, [metadata_index]),
        ]
        summary_start, summary, offsets = self._stream.tell(), b"", []
        for opcode, records in groups:
            group = _serialised(*records)
            offsets.append(
                SummaryOffset(
                    group_opcode=opcode,
                    group_start=summary_start + len(summary),
                    group_length=len(group),
                )
            )
            summary += group
        footer = Footer(
            summary_start=summary_start,
            summary_offset_start=summary_start + len(summary),
            summary_crc=0,
        )
        summary += _serialised(*offsets)
        # all up to the CRC itself
        footer.summary_crc = zlib.crc32(summary + _serialised(footer)[:-4])
        self._stream.write(summary + _serialised(footer) + MAGIC)

    def _channel(self, topic: str, type_name: str) -> Channel:
        """The channel of a topic, registering it and its schema on first use."""
        try:
            type_name = normalize_type_name(type_name)
        except ValueError as exc:
            raise BagError(self.path, f"{topic}: {exc}") from None
        channel = self._channels.get(topic)
        if channel is not None:
            if self._type_names[topic] != type_name:
                raise BagError(
                    self.path, f"{topic} has type {self._type_names[topic]}, not {type_name}"
                )
            return channel
        if not topic:
            raise BagError(self.path, "empty topic name")
        schema = self._schemas.get(type_name)
        if schema is None:
            try:
                definition = message_definition(type_name)
            except LookupError as exc:
                raise BagError(self.path, f"{topic}: {exc}") from None
            schema = Schema(
                id=len(self._schemas) + 1,
                name=type_name,
                encoding="ros2msg",
                data=definition.encode(),
            )
            self._schemas[type_name] = schema
            self._stream.write(_serialised(schema))
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding="cdr",
            schema_id=schema.id,
            metadata={
                "offered_qos_profiles": OFFERED_QOS_PROFILES,
                "topic_type_hash": type_hash(type_name),
            },
        )
        self._channels[topic], self._type_names[topic], self._sequences[channel.id] = (
            channel,
            type_name,
            0,
        )
        self._stream.write(_serialised(channel))
        return channel

    def _rosbag2_metadata(self) -> str:
        """The bag metadata YAML rosbag2 stores in the file's "rosbag2" metadata record."""
        counts = {topic: self._sequences[channel.id] for topic, channel in self._channels.items()}
        first = min(
            (index.message_start_time for index in self._chunk_indexes), default=_TIME_LIMIT - 1
        )
        last = max((index.message_end_time for index in self._chunk_indexes), default=0)
        start, duration = {"nanoseconds_since_epoch": first}, {"nanoseconds": max(last - first, 0)}
        return json.dumps(
            {
                "version": METADATA_VERSION,
                "storage_identifier": "mcap",
                "duration": duration,
                "starting_time": start,
                "message_count": sum(counts.values()),
                "topics_with_message_count": [
                    {
                        "topic_metadata": {
                            "name": topic,
                            "type": self._type_names[topic],
                            "serialization_format": "cdr",
                            "offered_qos_profiles": [OFFERED_QOS],
                            "type_description_hash": type_hash(self._type_names[topic]),
                        },
                        "message_count": count,
                    }
                    for topic, count in counts.items()
                ],
                "compression_format": "",
                "compression_mode": "",
                "relative_file_paths": [self.path.name],
                "files": [
                    {
                        "path": self.path.name,
                        "starting_time": start,
                        "duration": duration,
                        "message_count": sum(counts.values()),
                    }
                ],
                "custom_data": None,
                "ros_distro": "jazzy",
            }
        )
