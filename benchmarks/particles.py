"""Material points of the patch, carried exactly along characteristics with held inputs.

A profile z(t, xi) on [0, L] is held as particles (positions ascending, values (m, 2))
plus the entry point (0, 0). Over a step every particle moves by |omega r| h and relaxes
exactly by eq. 19; material that entered during the step is sampled analytically. Used by
the distributed reference solver and by the closure's history anchor.
"""

from __future__ import annotations

import numpy as np

from lugre_tire_ros.model.friction import relax


def advance(positions, values, w: float, vr, c0, period: float, spacing: float, length: float):
    """Carry particles through one step with held (w, vr, c0).

    New particles are inserted in the entered band [0, w h], clustered toward the entry,
    once the newest particle is `spacing` / 4 or more from it; particles beyond L are
    dropped except the first (so that z(t, L) interpolates).
    """
    entered = w * period
    positions = positions + entered
    values = np.exp(-c0 * period) * values + relax(vr, c0, period)
    newest = positions[0] if len(positions) else np.inf
    if entered > 0.0 and newest >= 0.25 * spacing:
        count = int(np.ceil(entered / spacing)) + 4
        fresh = entered * (np.arange(1, count + 1) / count) ** 2
        positions = np.concatenate([fresh, positions])
        values = np.concatenate([relax(vr, c0, fresh[:, None] / w), values])
    keep = np.searchsorted(positions, length, side="left") + 1
    return positions[:keep], values[:keep]


def steady(length: float, count: int, w: float, vr, c0):
    """Particles sampling the steady profile z_ss (eq. 28), clustered toward xi = 0."""
    positions = length * np.linspace(0.0, 1.0, count + 1)[1:] ** 3
    positions = np.union1d(positions, np.linspace(0.0, length, count + 1)[1:])
    with np.errstate(divide="ignore"):
        travel = positions[:, None] / w
    return positions, relax(vr, c0, travel)


def interpolate(positions, values, xi) -> np.ndarray:
    """z at xi (linear between particles, z(t, 0) = 0); shape (len(xi), 2)."""
    grid = np.concatenate([[0.0], positions])
    return np.stack(
        [np.interp(xi, grid, np.concatenate([[0.0], values[:, d]])) for d in range(2)], axis=-1
    )
