"""Synthetic logs for the friction tests: the distributed reference solver as the plant, with a
road friction level theta(t) that may change, and the wheel's measured torque and spin."""

from __future__ import annotations

import numpy as np

from lugre_tire_ros import params as schema
from lugre_tire_ros.estimator import NS, InputSamples, TireForceEstimator
from lugre_tire_ros.model import TireInputs

RATE_HZ = 1000.0


def plant_forces(p: dict, t: np.ndarray, omega, vx, vy, theta_changes=()) -> np.ndarray:
    """Forces (T, 3) of the distributed model over inputs sampled at the steps t (s, 1/rate_hz
    apart), the friction level set to theta at each (time, theta) of theta_changes (no reset)."""
    plant = TireForceEstimator(dict(p, model="distributed"))
    stamps = np.round(t * NS).astype(np.int64)
    series = plant.held_series(InputSamples(stamps, omega, vx, vy)).inputs
    bounds = [0] + [int(np.searchsorted(t, time)) for time, _ in theta_changes] + [len(t)]
    levels = [None] + [theta for _, theta in theta_changes]
    out = np.empty((len(t), 3))
    for start, end, level in zip(bounds[:-1], bounds[1:], levels):
        if level is not None:
            plant.reconfigure({"friction_level": level})
        rows = slice(start, end)
        part = TireInputs(
            series.omega[rows], series.vx[rows], series.vy[rows], series.normal_force[rows]
        )
        out[rows] = plant.run_held(part)[0][:, 0]
    return out


def braking(
    duration: float = 2.0,
    speed: float = 20.0,
    deceleration: float = 4.0,
    slip: float = 0.08,
    rise: float = 0.3,
    p: dict | None = None,
):
    """(t, omega, vx): a wheel braked to `slip` over `rise` s while the car slows at
    `deceleration`."""
    p = p or schema.defaults()
    t = np.arange(int(round(duration * RATE_HZ)) + 1) / RATE_HZ
    vx = speed - deceleration * t
    s = slip * np.clip(t / rise, 0.0, 1.0)
    return t, vx * (1.0 - s) / p["wheel_radius"], vx


def wheel_torque(p: dict, t: np.ndarray, omega: np.ndarray, fx: np.ndarray) -> np.ndarray:
    """T = J d(omega)/dt + r fx: the torque that makes the wheel follow omega (central
    differences)."""
    return p["wheel_inertia"] * np.gradient(omega, t) + p["wheel_radius"] * fx


def noisy(rng: np.random.Generator, values: np.ndarray, std: float) -> np.ndarray:
    return values + rng.normal(0.0, std, np.shape(values))


def brake_then_roll(
    braking_s: float = 0.6,
    rolling_s: float = 1.5,
    speed: float = 20.0,
    slip: float = 0.08,
    p: dict | None = None,
):
    """(t, omega, vx): braked at `slip` (reached in 0.2 s), then released to free rolling (omega
    r = vx) at constant speed."""
    p = p or schema.defaults()
    t = np.arange(int(round((braking_s + rolling_s) * RATE_HZ)) + 1) / RATE_HZ
    s = slip * np.clip(t / 0.2, 0.0, 1.0) * np.clip((braking_s + 0.05 - t) / 0.05, 0.0, 1.0)
    vx = np.full_like(t, speed)
    return t, vx * (1.0 - s) / p["wheel_radius"], vx


def wheel_log(
    p: dict,
    t,
    omega,
    vx,
    theta_changes=(),
    seed: int = 0,
    torque_std: float = 5.0,
    spin_std: float = 0.01,
):
    """An InputTable of the plant's measured spin (noisy), velocity and wheel torque (noisy), and
    the plant's forces (T, 3)."""
    from lugre_tire_ros.api.tables import InputTable

    forces = plant_forces(p, t, omega, vx, np.zeros_like(t), theta_changes)
    rng = np.random.default_rng(seed)
    torque = noisy(rng, wheel_torque(p, t, omega, forces[:, 0]), torque_std)
    return InputTable(
        t, noisy(rng, omega, spin_std), vx, np.zeros_like(t), None, {"torque": torque}
    ), forces


#: The parameters the fit tests recover (each away from its default).
TRUE_FIT = {"sigma0": [400.0, 400.0], "mu_k": 0.6, "mu_s": 1.0, "stribeck_velocity": 8.0}


def ramp_and_sweep(
    speed: float = 20.0,
    ramp_s: float = 1.5,
    sweep_s: float = 1.5,
    max_slip: float = 0.3,
    max_angle_deg: float = 8.0,
    p: dict | None = None,
):
    """(t, omega, vx, vy): a braking ramp through the friction peak (slip 0 -> max_slip), then free
    rolling through a slip-angle sweep (0 -> max_angle)."""
    p = p or schema.defaults()
    t = np.arange(int(round((ramp_s + sweep_s) * RATE_HZ)) + 1) / RATE_HZ
    slip = max_slip * np.clip(t / ramp_s, 0.0, 1.0) * (t <= ramp_s)
    angle = np.radians(max_angle_deg) * np.clip((t - ramp_s) / sweep_s, 0.0, 1.0)
    vx, vy = speed * np.cos(angle), speed * np.sin(angle)
    return t, vx * (1.0 - slip) / p["wheel_radius"], vx, vy


def write_force_log(
    path, p: dict, t, omega, vx, vy, seed: int = 0, noise: float = 0.01, floor=(10.0, 10.0, 0.1)
) -> np.ndarray:
    """A fit CSV: the inputs and the plant's fx, fy, mz plus white noise of `noise` of each one's
    peak (at least floor: N, N, N m)."""
    forces = plant_forces(p, t, omega, vx, vy)
    rng = np.random.default_rng(seed)
    std = np.maximum(noise * np.abs(forces).max(axis=0), floor)
    measured = forces + rng.normal(0.0, 1.0, forces.shape) * std
    np.savetxt(
        path,
        np.column_stack([t, omega, vx, vy, measured]),
        delimiter=",",
        comments="",
        header="t,omega,vx,vy,fx,fy,mz",
        fmt="%.17g",
    )
    return forces
