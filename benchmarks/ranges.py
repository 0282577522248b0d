"""Draws over the schema's ranges (fixed seed), for the property test of every model and the worst
step cost row of `python -m benchmarks --only targets`: the same draws in both.

Each draw is one tire's parameters, every tire parameter drawn over its schema range
(log-uniform where the range is positive), at the default rate_hz, with inputs that change
every step, each drawn over what the node's checks accept (|omega| <= spin_limit(wheel_radius),
|vx|, |vy| <= MAX_SPEED).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from lugre_tire_ros import params as schema
from lugre_tire_ros.api.simulate import simulate
from lugre_tire_ros.api.tables import InputTable
from lugre_tire_ros.core import MAX_SPEED, spin_limit

SEED = 26
#: The lumped models the cost bound is for (distributed is the PDE reference,
#: not a real-time model).
LUMPED = ("exact", "kappa", "kappa_ss")


@dataclass(frozen=True)
class RangeDraw:
    """One draw: the validated parameters and the inputs (one tire, a row per step)."""

    params: dict
    inputs: InputTable


@dataclass(frozen=True)
class DrawRun:
    """A draw's run: forces (T, 3) N, N m; sub-steps (RK4) or pieces (exact) of each step (T,); and
    the CPU µs per step of the run (set-up excluded: the run of the first step is subtracted)."""

    forces: np.ndarray
    substeps: np.ndarray
    step_us: float


def _drawn(rng: np.random.Generator, name: str) -> float:
    spec = schema.SPECS[name]
    low, high = spec.minimum, spec.maximum
    return (
        float(np.exp(rng.uniform(np.log(low), np.log(high))))
        if low > 0
        else float(rng.uniform(low, high))
    )


def schema_draws(model: str, count: int, steps: int, seed: int = SEED) -> list[RangeDraw]:
    """count draws of the model's parameters and steps rows of inputs each (seeded: the same every
    run)."""
    rng = np.random.default_rng([seed, LUMPED.index(model) if model in LUMPED else len(LUMPED)])
    draws = []
    for _ in range(count):
        length = _drawn(rng, "patch_length")
        mu_k = _drawn(rng, "mu_k")
        distribution = str(rng.choice(["uniform", "trapezoidal"]))
        ramp = np.sort(rng.uniform(0.0, length, 2))
        values = {
            "model": model,
            "distribution": distribution,
            "patch_length": length,
            "trapezoid_a": float(ramp[0]),
            "trapezoid_b": float(max(ramp[1], np.nextafter(ramp[0], 1.0))),
            "mu_k": mu_k,
            "mu_s": float(rng.uniform(mu_k, schema.SPECS["mu_s"].maximum)),
            **{
                name: [_drawn(rng, name), _drawn(rng, name)]
                for name in ("sigma0", "sigma1", "sigma2")
            },
            **{
                name: _drawn(rng, name)
                for name in (
                    "stribeck_velocity",
                    "stribeck_exponent",
                    "friction_level",
                    "normal_force",
                    "wheel_radius",
                    "standstill_speed",
                    "kappa",
                )
            },
        }
        p = schema.validate(values)
        t = np.arange(steps) / p["rate_hz"]
        limits = np.array([[spin_limit(p["wheel_radius"])], [MAX_SPEED], [MAX_SPEED]])
        omega, vx, vy = rng.uniform(-1.0, 1.0, (3, steps)) * limits
        draws.append(RangeDraw(p, InputTable(t, omega, vx, vy)))
    return draws


def run_draw(draw: RangeDraw) -> DrawRun:
    """simulate() of the draw, timed (process CPU) against a run of its first row alone."""
    first = InputTable(
        *(
            column[:1]
            for column in (draw.inputs.t, draw.inputs.omega, draw.inputs.vx, draw.inputs.vy)
        )
    )
    start = time.process_time()
    simulate(draw.params, first)
    set_up = time.process_time() - start
    start = time.process_time()
    _, forces, substeps = simulate(draw.params, draw.inputs)
    elapsed = time.process_time() - start - set_up
    return DrawRun(forces, substeps, 1e6 * max(elapsed, 0.0) / max(len(draw.inputs.t) - 1, 1))


def friction_bound(draw: RangeDraw) -> np.ndarray:
    """The most |(fx, fy)| may be at each step (N): theta mu_s Fn on the bristle force plus the
    viscous sigma2 |v_r| Fn (the friction bound limits the former; v_r's x part is omega
    r - vx, its y part vy)."""
    p, inputs = draw.params, draw.inputs
    viscous = np.hypot(
        p["sigma2"][0] * (inputs.omega * p["wheel_radius"] - inputs.vx), p["sigma2"][1] * inputs.vy
    )
    return p["normal_force"] * (p["friction_level"] * p["mu_s"] + viscous)
