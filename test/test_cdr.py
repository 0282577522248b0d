"""bag.cdr: every bulk layout against rclpy.serialization, byte for byte, both ways."""

from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import TwistStamped, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import Imu, JointState

from lugre_tire_ros.bag import cdr
from lugre_tire_ros.estimator import NS
from lugre_tire_ros.inputs import IMU, JOINT_STATE, ODOMETRY, TWIST, WRENCH

STAMP = 1_700_000_000 * NS + 123_456_789
# every padding length; a multi-byte name
FRAMES = ["", "w", "wheel", "wheel_fl", "abcdefghijk", "räd"]
CLASSES = {
    TWIST: TwistStamped,
    WRENCH: WrenchStamped,
    ODOMETRY: Odometry,
    IMU: Imu,
    JOINT_STATE: JointState,
}


def filled(type_name: str, frame_id: str, rng, counts=(0, 1, 0)):
    """A message of the type with random float64 fields, its header at STAMP, and the values
    encode() takes for it."""
    message = CLASSES[type_name]()
    message.header.frame_id = frame_id
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(STAMP, NS)
    values = {}
    if type_name == JOINT_STATE:
        message.name = ["wheel_" + frame_id]
        for name, count in zip(cdr.JOINT_ARRAYS, counts):
            if count:
                values[name] = rng.normal(size=(1, count))
                setattr(message, name, values[name][0].tolist())
        return message, values
    if type_name == ODOMETRY:
        message.child_frame_id = frame_id[::-1] + "_base"
    for name, length in cdr.VALUES[type_name]:
        values[name] = rng.normal(size=(1, length))
    target = {TWIST: (message, "twist"), WRENCH: (message, "wrench")}.get(type_name)
    if target is not None:
        vectors = getattr(*target)
        for name, _ in cdr.VALUES[type_name]:
            x, y, z = values[name][0]
            getattr(vectors, name).x, getattr(vectors, name).y, getattr(vectors, name).z = x, y, z
    elif type_name == IMU:
        for name, _ in cdr.VALUES[IMU]:
            field = getattr(message, name)
            if name.endswith("covariance"):
                field[:] = values[name][0]
            else:
                for axis, value in zip("xyzw", values[name][0]):
                    setattr(field, axis, value)
    else:
        pose, twist = message.pose, message.twist
        for axis, value in zip("xyz", values["position"][0]):
            setattr(pose.pose.position, axis, value)
        for axis, value in zip("xyzw", values["orientation"][0]):
            setattr(pose.pose.orientation, axis, value)
        pose.covariance[:] = values["pose_covariance"][0]
        for name in ("linear", "angular"):
            for axis, value in zip("xyz", values[name][0]):
                setattr(getattr(twist.twist, name), axis, value)
        twist.covariance[:] = values["twist_covariance"][0]
    return message, values


def padding_mask(template: np.ndarray) -> np.ndarray:
    """True at the bytes of a layout no field covers (CDR alignment padding)."""
    covered = np.zeros(template.itemsize, dtype=bool)
    for name in template.dtype.names:
        base, offset = template.dtype.fields[name][:2]
        covered[offset : offset + base.itemsize] = True
    return ~covered


CASES = [
    (type_name, frame_id, (0, 1, 0))
    for type_name in (TWIST, WRENCH, ODOMETRY, IMU)
    for frame_id in FRAMES
]
CASES += [
    (JOINT_STATE, frame_id, counts)
    for frame_id in FRAMES
    for counts in ((0, 1, 0), (1, 1, 1), (0, 0, 0), (0, 0, 1), (2, 1, 0), (1, 0, 3))
]


@pytest.mark.parametrize("type_name, frame_id, counts", CASES)
def test_every_layout_is_rclpys_cdr_byte_for_byte(type_name, frame_id, counts):
    """encode() writes the bytes rclpy writes, but for the padding (zeros here; rclpy leaves it,
    and a few bytes it appends past the message, uninitialised); decode() reads rclpy's bytes back
    to the same values."""
    message, values = filled(
        type_name, frame_id, np.random.default_rng(len(frame_id) + sum(counts)), counts
    )
    ours = cdr.encode(
        type_name,
        [STAMP],
        frame_id,
        getattr(message, "child_frame_id", ""),
        message.name[0] if type_name == JOINT_STATE else "",
        **values,
    )[0]
    theirs = np.frombuffer(serialize_message(message), dtype=np.uint8)
    template = cdr.layout_of(type_name, theirs.tobytes())
    padding = padding_mask(template)
    assert len(ours) == template.itemsize <= len(theirs)
    assert (
        np.array_equal(ours[~padding], theirs[: len(ours)][~padding]) and not ours[padding].any()
    )
    assert deserialize_message(ours.tobytes(), CLASSES[type_name]) == message
    fields = (
        [(n, c) for n, c in zip(cdr.JOINT_ARRAYS, counts) if c]
        if type_name == JOINT_STATE
        else cdr.VALUES[type_name]
    )
    records = np.concatenate([np.zeros(31, np.uint8), theirs, np.zeros(31, np.uint8), theirs])
    for name, width in fields:
        decoded, read = cdr.decode(
            type_name,
            records,
            np.array([31, 62 + len(theirs)]),
            np.full(2, len(theirs)),
            lambda rows: rows[name].reshape(len(rows), -1),
            width,
        )
        assert read.all() and np.array_equal(decoded, np.repeat(values[name], 2, axis=0))


@pytest.mark.parametrize("type_name", [TWIST, WRENCH, ODOMETRY, IMU])
def test_encode_one_is_encode(type_name):
    rng = np.random.default_rng(7)
    for frame_id in FRAMES:
        values = {name: rng.normal(size=(2, length)) for name, length in cdr.VALUES[type_name]}
        rows = cdr.encode(type_name, [STAMP, 5], frame_id, **values)
        for row, stamp in zip(range(2), (STAMP, 5)):
            floats = np.concatenate(
                [values[name][row] for name, _ in cdr.VALUES[type_name]]
            ).tolist()
            assert rows[row].tobytes() == cdr.encode_one(type_name, stamp, frame_id, floats)


def cdr_rows(messages: list[bytes]):
    """(records, offsets, sizes) of messages laid one after the other with 31-byte gaps (as in
    MCAP message records)."""
    records, offsets = bytearray(), []
    for data in messages:
        records += bytes(31)
        offsets.append(len(records))
        records += data
    return (
        np.frombuffer(bytes(records), dtype=np.uint8),
        np.array(offsets, dtype=np.int64),
        np.array([len(data) for data in messages], dtype=np.int64),
    )


def joint_state(stamp_ns: int, names, velocity, position=(), frame_id: str = "") -> bytes:
    message = JointState(name=names, velocity=velocity, position=position)
    message.header.frame_id = frame_id
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(stamp_ns, NS)
    return serialize_message(message)


def test_decode_reads_a_layout_only_where_every_fixed_field_agrees():
    one = [
        cdr.encode(JOINT_STATE, [NS + k], joint="wheel", velocity=[[1.5 * k]])[0].tobytes()
        for k in range(5)
    ]
    messages = one + [
        joint_state(7, ["a", "wheel"], [3.0, -4.0], [1.0, 2.0]),  # two names
        # another joint
        cdr.encode(JOINT_STATE, [8], joint="other", velocity=[[1.0]])[0].tobytes(),
        cdr.encode(JOINT_STATE, [9], joint="wheel")[0].tobytes(),  # no velocity
        # other size
        cdr.encode(JOINT_STATE, [10], "abcdefghij", joint="wheel", velocity=[[2.5]])[0].tobytes(),
        # same size, unlike
        cdr.encode(JOINT_STATE, [10], "x", joint="wheel", velocity=[[2.5]])[0].tobytes(),
        # same size, no joint
        cdr.encode(JOINT_STATE, [11], joint="wheek", velocity=[[1.0]])[0].tobytes(),
        b"\x00\x01\x00\x00\x01",
    ]  # malformed
    assert len({len(m) for m in one + messages[9:11]}) == 1  # the first layout's size

    def velocity_of_wheel(rows):
        return (
            rows["velocity"][:, :1]
            if rows["name"][0] == b"wheel" and "velocity" in rows.dtype.names
            else None
        )

    velocity, read = cdr.decode(JOINT_STATE, *cdr_rows(messages), velocity_of_wheel, 1)
    assert read.tolist() == [True] * 5 + [False, False, False, True, False, False, False]
    assert velocity[read, 0].tolist() == [0.0, 1.5, 3.0, 4.5, 6.0, 2.5]
    big_endian = b"\x00\x00\x00\x00" + bytes(64)
    values, read = cdr.decode(TWIST, *cdr_rows([big_endian]), lambda rows: rows["linear"], 3)
    assert not read.any()
