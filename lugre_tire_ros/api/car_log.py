"""A synthetic car log with a real car's defects, for `calibrate` -> `fit` -> `replay` (tests, the
guide).

The car (CAR_PARAMETERS, front tires 30 % softer than the rear ones: TRUE_TIRES) drives a
manoeuvre logged at 50 Hz (Manoeuvre), driven by its tires: a planar rigid body whose four tires
are the distributed reference solver (simulate_drive), not the lumped model that fit fits. The
log has a city car's CAN and sensor defects (LogDefects).
Guide: doc/vehicle-fit.md (1. A log).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import params as schema
from ..estimator import NS, TireForceEstimator
from ..vehicle import WHEELS, G, normal_loads, steering_from_wheel_angle, wheel_velocities
from ..vehicle.adapter import VehicleInputs, geometry_from_params

START_NS = 1_717_000_000 * NS
LOG_HZ = 50.0
PLANT_HZ = 500.0
SPEED = 20.0  # m/s
BRAKING_G = 0.5
SEED = 20241224
#: Rounds of scaling the steering gain and the braking slip to reach the manoeuvre's peaks.
TUNING_ROUNDS = 3
#: The car and the logging set-up (vehicle mode), as the user's parameter file would give them.
CAR_PARAMETERS = {
    "mode": "vehicle",
    "wheel_speed_unit": "m/s",
    "steering_source": "steering_wheel",
    "steering_ratio": 15.0,
    "body_twist": "twist",
    "acceleration_source": "imu",
    "imu_axes": "y_only",
    "mass": 1150.0,
    "cg_to_front_axle": 0.95,
    "cg_to_rear_axle": 1.45,
    "track_front": 1.45,
    "track_rear": 1.43,
    "cg_height": 0.52,
    "wheel_radius": 0.29,
    "input_hold": "linear",
    "yaw_inertia": 1600.0,
}
#: The true tires: the defaults but for the stiffness (front 30 % below rear) and
#: the friction levels.
TRUE_TIRES = {
    "front.sigma0": (210.0, 210.0),
    "rear.sigma0": (300.0, 300.0),
    "mu_k": 0.6,
    "mu_s": 0.8,
}


@dataclass(frozen=True)
class LogDefects:
    """The sensors' defects (SI units; angles in rad)."""

    wheel_speed_step: float = 0.05 / 3.6  # m/s, quantisation of the CAN wheel speeds
    steering_offset: float = 0.2  # rad at the steering wheel
    accel_bias: float = 0.05  # m/s^2 on a_y
    accel_noise: float = 0.05  # m/s^2, standard deviation
    sideslip_noise: float = math.radians(0.3)  # rad, standard deviation
    yaw_rate_noise: float = 0.005  # rad/s, standard deviation


@dataclass(frozen=True)
class Manoeuvre:
    """Segment durations (s): straight, slalom (two periods), straight, braking ramp
    and hold, straight."""

    peak_g: float = 0.6
    phases: tuple[float, float, float, float, float] = (3.0, 8.0, 2.0, 2.0, 3.0)
    braking_g: float = BRAKING_G

    @property
    def duration(self) -> float:
        return float(sum(self.phases))

    def targets(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lateral, longitudinal) acceleration targets (m/s^2) at t (s): the slalom's sine, the
        braking's ramp over its first 40 % and hold."""
        straight, slalom, between, braking, _ = self.phases
        inside = (t >= straight) & (t < straight + slalom)
        lateral = np.where(
            inside, self.peak_g * G * np.sin(2.0 * math.pi * 2.0 * (t - straight) / slalom), 0.0
        )
        start = straight + slalom + between
        ramp = np.clip((t - start) / (0.4 * braking), 0.0, 1.0) * (
            (t >= start) & (t < start + braking)
        )
        return lateral, -self.braking_g * G * ramp


@dataclass(frozen=True)
class CarLog:
    """What was written: the path, the truth (the full parameter set of the plant) and the
    messages."""

    path: Path
    truth: dict = field(repr=False)
    messages: int = 0


def car_parameters(**changes) -> dict:
    """The car's parameters (the default tire), validated; changes override."""
    return schema.validate({**CAR_PARAMETERS, **changes})


@dataclass(frozen=True)
class Drive:
    """A simulated drive at PLANT_HZ: times t (T,) s; the axle-centre steering angle (T,) rad and
    the road-wheel angles (T, 4); the CG's body velocity vx, vy (T,) m/s, yaw rate (T,) rad/s and
    acceleration ax, ay (T,) m/s^2 (x forward, y left); the wheels' spin (T, 4) rad/s."""

    t: np.ndarray
    delta: np.ndarray
    steer: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    yaw_rate: np.ndarray
    ax: np.ndarray
    ay: np.ndarray
    omega: np.ndarray


def simulate_drive(
    truth: dict, manoeuvre: Manoeuvre, steering_gain: float, braking_slip: float
) -> Drive:
    """The car driven by its tires (truth's model, stepped as the node steps it, inputs held over
    each step): a planar rigid body, m (dvx/dt - r vy) = sum Fx, m (dvy/dt + r vx) = sum Fy and
    yaw_inertia dr/dt = Mz about the CG, stepped at PLANT_HZ with the forces of the step's start
    (explicit Euler; the body's time constants are 0.1 s and more), the loads from the last step's
    accelerations. The driver steers the axle-centre angle steering_gain times the lateral target
    (rad per m/s^2) and brakes every wheel to a slip that follows the longitudinal target,
    braking_slip at braking_g."""
    geometry = geometry_from_params(truth)
    radii = np.asarray(geometry.wheel_radii)
    t = np.arange(int(round(manoeuvre.duration * PLANT_HZ)) + 1) / PLANT_HZ
    lateral, longitudinal = manoeuvre.targets(t)
    delta = steering_gain * lateral
    slip = braking_slip * longitudinal / (-manoeuvre.braking_g * G)
    steer = steering_from_wheel_angle(
        delta * truth["steering_ratio"], truth["steering_ratio"], geometry
    )
    estimator = TireForceEstimator(truth, n=4)
    body = VehicleInputs(estimator)
    h, inertia, mass = 1.0 / PLANT_HZ, truth["yaw_inertia"], truth["mass"]
    vx, vy, r, ax, ay = SPEED, 0.0, 0.0, 0.0, 0.0
    motion, spins = np.empty((len(t), 5)), np.empty((len(t), 4))
    for k in range(len(t)):
        wheel_vx, wheel_vy = wheel_velocities(geometry, vx, vy, r, steer[k])
        spins[k] = wheel_vx * (1.0 - slip[k]) / radii
        estimator.hold_spin(spins[k])
        estimator.hold_velocity(wheel_vx, wheel_vy)
        estimator.hold_normal_force(normal_loads(geometry, ax, ay))
        if k == 0:
            estimator.start(0)
        fx, fy, mz = body.body_wrench(estimator.tick().forces, steer[k], vx)
        ax, ay = fx / mass, fy / mass
        motion[k] = (vx, vy, r, ax, ay)
        vx, vy, r = vx + h * (ax + r * vy), vy + h * (ay - r * vx), r + h * mz / inertia
    return Drive(t, delta, steer, *motion.T, spins)


def tuned_drive(truth: dict, manoeuvre: Manoeuvre) -> Drive:
    """simulate_drive of the truth with the steering gain and braking slip that reach the
    manoeuvre's peak lateral and braking accelerations, found by TUNING_ROUNDS of scaling on
    the exact model (the lumped model of the same tires: fast, and equal to the distributed
    one to rounding)."""
    exact = dict(truth, model="exact")
    wheelbase = truth["cg_to_front_axle"] + truth["cg_to_rear_axle"]
    gain, slip = wheelbase / SPEED**2, 0.05  # kinematic steering, a braking slip to start from
    for _ in range(TUNING_ROUNDS):
        drive = simulate_drive(exact, manoeuvre, gain, slip)
        gain *= manoeuvre.peak_g * G / np.max(np.abs(drive.ay))
        slip *= manoeuvre.braking_g * G / np.max(-drive.ax)
    return simulate_drive(truth, manoeuvre, gain, slip)


def write_car_log(
    path: str | Path,
    manoeuvre: Manoeuvre = Manoeuvre(),
    defects: LogDefects = LogDefects(),
    seed: int = SEED,
    plant: str = "distributed",
) -> CarLog:
    """Write the car's log (rosbag2 MCAP) of the manoeuvre; returns it with the plant's parameters.
    plant: the tires' model (the distributed reference; "exact", equal to it to rounding and a
    hundred times faster, for timing runs)."""
    from geometry_msgs.msg import TwistStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64

    from ..bag import BagWriter
    from ..inputs import FLOAT64, IMU, JOINT_STATE, TWIST

    truth = car_parameters(**TRUE_TIRES, model=plant, friction_bound=False, rate_hz=PLANT_HZ)
    drive = tuned_drive(truth, manoeuvre)
    rng = np.random.default_rng(seed)
    rows = np.arange(0, len(drive.t), int(round(PLANT_HZ / LOG_HZ)))
    log_ns = START_NS + np.round(drive.t[rows] * NS).astype(np.int64)
    radii = np.asarray(geometry_from_params(truth).wheel_radii)
    linear = (
        np.round(drive.omega[rows] * radii / defects.wheel_speed_step) * defects.wheel_speed_step
    )
    speed = drive.vx[rows]
    sideslip = np.arctan2(drive.vy[rows], speed) + rng.normal(
        0.0, defects.sideslip_noise, len(rows)
    )
    ay = drive.ay[rows] + defects.accel_bias + rng.normal(0.0, defects.accel_noise, len(rows))
    gyro = drive.yaw_rate[rows] + rng.normal(0.0, defects.yaw_rate_noise, len(rows))
    steering_wheel = drive.delta[rows] * truth["steering_ratio"] + defects.steering_offset
    messages = []
    for k, ns in enumerate(log_ns.tolist()):
        stamp = _stamp(ns)
        joints = JointState(name=[f"wheel_{w}" for w in WHEELS], velocity=linear[k].tolist())
        joints.header.stamp = stamp
        twist = TwistStamped()
        twist.header.stamp, twist.header.frame_id = stamp, "base_link"
        twist.twist.linear.x, twist.twist.linear.y = (
            float(speed[k]),
            float(speed[k] * math.tan(sideslip[k])),
        )
        twist.twist.angular.z = float(gyro[k])
        imu = Imu()
        imu.header.stamp, imu.header.frame_id = stamp, "imu"
        imu.linear_acceleration.y = float(ay[k])
        messages += [
            (ns, "/joint_states", JOINT_STATE, joints),
            (ns, "/body_twist", TWIST, twist),
            (ns, "/steering_wheel_angle", FLOAT64, Float64(data=float(steering_wheel[k]))),
            (ns, "/imu", IMU, imu),
        ]
    with BagWriter(path) as writer:
        for ns, topic, type_name, message in messages:
            writer.write(topic, type_name, serialize_message(message), ns)
    return CarLog(Path(path), truth, len(messages))


def _stamp(ns: int):
    from builtin_interfaces.msg import Time

    return Time(sec=ns // NS, nanosec=ns % NS)
