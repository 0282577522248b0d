"""Input routes and output topics, shared by the node and the offline replay.

A route is one input topic: its default (relative) name, its message type and how a message
is checked and held into the estimator. Wheel mode: joint_states + wheel_velocity for one
tire. Vehicle mode: joint_states (four wheel speeds, optionally steering joints),
body_twist, steering_wheel_angle or road_wheel_angle, and imu or acceleration_x / _y, through
VehicleInputs, for four tires.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from .core import (
    MAX_SPEED,
    MAX_SPIN,
    magnitude_problem,
    spin_limit,
    wheel_spin,
    wheel_velocity,
)
from .estimator import NS, TireForceEstimator
from .params import imu_axis_names
from .vehicle import WHEELS

JOINT_STATE = "sensor_msgs/msg/JointState"
TWIST = "geometry_msgs/msg/TwistStamped"
ODOMETRY = "nav_msgs/msg/Odometry"
FLOAT64 = "std_msgs/msg/Float64"
IMU = "sensor_msgs/msg/Imu"
WRENCH = "geometry_msgs/msg/WrenchStamped"
MAX_ACCELERATION = 200.0  # m/s^2
MAX_ANGLE = 20.0  # rad
#: The input types whose first field is a std_msgs/Header (input_time header
#: holds them at its stamp).
STAMPED_TYPES = frozenset((JOINT_STATE, TWIST, ODOMETRY, IMU))


@dataclass(frozen=True)
class Route:
    """One input topic: name (relative) and type; read(msg) -> (value, problem) checks a
    message (problem is a reason to drop it), hold(value, t_ns) holds it into the estimator
    (t_ns: its receipt time on the node's clock, the log time in a replay); addressed(msg) is
    False for a message meant for others (a JointState naming none of the estimator's joints:
    an arm's, a gripper's), to be ignored rather than dropped as bad."""

    topic: str
    type_name: str
    read: Callable[[object], tuple[object, str | None]]
    hold: Callable[[object, int], None]
    addressed: Callable[[object], bool] = lambda msg: True

    @property
    def stamped(self) -> bool:
        """Whether its messages have a header stamp (else input_time header holds
        them at receipt)."""
        return self.type_name in STAMPED_TYPES


def header_ns(msg) -> int:
    """A stamped message's header stamp, ns."""
    return msg.header.stamp.sec * NS + msg.header.stamp.nanosec


def held_time_ns(stamp_ns, arrival_ns, delay_ns: int):
    """input_time header: the time a sample is held from, ns: its stamp, but no earlier than
    input_delay before its arrival (receipt on the node clock, or log time), so that the
    node, stepping input_delay behind its clock, holds every sample at a time still to step.
    Scalars or arrays."""
    return np.maximum(stamp_ns, np.subtract(arrival_ns, delay_ns))


def stamp_ahead_problem(stamp_ns: int, arrival_ns: int, limit_ns: int) -> str | None:
    """A reason to drop a sample stamped more than limit_ns (input_timeout) after its arrival: a
    sender whose clock is not the node's, whose samples would otherwise wait in the queue."""
    if stamp_ns - arrival_ns <= limit_ns:
        return None
    return (
        f"header stamp {(stamp_ns - arrival_ns) / NS:.3g} s after its receipt (more than "
        "input_timeout: is the sender's clock the node's? else set input_time: arrival)"
    )


@dataclass(frozen=True, order=True)
class QueuedSample:
    """A checked input sample waiting in a StampQueue: held from held_ns; sequence orders equal
    times by arrival."""

    held_ns: int
    sequence: int
    route: Route = field(compare=False)
    value: object = field(compare=False)


class StampQueue:
    """The node's samples under input_time header, ordered by the time they are held from (equal
    times in arrival order), until the steps reach it."""

    def __init__(self):
        self._heap: list[QueuedSample] = []
        self._count = 0

    def __len__(self) -> int:
        return len(self._heap)

    def push(self, held_ns: int, route: Route, value) -> None:
        self._count += 1
        heapq.heappush(self._heap, QueuedSample(int(held_ns), self._count, route, value))

    def release(self, through_ns: int) -> Iterator[QueuedSample]:
        """The samples held from through_ns or before,
        in order (removed from the queue as they are yielded)."""
        while self._heap and self._heap[0].held_ns <= through_ns:
            yield heapq.heappop(self._heap)


def names_any(joints) -> Callable[[object], bool]:
    """addressed() of a JointState route: the message names at least one of the joints."""
    joints = frozenset(joints)
    return lambda msg: not joints.isdisjoint(msg.name)


def tire_count(params: dict) -> int:
    return len(WHEELS) if params["mode"] == "vehicle" else 1


def make_estimator(params: dict):
    """(estimator, routes, vehicle adapter or None) for the parameters' mode."""
    estimator = TireForceEstimator(params, n=tire_count(params))
    if estimator.params["mode"] != "vehicle":
        return estimator, wheel_routes(estimator), None
    from .vehicle.adapter import VehicleInputs

    vehicle = VehicleInputs(estimator)
    return estimator, vehicle_routes(vehicle), vehicle


def wheel_routes(estimator: TireForceEstimator) -> list[Route]:
    joint = estimator.params["wheel_joint"]
    limit = spin_limit(estimator.params["wheel_radius"])
    return [
        Route(
            "joint_states",
            JOINT_STATE,
            lambda msg: wheel_spin(msg.name, msg.velocity, joint, limit),
            lambda value, t_ns: estimator.hold_spin(value),
            names_any([joint]),
        ),
        Route(
            "wheel_velocity",
            TWIST,
            lambda msg: wheel_velocity(msg.twist.linear.x, msg.twist.linear.y),
            lambda value, t_ns: estimator.hold_velocity(*value),
        ),
    ]


def _joints(msg, names, limit: float = MAX_SPIN) -> tuple[list[float] | None, str | None]:
    values = []
    for name in names:
        value, problem = wheel_spin(msg.name, msg.velocity, name, limit)
        if problem:
            return None, problem
        values.append(value)
    return values, None


def _checked(values: dict[str, float], limit: float, unit: str):
    for label, value in values.items():
        problem = magnitude_problem(label, value, limit, unit)
        if problem:
            return None, problem
    return tuple(values.values()), None


def vehicle_routes(vehicle) -> list[Route]:
    params = vehicle.estimator.params
    steering_joints = params["steering_source"] == "joints"

    # wheel speeds in rad/s: each wheel's surface speed at most MAX_SPEED;
    # in m/s: that speed itself
    speed_limit = (
        spin_limit(params["wheel_radius"]) if params["wheel_speed_unit"] == "rad/s" else MAX_SPEED
    )

    def read_joint_states(msg):
        speeds, problem = _joints(msg, params["wheel_joints"], speed_limit)
        if problem or not steering_joints:
            return (speeds, None), problem
        angles, problem = _joints(msg, params["steering_joints"])
        return (speeds, angles), problem

    def hold_joint_states(value, t_ns):
        speeds, angles = value
        if angles is not None:
            vehicle.hold_road_wheel_angles(*angles)
        vehicle.hold_wheel_speeds(speeds)

    def read_twist(msg):
        twist = msg.twist.twist if hasattr(msg, "pose") else msg.twist
        return _checked(
            {
                "linear.x": float(twist.linear.x),
                "linear.y": float(twist.linear.y),
                "angular.z": float(twist.angular.z),
            },
            MAX_SPEED,
            "m/s",
        )

    def read_float(label: str, limit: float, unit: str):
        return lambda msg: _checked({label: float(msg.data)}, limit, unit)

    joints = [*params["wheel_joints"], *(params["steering_joints"] if steering_joints else ())]
    routes = [
        Route(
            "joint_states", JOINT_STATE, read_joint_states, hold_joint_states, names_any(joints)
        ),
        Route(
            "body_twist",
            ODOMETRY if params["body_twist"] == "odometry" else TWIST,
            read_twist,
            lambda value, t_ns: vehicle.hold_body_twist(*value, t_ns),
        ),
    ]
    if params["steering_source"] == "steering_wheel":
        routes.append(
            Route(
                "steering_wheel_angle",
                FLOAT64,
                read_float("steering wheel angle", MAX_ANGLE, "rad"),
                lambda value, t_ns: vehicle.hold_steering_wheel_angle(value[0]),
            )
        )
    if params["steering_source"] == "road_wheel":
        routes.append(
            Route(
                "road_wheel_angle",
                FLOAT64,
                read_float("road wheel angle", MAX_ANGLE, "rad"),
                lambda value, t_ns: vehicle.hold_road_wheel_angle(value[0]),
            )
        )
    axes = imu_axis_names(params)
    if params["acceleration_source"] == "imu":

        def hold_imu(value, t_ns):
            ax, ay = value
            vehicle.hold_acceleration(ax if "x" in axes else None, ay if "y" in axes else None)

        routes.append(
            Route(
                "imu",
                IMU,
                lambda msg: _checked(
                    {
                        "linear_acceleration.x": float(msg.linear_acceleration.x),
                        "linear_acceleration.y": float(msg.linear_acceleration.y),
                    },
                    MAX_ACCELERATION,
                    "m/s^2",
                ),
                hold_imu,
            )
        )
    if params["acceleration_source"] == "topics":
        if "x" in axes:
            routes.append(
                Route(
                    "acceleration_x",
                    FLOAT64,
                    read_float("acceleration x", MAX_ACCELERATION, "m/s^2"),
                    lambda value, t_ns: vehicle.hold_acceleration(ax=value[0]),
                )
            )
        if "y" in axes:
            routes.append(
                Route(
                    "acceleration_y",
                    FLOAT64,
                    read_float("acceleration y", MAX_ACCELERATION, "m/s^2"),
                    lambda value, t_ns: vehicle.hold_acceleration(ay=value[0]),
                )
            )
    return routes


def required_topics(routes: list[Route]) -> list[str]:
    """The routes without which the estimator cannot start (accelerations and
    steering are optional)."""
    return [r.topic for r in routes if r.type_name in (JOINT_STATE, TWIST, ODOMETRY)]


def output_topics(params: dict) -> list[tuple[str, str]]:
    """(topic, frame_id) of each published wrench, in the order of `output_values`."""
    frame = params["frame_id"]
    if params["mode"] != "vehicle":
        return [("tire_force", frame)]
    return [(f"tire_force/{w}", f"{frame}_{w}") for w in WHEELS] + [
        ("tire_force/body", params["body_frame_id"])
    ]


def output_values(
    forces: np.ndarray, vehicle, steer: np.ndarray | None = None, airspeed: float | None = None
) -> np.ndarray:
    """(topics, 3) [fx, fy, mz] per output topic from the estimator's (n, 3) forces
    (steer, airspeed: the road-wheel angles and forward speed they were computed with,
    default those held now)."""
    if vehicle is None:
        return forces
    return np.concatenate((forces, vehicle.body_wrench(forces, steer, airspeed)[None, :]))


MAX_TORQUE = 1.0e5  # N m


def friction_routes(routes: list[Route], feed) -> list[Route]:
    """The routes with the friction-level estimate's measurement
    (identification.level.FrictionLevelFeed): wheel mode adds wheel_torque (std_msgs/Float64, N m,
    drive minus brake about the axle, positive driving forward); vehicle mode measures the body
    acceleration the adapter holds from its acceleration_source (imu, topics or twist), through the
    routes it has already."""
    if feed.vehicle is not None:
        return routes
    return routes + [
        Route(
            "wheel_torque",
            FLOAT64,
            lambda msg: _checked({"wheel torque": float(msg.data)}, MAX_TORQUE, "N m"),
            lambda value, t_ns: feed.hold_torque(value[0]),
        )
    ]
