"""Vehicle mode: turn car signals into the four tires' inputs (omega, vx, vy, Fn). Pure NumPy."""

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
