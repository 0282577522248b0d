"""CDR (little endian, XCDR1) of the few message types the tools write and read, without rclpy.

rclpy's serializer leaves padding bytes uninitialised, so the same message can serialize to
different bytes; these write zero padding. Reading skips building message objects (faster).
"""
from __future__ import annotations

import functools
import struct

import numpy as np

from ..bag.block import distinct
from ..estimator import NS

_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR little endian, no options


class _Buffer:
    """CDR body after the encapsulation header; alignment is relative to the body start."""

    def __init__(self):
        self.data = bytearray()

    def align(self, size: int) -> None:
        self.data += b"\0" * (-len(self.data) % size)

    def pack(self, fmt: str, *values, alignment: int = 4) -> None:
        self.align(alignment)
        self.data += struct.pack("<" + fmt, *values)

    def string(self, text: str) -> None:
        raw = text.encode()
        self.pack("I", len(raw) + 1)
        self.data += raw + b"\0"

    def header(self, stamp_ns: int, frame_id: str) -> None:
        self.pack("iI", *divmod(stamp_ns, NS))
        self.string(frame_id)

    def doubles(self, values) -> None:
        self.pack("I", len(values))
        if values:
            self.pack(f"{len(values)}d", *values, alignment=8)

    def bytes(self) -> bytes:
        return _ENCAPSULATION + bytes(self.data)


@functools.lru_cache(maxsize=64)
def _stamped_six_layout(frame_id: str) -> tuple[struct.Struct, bytes]:
    """The packing of header + six float64 for one frame_id, and its NUL-terminated bytes."""
    raw = frame_id.encode() + b"\0"
    padding = -(12 + len(raw)) % 8  # the doubles are 8-aligned
    return struct.Struct(f"<4siII{len(raw)}s{padding}x6d"), raw


def stamped_six(stamp_ns: int, frame_id: str, values) -> bytes:
    """A header then six float64: geometry_msgs TwistStamped (linear, angular) or WrenchStamped
    (force, torque)."""
    layout, raw = _stamped_six_layout(frame_id)
    sec, nanosec = divmod(stamp_ns, NS)
    return layout.pack(_ENCAPSULATION, sec, nanosec, len(raw), raw, *values)


def joint_state(stamp_ns: int, names, position=(), velocity=(), effort=(), frame_id: str = "") -> bytes:
    """sensor_msgs/msg/JointState: names, then position (rad), velocity (rad/s), effort (N m)."""
    buffer = _Buffer()
    buffer.header(stamp_ns, frame_id)
    buffer.pack("I", len(names))
    for name in names:
        buffer.string(name)
    for values in (position, velocity, effort):
        buffer.doubles(list(values))
    return buffer.bytes()


class _Cursor:
    """Reads a little-endian CDR body; raises ValueError on anything malformed.

    values: the byte ranges (in data, encapsulation included) read as stamps or float64 arrays,
    which can differ between messages of one layout."""

    def __init__(self, data: bytes):
        if data[:2] != b"\x00\x01":
            raise ValueError("not little-endian plain CDR")
        self.data, self.position = memoryview(data)[4:], 0
        self.values: list[tuple[int, int]] = []

    def unpack(self, fmt: str, alignment: int = 4, value: bool = False):
        self.position += -self.position % alignment
        values = struct.unpack_from("<" + fmt, self.data, self.position)
        start, self.position = self.position, self.position + struct.calcsize("<" + fmt)
        if value:
            self.values.append((4 + start, 4 + self.position))
        return values

    def string(self) -> str:
        (length,) = self.unpack("I")
        if length == 0 or self.position + length > len(self.data):
            raise ValueError("bad string length")
        text = bytes(self.data[self.position:self.position + length - 1]).decode()
        self.position += length
        return text

    def doubles(self) -> tuple[float, ...]:
        (count,) = self.unpack("I")
        return self.unpack(f"{count}d", alignment=8, value=True) if count else ()

    def skip_header(self) -> None:
        self.unpack("iI", value=True)
        self.string()


def _joint_state(data: bytes) -> tuple[list[str], tuple[float, ...], int, _Cursor]:
    """(name, velocity, offset of velocity in data, the cursor that read them)."""
    try:
        cursor = _Cursor(data)
        cursor.skip_header()
        (count,) = cursor.unpack("I")
        if count > len(data):
            raise ValueError("bad name count")
        names = [cursor.string() for _ in range(count)]
        cursor.doubles()  # position
        velocity = cursor.doubles()
        velocity_at = cursor.values[-1][0] if velocity else 0
        cursor.doubles()  # effort
        return names, velocity, velocity_at, cursor
    except (struct.error, UnicodeDecodeError) as exc:
        raise ValueError(str(exc)) from None


def _stamped_six(data: bytes) -> tuple[tuple[float, ...], _Cursor]:
    try:
        cursor = _Cursor(data)
        cursor.skip_header()
        return cursor.unpack("6d", alignment=8, value=True), cursor
    except (struct.error, UnicodeDecodeError) as exc:
        raise ValueError(str(exc)) from None


def read_joint_state(data: bytes) -> tuple[list[str], tuple[float, ...]]:
    """(name, velocity) of sensor_msgs/msg/JointState CDR bytes; ValueError if malformed."""
    names, velocity, _, _ = _joint_state(data)
    return names, velocity


def read_stamped_six(data: bytes) -> tuple[float, ...]:
    """The six float64 after the header of TwistStamped / WrenchStamped CDR bytes."""
    return _stamped_six(data)[0]


def _alike(records: np.ndarray, offsets: np.ndarray, sizes: np.ndarray, read):
    """Messages (bytes records[offsets[i]:offsets[i] + sizes[i]]) laid out like the first message
    of their size, per size: (rows of that size, their bytes (R, size), which are alike (R,),
    what read(bytes of the first) returns). read returns a tuple ending with its cursor; alike:
    equal bytes but in the cursor's value ranges (stamps, float64 arrays), so read() would walk
    them the same way. A first message read() rejects (ValueError) leaves its size out."""
    for size in distinct(sizes):
        rows = np.flatnonzero(sizes == size)
        matrix = _rows_of(records, offsets[rows], size)
        try:
            result = read(matrix[0].tobytes())
        except ValueError:
            continue
        alike = np.ones(len(rows), dtype=bool)
        start = 0
        for stop, after in [*result[-1].values, (size, size)]:
            if stop > start:
                alike &= np.all(matrix[:, start:stop] == matrix[0, start:stop], axis=1)
            start = after
        yield rows, matrix, alike, result


def _rows_of(records: np.ndarray, offsets: np.ndarray, size: int) -> np.ndarray:
    """(R, size) bytes at offsets: a strided view if the offsets are evenly spaced, else a copy."""
    if len(offsets) > 1:
        step = int(offsets[1] - offsets[0])
        if step > 0 and np.all(np.diff(offsets) == step):
            return np.lib.stride_tricks.as_strided(records[int(offsets[0]):], shape=(len(offsets), size),
                                                   strides=(step, 1), writeable=False)
    return np.lib.stride_tricks.sliding_window_view(records, size)[offsets]


def _float64s(matrix: np.ndarray, start: int, count: int) -> np.ndarray:
    """(R, count) float64 at byte start of each row of matrix."""
    return np.ascontiguousarray(matrix[:, start:start + 8 * count]).view("<f8")


def joint_velocities(records: np.ndarray, offsets: np.ndarray, sizes: np.ndarray, joint: str):
    """(velocity (N,), read (N,) bool) of JointState messages: velocity[name.index(joint)], as
    read_joint_state gives it, where read; messages of another layout, or whose name lacks the
    joint or whose velocity is too short, are left unread (read False) to be decoded singly."""
    velocity, read = np.full(len(offsets), np.nan), np.zeros(len(offsets), dtype=bool)
    for rows, matrix, alike, (names, values, velocity_at, _) in _alike(records, offsets, sizes, _joint_state):
        if joint in names and names.index(joint) < len(values):
            velocity[rows[alike]] = _float64s(matrix, velocity_at + 8 * names.index(joint), 1)[alike, 0]
            read[rows[alike]] = True
    return velocity, read


def stamped_six_values(records: np.ndarray, offsets: np.ndarray, sizes: np.ndarray):
    """(values (N, 6), read (N,) bool): the six float64 of TwistStamped / WrenchStamped messages
    as read_stamped_six gives them, where read (others: another layout, decode them singly)."""
    values, read = np.full((len(offsets), 6), np.nan), np.zeros(len(offsets), dtype=bool)
    for rows, matrix, alike, (_, cursor) in _alike(records, offsets, sizes, _stamped_six):
        values[rows[alike]] = _float64s(matrix, cursor.values[-1][0], 6)[alike]
        read[rows[alike]] = True
    return values, read


def stamped_six_rows(stamps_ns: np.ndarray, frame_id: str, values: np.ndarray) -> np.ndarray:
    """stamped_six() of each stamp (T,) and values row (T, 6), as the rows of a (T, size) uint8 array."""
    layout, raw = _stamped_six_layout(frame_id)
    sec, nanosec = np.divmod(np.asarray(stamps_ns, dtype=np.int64), NS)
    rows = np.zeros((len(sec), layout.size), dtype=np.uint8)
    head = np.frombuffer(layout.pack(_ENCAPSULATION, 0, 0, len(raw), raw, *[0.0] * 6), dtype=np.uint8)
    rows[:] = head
    rows[:, 4:8] = sec.astype("<i4").view(np.uint8).reshape(-1, 4)
    rows[:, 8:12] = nanosec.astype("<u4").view(np.uint8).reshape(-1, 4)
    rows[:, layout.size - 48:] = np.ascontiguousarray(values, dtype="<f8").view(np.uint8).reshape(-1, 48)
    return rows
