"""Messages in columns: MCAP Message records in one byte buffer, with their topics and log times.

The reader yields a bag's messages as blocks and the writer takes them, so that a replay
handles messages in NumPy operations per block instead of Python objects per message."""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import Message

#: The head of an MCAP Message record (opcode, record length, then the fields of
#: mcap.records.Message before its data), as a packed little-endian dtype.
HEAD = np.dtype(
    [
        ("opcode", "u1"),
        ("length", "<u8"),
        ("channel_id", "<u2"),
        ("sequence", "<u4"),
        ("log_time", "<u8"),
        ("publish_time", "<u8"),
    ]
)
RECORD_PREFIX = 9  # opcode and length, before a record's content
#: The head of an MCAP MessageIndex record: opcode, record length, channel id, and the byte length
#: of the (log time, offset) u8 pairs that follow.
MESSAGE_INDEX_HEAD = struct.Struct("<BQHI")
#: An MCAP file's first and last bytes (mcap.writer.MCAP0_MAGIC, not imported: mcap.writer's import
#: of importlib.metadata would cost every replay tens of ms).
MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class BagMessage:
    """One serialized message of a bag."""

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    sequence: int


def distinct(values: np.ndarray) -> list[int]:
    """The distinct values, in order of first appearance (few expected)."""
    found = []
    while len(values):
        found.append(int(values[0]))
        values = values[values != values[0]]
    return found


@dataclass(frozen=True)
class MessageBlock:
    """Messages in order: record i is records[offsets[i]:offsets[i] + sizes[i]], on
    topics[topic[i]]."""

    topics: Sequence[str]  # topic names, which topic indexes
    type_names: Sequence[str]  # their message types
    topic: np.ndarray  # (N,) int64
    log_time_ns: np.ndarray  # (N,) int64
    offsets: np.ndarray  # (N,) int64
    sizes: np.ndarray  # (N,) int64: record size, head included
    records: np.ndarray  # uint8 buffer holding the records (and maybe other bytes between them)

    def __len__(self) -> int:
        return len(self.topic)

    @property
    def data_offsets(self) -> np.ndarray:
        return self.offsets + HEAD.itemsize

    @property
    def data_sizes(self) -> np.ndarray:
        return self.sizes - HEAD.itemsize

    def on(self, topic: str) -> np.ndarray:
        """The indices of the messages on a topic."""
        return np.flatnonzero(
            np.array([name == topic for name in self.topics], dtype=bool)[self.topic]
        )

    def packed(self) -> MessageBlock:
        """The same messages with their records back to back from the start of the buffer
        (this block if they are, else a copy)."""
        packed = np.array_equal(
            np.append(self.offsets, len(self.records)), np.cumsum(np.append(0, self.sizes))
        )
        return self if packed else self.take(np.arange(len(self)))

    def take(self, rows) -> MessageBlock:
        """The messages at rows (indices or a mask), with their records copied back to back: in
        one strided copy per record size where the sizes are few, else record by record."""
        offsets, sizes = self.offsets[rows], self.sizes[rows]
        starts, ordered = np.cumsum(sizes) - sizes, np.sort(sizes)
        kinds = (
            ordered[np.r_[True, ordered[1:] != ordered[:-1]]] if len(sizes) else sizes
        )  # np.unique imports numpy.ma
        if len(kinds) * 16 > len(sizes):
            buffer = memoryview(self.records)
            records = np.frombuffer(
                b"".join(
                    [
                        buffer[start : start + size]
                        for start, size in zip(offsets.tolist(), sizes.tolist())
                    ]
                ),
                dtype=np.uint8,
            )
        else:
            records, windows = (
                np.empty(int(sizes.sum()), dtype=np.uint8),
                np.lib.stride_tricks.sliding_window_view,
            )
            for size in kinds.tolist():
                records_of = sizes == size
                windows(records, size, writeable=True)[starts[records_of]] = windows(
                    self.records, size
                )[offsets[records_of]]
        return MessageBlock(
            self.topics,
            self.type_names,
            self.topic[rows],
            self.log_time_ns[rows],
            starts,
            sizes,
            records,
        )

    def rows(self, start: int, stop: int) -> MessageBlock:
        """Messages start..stop-1, sharing the buffer."""
        if (start, stop) == (0, len(self)):
            return self
        part = slice(start, stop)
        return MessageBlock(
            self.topics,
            self.type_names,
            self.topic[part],
            self.log_time_ns[part],
            self.offsets[part],
            self.sizes[part],
            self.records,
        )

    def messages(self) -> Iterator[BagMessage]:
        buffer, head = self.records.tobytes(), heads(self.records, self.offsets)
        for topic, log_ns, publish_ns, sequence, start, end in zip(
            self.topic.tolist(),
            self.log_time_ns.tolist(),
            head["publish_time"].tolist(),
            head["sequence"].tolist(),
            self.data_offsets.tolist(),
            (self.offsets + self.sizes).tolist(),
        ):
            yield BagMessage(
                self.topics[topic],
                self.type_names[topic],
                log_ns,
                publish_ns,
                buffer[start:end],
                sequence,
            )


def heads(records: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """The message record heads at offsets (each within records),
    a structured array (N,) of HEAD."""
    return np.lib.stride_tricks.sliding_window_view(records, HEAD.itemsize)[offsets].view(HEAD)[
        :, 0
    ]


def concatenate(blocks: Sequence[MessageBlock]) -> MessageBlock:
    """The messages of blocks one after the other, their records packed in one buffer, on one
    topic table: the blocks' (topic, type name) pairs in order of first appearance."""
    blocks = [block.packed() for block in blocks]
    pairs = list(
        dict.fromkeys(pair for block in blocks for pair in zip(block.topics, block.type_names))
    )
    number = {pair: i for i, pair in enumerate(pairs)}
    starts = np.cumsum([0] + [len(block.records) for block in blocks])
    return MessageBlock(
        [topic for topic, _ in pairs],
        [type_name for _, type_name in pairs],
        np.concatenate(
            [
                np.array([number[pair] for pair in zip(b.topics, b.type_names)], dtype=np.int64)[
                    b.topic
                ]
                for b in blocks
            ]
        ),
        np.concatenate([b.log_time_ns for b in blocks]),
        np.concatenate([b.offsets + start for b, start in zip(blocks, starts)]),
        np.concatenate([b.sizes for b in blocks]),
        np.concatenate([b.records for b in blocks]),
    )


def ordered(block: MessageBlock, key: np.ndarray) -> tuple[MessageBlock, np.ndarray]:
    """The block and key (N,) ordered by (log time, key): the same arrays where they are."""
    log_ns = block.log_time_ns
    if np.all((log_ns[1:] > log_ns[:-1]) | ((log_ns[1:] == log_ns[:-1]) & (key[1:] > key[:-1]))):
        return block, key
    order = np.lexsort((key, log_ns))
    return block.take(order), key[order]


def interleaved(first: MessageBlock, second: MessageBlock) -> MessageBlock:
    """The messages of two blocks, each in log-time order, in log-time order; at equal log
    times those of first come first."""
    joined = concatenate([first, second])
    return ordered(joined, np.arange(len(joined)))[0]


def from_messages(
    messages: Iterable[Message],
    topics: Sequence[str],
    type_names: Sequence[str],
    topic: np.ndarray,
) -> MessageBlock:
    """A block of mcap Message records; topic (N,): the topic index of each."""
    builder, offsets, log_times = RecordBuilder(), [], []
    for message in messages:
        offsets.append(builder.count)
        log_times.append(message.log_time)
        message.write(builder)
    records = np.frombuffer(builder.end(), dtype=np.uint8)
    offsets = np.array(offsets, dtype=np.int64)
    return MessageBlock(
        topics,
        type_names,
        topic,
        np.array(log_times, dtype=np.int64),
        offsets,
        np.diff(np.append(offsets, len(records))),
        records,
    )


def stacked(
    topics: Sequence[str],
    type_names: Sequence[str],
    log_time_ns: np.ndarray,
    data: Sequence[np.ndarray],
) -> MessageBlock:
    """One message on each of topics at each log time (T,), time after time and, at one time, in
    topic order; data[j] (T, size_j) uint8: the messages of topics[j]. Publish time = log time;
    channel ids and sequence numbers are left 0 (the writer sets them)."""
    count, parts = len(log_time_ns), []
    for matrix in data:
        head = np.zeros(count, dtype=HEAD)
        head["opcode"], head["length"] = (
            Opcode.MESSAGE,
            HEAD.itemsize - RECORD_PREFIX + matrix.shape[1],
        )
        head["log_time"] = head["publish_time"] = log_time_ns
        parts += [head.view(np.uint8).reshape(count, HEAD.itemsize), matrix]
    sizes = np.tile([HEAD.itemsize + matrix.shape[1] for matrix in data], count).astype(np.int64)
    return MessageBlock(
        topics,
        type_names,
        np.tile(np.arange(len(data)), count),
        np.repeat(log_time_ns, len(data)),
        np.cumsum(sizes) - sizes,
        sizes,
        np.hstack(parts).reshape(-1),
    )
