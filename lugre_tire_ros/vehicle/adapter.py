"""Vehicle mode: car signals, sample-and-hold, into the held inputs of a four-tire estimator.

Every signal is held until its next sample; each new sample recomputes what it feeds:
wheel speeds (times wheel_speed_scale) -> omega of the four tires; body twist or steering
(less steering_offset) -> the wheel-centre velocities in each wheel's frame (rigid-body
kinematics); the body acceleration (IMU, Float64 topics or derived from the twist) and the
downforce -> normal loads (static plus load transfer). The estimator itself is the one the
single-tire node uses. Parameter changes (reconfigure) re-derive everything from the held raw
signals, so e.g. steering_offset or wheel_speed_scale change at run time without a reset.
Guide: doc/vehicle.md (four tires from a car's signals).
"""

from __future__ import annotations

import math

import numpy as np

from ..estimator import NS, TireForceEstimator
from ..params import model_wheel_radius
from .geometry import WHEELS, VehicleGeometry
from .kinematics import steering_from_road_wheel_angle, steering_from_wheel_angle, wheel_velocities
from .loads import aerodynamic_forces, normal_loads, static_loads

GEOMETRY_KEYS = (
    "mass",
    "cg_to_front_axle",
    "cg_to_rear_axle",
    "track_front",
    "track_rear",
    "cg_height",
    "wheel_radius",
    "reference_point",
    "steering_ratio",
)
#: A twist gap longer than this (s) restarts the derived acceleration (no derivative across it).
DERIVATIVE_GAP = 1.0


def geometry_from_params(params: dict) -> VehicleGeometry:
    return VehicleGeometry.from_params({key: params[key] for key in GEOMETRY_KEYS})


class VehicleInputs:
    """Feeds a TireForceEstimator(n=4) (wheels in WHEELS order) from car signals."""

    def __init__(self, estimator: TireForceEstimator):
        if estimator.n != len(WHEELS):
            raise ValueError("vehicle mode needs an estimator for four tires")
        self.estimator = estimator
        self.geometry = geometry_from_params(estimator.params)
        self.steer = np.zeros(len(WHEELS))
        self._speeds: np.ndarray | None = None
        self._steering: tuple[str, object] | None = None
        self._twist: tuple[float, float, float] | None = None
        self._acceleration = [0.0, 0.0]
        # (t ns, CG vx, vy, yaw rate)
        self._last_twist: tuple[int, float, float, float] | None = None
        estimator.hold_normal_force(static_loads(self.geometry))

    @property
    def params(self) -> dict:
        return self.estimator.params

    def reconfigure(self) -> None:
        """Re-derive every input from the held signals after the estimator's parameters changed."""
        self.geometry = geometry_from_params(self.params)
        if self._speeds is not None:
            self._hold_spin()
        if self._steering is not None:
            self._hold_steer()
        self._update_velocities()
        self._hold_loads()

    # --- wheel speeds
    def hold_wheel_speeds(self, speeds) -> None:
        """Four wheel speeds in wheel_speed_unit (rad/s, or m/s of linear speed), before
        wheel_speed_scale."""
        self._speeds = np.asarray(speeds, float)
        self._hold_spin()

    def _hold_spin(self) -> None:
        """omega r of each wheel = speed scale (times its own radius for rad/s), held as the spin
        at the model's radius (params.model_wheel_radius)."""
        linear = self._speeds * np.asarray(self.params["wheel_speed_scale"])
        if self.params["wheel_speed_unit"] == "rad/s":
            linear = linear * self.geometry.wheel_radii
        self.estimator.hold_spin(linear / model_wheel_radius(self.params))

    # --- steering
    def hold_road_wheel_angles(self, front_left: float, front_right: float) -> None:
        """Front road-wheel steering angles (joints), rad, positive to the left; no Ackermann."""
        self._steering = ("joints", (float(front_left), float(front_right)))
        self._hold_steer()

    def hold_steering_wheel_angle(self, angle: float) -> None:
        """Steering-wheel angle, rad; road-wheel angles by steering_ratio with
        Ackermann geometry."""
        self._steering = ("steering_wheel", float(angle))
        self._hold_steer()

    def hold_road_wheel_angle(self, angle: float) -> None:
        """Mean front road-wheel angle, rad; split between the front wheels by
        Ackermann geometry."""
        self._steering = ("road_wheel", float(angle))
        self._hold_steer()

    def _hold_steer(self) -> None:
        kind, raw = self._steering
        offset = self.params["steering_offset"]
        if kind == "joints":
            steer = np.array([raw[0] - offset, raw[1] - offset, 0.0, 0.0])
        elif kind == "steering_wheel":
            steer = steering_from_wheel_angle(
                raw - offset, self.geometry.steering_ratio, self.geometry
            )
        else:
            steer = steering_from_road_wheel_angle(raw - offset, self.geometry)
        self.steer = np.asarray(steer, float)
        self._update_velocities()

    # --- body twist and acceleration
    def hold_body_twist(
        self, vx: float, vy: float, yaw_rate: float, t_ns: int | None = None
    ) -> None:
        """Body velocity at reference_point (m/s, body frame) and yaw rate (rad/s), sampled at t_ns
        (needed for acceleration_source twist)."""
        self._twist = (float(vx), float(vy), float(yaw_rate))
        self._update_velocities()
        derived = self.params["acceleration_source"] == "twist" and t_ns is not None
        if derived:
            self._derive_acceleration(int(t_ns))
        if derived or self.params["aero_downforce_coefficient"] > 0.0:
            self._hold_loads()

    def hold_acceleration(self, ax: float | None = None, ay: float | None = None) -> None:
        """Body acceleration, m/s^2 (x forward, y left) at the CG: loads with longitudinal and
        lateral transfer. An axis given as None keeps its held value (0 until one is given)."""
        for axis, value in enumerate((ax, ay)):
            if value is not None:
                self._acceleration[axis] = float(value)
        self._hold_loads()

    @property
    def acceleration(self) -> tuple[float, float]:
        """The held body acceleration (ax, ay) at the CG, m/s^2."""
        return tuple(self._acceleration)

    @property
    def yaw_rate(self) -> float:
        """The yaw rate the wheel velocities use (rad/s): the twist's, or kinematic_yaw_rate's."""
        if self._twist is None:
            return 0.0
        if self.params["kinematic_yaw_rate"]:
            return (
                self._twist[0]
                * np.tan(0.5 * (self.steer[0] + self.steer[1]))
                / self.geometry.wheelbase
            )
        return self._twist[2]

    @property
    def body_twist(self) -> tuple[float, float, float]:
        """The held twist at reference_point as the wheel velocities use it: vx, vy (m/s; vy 0 with
        kinematic_yaw_rate) and the yaw rate (rad/s); zeros before one."""
        if self._twist is None:
            return 0.0, 0.0, 0.0
        vx, vy, _ = self._twist
        return vx, 0.0 if self.params["kinematic_yaw_rate"] else vy, self.yaw_rate

    @property
    def steering_input(self) -> float:
        """The held steering input in its own units before steering_offset (the mean of the two
        joints for joints); NaN before one."""
        if self._steering is None:
            return math.nan
        kind, raw = self._steering
        return 0.5 * (raw[0] + raw[1]) if kind == "joints" else raw

    @property
    def airspeed(self) -> float:
        """Forward speed of the held twist (m/s; 0 before one): the airspeed of the
        aerodynamic forces."""
        return 0.0 if self._twist is None else self._twist[0]

    def _derive_acceleration(self, t_ns: int) -> None:
        """a_x = dvx/dt - vy r, a_y = dvy/dt + vx r of the CG (velocity transported from
        reference_point), over the last twist interval with its mean velocities and yaw rate,
        first-order low-passed at accel_filter_hz (exact discretisation for held input). With
        kinematic_yaw_rate, vy = 0 and the kinematic yaw rate, as the wheel velocities use them."""
        vx, vy, _ = self._twist
        vy, yaw_rate = (0.0 if self.params["kinematic_yaw_rate"] else vy), self.yaw_rate
        ref_x, ref_y = self.geometry.reference_point
        cg = (t_ns, vx + yaw_rate * ref_y, vy - yaw_rate * ref_x, yaw_rate)
        last, self._last_twist = self._last_twist, cg
        dt = None if last is None else (t_ns - last[0]) / NS
        if dt is None or dt > DERIVATIVE_GAP or dt < 0.0:
            self._acceleration = [-yaw_rate * cg[2], yaw_rate * cg[1]]
            return
        if dt == 0.0:
            return
        mean_vx, mean_vy, mean_r = ((a + b) / 2.0 for a, b in zip(cg[1:], last[1:]))
        raw = (
            (cg[1] - last[1]) / dt - mean_r * mean_vy,
            (cg[2] - last[2]) / dt + mean_r * mean_vx,
        )
        gain = -math.expm1(-2.0 * math.pi * self.params["accel_filter_hz"] * dt)
        self._acceleration = [a + gain * (r - a) for a, r in zip(self._acceleration, raw)]

    def _hold_loads(self) -> None:
        p = self.params
        downforce, _ = aerodynamic_forces(
            self.airspeed, p["air_density"], p["aero_downforce_coefficient"], 0.0
        )
        self.estimator.hold_normal_force(
            normal_loads(self.geometry, *self._acceleration, downforce, p["aero_balance"])
        )

    def _update_velocities(self) -> None:
        if self._twist is None:
            return
        vx, vy, _ = self._twist
        vy = 0.0 if self.params["kinematic_yaw_rate"] else vy
        wheel_vx, wheel_vy = wheel_velocities(self.geometry, vx, vy, self.yaw_rate, self.steer)
        self.estimator.hold_velocity(wheel_vx, wheel_vy)

    def body_wrench(
        self, forces: np.ndarray, steer: np.ndarray | None = None, airspeed: float | None = None
    ) -> np.ndarray:
        """Summed force (N) and yaw moment (N m) on the vehicle at reference_point, body frame:
        the road's through the four tires' (fx, fy, mz) in their wheel frames, plus the
        aerodynamic drag (aero_drag_coefficient, along -x through the CG): shape (3,). steer and
        airspeed: the road-wheel angles and forward speed the forces were computed with
        (default: those held now)."""
        steer = self.steer if steer is None else steer
        # On Python floats: four tires, a step's worth (NumPy's per-call cost would be most of it).
        ref_x, ref_y = self.geometry.reference_point
        fx_sum = fy_sum = mz_sum = 0.0
        for (x, y), angle, (fx_wheel, fy_wheel, mz) in zip(
            self.geometry.wheel_positions.tolist(), steer.tolist(), forces.tolist()
        ):
            c, s = math.cos(angle), math.sin(angle)
            fx, fy = c * fx_wheel - s * fy_wheel, s * fx_wheel + c * fy_wheel
            fx_sum, fy_sum = fx_sum + fx, fy_sum + fy
            mz_sum += (x - ref_x) * fy - (y - ref_y) * fx + mz
        wrench = np.array([fx_sum, fy_sum, mz_sum])
        p = self.params
        if p["aero_drag_coefficient"] > 0.0:
            _, drag = aerodynamic_forces(
                self.airspeed if airspeed is None else airspeed,
                p["air_density"],
                0.0,
                p["aero_drag_coefficient"],
            )
            wrench[0] -= drag
            # arm from reference_point to the CG: -ref
            wrench[2] -= self.geometry.reference_point[1] * drag
        return wrench
