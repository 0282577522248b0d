"""A synthetic car log with a real car's defects, for `calibrate` -> `fit` -> `replay` (tests, the guide).

The car (CAR_PARAMETERS, a small front-engined car whose front tires are 30 % softer than its
rear ones: TRUE_TIRES) drives a prescribed manoeuvre at 50 Hz of logging: straight at 20 m/s, a
slalom whose lateral acceleration reaches peak_g, straight, a straight-line braking to
BRAKING_G, straight. The motion is kinematic: each axle's slip angle is the one whose
steady-state lateral force gives the axle its share of m a_y (the true tire's curve, inverted),
the braking slip the one that gives m BRAKING_G; the four tires' forces then come from the
distributed reference solver (model: distributed, not the lumped model that fit fits), run on
inputs that change every plant step, and the IMU reads their sum over the mass.

Defects, as a city car's CAN and sensors have them (LogDefects): wheel speeds (m/s) quantised to
0.05 km/h, a steering-wheel zero offset of 0.2 rad, an IMU that logs only a_y, with a bias of
0.05 m/s^2 and white noise of 0.05 m/s^2, an optical sideslip sensor (the twist's linear.y) with
white noise of 0.3 deg, the yaw-rate gyro with 0.005 rad/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import params as schema
from ..estimator import NS, TireForceEstimator
from ..vehicle import G, WHEELS, normal_loads, steering_from_wheel_angle, wheel_velocities
from ..vehicle.adapter import VehicleInputs, geometry_from_params

START_NS = 1_717_000_000 * NS
LOG_HZ = 50.0
PLANT_HZ = 500.0
SPEED = 20.0              # m/s
BRAKING_G = 0.5
SEED = 20241224
#: The car and the logging set-up (vehicle mode), as the user's parameter file would give them.
CAR_PARAMETERS = {
    "mode": "vehicle", "wheel_speed_unit": "m/s", "steering_source": "steering_wheel", "steering_ratio": 15.0,
    "body_twist": "twist", "acceleration_source": "imu", "imu_axes": "y", "mass": 1150.0,
    "cg_to_front_axle": 0.95, "cg_to_rear_axle": 1.45, "track_front": 1.45, "track_rear": 1.43,
    "cg_height": 0.52, "wheel_radius": 0.29, "input_hold": "linear",
}
#: The true tires: the defaults but for the stiffness (front 30 % below rear) and the friction levels.
TRUE_TIRES = {"front.sigma0": (210.0, 210.0), "rear.sigma0": (300.0, 300.0), "mu_k": 0.6, "mu_s": 0.8}


@dataclass(frozen=True)
class LogDefects:
    """The sensors' defects (SI units; angles in rad)."""

    wheel_speed_step: float = 0.05 / 3.6          # m/s, quantisation of the CAN wheel speeds
    steering_offset: float = 0.2                  # rad at the steering wheel
    accel_bias: float = 0.05                      # m/s^2 on a_y
    accel_noise: float = 0.05                     # m/s^2, standard deviation
    sideslip_noise: float = math.radians(0.3)     # rad, standard deviation
    yaw_rate_noise: float = 0.005                 # rad/s, standard deviation


@dataclass(frozen=True)
class Manoeuvre:
    """Segment durations (s): straight, slalom (two periods), straight, braking ramp and hold, straight."""

    peak_g: float = 0.6
    phases: tuple[float, float, float, float, float] = (3.0, 8.0, 2.0, 3.0, 3.0)
    braking_g: float = BRAKING_G

    @property
    def duration(self) -> float:
        return float(sum(self.phases))

    def targets(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lateral, longitudinal) acceleration targets (m/s^2) at t (s)."""
        straight, slalom, _, braking, _ = self.phases
        g = G
        inside = (t >= straight) & (t < straight + slalom)
        lateral = np.where(inside, self.peak_g * g * np.sin(2.0 * math.pi * 2.0 * (t - straight) / slalom), 0.0)
        start = straight + slalom + self.phases[2]
        ramp = np.clip((t - start) / (0.4 * braking), 0.0, 1.0) * ((t >= start) & (t < start + braking))
        return lateral, -self.braking_g * g * ramp


@dataclass(frozen=True)
class CarLog:
    """What was written: the path, the truth (the full parameter set of the plant) and the messages."""

    path: Path
    truth: dict = field(repr=False)
    messages: int = 0


def car_parameters(**changes) -> dict:
    """The car's parameters (the default tire), validated; changes override."""
    return schema.validate({**CAR_PARAMETERS, **changes})


def _steady_forces(params: dict, vx, vy, omega, load) -> np.ndarray:
    """(k, n, 3) steady-state forces of the model for k input rows of n tires (sec. 4.4)."""
    estimator = TireForceEstimator(params, n=np.shape(vx)[-1])
    out = []
    for row in zip(omega, vx, vy, load):
        estimator.hold_spin(row[0])
        estimator.hold_velocity(row[1], row[2])
        estimator.hold_normal_force(row[3])
        estimator.start(0)
        out.append(estimator.tick().forces)
    return np.array(out)


def _inverse_curve(levels: np.ndarray, demanded: np.ndarray) -> np.ndarray:
    """For a monotone table levels (k,) of slip 0..k-1 steps, the fractional index where it reaches each
    demanded value (clipped to its peak)."""
    peak = int(np.argmax(levels))
    return np.interp(np.clip(demanded, levels[0], levels[peak]), levels[: peak + 1], np.arange(peak + 1))


def write_car_log(path: str | Path, manoeuvre: Manoeuvre = Manoeuvre(), defects: LogDefects = LogDefects(),
                  seed: int = SEED) -> CarLog:
    """Write the car's log (rosbag2 MCAP) of the manoeuvre; returns it with the plant's parameters."""
    from rclpy.serialization import serialize_message
    from geometry_msgs.msg import TwistStamped
    from sensor_msgs.msg import Imu, JointState
    from std_msgs.msg import Float64

    from ..bag import BagWriter
    from ..inputs import FLOAT64, IMU, JOINT_STATE, TWIST

    truth = car_parameters(**TRUE_TIRES, model="distributed", friction_bound=False, rate_hz=PLANT_HZ)
    geometry = geometry_from_params(truth)
    t = np.arange(int(round(manoeuvre.duration * PLANT_HZ)) + 1) / PLANT_HZ
    lateral, longitudinal = manoeuvre.targets(t)
    loads = normal_loads(geometry, longitudinal, lateral)                       # (T, 4)
    # the true tires' steady curves at the static load: lateral force per slip angle, longitudinal per slip
    static = normal_loads(geometry, 0.0, 0.0)
    exact = dict(truth, model="exact")
    alphas = np.radians(np.linspace(0.0, 12.0, 241))
    rolling = np.ones((len(alphas), 4))
    sweep = _steady_forces(exact, SPEED * np.cos(alphas)[:, None] * rolling, SPEED * np.sin(alphas)[:, None] * rolling,
                           SPEED * np.cos(alphas)[:, None] * rolling / truth["wheel_radius"], static * rolling)
    front_share = -(sweep[:, 0, 1] + sweep[:, 1, 1]) / (static[0] + static[1])   # lateral force / load
    rear_share = -(sweep[:, 2, 1] + sweep[:, 3, 1]) / (static[2] + static[3])
    alpha_front = np.interp(_inverse_curve(front_share, np.abs(lateral) / G), np.arange(len(alphas)), alphas)
    alpha_rear = np.interp(_inverse_curve(rear_share, np.abs(lateral) / G), np.arange(len(alphas)), alphas)
    sign = np.sign(lateral)
    slips = np.linspace(0.0, 0.3, 301)
    braking = _steady_forces(exact, np.full((len(slips), 4), SPEED), np.zeros((len(slips), 4)),
                             (SPEED * (1.0 - slips) / truth["wheel_radius"])[:, None] * np.ones(4),
                             np.broadcast_to(static, (len(slips), 4)))
    grip = -braking[:, :, 0].sum(axis=1) / static.sum()
    slip = np.interp(_inverse_curve(grip, -longitudinal / G), np.arange(len(slips)), slips)
    # body motion: speed from the braking, yaw rate a_y / v, sideslip and steering from the axles' slip angles
    speed = SPEED + np.concatenate([[0.0], np.cumsum(0.5 * (longitudinal[1:] + longitudinal[:-1]) / PLANT_HZ)])
    yaw_rate = lateral / speed
    vy_cg = yaw_rate * geometry.cg_to_rear_axle - speed * np.tan(sign * alpha_rear)
    delta = np.arctan2(vy_cg + yaw_rate * geometry.cg_to_front_axle, speed) + sign * alpha_front
    steering_wheel = delta * truth["steering_ratio"]
    steer = steering_from_wheel_angle(steering_wheel, truth["steering_ratio"], geometry)
    wheel_vx, wheel_vy = wheel_velocities(geometry, speed, vy_cg, yaw_rate, steer)
    omega = wheel_vx * (1.0 - slip[:, None]) / np.asarray(geometry.wheel_radii)
    plant = TireForceEstimator(truth, n=4)
    stamps = np.round(t * NS).astype(np.int64)
    _, forces, _ = plant.run_series(stamps, omega, wheel_vx, wheel_vy, loads)
    body = VehicleInputs(plant)
    lateral_true = np.array([body.body_wrench(f, s, v)[1] for f, s, v in zip(forces, steer, speed)]) / truth["mass"]
    # the log at LOG_HZ, with the sensors' defects
    rng = np.random.default_rng(seed)
    rows = np.arange(0, len(t), int(round(PLANT_HZ / LOG_HZ)))
    log_ns = START_NS + stamps[rows]
    linear = np.round(omega[rows] * np.asarray(geometry.wheel_radii) / defects.wheel_speed_step) * \
        defects.wheel_speed_step
    sideslip = np.arctan2(vy_cg[rows], speed[rows]) + rng.normal(0.0, defects.sideslip_noise, len(rows))
    ay = lateral_true[rows] + defects.accel_bias + rng.normal(0.0, defects.accel_noise, len(rows))
    gyro = yaw_rate[rows] + rng.normal(0.0, defects.yaw_rate_noise, len(rows))
    messages = []
    for k, ns in enumerate(log_ns.tolist()):
        stamp = _stamp(ns)
        joints = JointState(name=[f"wheel_{w}" for w in WHEELS], velocity=linear[k].tolist())
        joints.header.stamp = stamp
        twist = TwistStamped()
        twist.header.stamp, twist.header.frame_id = stamp, "base_link"
        twist.twist.linear.x, twist.twist.linear.y = float(speed[rows[k]]), float(speed[rows[k]] * math.tan(sideslip[k]))
        twist.twist.angular.z = float(gyro[k])
        imu = Imu()
        imu.header.stamp, imu.header.frame_id = stamp, "imu"
        imu.linear_acceleration.y = float(ay[k])
        messages += [(ns, "/joint_states", JOINT_STATE, joints), (ns, "/body_twist", TWIST, twist),
                     (ns, "/steering_wheel_angle", FLOAT64,
                      Float64(data=float(steering_wheel[rows[k]] + defects.steering_offset))),
                     (ns, "/imu", IMU, imu)]
    with BagWriter(path) as writer:
        for ns, topic, type_name, message in messages:
            writer.write(topic, type_name, serialize_message(message), ns)
    return CarLog(Path(path), truth, len(messages))


def _stamp(ns: int):
    from builtin_interfaces.msg import Time

    return Time(sec=ns // NS, nanosec=ns % NS)
