"""Planar rigid-body kinematics: from the body twist and steering to each wheel's inputs.

Angles in rad, positive counter-clockwise seen from above (to the left); yaw rate in
rad/s, positive to the left; velocities in m/s. Every function broadcasts over leading
(time or batch) axes; per-wheel results have a last axis of 4 in ``WHEELS`` order.
Guide: doc/vehicle.md.
"""

from __future__ import annotations

import numpy as np

from .geometry import VehicleGeometry, check_number


def wheel_velocities(
    geometry: VehicleGeometry, vx_ref, vy_ref, yaw_rate, steer
) -> tuple[np.ndarray, np.ndarray]:
    """Velocity over ground of each wheel centre, in that wheel's own frame.

    vx_ref, vy_ref: velocity (m/s) of ``geometry.reference_point`` in the body frame, shape (...).
    yaw_rate: r (rad/s), shape (...).
    steer: road-wheel angles delta (rad), shape (4,) or (..., 4), or a scalar for all wheels.

    In the body frame v_w = v_ref + r e_z x (p_w - p_ref), i.e. vx = vx_ref - r dy and
    vy = vy_ref + r dx; then rotated by -delta into the wheel frame (x along the wheel
    heading): vx_w = cos(delta) vx + sin(delta) vy, vy_w = -sin(delta) vx + cos(delta) vy.
    Returns (vx_w, vy_w), each of shape (..., 4).
    """
    r = np.asarray(yaw_rate, dtype=float)[..., None]
    offset = geometry.wheel_positions - np.asarray(geometry.reference_point)
    vx = np.asarray(vx_ref, dtype=float)[..., None] - r * offset[:, 1]
    vy = np.asarray(vy_ref, dtype=float)[..., None] + r * offset[:, 0]
    delta = np.asarray(steer, dtype=float)
    c, s = np.cos(delta), np.sin(delta)
    return c * vx + s * vy, c * vy - s * vx


def steering_from_wheel_angle(
    steering_wheel_angle, ratio: float, geometry: VehicleGeometry | None = None
) -> np.ndarray:
    """Road-wheel angles (rad), shape (..., 4), from the steering-wheel angle (rad), shape (...).

    delta = steering_wheel_angle / ratio is the front-axle-centre (bicycle-model) angle; the
    rear wheels get 0. Without ``geometry`` both front wheels get delta (parallel steer).
    With it, the fronts are split by Ackermann about a turn centre on the rear-axle line:
    tan(delta_l) = L sin(delta) / (L cos(delta) - t/2 sin(delta)), and the same with +t/2
    for delta_r (L wheelbase, t front track), so the inner wheel steers more.
    """
    delta = np.asarray(steering_wheel_angle, dtype=float) / check_number("ratio", ratio)
    if geometry is None:
        left = right = delta
    else:
        length, half = geometry.wheelbase, geometry.track_front / 2.0
        s, c = np.sin(delta), np.cos(delta)
        left = np.arctan2(length * s, length * c - half * s)
        right = np.arctan2(length * s, length * c + half * s)
    rear = np.zeros_like(delta)
    return np.stack([left, right, rear, rear], axis=-1)


def steering_from_road_wheel_angle(mean_angle, geometry: VehicleGeometry) -> np.ndarray:
    """Road-wheel angles (rad), shape (..., 4), from the mean of the two front
    road-wheel angles (rad).

    The Ackermann split of ``steering_from_wheel_angle`` about the axle-centre angle delta whose
    split has that mean: (delta_l + delta_r) / 2 = delta + O(delta^3), so delta is found by the
    fixed-point iteration delta <- delta + (mean - mean(delta)), run to rounding (a few steps at
    small angles, about 20 at 1 rad; tested).
    """
    mean_angle = np.asarray(mean_angle, dtype=float)
    delta = mean_angle
    for _ in range(60):
        split = steering_from_wheel_angle(delta, 1.0, geometry)
        residual = mean_angle - 0.5 * (split[..., 0] + split[..., 1])
        if np.all(np.abs(residual) <= 1e-15):
            break
        delta = delta + residual
    return split


def spin_from_linear(speed_mps, wheel_radius) -> np.ndarray:
    """Wheel spin omega (rad/s) from a linear wheel speed (m/s, e.g. from CAN): speed / radius
    (radius a scalar or one per wheel)."""
    radius = np.array([check_number("wheel_radius", r) for r in np.ravel(wheel_radius)])
    return np.asarray(speed_mps, dtype=float) / (radius if np.ndim(wheel_radius) else radius[0])
