"""Vehicle mode: turn car signals into the four tires' inputs (omega, vx, vy, Fn). Pure NumPy.

geometry: the car and its wheels; kinematics: each wheel's velocity from the body twist and
steering; loads: the normal loads; adapter: the signals held into a four-tire estimator.
Guide: doc/vehicle.md.
"""

from .geometry import WHEELS, VehicleGeometry
from .kinematics import (
    spin_from_linear,
    steering_from_road_wheel_angle,
    steering_from_wheel_angle,
    wheel_velocities,
)
from .loads import LOAD_FLOOR_FRACTION, G, aerodynamic_forces, normal_loads, static_loads

__all__ = [
    "G",
    "LOAD_FLOOR_FRACTION",
    "WHEELS",
    "VehicleGeometry",
    "aerodynamic_forces",
    "normal_loads",
    "spin_from_linear",
    "static_loads",
    "steering_from_road_wheel_angle",
    "steering_from_wheel_angle",
    "wheel_velocities",
]
