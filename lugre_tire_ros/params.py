"""The one parameter schema: names, units, defaults, ranges and descriptions.

It feeds the node's parameter declarations, the YAML loader shared by the node, ``replay``
and ``simulate``, the command line's validation and the parameter page (doc/parameters.md).
No rclpy import here.

Defaults for the friction law and the patch length are the published LuGre tire set
of Canudas de Wit, Tsiotras, Velenis, Basset and Gissinger, "Dynamic friction models
for road/tire longitudinal interaction", Vehicle System Dynamics 39(3), 2003 (first in
Canudas de Wit & Tsiotras, IEEE CDC 1999): sigma1 = 4.9487 s/m, sigma2 = 0.0018 s/m,
mu_k = 0.5, mu_s = 0.9, v_s = 12.5 m/s, gamma = 1/2, L = 0.25 m; except sigma0, which is
500 1/m, the stiff case of Tsiotras, Velenis & Sorine (2004), section 5.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

NODE_NAME = "lugre_tire"

#: How a change of a parameter at run time is honoured.
TAKES_EFFECT_NEXT_STEP = "next step"  # friction law, outputs: no reset
REINITIALISES = "re-initialise"  # geometry, load, model: steady state from the held inputs
READ_ONLY = "read-only"  # node wiring: fixed at start-up


class ParameterError(ValueError):
    """An invalid parameter name, type, value or combination; the message names it."""

    def __init__(self, name: str, message: str):
        super().__init__(f"parameter '{name}': {message}")
        self.name = name


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name, kind, default, unit, range and what changing it does."""

    name: str
    kind: str  # "float" | "int" | "str" | "bool" | "float[]" | "str[]" | "float or float[]"
    default: Any
    unit: str
    description: str
    minimum: float | None = None  # inclusive
    maximum: float | None = None
    choices: tuple[str, ...] = ()
    length: int | None = None  # fixed length of an array parameter
    on_change: str = TAKES_EFFECT_NEXT_STEP
    group: str = "model"  # "model" | "axles" | "vehicle" | "friction" | "node"
    fallback: str | None = (
        None  # a per-axle override: unset (None), the shared parameter of this name
    )

    def check(self, value: Any) -> Any:
        """Return the value as stored (tuples for arrays), or raise ParameterError."""
        if value is None and self.fallback is not None:
            return None
        kind = self.kind
        if kind == "float or float[]":
            if not isinstance(value, (list, tuple, np.ndarray)):
                return self._check_scalar(value, "float")
            kind = "float[]"
        if kind.endswith("[]"):
            if isinstance(value, np.ndarray):
                value = value.tolist()
            if not isinstance(value, (list, tuple)):
                raise ParameterError(self.name, f"expected a list of {kind[:-2]}, got {value!r}")
            if self.length is not None and len(value) != self.length:
                raise ParameterError(self.name, f"expected {self.length} values, got {len(value)}")
            return tuple(self._check_scalar(v, kind[:-2]) for v in value)
        return self._check_scalar(value, kind)

    def _check_scalar(self, value: Any, kind: str) -> Any:
        if kind == "float":
            if isinstance(value, bool) or not isinstance(value, float):
                hint = (
                    f" (write {value}.0)"
                    if isinstance(value, int) and not isinstance(value, bool)
                    else ""
                )
                raise ParameterError(self.name, f"expected a float, got {value!r}{hint}")
            if not math.isfinite(value):
                raise ParameterError(self.name, f"must be finite, got {value!r}")
            self._check_range(value)
        elif kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ParameterError(self.name, f"expected an integer, got {value!r}")
            self._check_range(value)
        elif kind == "bool":
            if not isinstance(value, bool):
                raise ParameterError(self.name, f"expected true or false, got {value!r}")
        elif kind == "str":
            if isinstance(value, bool):
                raise ParameterError(
                    self.name,
                    f"expected a string, got the boolean {value!r} (in a parameter file "
                    "a bare y, n, yes, no, on or off is one to ROS: quote it)",
                )
            if not isinstance(value, str):
                raise ParameterError(self.name, f"expected a string, got {value!r}")
            if self.choices and value not in self.choices:
                raise ParameterError(
                    self.name, f"must be one of {', '.join(self.choices)}; got {value!r}"
                )
        return value

    def _check_range(self, value: float) -> None:
        lo, hi = self.minimum, self.maximum
        if value != 0 and abs(value) < sys.float_info.min:
            raise ParameterError(
                self.name, f"must be 0 or a normal number, got the subnormal {value!r}"
            )
        if lo is not None and value < lo:
            raise ParameterError(self.name, f"must be >= {lo:g}, got {value!r}")
        if hi is not None and value > hi:
            raise ParameterError(self.name, f"must be <= {hi:g}, got {value!r}")

    @property
    def default_text(self) -> str:
        """The default as the parameter table shows it."""
        if self.fallback is not None:
            return f"unset: `{self.fallback}`"
        default = list(self.default) if isinstance(self.default, tuple) else self.default
        return str(default).lower() if isinstance(default, bool) else f"`{default}`"

    @property
    def range_text(self) -> str:
        if self.choices:
            return " \\| ".join(self.choices)
        if self.minimum is None and self.maximum is None:
            return ""
        lo = "" if self.minimum is None else f"{self.minimum:g}"
        hi = "" if self.maximum is None else f"{self.maximum:g}"
        return f"[{lo}, {hi}]"


#: imu_axes' choices and the body axes each measures.
IMU_AXES = {"xy": "xy", "x_only": "x", "y_only": "y"}


def imu_axis_names(p: dict[str, Any]) -> str:
    """The body axes the accelerometer measures, of "xy" (imu_axes)."""
    return IMU_AXES[p["imu_axes"]]


def _spec(*args, **kwargs) -> ParamSpec:
    return ParamSpec(*args, **kwargs)


SCHEMA: tuple[ParamSpec, ...] = (
    # --- model selection and stepping
    _spec(
        "rate_hz",
        "float",
        1000.0,
        "Hz",
        "Fixed stepping rate of the estimator; inputs are held over each step.",
        minimum=10.0,
        maximum=20000.0,
        on_change=REINITIALISES,
    ),
    _spec(
        "input_hold",
        "str",
        "zoh",
        "",
        "replay and simulate: zoh holds each input sample until the next; linear interpolates "
        "each input between its own samples (for inputs slower than rate_hz, e.g. 25 Hz logs, "
        "whose held jumps would otherwise excite the bristle damping).",
        choices=("zoh", "linear"),
    ),
    _spec(
        "input_lowpass_hz",
        "float",
        0.0,
        "Hz",
        "Cut-off of a first-order low-pass on the held inputs, stepped at rate_hz (node, replay "
        "and simulate alike): smooths held jumps where inputs cannot be interpolated (the live "
        "node). 0: off.",
        minimum=0.0,
        maximum=10000.0,
    ),
    _spec(
        "input_time",
        "str",
        "arrival",
        "",
        "The time an input sample is held from. arrival: its receipt on the node clock (replay "
        "and fit: its log time); no added latency, but a sample delivered a step late shifts "
        "its held jump by a step. header: its header stamp (a message without one, "
        "std_msgs/Float64: its receipt / log time), held no earlier than input_delay before its "
        "receipt (a later one is counted late); the node steps input_delay behind its clock, in "
        "stamp order, and so gives replay's forces under play --clock (doc/inputs.md).",
        choices=("arrival", "header"),
        on_change=READ_ONLY,
    ),
    _spec(
        "input_delay",
        "float",
        0.02,
        "s",
        "input_time header: how far the steps run behind the node clock to wait for samples in "
        "transit, the latency it adds to tire_force. Choose it above the inputs' "
        "stamp-to-receipt latency (the diagnostics' '<topic> latency max (s)'). Range 0-10 s: "
        "the node keeps input_delay of samples queued.",
        minimum=0.0,
        maximum=10.0,
    ),
    _spec(
        "model",
        "str",
        "exact",
        "",
        "exact: method-of-moments lumped model (TVS 2004, eqs. 9-19); kappa / kappa_ss: "
        "approximate lumped models (eqs. 29-33); distributed: PDE reference solver.",
        choices=("exact", "kappa", "kappa_ss", "distributed"),
        on_change=REINITIALISES,
    ),
    _spec(
        "integrator",
        "str",
        "closed_form",
        "",
        "Integrator of the exact model: closed_form steps the moment ODEs exactly, piece by "
        "piece between the kinks of their boundary values (no step-size error); rk4 is "
        "classical fourth-order Runge-Kutta on the same pieces, sub-stepped where C0 h or the "
        "patch speed times h / l exceed 0.5 (l the shortest load segment), as a fixed-step RK4 "
        "model would step them. The approximate models keep their exponential RK4. A change "
        "keeps the state.",
        choices=("closed_form", "rk4"),
    ),
    _spec(
        "kappa",
        "float",
        1.2,
        "",
        "Constant kappa of the approximate lumped model (eq. 29), for forces and "
        "aligning torque; used with model = kappa.",
        minimum=0.1,
        maximum=10.0,
    ),
    _spec(
        "distribution",
        "str",
        "quartic",
        "",
        "Normal-load distribution along the patch (TVS 2004, sec. 4); "
        "piecewise: a measured shape, load_breakpoints / load_degree / load_coefficients.",
        choices=("uniform", "trapezoidal", "quartic", "piecewise"),
        on_change=REINITIALISES,
    ),
    _spec(
        "normal_force",
        "float",
        4000.0,
        "N",
        "Total normal load Fn on the tire (eq. 14); the load shape is scaled so that its "
        "integral equals it. Range: from 1 N (less is no tire on a road; the model divides by "
        "Fn) to 1e5 N (a heavy truck tire's rated load is about 4e4 N).",
        minimum=1.0,
        maximum=1.0e5,
    ),
    _spec(
        "patch_length",
        "float",
        0.25,
        "m",
        "Contact patch length L.",
        minimum=0.01,
        maximum=2.0,
        on_change=REINITIALISES,
    ),
    _spec(
        "wheel_radius",
        "float or float[]",
        0.3,
        "m",
        "Effective rolling radius r (v_rx = omega r - vx). Vehicle "
        "mode: one value, or four [fl, fr, rl, rr], each for its own wheel's omega r.",
        minimum=0.05,
        maximum=3.0,
        length=4,
    ),
    _spec(
        "trapezoid_a",
        "float",
        0.05,
        "m",
        "Trapezoidal load: end of the rising ramp (load 0 at xi = 0, fmax at a).",
        minimum=0.0,
        maximum=2.0,
        on_change=REINITIALISES,
    ),
    _spec(
        "trapezoid_b",
        "float",
        0.15,
        "m",
        "Trapezoidal load: start of the falling ramp (fmax at b, 0 at xi = L).",
        minimum=0.0,
        maximum=2.0,
        on_change=REINITIALISES,
    ),
    _spec(
        "quartic_coefficients",
        "float[]",
        (0.0, 1.0, -6.787811111, 13.094217144, -7.771890793),
        "shape",
        "Quartic load shape c0..c4 of fn(xi) = sum c_k xi^k, xi in m (eq. 23); scaled to "
        "normal_force, must be >= 0 on [0, L]. Default: same Fn and pneumatic trail as the "
        "default trapezoid. Range: each within +-1e6 (the shape is scaled to normal_force, so "
        "only ratios matter; the bound keeps its integral far from overflow).",
        length=5,
        minimum=-1.0e6,
        maximum=1.0e6,
        on_change=REINITIALISES,
    ),
    _spec(
        "load_breakpoints",
        "float[]",
        (0.0, 0.05, 0.15, 0.25),
        "m",
        "Piecewise load: the segment ends "
        "xi_0 = 0 < xi_1 < ... < xi_S = patch_length, from the leading edge.",
        minimum=0.0,
        maximum=2.0,
        on_change=REINITIALISES,
    ),
    _spec(
        "load_degree",
        "int",
        1,
        "",
        "Piecewise load: the degree d of every segment's polynomial.",
        minimum=0,
        maximum=4,
        on_change=REINITIALISES,
    ),
    _spec(
        "load_coefficients",
        "float[]",
        (0.0, 1.0, 1.0, 0.0, 1.0, -1.0),
        "shape",
        "Piecewise load: c_j0..c_jd of fn = sum c_jk u^k on segment j in its local coordinate u "
        "= (xi - xi_j) / (xi_(j+1) - xi_j) in [0, 1] (not metres), segment after segment: S (d "
        "+ 1) values. Scaled so that the load's integral over the patch equals normal_force; "
        "must be >= 0 on every segment. Default: the default trapezoid.",
        on_change=REINITIALISES,
    ),
    _spec(
        "load_continuous",
        "bool",
        True,
        "",
        "Piecewise load: true requires the segments to meet at every "
        "interior breakpoint (within 1e-6 of the peak); false allows the load to jump there.",
        on_change=REINITIALISES,
    ),
    _spec(
        "sigma0",
        "float[]",
        (500.0, 500.0),
        "1/m",
        "Bristle stiffness [x, y] (eq. 2). Range: 1-1e5 1/m (tires measure 100-1000; below 1 "
        "the bristles need metres of deflection, above 1e5 the stiff steps need more sub-steps "
        "than a real-time step allows).",
        length=2,
        minimum=1.0,
        maximum=1.0e5,
    ),
    _spec(
        "sigma1",
        "float[]",
        (4.9487, 4.9487),
        "s/m",
        "Bristle damping [x, y] (eq. 2).",
        length=2,
        minimum=0.0,
        maximum=1.0e3,
    ),
    _spec(
        "sigma2",
        "float[]",
        (0.0018, 0.0018),
        "s/m",
        "Viscous relative damping [x, y] (eq. 2).",
        length=2,
        minimum=0.0,
        maximum=1.0e2,
    ),
    _spec(
        "mu_k",
        "float",
        0.5,
        "",
        "Kinetic (Coulomb) friction coefficient (eq. 6). Range: 0.01-5 (polished ice is about "
        "0.05; below 0.01 the friction bound divides to rounding noise).",
        minimum=0.01,
        maximum=5.0,
    ),
    _spec(
        "mu_s",
        "float",
        0.9,
        "",
        "Static friction coefficient, >= mu_k (eq. 6). Range: 0.01-5, as mu_k's.",
        minimum=0.01,
        maximum=5.0,
    ),
    _spec(
        "stribeck_velocity",
        "float",
        12.5,
        "m/s",
        "Stribeck velocity v_s (eq. 6). Range: 0.01-1e3 m/s (measured 1-20; below 0.01 (|v_r| / "
        "v_s)^gamma overflows at the largest slip).",
        minimum=0.01,
        maximum=1.0e3,
    ),
    _spec(
        "stribeck_exponent",
        "float",
        0.5,
        "",
        "Stribeck exponent gamma in exp(-(|v_r|/v_s)^gamma) (eq. 6). Range: 0.01-10 "
        "(measured 0.5-2).",
        minimum=0.01,
        maximum=10.0,
    ),
    _spec(
        "friction_level",
        "float",
        1.0,
        "",
        "Road friction level theta: scales the Coulomb/Stribeck curve, g_theta = theta g, so C0 "
        "= sigma0 |v_r| / (theta g) (Canudas de Wit et al., VSD 39(3), 2003). 1 dry reference "
        "road; about 0.5-0.7 wet. Range: 0.01-2 (below 0.01 no road holds a car: the friction "
        "bound divides to rounding noise).",
        minimum=0.01,
        maximum=2.0,
    ),
    _spec(
        "standstill_speed",
        "float",
        0.1,
        "m/s",
        "Low-speed mechanism: the slip velocity is scaled by 1 - exp(-(V / v_0)^2), V = "
        "max(|omega r|, |v|) the wheel's travel speed, so velocity noise at standstill (no "
        "transport to flush the bristles) does not wind them up to the friction limit; 1 to "
        "rounding above 6 v_0. 0: off (the paper's model at every speed).",
        minimum=0.0,
        maximum=10.0,
    ),
    _spec(
        "friction_bound",
        "bool",
        True,
        "",
        "Limit the bristle force F - sigma2 v_r Fn (eq. 2) to theta mu_s Fn, scaling the "
        "aligning moment alike: the sigma1 dz/dt term is unbounded when v_r jumps (held inputs "
        "of slow logs) or reverses at rest. false: the paper's model's output as is (as the "
        "distributed reference).",
    ),
    _spec(
        "closure_history",
        "float",
        2.0,
        "s",
        "Input history kept for the closure (sec. 3.1). Characteristics older than this "
        "(transit L/|omega r| longer than it) start from a tracked profile at the horizon.",
        minimum=0.01,
        maximum=60.0,
        on_change=REINITIALISES,
    ),
    # --- vehicle mode: four tires from car signals (lugre_tire_ros.vehicle)
    _spec(
        "mode",
        "str",
        "wheel",
        "",
        "wheel: one tire from joint_states + wheel_velocity; vehicle: four tires from "
        "wheel speeds, body twist, steering and (optionally) an IMU.",
        choices=("wheel", "vehicle"),
        on_change=READ_ONLY,
        group="vehicle",
    ),
    _spec(
        "wheel_joints",
        "str[]",
        ("wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"),
        "",
        "Vehicle mode: JointState names of the front-left, front-right, rear-left, "
        "rear-right wheels.",
        length=4,
        on_change=READ_ONLY,
        group="vehicle",
    ),
    _spec(
        "wheel_speed_unit",
        "str",
        "rad/s",
        "",
        "Vehicle mode: unit of the wheel speeds in joint_states "
        "(m/s: linear speed, divided by wheel_radius).",
        choices=("rad/s", "m/s"),
        group="vehicle",
    ),
    _spec(
        "steering_source",
        "str",
        "steering_wheel",
        "",
        "Vehicle mode: steering_wheel (std_msgs/Float64 on steering_wheel_angle, rad, divided "
        "by steering_ratio, Ackermann), road_wheel (std_msgs/Float64 on road_wheel_angle, rad, "
        "the mean of the front road-wheel angles, Ackermann), joints (steering_joints in "
        "joint_states, per-wheel road-wheel angles, rad, no Ackermann) or none.",
        choices=("steering_wheel", "road_wheel", "joints", "none"),
        on_change=READ_ONLY,
        group="vehicle",
    ),
    _spec(
        "steering_offset",
        "float",
        0.0,
        "rad",
        "Vehicle mode: zero offset of the steering input, in its own units (steering-wheel or "
        "road-wheel angle; each joint for joints), subtracted before steering_ratio and "
        "Ackermann (lugre-tire calibrate estimates it).",
        minimum=-20.0,
        maximum=20.0,
        group="vehicle",
    ),
    _spec(
        "steering_joints",
        "str[]",
        ("steer_fl", "steer_fr"),
        "",
        "Vehicle mode: JointState names of the "
        "front-left and front-right road-wheel steering angles.",
        length=2,
        on_change=READ_ONLY,
        group="vehicle",
    ),
    _spec(
        "steering_ratio",
        "float",
        15.0,
        "",
        "Vehicle mode: steering-wheel angle / road-wheel angle.",
        minimum=1.0,
        maximum=100.0,
        group="vehicle",
    ),
    _spec(
        "body_twist",
        "str",
        "twist",
        "",
        "Vehicle mode: message type of body_twist: twist (geometry_msgs/TwistStamped) or "
        "odometry (nav_msgs/Odometry); linear x, y and angular z at reference_point, body frame.",
        choices=("twist", "odometry"),
        on_change=READ_ONLY,
        group="vehicle",
    ),
    _spec(
        "kinematic_yaw_rate",
        "bool",
        False,
        "",
        "Vehicle mode: take the yaw rate as vx tan(delta) / wheelbase and vy = 0 at "
        "reference_point (for logs that measure neither; put reference_point on the rear axle).",
        group="vehicle",
    ),
    _spec(
        "acceleration_source",
        "str",
        "none",
        "",
        "Vehicle mode: body acceleration for load transfer: none (static loads), imu "
        "(sensor_msgs/Imu linear_acceleration), topics (std_msgs/Float64 on acceleration_x, "
        "acceleration_y, m/s^2) or twist (from body_twist at the CG: a_x = dvx/dt - vy r, a_y = "
        "dvy/dt + vx r, low-passed at accel_filter_hz).",
        choices=("none", "imu", "topics", "twist"),
        on_change=READ_ONLY,
        group="vehicle",
    ),
    _spec(
        "imu_axes",
        "str",
        "xy",
        "",
        "Vehicle mode: the axes the accelerometer (imu or topics) measures: xy, x_only or "
        "y_only (names no YAML parser reads as a boolean, as ROS's reads a bare y); an axis not "
        "measured is taken as 0 for load transfer.",
        choices=tuple(IMU_AXES),
        on_change=READ_ONLY,
        group="vehicle",
    ),
    _spec(
        "accel_filter_hz",
        "float",
        2.0,
        "Hz",
        "Vehicle mode, acceleration_source twist: cut-off of the first-order low-pass on the "
        "accelerations derived from the body twist. Range: 0.01-1000 Hz (below, a time constant "
        "of minutes).",
        minimum=0.01,
        maximum=1000.0,
        group="vehicle",
    ),
    _spec(
        "wheel_speed_scale",
        "float[]",
        (1.0, 1.0, 1.0, 1.0),
        "",
        "Vehicle mode: factor on each wheel speed "
        "[fl, fr, rl, rr] (sensor or radius calibration; lugre-tire calibrate estimates it).",
        length=4,
        minimum=0.5,
        maximum=2.0,
        group="vehicle",
    ),
    _spec(
        "aero_downforce_coefficient",
        "float",
        0.0,
        "m^2",
        "Vehicle mode: downforce area ClA: 0.5 rho ClA vx^2 is "
        "added to the normal loads (front share aero_balance).",
        minimum=0.0,
        maximum=100.0,
        group="vehicle",
    ),
    _spec(
        "aero_drag_coefficient",
        "float",
        0.0,
        "m^2",
        "Vehicle mode: drag area CdA: -0.5 rho CdA vx |vx| is added to the body wrench's x "
        "force (tire_force/body is then the road's and the air's force).",
        minimum=0.0,
        maximum=100.0,
        group="vehicle",
    ),
    _spec(
        "aero_balance",
        "float",
        0.5,
        "",
        "Vehicle mode: share of the downforce on the front axle.",
        minimum=0.0,
        maximum=1.0,
        group="vehicle",
    ),
    _spec(
        "air_density",
        "float",
        1.225,
        "kg/m^3",
        "Vehicle mode: air density rho (ISA sea level 1.225). Range: 0.01-5 kg/m^3 (air at 30 "
        "km altitude is about 0.02).",
        minimum=0.01,
        maximum=5.0,
        group="vehicle",
    ),
    _spec(
        "mass",
        "float",
        1600.0,
        "kg",
        "Vehicle mode: total mass.",
        minimum=1.0,
        maximum=1.0e5,
        group="vehicle",
    ),
    _spec(
        "cg_to_front_axle",
        "float",
        1.2,
        "m",
        "Vehicle mode: CG to front axle a.",
        minimum=0.01,
        maximum=20.0,
        group="vehicle",
    ),
    _spec(
        "cg_to_rear_axle",
        "float",
        1.5,
        "m",
        "Vehicle mode: CG to rear axle b.",
        minimum=0.01,
        maximum=20.0,
        group="vehicle",
    ),
    _spec(
        "track_front",
        "float",
        1.55,
        "m",
        "Vehicle mode: front track width.",
        minimum=0.1,
        maximum=10.0,
        group="vehicle",
    ),
    _spec(
        "track_rear",
        "float",
        1.55,
        "m",
        "Vehicle mode: rear track width.",
        minimum=0.1,
        maximum=10.0,
        group="vehicle",
    ),
    _spec(
        "yaw_inertia",
        "float",
        0.0,
        "kg m^2",
        "Vehicle mode: yaw moment of inertia about the CG. Given (> 0), fit adds the yaw "
        "balance (yaw_inertia times the yaw acceleration of the measured yaw rate equals the "
        "tires' yaw moment about the CG), which tells the front tires from the rear ones; 0: "
        "not used (m a b, a radius of gyration of sqrt(a b), is a first guess).",
        minimum=0.0,
        maximum=1.0e7,
        group="vehicle",
    ),
    _spec(
        "cg_height",
        "float",
        0.55,
        "m",
        "Vehicle mode: CG height (load transfer).",
        minimum=0.0,
        maximum=10.0,
        group="vehicle",
    ),
    _spec(
        "reference_point",
        "float[]",
        (0.0, 0.0),
        "m",
        "Vehicle mode: [x, y] from the CG of the point whose "
        "velocity body_twist gives, and about which the body wrench is summed.",
        length=2,
        group="vehicle",
    ),
    _spec(
        "body_frame_id",
        "str",
        "base_link",
        "",
        "Vehicle mode: frame_id of the summed body wrench (tire_force/body) at reference_point.",
        group="vehicle",
    ),
    # --- road-friction estimation (lugre_tire_ros.identification.level)
    _spec(
        "estimate_friction",
        "bool",
        False,
        "",
        "Estimate the road's friction level theta online (scalar EKF over the exact model) and "
        "publish it on friction_level; the model then runs at the estimate. Wheel mode needs "
        "wheel_torque, vehicle mode an acceleration_source (imu, topics or twist: m a = sum F "
        "on the measured axes).",
        on_change=READ_ONLY,
        group="friction",
    ),
    _spec(
        "wheel_inertia",
        "float",
        1.2,
        "kg m^2",
        "Spin inertia J of wheel, tire and hub about the axle: J d(omega)/dt = T - r fx "
        "(wheel-mode friction estimation). Range: 0.001-1000 kg m^2 (a bicycle wheel "
        "is about 0.1).",
        minimum=0.001,
        maximum=1.0e3,
        group="friction",
    ),
    _spec(
        "wheel_torque_noise",
        "float",
        5.0,
        "N m",
        "Standard deviation of a wheel_torque sample. Range: 0.001-1e5 N m (the EKF divides by "
        "its square).",
        minimum=0.001,
        maximum=1.0e5,
        group="friction",
    ),
    _spec(
        "wheel_speed_noise",
        "float",
        0.01,
        "rad/s",
        "Standard deviation of a wheel-spin sample (the "
        "J d(omega)/dt term). Range: 1e-6-100 rad/s (the EKF divides by its square).",
        minimum=1e-06,
        maximum=100.0,
        group="friction",
    ),
    _spec(
        "acceleration_noise",
        "float",
        0.3,
        "m/s^2",
        "Standard deviation of a body-acceleration sample (IMU, Float64 topic or "
        "twist-derived), including what m a = sum F leaves out (drag, grade; vehicle-mode "
        "friction estimation). Range: 1e-6-100 m/s^2 (the EKF divides by its square).",
        minimum=1e-06,
        maximum=100.0,
        group="friction",
    ),
    _spec(
        "friction_update_period",
        "float",
        0.01,
        "s",
        "Interval between the filter's updates: the force impulse over it is one measurement.",
        minimum=0.001,
        maximum=10.0,
        group="friction",
    ),
    _spec(
        "friction_min_excitation",
        "float",
        100.0,
        "N",
        "Updates need the modelled force to change by at least this much per unit of theta "
        "(|dF/dtheta|); below it (free rolling, small slip: the force does not depend on theta) "
        "the estimate is held and its standard deviation grows.",
        minimum=0.0,
        maximum=1.0e6,
        group="friction",
    ),
    _spec(
        "friction_level_std",
        "float",
        0.3,
        "",
        "Standard deviation of the initial estimate (friction_level); setting friction_level or "
        "this restarts the filter. Range: 0.001-10 (the EKF divides by its square).",
        minimum=0.001,
        maximum=10.0,
        group="friction",
    ),
    _spec(
        "friction_level_rate_std",
        "float",
        0.2,
        "1/sqrt(s)",
        "Random walk of theta: its variance grows by this squared per second; larger tracks a "
        "change of road faster and noisier. Range: 1e-6-100 (the EKF's process noise).",
        minimum=1e-06,
        maximum=100.0,
        group="friction",
    ),
    # --- node wiring
    _spec(
        "wheel_joint",
        "str",
        "wheel",
        "",
        "JointState name whose velocity (rad/s) is the wheel spin omega.",
        on_change=READ_ONLY,
        group="node",
    ),
    _spec(
        "frame_id",
        "str",
        "wheel",
        "",
        "header.frame_id of the published WrenchStamped (the wheel frame, REP 103).",
        group="node",
    ),
    _spec(
        "input_timeout",
        "float",
        0.1,
        "s",
        "Inputs older than this stop publication (state stale); the estimator re-initialises at "
        "steady state when they resume. Range: 0.001-60 s (a 1 ms timeout stales between 1 kHz "
        "samples already).",
        minimum=0.001,
        maximum=60.0,
        group="node",
    ),
    _spec(
        "input_qos",
        "str",
        "sensor_data",
        "",
        "QoS of the input subscriptions: sensor_data (best effort) or reliable.",
        choices=("sensor_data", "reliable"),
        on_change=READ_ONLY,
        group="node",
    ),
    _spec(
        "step_batch",
        "int",
        1,
        "",
        "Steps per tick of the node's step timer: 1 computes and publishes every step at its "
        "time; N > 1 wakes once per N steps (less timer CPU) and publishes them together, up to "
        "N - 1 periods late (the output publishers keep max(10, N) messages: subscribers need "
        "that depth).",
        minimum=1,
        maximum=1000,
        on_change=READ_ONLY,
        group="node",
    ),
    _spec(
        "publish_decimation",
        "int",
        1,
        "",
        "Publish tire_force every N-th step.",
        minimum=1,
        maximum=10000,
        group="node",
    ),
)

#: Vehicle mode's axles: front (fl, fr) and rear (rl, rr) tires may differ.
AXLES = ("front", "rear")
#: The tire parameters an axle may set for itself, as front.NAME and rear.NAME (ROS's nested names:
#: `front: {sigma0: [..]}` in a parameter file); unset, the axle's tires take the shared NAME.
AXLE_PARAMETERS = (
    "sigma0",
    "sigma1",
    "sigma2",
    "mu_k",
    "mu_s",
    "stribeck_velocity",
    "stribeck_exponent",
    "patch_length",
    "distribution",
    "trapezoid_a",
    "trapezoid_b",
    "quartic_coefficients",
    "load_breakpoints",
    "load_degree",
    "load_coefficients",
    "load_continuous",
)


def _axle_spec(axle: str, shared: ParamSpec) -> ParamSpec:
    return dataclasses.replace(
        shared,
        name=f"{axle}.{shared.name}",
        default=None,
        group="axles",
        fallback=shared.name,
        description=f"Vehicle mode, the {axle} tires' own {shared.name} (unset: the shared "
        f"one). {shared.description}",
    )


_SHARED = {spec.name: spec for spec in SCHEMA}
_FIRST_VEHICLE = next(k for k, spec in enumerate(SCHEMA) if spec.group == "vehicle")
SCHEMA = (
    SCHEMA[:_FIRST_VEHICLE]
    + tuple(_axle_spec(axle, _SHARED[name]) for axle in AXLES for name in AXLE_PARAMETERS)
    + SCHEMA[_FIRST_VEHICLE:]
)

SPECS: dict[str, ParamSpec] = {spec.name: spec for spec in SCHEMA}

#: The parameters that make the load shape together: the node applies a request that sets any of
#: them as one set or not at all (a load half changed is no user's intent).
LOAD_SHAPE = frozenset(
    {
        "distribution",
        "patch_length",
        "trapezoid_a",
        "trapezoid_b",
        "quartic_coefficients",
        "load_breakpoints",
        "load_degree",
        "load_coefficients",
        "load_continuous",
    }
)


def defaults() -> dict[str, Any]:
    """All parameters at their defaults."""
    return {spec.name: spec.default for spec in SCHEMA}


def validate(values: dict[str, Any], base: dict[str, Any] | None = None) -> dict[str, Any]:
    """Merge ``values`` over ``base`` (default: the defaults) and check them as a set.

    Raises ParameterError naming the first unknown name, wrong type, out-of-range value
    or invalid combination. Returns the complete, checked parameter dict.
    """
    merged = dict(defaults() if base is None else base)
    for name, value in values.items():
        spec = SPECS.get(name)
        if spec is None:
            raise ParameterError(name, "unknown parameter")
        merged[name] = spec.check(value)
    _check_combinations(merged)
    return merged


def model_wheel_radius(p: dict[str, Any]) -> float:
    """The radius the tire model multiplies omega by: wheel_radius, or the mean of four
    (vehicle mode then holds each wheel's spin as omega_i r_i / that mean, so omega r is
    each wheel's own)."""
    return float(np.mean(p["wheel_radius"]))


class TireGroup(NamedTuple):
    """Tires that share one tire parameter set:
    their indices (a slice of the n tires) and the set."""

    tires: slice
    params: dict[str, Any]


def axle_params(p: dict[str, Any], axle: str) -> dict[str, Any]:
    """The parameters of an axle's tires: p with each set axle.NAME as NAME."""
    own = {
        name: p[f"{axle}.{name}"]
        for name in AXLE_PARAMETERS
        if p.get(f"{axle}.{name}") is not None
    }
    return dict(p, **own) if own else p


def has_axle_tires(p: dict[str, Any]) -> bool:
    """Whether any axle sets a tire parameter of its own."""
    return any(p.get(f"{axle}.{name}") is not None for axle in AXLES for name in AXLE_PARAMETERS)


def tire_groups(p: dict[str, Any], n: int) -> list[TireGroup]:
    """The n tires in groups of one parameter set each: all of them, or in vehicle mode with
    per-axle tires the front (fl, fr) and the rear (rl, rr) axle."""
    if not has_axle_tires(p):
        return [TireGroup(slice(0, n), p)]
    return [
        TireGroup(slice(2 * k, 2 * k + 2), axle_params(p, axle)) for k, axle in enumerate(AXLES)
    ]


def _check_combinations(p: dict[str, Any]) -> None:
    if isinstance(p["wheel_radius"], tuple) and p["mode"] != "vehicle":
        raise ParameterError("wheel_radius", "four values need mode: vehicle")
    if p["estimate_friction"] and p["mode"] == "vehicle" and p["acceleration_source"] == "none":
        raise ParameterError(
            "estimate_friction",
            "vehicle mode measures the tire forces by the body acceleration: "
            "set acceleration_source (imu, topics or twist)",
        )
    _check_tire(p)
    if has_axle_tires(p):
        if p["mode"] != "vehicle":
            name = next(
                f"{axle}.{n}"
                for axle in AXLES
                for n in AXLE_PARAMETERS
                if p[f"{axle}.{n}"] is not None
            )
            raise ParameterError(name, "per-axle tire parameters need mode: vehicle")
        for axle in AXLES:
            _check_tire(axle_params(p, axle), f"{axle}.")


def _check_tire(p: dict[str, Any], axle: str = "") -> None:
    """The tire parameters' combinations (friction law, load shape); axle: 'front.' or 'rear.'
    naming an axle's set in the error."""
    try:
        _check_tire_set(p)
    except ParameterError as exc:
        if not axle:
            raise
        own = p.get(axle + exc.name) is not None
        raise ParameterError(
            axle + exc.name if own else exc.name,
            str(exc).split(": ", 1)[1] + ("" if own else f" (the {axle[:-1]} tires')"),
        ) from None


def _check_tire_set(p: dict[str, Any]) -> None:
    if p["mu_s"] < p["mu_k"]:
        raise ParameterError("mu_s", f"must be >= mu_k ({p['mu_k']}), got {p['mu_s']}")
    length = p["patch_length"]
    if p["distribution"] == "trapezoidal":
        a, b = p["trapezoid_a"], p["trapezoid_b"]
        if not a < b:
            raise ParameterError("trapezoid_a", f"must be < trapezoid_b ({b}), got {a}")
        if b > length:
            raise ParameterError("trapezoid_b", f"must be <= patch_length ({length}), got {b}")
    if p["distribution"] == "quartic":
        name, problem = _shape_error(length, tuple(p["quartic_coefficients"]))
    elif p["distribution"] == "piecewise":
        name, problem = _shape_error(
            length,
            tuple(p["load_coefficients"]),
            tuple(p["load_breakpoints"]),
            p["load_degree"],
            p["load_continuous"],
        )
    else:
        name, problem = "", ""
    if problem:
        raise ParameterError(name, problem)


@functools.lru_cache(maxsize=64)
def _shape_error(length: float, coefficients: tuple[float, ...], *piecewise) -> tuple[str, str]:
    """(parameter, reason) from model.loads.quartic_shape_error or, given (breakpoints,
    degree, continuous), piecewise_shape_error; remembered: validate() runs at every
    friction-level update."""
    from .model import loads

    if not piecewise:
        return "quartic_coefficients", loads.quartic_shape_error(coefficients, length)
    breakpoints, degree, continuous = piecewise
    return loads.piecewise_shape_error(breakpoints, coefficients, degree, continuous, length)


def load_file(path: str | Path, node_name: str = NODE_NAME) -> dict[str, Any]:
    """Read a ROS 2 parameter file (``node_name: {ros__parameters: {...}}``) and validate it.

    ``/node_name`` and the wildcard ``/**`` are accepted as the node key, as rclpy does.
    Raises ParameterError (bad parameters) or OSError / ValueError (unreadable file).
    """
    import yaml

    data = Path(path).read_bytes()
    try:
        document = yaml.safe_load(data.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"{path}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset {exc.start})"
        ) from None
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({str(exc).splitlines()[0]})") from None
    if document is None:
        raise ValueError(f"{path}: empty; expected '{node_name}: {{ros__parameters: {{...}}}}'")
    if not isinstance(document, dict):
        raise ValueError(f"{path}: expected '{node_name}: {{ros__parameters: {{...}}}}'")
    values: dict[str, Any] = {}
    for key in ("/**", node_name, "/" + node_name):
        section = document.get(key)
        if section is None:
            continue
        if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
            raise ValueError(f"{path}: '{key}' has no 'ros__parameters' mapping")
        values.update(flattened(section["ros__parameters"]))
    if not values and document:
        raise ValueError(f"{path}: no '{node_name}' (or '/**') section with ros__parameters")
    return validate(values)


def flattened(values: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested parameter mappings as ROS names them: {front: {sigma0: v}} -> {front.sigma0: v}."""
    out: dict[str, Any] = {}
    for name, value in values.items():
        if isinstance(value, dict):
            out.update(flattened(value, f"{prefix}{name}."))
        else:
            out[f"{prefix}{name}"] = value
    return out


def _cell(text: str) -> str:
    """Text as one Markdown table cell: a pipe (|v_r|) would end the cell, so it is escaped."""
    return text.replace("|", "\\|")


#: The parameter page's introduction (doc/parameters.md, generated by parameter_page_text).
PAGE_INTRO = """\
One schema (`lugre_tire_ros/params.py`) feeds the node's declarations, the YAML loader, the CLI,
`config/lugre_tire.yaml` and this page. Defaults: Canudas de Wit, Tsiotras, Velenis, Basset &
Gissinger, *Dynamic friction models for road/tire longitudinal interaction*, Vehicle System
Dynamics 39(3), 2003 (σ1, σ2, μ_k, μ_s, v_s, γ, L), with σ0 = 500 1/m, the stiff case of the 2004
paper; the default quartic has the default trapezoid's Fn and small-slip pneumatic trail. Floats
must be written as floats in YAML (`40.0`, not `40`).

*On change* says what a change at run time (`/lugre_tire/set_parameters`) does: **next step**
(taken at the next step, no reset), **re-initialise** (the model is rebuilt at the steady state of
the held inputs) or **read-only** (fixed at start-up). A range `(a, b]` excludes a, `[a, b]`
includes it."""


def parameter_page_text() -> str:
    """doc/parameters.md:
    every parameter of the schema by group, generated (a test holds it current).

    Regenerate with ``python -c "from lugre_tire_ros import params;
    params.write_parameter_page()"``.
    """
    lines = [
        "# Parameters",
        "",
        "<!-- Generated from lugre_tire_ros.params.SCHEMA by parameter_page_text(); do "
        "not edit. -->",
        "",
        PAGE_INTRO,
    ]
    header = [
        "| name | type | unit | default | range | on change | description |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    group = None
    for spec in SCHEMA:
        if spec.group != group:
            group = spec.group
            title = GROUP_TITLES[group]
            lines += ["", f"## {title[0].upper()}{title[1:]}", "", *header]
        if spec.fallback:
            description = f"The {spec.name.split('.')[0]} tires' own `{spec.fallback}`."
        else:
            description = _cell(spec.description)
        lines.append(
            f"| `{spec.name}` | {spec.kind} | {_cell(spec.unit)} | {_cell(spec.default_text)} | "
            f"{spec.range_text} | {spec.on_change} | {description} |"
        )
    return "\n".join(lines) + "\n"


def write_parameter_page(path: str | Path | None = None) -> Path:
    """Write parameter_page_text() to doc/parameters.md of this checkout (or to path)."""
    target = (
        Path(path)
        if path is not None
        else Path(__file__).resolve().parents[1] / "doc" / "parameters.md"
    )
    target.write_text(parameter_page_text())
    return target


GROUP_TITLES = {
    "model": "model: selection, stepping, load and friction law",
    "axles": "vehicle mode, per axle: the front and rear tires' own values (unset: the shared "
    "ones; types, units and ranges as theirs)",
    "vehicle": "vehicle mode: four tires from car signals",
    "friction": "road-friction estimation",
    "node": "node wiring",
}


def _yaml_value(value) -> str:
    if isinstance(value, tuple):
        return "[" + ", ".join(_yaml_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def parameter_file_text() -> str:
    """config/lugre_tire.yaml: every parameter at its default, each documented (generated)."""
    import textwrap

    lines = [
        "# lugre_tire node parameters, every one at its default (lugre_tire_ros.params.SCHEMA;",
        "# generated by lugre_tire_ros.params.parameter_file_text, checked by a test).",
        "# Use: lugre-tire node --ros-args --params-file config/lugre_tire.yaml",
        "# Floats must be written with a decimal point (1000.0, not 1000): rclpy types "
        "them strictly.",
        "# 'On change' says what a change through set_parameters does: next step (no reset),",
        "# re-initialise (model rebuilt at the steady state of the held inputs) or read-only.",
        f"{NODE_NAME}:",
        "  ros__parameters:",
    ]
    group = None
    for spec in SCHEMA:
        if spec.group != group:
            group = spec.group
            lines += ["", f"    # --- {GROUP_TITLES[group]}"]
        if (
            spec.fallback
        ):  # an unset override has no value a parameter file can hold: commented out
            lines.append(f"    # {spec.name}: {_yaml_value(SPECS[spec.fallback].default)}")
            continue
        lines += textwrap.wrap(
            spec.description, 96, initial_indent="    # ", subsequent_indent="    # "
        )
        facts = [f"Type: {spec.kind}."]
        if spec.unit:
            facts.append(f"Unit: {spec.unit}.")
        if spec.choices:
            facts.append(f"One of: {', '.join(spec.choices)}.")
        elif spec.range_text:
            facts.append(f"Range: {spec.range_text}.")
        facts.append(f"On change: {spec.on_change}.")
        lines += [f"    # {' '.join(facts)}", f"    {spec.name}: {_yaml_value(spec.default)}"]
    return "\n".join(lines) + "\n"
