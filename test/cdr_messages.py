"""CDR of the input messages the tests write into bags, one message at a time."""

from __future__ import annotations

from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from lugre_tire_ros.bag import cdr
from lugre_tire_ros.bag.typesupport import stamp

TWIST = "geometry_msgs/msg/TwistStamped"


def joint_state(stamp_ns: int, names, velocity) -> bytes:
    """A JointState with the names' velocities (rad/s, or m/s), by rclpy (any number of names)."""
    message = JointState(name=list(names), velocity=[float(v) for v in velocity])
    message.header.stamp = stamp(stamp_ns)
    return serialize_message(message)


def stamped_vectors(stamp_ns: int, frame_id: str, six) -> bytes:
    """A header and two Vector3 (x, y, z, x, y, z):
    the CDR of a TwistStamped and of a WrenchStamped."""
    return cdr.encode_one(TWIST, stamp_ns, frame_id, tuple(float(v) for v in six))
