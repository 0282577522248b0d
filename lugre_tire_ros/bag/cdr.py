"""CDR (XCDR1, little endian) of the fixed-layout messages, as NumPy structured dtypes.

A message's layout is fixed once its strings and sequence lengths are: a TwistStamped,
WrenchStamped or Imu of one frame_id, an Odometry of one frame_id and child_frame_id, a
JointState of one joint name and given position / velocity / effort lengths. Its dtype puts
every field at the offset CDR aligns it to (from the body, after the 4-byte encapsulation), so
that many messages encode or decode as one array. Padding is written as zeros (rclpy leaves it
uninitialised). A layout is read off a message's own bytes (layout_of), so that the bulk path
needs no rclpy; everything else goes through rclpy.serialization."""

from __future__ import annotations

import functools
import struct
from collections.abc import Callable

import numpy as np

from ..estimator import NS
from ..inputs import IMU, JOINT_STATE, ODOMETRY, TWIST, WRENCH
from .block import distinct

ENCAPSULATION = (0, 1, 0, 0)  # plain CDR, little endian
F8, U4 = np.dtype("<f8"), np.dtype("<u4")
VALUES = {  # the float64 fields after the header (and strings) of each fixed layout: name, length
    TWIST: [("linear", 3), ("angular", 3)],
    WRENCH: [("force", 3), ("torque", 3)],
    ODOMETRY: [
        ("position", 3),
        ("orientation", 4),
        ("pose_covariance", 36),
        ("linear", 3),
        ("angular", 3),
        ("twist_covariance", 36),
    ],
    IMU: [
        ("orientation", 4),
        ("orientation_covariance", 9),
        ("angular_velocity", 3),
        ("angular_velocity_covariance", 9),
        ("linear_acceleration", 3),
        ("linear_acceleration_covariance", 9),
    ],
}
JOINT_ARRAYS = ("position", "velocity", "effort")


def _string(name: str, text: str) -> list[tuple[str, np.dtype, object]]:
    raw = text.encode() + b"\0"
    return [(f"{name}_length", U4, len(raw)), (name, np.dtype(f"S{len(raw)}"), raw)]


@functools.lru_cache(maxsize=256)
def layout(
    type_name: str,
    frame_id: str = "",
    child_frame_id: str = "",
    joint: str = "",
    counts: tuple[int, int, int] = (0, 1, 0),
) -> np.ndarray:
    """The layout of a message type as a template: one zeroed message (a structured array of
    shape (1,)) with its fixed fields set (encapsulation, string lengths and bytes, sequence
    lengths). joint and counts (position, velocity, effort lengths): of a one-name JointState."""
    fields = [
        ("encapsulation", np.dtype("u1"), ENCAPSULATION),
        ("sec", np.dtype("<i4"), None),
        ("nanosec", U4, None),
        *_string("frame_id", frame_id),
    ]
    if type_name == JOINT_STATE:
        fields += [("name_count", U4, 1), *_string("name", joint)]
        for name, count in zip(JOINT_ARRAYS, counts):
            fields += [(f"{name}_count", U4, count)] + ([(name, F8, count)] if count else [])
    else:
        fields += _string("child_frame_id", child_frame_id) if type_name == ODOMETRY else []
        fields += [(name, F8, count) for name, count in VALUES[type_name]]
    names, formats, offsets, at = [], [], [], 0
    for name, base, value in fields:
        shape = (
            (value,) if base == F8 else (len(ENCAPSULATION),) if name == "encapsulation" else ()
        )
        at += -(at - len(ENCAPSULATION)) % (base.itemsize if base.kind in "iuf" else 1)
        names.append(name), formats.append((base, shape)), offsets.append(at)
        at += base.itemsize * int(np.prod(shape))
    template = np.zeros(
        1, np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": at})
    )
    for name, base, value in fields:
        if value is not None and base != F8:
            template[name] = value
    return template


def layout_of(type_name: str, data: bytes) -> np.ndarray | None:
    """The layout of a message's CDR bytes, its strings and sequence lengths read from them; None
    if its type has no fixed layout or the bytes are none (another encapsulation, several joint
    names, cut short)."""
    if (type_name != JOINT_STATE and type_name not in VALUES) or data[:4] != bytes(ENCAPSULATION):
        return None
    at = 12  # past the encapsulation and the stamp

    def count() -> int:
        nonlocal at
        at += -(at - len(ENCAPSULATION)) % 4 + 4
        return int.from_bytes(data[at - 4 : at], "little")

    def string() -> str:
        nonlocal at
        length = count()
        at += length
        raw = data[at - length : at]
        if not length or len(raw) < length or raw[-1]:
            raise ValueError("not a CDR string")
        return raw[:-1].decode()

    try:
        frame_id = string()
        if type_name != JOINT_STATE:
            return layout(type_name, frame_id, string() if type_name == ODOMETRY else "")
        if count() != 1:
            return None
        joint, counts = string(), []
        for _ in JOINT_ARRAYS:
            counts.append(count())
            if counts[-1]:  # float64s, aligned to 8
                at += -(at - len(ENCAPSULATION)) % 8 + 8 * counts[-1]
        return (
            layout(type_name, frame_id, joint=joint, counts=tuple(counts))
            if at <= len(data)
            else None
        )
    except ValueError:  # a string cut short or not UTF-8
        return None


def encode(
    type_name: str,
    stamps_ns,
    frame_id: str = "",
    child_frame_id: str = "",
    joint: str = "",
    **values,
) -> np.ndarray:
    """CDR of T messages, as the rows of a (T, size) uint8 array: header stamps (T,) ns and
    float64 fields (name=(T, length) array, e.g. force=..., torque=...; those not given are 0)."""
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    counts = tuple(np.shape(values[name])[1] if name in values else 0 for name in JOINT_ARRAYS)
    template = layout(type_name, frame_id, child_frame_id, joint, counts)
    rows = np.tile(template.view(np.uint8), len(stamps_ns)).view(
        template.dtype
    )  # padding too, unlike np.repeat
    rows["sec"], rows["nanosec"] = np.divmod(stamps_ns, NS)
    for name, column in values.items():
        if np.size(column):  # (T, 0): an empty sequence, no field
            rows[name] = column
    return rows.view(np.uint8).reshape(len(rows), template.itemsize)


def encode_one(type_name: str, stamp_ns: int, frame_id: str, floats) -> bytes:
    """encode() of one message of a header-then-float64s layout (not JointState): floats, all its
    float64 fields in layout order (e.g. force then torque). One struct.pack of a format made
    from the layout (the node's per-step path: a (1,) structured array costs ten times more)."""
    packer, encapsulation, strings = _packing(type_name, frame_id)
    sec, nanosec = divmod(stamp_ns, NS)
    return packer.pack(encapsulation, sec, nanosec, strings, *floats)


@functools.lru_cache(maxsize=256)
def _packing(type_name: str, frame_id: str) -> tuple[struct.Struct, bytes, bytes]:
    """The struct of a layout as (encapsulation, sec, nanosec, the bytes from there to the first
    float64, the float64s), and those two byte fields from its template."""
    template = layout(type_name, frame_id)
    raw, fields = template.tobytes(), template.dtype.fields
    stamp_at, floats_at = fields["sec"][1], fields[VALUES[type_name][0][0]][1]
    strings_at = fields["nanosec"][1] + 4
    count = sum(length for _, length in VALUES[type_name])
    packer = struct.Struct(f"<{stamp_at}siI{floats_at - strings_at}s{count}d")
    return packer, raw[:stamp_at], raw[strings_at:floats_at]


def decode(
    type_name: str,
    records: np.ndarray,
    offsets: np.ndarray,
    sizes: np.ndarray,
    pick: Callable[[np.ndarray], np.ndarray | None],
    width: int,
) -> tuple[np.ndarray, np.ndarray]:
    """(values (N, width), decoded (N,) bool) of the messages
    records[offsets[i]:offsets[i] + sizes[i]].

    Per size, the first message's bytes give the layout (layout_of); the messages with its
    fixed fields are viewed through it and pick(rows) returns their values (R, width), or
    None to leave them undecoded, as are messages of no fixed layout (for the caller to
    deserialise one by one)."""
    values, decoded = np.full((len(offsets), width), np.nan), np.zeros(len(offsets), dtype=bool)
    for size in distinct(sizes):
        group = np.flatnonzero(sizes == size)
        start = int(offsets[group[0]])
        template = layout_of(type_name, records[start : start + size].tobytes())
        if template is None or template.itemsize > size:  # rclpy may append bytes past the message
            continue
        raw = np.lib.stride_tricks.sliding_window_view(records, template.itemsize)[offsets[group]]
        shared = np.zeros(
            template.itemsize, dtype=bool
        )  # the bytes all its messages share: all but stamps, float64s
        for name, (base, offset) in template.dtype.fields.items():
            shared[offset : offset + base.itemsize] = (
                name not in ("sec", "nanosec") and base.base != F8
            )
        alike = np.all(raw[:, shared] == template.view(np.uint8)[shared], axis=1)
        picked = pick(raw[alike].view(template.dtype)[:, 0]) if alike.any() else None
        if picked is not None:
            values[group[alike]], decoded[group[alike]] = picked, True
    return values, decoded


#: A stamped message's first bytes:
#: the encapsulation, then its header's stamp (int32 sec, uint32 nanosec).
STAMP_HEAD = 12


def header_stamps(records: np.ndarray, offsets: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """The header stamps (N,) ns of messages whose first field is a std_msgs/Header, their CDR
    data at records[offsets[i]:offsets[i] + sizes[i]], in each one's byte order; -1 for data too
    short to hold one."""
    stamps = np.full(len(offsets), -1, dtype=np.int64)
    whole = (sizes >= STAMP_HEAD) & (offsets + STAMP_HEAD <= len(records))
    if not whole.any():
        return stamps
    head = np.ascontiguousarray(
        np.lib.stride_tricks.sliding_window_view(records, STAMP_HEAD)[offsets[whole]]
    )
    for little, order in ((True, "<"), (False, ">")):
        rows = (head[:, 1] == 1) == little  # encapsulation 0x00 0x01: CDR_LE; 0x00 0x00: CDR_BE
        fields = (
            head[rows, 4:]
            .copy()
            .view(np.dtype([("sec", order + "i4"), ("nanosec", order + "u4")]))[:, 0]
        )
        stamps[np.flatnonzero(whole)[rows]] = (
            fields["sec"].astype(np.int64) * NS + fields["nanosec"]
        )
    return stamps
