"""Messages in columns: MCAP Message records in one byte buffer, with their topics and log times.

The reader yields a bag's messages as blocks and the writer takes them, so a replay handles
messages in NumPy operations per block instead of Python objects per message.
"""
from __future__ import annotations

import struct
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

#: Message record head: opcode, record length, channel id, sequence, log time, publish time.
MESSAGE_HEAD = struct.Struct("<BQHIQQ")
HEAD_SIZE = MESSAGE_HEAD.size                     # 31 bytes, then the message data
MESSAGE_OPCODE, CHUNK_OPCODE = 0x05, 0x06
CHANNEL_AT, SEQUENCE_AT, PUBLISH_TIME_AT = 9, 11, 23   # field offsets in a record
#: Chunk record head: opcode, length, message start and end time, uncompressed size and CRC, compression length.
CHUNK_HEAD = struct.Struct("<BQQQQII")
HEAD = np.dtype([("opcode", "u1"), ("length", "<u8"), ("channel", "<u2"), ("sequence", "<u4"),
                 ("log_time", "<u8"), ("publish_time", "<u8")])  # MESSAGE_HEAD as a packed dtype


@dataclass(frozen=True)
class BagMessage:
    """One serialized message of a bag."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    sequence: int


def heads(records: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """The message record heads at offsets (each within records), as a structured array (N,) of
    fields opcode, length, channel, sequence, log_time, publish_time."""
    return np.lib.stride_tricks.sliding_window_view(records, HEAD_SIZE)[offsets].view(HEAD)[:, 0]


@dataclass(frozen=True)
class ChunkHead:
    """The fields of a chunk record before its data; data_at: offset of the compressed records."""

    message_start_time: int
    message_end_time: int
    uncompressed_size: int
    uncompressed_crc: int
    compression: bytes
    data_at: int
    data_size: int


def chunk_head(raw: bytes) -> ChunkHead | None:
    """The head of the chunk record at the start of raw (opcode and all), None unless it is one
    whose length fields agree with each other and with len(raw)."""
    if len(raw) < CHUNK_HEAD.size + 8:
        return None
    opcode, length, start, end, size, crc, name_length = CHUNK_HEAD.unpack_from(raw)
    name_end = CHUNK_HEAD.size + name_length
    if opcode != CHUNK_OPCODE or 9 + length != len(raw) or name_end + 8 > len(raw):
        return None
    (data_size,) = struct.unpack_from("<Q", raw, name_end)
    if name_end + 8 + data_size != len(raw):
        return None
    return ChunkHead(start, end, size, crc, bytes(raw[CHUNK_HEAD.size:name_end]), name_end + 8, data_size)


def distinct(values: np.ndarray) -> list[int]:
    """The distinct values, in order of first appearance (few expected)."""
    found = []
    while len(values):
        found.append(int(values[0]))
        values = values[values != values[0]]
    return found


def ranges(starts: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """The indices of the byte ranges [starts[i], starts[i] + sizes[i]), one after the other."""
    before = np.cumsum(sizes) - sizes
    return np.repeat(starts - before, sizes) + np.arange(int(sizes.sum()))


@dataclass(frozen=True)
class MessageBlock:
    """Messages in order: record i is records[offsets[i]:offsets[i] + sizes[i]], on topics[topic[i]]."""

    topics: Sequence[str]        # topic names of the bag, which topic indexes
    type_names: Sequence[str]    # their message types
    topic: np.ndarray            # (N,) int64
    log_time_ns: np.ndarray      # (N,) int64
    offsets: np.ndarray          # (N,) int64
    sizes: np.ndarray            # (N,) int64: record size, head included
    records: np.ndarray          # uint8 buffer holding the records (and maybe other bytes between them)
    chunk: bytes | None = None   # the MCAP chunk record whose records are exactly these, back to back

    def __len__(self) -> int:
        return len(self.topic)

    @property
    def data_offsets(self) -> np.ndarray:
        return self.offsets + HEAD_SIZE

    @property
    def data_sizes(self) -> np.ndarray:
        return self.sizes - HEAD_SIZE

    def packed(self) -> MessageBlock:
        """The same messages with their records back to back from the start of the buffer: this
        block or one with a buffer slice, if they already lie back to back, else a copy."""
        if not len(self):
            return self
        start, end = int(self.offsets[0]), int(self.offsets[-1] + self.sizes[-1])
        if not np.array_equal(self.offsets[1:], self.offsets[:-1] + self.sizes[:-1]):
            return self.take(np.arange(len(self)))
        if start == 0 and end == len(self.records):
            return self
        return MessageBlock(self.topics, self.type_names, self.topic, self.log_time_ns, self.offsets - start,
                            self.sizes, self.records[start:end])

    def take(self, rows) -> MessageBlock:
        """The messages at rows (indices or a mask), with their records copied back to back."""
        offsets, sizes = self.offsets[rows], self.sizes[rows]
        return MessageBlock(self.topics, self.type_names, self.topic[rows], self.log_time_ns[rows],
                            np.cumsum(sizes) - sizes, sizes, self.records[ranges(offsets, sizes)])

    def rows(self, start: int, stop: int) -> MessageBlock:
        """Messages start..stop-1, sharing the buffer."""
        if (start, stop) == (0, len(self)):
            return self
        part = slice(start, stop)
        return MessageBlock(self.topics, self.type_names, self.topic[part], self.log_time_ns[part],
                            self.offsets[part], self.sizes[part], self.records)

    def messages(self) -> Iterator[BagMessage]:
        buffer = self.records.tobytes()
        head = heads(self.records, self.offsets)
        publish, sequence = head["publish_time"].tolist(), head["sequence"].tolist()
        for topic, log_ns, publish_ns, seq, start, end in zip(
                self.topic.tolist(), self.log_time_ns.tolist(), publish, sequence,
                self.data_offsets.tolist(), (self.offsets + self.sizes).tolist()):
            yield BagMessage(self.topics[topic], self.type_names[topic], log_ns, publish_ns, buffer[start:end], seq)


def concatenate(blocks: Sequence[MessageBlock]) -> MessageBlock:
    """The messages of blocks one after the other (their records compacted into one buffer)."""
    blocks = [block.packed() for block in blocks]
    bases = np.cumsum([0] + [len(block.records) for block in blocks])
    first = blocks[0]
    return MessageBlock(first.topics, first.type_names, np.concatenate([b.topic for b in blocks]),
                        np.concatenate([b.log_time_ns for b in blocks]),
                        np.concatenate([b.offsets + base for b, base in zip(blocks, bases)]),
                        np.concatenate([b.sizes for b in blocks]), np.concatenate([b.records for b in blocks]))


def pack_messages(messages, topics: Sequence[str], type_names: Sequence[str], topic_of) -> MessageBlock:
    """A block of mcap Message records (objects with channel_id, sequence, log_time, publish_time,
    data); topic_of(channel_id) is the topic index."""
    parts, topic, log_times, sizes = [], [], [], []
    for message in messages:
        data = bytes(message.data)
        parts.append(MESSAGE_HEAD.pack(MESSAGE_OPCODE, HEAD_SIZE - 9 + len(data), message.channel_id,
                                       message.sequence, message.log_time, message.publish_time) + data)
        topic.append(topic_of(message.channel_id))
        log_times.append(message.log_time)
        sizes.append(HEAD_SIZE + len(data))
    sizes = np.array(sizes, dtype=np.int64)
    return MessageBlock(topics, type_names, np.array(topic, dtype=np.int64), np.array(log_times, dtype=np.int64),
                        np.cumsum(sizes) - sizes, sizes, np.frombuffer(b"".join(parts), dtype=np.uint8))


def stacked_block(topics: Sequence[str], type_names: Sequence[str], log_time_ns: np.ndarray,
                  data: Sequence[np.ndarray]) -> MessageBlock:
    """One message on each of topics at each log time (T,), time after time and, at one time, in
    topic order; data[j] (T, size_j) uint8: the messages of topics[j]. Publish time = log time;
    channel ids and sequence numbers are left 0 (the writer sets them)."""
    count = len(log_time_ns)
    parts = []
    for matrix in data:
        head = np.zeros(count, dtype=HEAD)
        head["opcode"], head["length"] = MESSAGE_OPCODE, HEAD_SIZE - 9 + matrix.shape[1]
        head["log_time"] = head["publish_time"] = log_time_ns
        parts += [head.view(np.uint8).reshape(count, HEAD_SIZE), matrix]
    sizes = np.tile([HEAD_SIZE + matrix.shape[1] for matrix in data], count).astype(np.int64)
    return MessageBlock(topics, type_names, np.tile(np.arange(len(data)), count), np.repeat(log_time_ns, len(data)),
                        np.cumsum(sizes) - sizes, sizes, np.hstack(parts).reshape(-1))
