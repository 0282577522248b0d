"""Input histories (excitations) for tests, figures, bundled bags and benchmarks.

Each returns an Excitation sampled at `rate_hz`: wheel spin omega (rad/s) and wheel-centre
velocity (vx, vy) in the wheel frame (m/s). Slip angle alpha: vy = v sin(alpha).
Guide: doc/model.md (the paper's figures); the bags they make: bags/README.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Excitation:
    t: np.ndarray
    omega: np.ndarray
    vx: np.ndarray
    vy: np.ndarray

    def rows(self):
        return np.column_stack([self.t, self.omega, self.vx, self.vy])


def _time(duration: float, rate_hz: float) -> np.ndarray:
    return np.arange(int(round(duration * rate_hz)) + 1) / rate_hz


def _at_slip_angle(t, omega, speed, alpha) -> Excitation:
    speed, alpha = np.broadcast_to(speed, t.shape), np.broadcast_to(alpha, t.shape)
    return Excitation(
        t,
        np.broadcast_to(omega, t.shape).astype(float),
        speed * np.cos(alpha),
        speed * np.sin(alpha),
    )


def braking_ramp(
    alpha_deg: float = 4.0,
    wheel_radius: float = 0.3,
    rate_hz: float = 1000.0,
    omega0: float = 32.0,
    duration: float = 2.0,
) -> Excitation:
    """The paper's excitation (sec. 5): omega falls linearly from 32 rad/s to 0 in 2 s; v and
    alpha constant, v cos(alpha) = omega0 r (free rolling at the start)."""
    t = _time(duration, rate_hz)
    alpha = np.radians(alpha_deg)
    return _at_slip_angle(
        t, omega0 * (1.0 - t / duration), omega0 * wheel_radius / np.cos(alpha), alpha
    )


def lock_and_release(
    speed: float = 20.0,
    wheel_radius: float = 0.3,
    rate_hz: float = 1000.0,
    hold: float = 0.5,
    alpha_deg: float = 1.0,
) -> Excitation:
    """Free rolling, brake to wheel lock in 0.15 s, locked for `hold` s, released in 0.15 s."""
    t = _time(0.3 + 0.15 + hold + 0.15 + 0.4, rate_hz)
    free = speed * np.cos(np.radians(alpha_deg)) / wheel_radius
    knots = np.cumsum([0.0, 0.3, 0.15, hold, 0.15, 0.4])
    omega = np.interp(t, knots, [free, free, 0.0, 0.0, free, free])
    return _at_slip_angle(t, omega, speed, np.radians(alpha_deg))


def traction_spin_up(
    speed: float = 5.0, wheel_radius: float = 0.3, rate_hz: float = 1000.0
) -> Excitation:
    """Wheel spins up from free rolling to omega r = 1.6 v (traction, omega r > vx) and back."""
    t = _time(1.5, rate_hz)
    free = speed / wheel_radius
    omega = free * np.interp(t, [0.0, 0.2, 0.7, 1.1, 1.5], [1.0, 1.0, 1.6, 1.0, 1.0])
    return _at_slip_angle(t, omega, speed, 0.0)


def oscillating_spin(
    frequency_hz: float = 10.0,
    speed: float = 15.0,
    wheel_radius: float = 0.3,
    rate_hz: float = 1000.0,
    alpha_deg: float = 2.0,
) -> Excitation:
    """ABS-like wheel-speed oscillation around 8 % slip, amplitude 6 %."""
    t = _time(1.0, rate_hz)
    free = speed * np.cos(np.radians(alpha_deg)) / wheel_radius
    omega = free * (0.92 + 0.06 * np.sin(2.0 * np.pi * frequency_hz * t))
    return _at_slip_angle(t, omega, speed, np.radians(alpha_deg))


def slip_angle_steps(
    speed: float = 15.0, wheel_radius: float = 0.3, rate_hz: float = 1000.0
) -> Excitation:
    """Slip angle steps 0 -> 3 -> -3 -> 6 -> 0 deg every 0.3 s, free rolling in x."""
    t = _time(1.5, rate_hz)
    alpha = np.radians(np.select([t < 0.3, t < 0.6, t < 0.9, t < 1.2], [0.0, 3.0, -3.0, 6.0], 0.0))
    out = _at_slip_angle(t, 0.0, speed, alpha)
    return Excitation(t, out.vx / wheel_radius, out.vx, out.vy)


def slowing_vehicle(wheel_radius: float = 0.3, rate_hz: float = 1000.0) -> Excitation:
    """A vehicle slowing from 25 to 5 m/s in 4 s under braking at 5 % slip, alpha = 1 deg."""
    t = _time(4.0, rate_hz)
    speed = 25.0 - 5.0 * t
    alpha = np.radians(1.0)
    return _at_slip_angle(t, 0.95 * speed * np.cos(alpha) / wheel_radius, speed, alpha)


def walking_pace(wheel_radius: float = 0.3, rate_hz: float = 1000.0) -> Excitation:
    """Rolling at 1.4 m/s with a slip-angle step to 3 deg and light braking."""
    t = _time(1.5, rate_hz)
    alpha = np.radians(np.where(t < 0.3, 0.0, 3.0))
    out = _at_slip_angle(t, 0.0, 1.4, alpha)
    return Excitation(t, 0.97 * out.vx / wheel_radius, out.vx, out.vy)


def lane_change(
    speed: float = 20.0, wheel_radius: float = 0.3, rate_hz: float = 1000.0, peak_deg: float = 6.0
) -> Excitation:
    """Single lane change:
    slip angle one sine period to about +/- peak_deg over 2 s, free rolling."""
    t = _time(3.0, rate_hz)
    alpha = np.radians(peak_deg) * np.where((t > 0.5) & (t < 2.5), np.sin(np.pi * (t - 0.5)), 0.0)
    out = _at_slip_angle(t, 0.0, speed, alpha)
    return Excitation(t, out.vx / wheel_radius, out.vx, out.vy)


#: The acceptance set of the exact model (issue: core model), by name.
ACCEPTANCE = {
    "braking_ramp_4deg": lambda r: braking_ramp(4.0, r),
    "braking_ramp_15deg": lambda r: braking_ramp(15.0, r),
    "lock_and_release": lambda r: lock_and_release(wheel_radius=r),
    "traction_spin_up": lambda r: traction_spin_up(wheel_radius=r),
    "oscillating_5hz": lambda r: oscillating_spin(5.0, wheel_radius=r),
    "oscillating_20hz": lambda r: oscillating_spin(20.0, wheel_radius=r),
    "slip_angle_steps": lambda r: slip_angle_steps(wheel_radius=r),
    "slowing_25_to_5": lambda r: slowing_vehicle(wheel_radius=r),
    "walking_pace": lambda r: walking_pace(wheel_radius=r),
}
