"""Quasi-static normal loads on the four tires from mass, geometry and the CG acceleration.

Assumptions: flat, level road; rigid body (suspension dynamics, pitch and roll angles
ignored); downforce (if given) shared between the axles by its balance, its and the drag's
pitch moment ignored; lateral load transfer shared between the axles in proportion to their
static loads (no roll-stiffness distribution is known), so each wheel of an axle changes by
-/+ m_axle ay h / t_axle. ax, ay (m/s^2) are the CG's acceleration in the body frame, positive
forward / to the left; a level IMU's x, y specific force is that acceleration (transport it
to the CG if the IMU is far from it).
Guide: doc/vehicle.md.
"""

from __future__ import annotations

import numpy as np

from .geometry import VehicleGeometry

#: Standard gravity (m/s^2).
G = 9.80665
#: Each corner load is clamped to at least this fraction of its static value, so a
#: wheel lifting off still passes a small positive Fn to the tire model. While a corner
#: is clamped the four loads sum to more than m g.
LOAD_FLOOR_FRACTION = 0.01


def static_loads(geometry: VehicleGeometry) -> np.ndarray:
    """Corner loads at rest (N), shape (4,): front axle m g b / L, rear m g a / L,
    halved left/right."""
    m, a, b = geometry.mass, geometry.cg_to_front_axle, geometry.cg_to_rear_axle
    front, rear = m * G * b / geometry.wheelbase, m * G * a / geometry.wheelbase
    return np.array([front, front, rear, rear]) / 2.0


def aerodynamic_forces(airspeed, air_density: float, downforce_area: float, drag_area: float):
    """(downforce, drag) in N for the airspeed vx (m/s, still air: the body's forward speed),
    shape of vx: downforce 0.5 rho ClA vx^2 (pressing down), drag 0.5 rho CdA vx |vx|
    (against the motion)."""
    pressure = 0.5 * air_density * np.asarray(airspeed, dtype=float)
    return downforce_area * pressure * airspeed, drag_area * pressure * np.abs(airspeed)


def normal_loads(
    geometry: VehicleGeometry, ax=0.0, ay=0.0, downforce=0.0, balance: float = 0.5
) -> np.ndarray:
    """Normal load Fn (N) on each tire, shape (..., 4) for ax, ay, downforce broadcast to shape
    (...).

    Longitudinal transfer m ax h / L: the front axle loses it and the rear gains it under
    acceleration (ax > 0), half per wheel. Lateral transfer per wheel m_axle ay h / t_axle,
    m_axle = m b / L (front) or m a / L (rear): ay > 0 (to the left) loads the right
    wheels. downforce (N) adds balance of it to the front axle and the rest to the rear, half
    per wheel. Each result is then clamped to >= ``LOAD_FLOOR_FRACTION`` times its static value.
    """
    m, a, b, h = (
        geometry.mass,
        geometry.cg_to_front_axle,
        geometry.cg_to_rear_axle,
        geometry.cg_height,
    )
    scale = m * h / geometry.wheelbase
    per_ax = scale * np.array([-0.5, -0.5, 0.5, 0.5])
    per_ay = scale * np.array(
        [
            -b / geometry.track_front,
            b / geometry.track_front,
            -a / geometry.track_rear,
            a / geometry.track_rear,
        ]
    )
    static = static_loads(geometry)
    loads = (
        static
        + np.asarray(ax, dtype=float)[..., None] * per_ax
        + np.asarray(ay, dtype=float)[..., None] * per_ay
        + np.asarray(downforce, dtype=float)[..., None]
        * (0.5 * np.array([balance, balance, 1.0 - balance, 1.0 - balance]))
    )
    return np.maximum(loads, LOAD_FLOOR_FRACTION * static)
