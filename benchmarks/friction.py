"""Benchmarks of issue 15's targets: `fit` of 60 s at 1 kHz with 4 free parameters (<= 30 s), and
the node's CPU at 1 kHz with the friction-level estimate on against the plain node (<= 2x)."""

from __future__ import annotations

import resource
import tempfile
import time
from pathlib import Path

import numpy as np

from lugre_tire_ros import params as schema
from lugre_tire_ros.estimator import NS, TireForceEstimator

from .tables import Table

#: The log's tire (sigma0 x, mu_k, mu_s, v_s away from the default start) and the
#: fit's free parameters.
TRUTH = {"sigma0": [400.0, 500.0], "mu_k": 0.6, "mu_s": 1.0, "stribeck_velocity": 8.0}
FREE = "sigma0[0],mu_k,mu_s,stribeck_velocity"
CYCLE_S = 3.0  # one braking ramp to MAX_SLIP and release, then a slip-angle sweep
MAX_SLIP = 0.5  # through the friction peak (a few %) to v_r = 12.5 m/s, beyond v_s
ROAD = 0.8  # the node benchmark's road: its torque is the steady state's on theta = 0.8


def fit_log(path: Path, duration_s: float, rate_hz: float = 1000.0, seed: int = 0) -> None:
    """A fit CSV of duration_s at rate_hz: cycles of a braking ramp through the friction peak to
    MAX_SLIP and a slip-angle sweep to 8 deg at 25 m/s, forces by the exact model at TRUTH plus 1 %
    of peak white noise."""
    t = np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz
    phase = (t % CYCLE_S) / CYCLE_S
    slip = np.where(phase < 0.5, MAX_SLIP * phase / 0.5, 0.0)
    angle = np.radians(8.0) * np.where(phase >= 0.5, np.sin(np.pi * (phase - 0.5) / 0.5), 0.0)
    p = schema.validate(TRUTH)
    vx, vy = 25.0 * np.cos(angle), 25.0 * np.sin(angle)
    omega = vx * (1.0 - slip) / p["wheel_radius"]
    _, forces, _ = TireForceEstimator(p).run_series(
        np.round(t * NS).astype(np.int64), omega, vx, vy
    )
    forces = forces[:, 0]
    noisy = forces + np.random.default_rng(seed).normal(0.0, 1.0, forces.shape) * 0.01 * np.abs(
        forces
    ).max(axis=0)
    np.savetxt(
        path,
        np.column_stack([t, omega, vx, vy, noisy]),
        delimiter=",",
        comments="",
        header="t,omega,vx,vy,fx,fy,mz",
        fmt="%.17g",
    )


def _cpu_with_children() -> float:
    """CPU time (s) of this process and of its ended children (the fit's Jacobian workers)."""
    own, children = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def fit_figures(duration_s: float) -> dict:
    """Wall and CPU time (the Jacobian's worker processes included) of `lugre-tire fit`
    (in process) on fit_log(duration_s), its model runs and its relative errors."""
    from lugre_tire_ros.api.fit import run_fit
    from lugre_tire_ros.identification.fit import free_parameters

    with tempfile.TemporaryDirectory(prefix="lugre_tire_fit_") as tmp:
        log = Path(tmp, "log.csv")
        fit_log(log, duration_s)
        free = free_parameters(FREE)
        wall, cpu = time.perf_counter(), _cpu_with_children()
        result = run_fit(
            str(log), schema.defaults(), free, str(Path(tmp, "FITTED.yaml")), force=True
        ).result
        wall, cpu = time.perf_counter() - wall, _cpu_with_children() - cpu
    errors = {
        p.name: abs(
            value / (TRUTH[p.parameter][p.index] if p.index is not None else TRUTH[p.parameter])
            - 1.0
        )
        for p, value in zip(free, result.values)
    }
    return {
        "fit_log_s": duration_s,
        "fit_wall_s": wall,
        "fit_cpu_s": cpu,
        "fit_model_runs": result.evaluations,
        **{f"fit_error_{name}": error for name, error in errors.items()},
    }


def road_torque() -> float:
    """r fx of the node benchmark's inputs on a road of theta = ROAD (steady state): T holding
    omega."""
    from .node import OMEGA, VX, VY

    p = schema.validate({"friction_level": ROAD})
    estimator = TireForceEstimator(p)
    estimator.hold_spin(OMEGA)
    estimator.hold_velocity(VX, VY)
    estimator.start(0)
    return p["wheel_radius"] * float(estimator.tick().forces[0, 0])


def friction_table(quick: bool = False) -> Table:
    """The fit's time and the node's CPU with and without estimate_friction
    (benchmarks.node.run)."""
    from . import node

    table = Table("friction", "Road-friction estimation (issue 15 targets)", ["figure", "value"])
    fit = fit_figures(6.0 if quick else 60.0)
    table.rows += [[key, value] for key, value in fit.items()]
    duration = 2.0 if quick else 30.0
    plain = node.run(duration_s=duration, rate_hz=1000.0, delivery_s=0.0)  # CPU only
    estimating = node.run(
        duration_s=duration,
        rate_hz=1000.0,
        extra_params="    estimate_friction: true\n",
        torque=road_torque(),
        delivery_s=0.0,
    )
    for key in (
        "node_cpu_fraction",
        "node_cpu_per_step_ms",
        "node_estimator_cpu_per_step_ms",
        "missed_steps",
    ):
        table.rows += [[f"plain {key}", plain[key]], [f"estimating {key}", estimating[key]]]
    ratio = (
        estimating["node_cpu_s"] / plain["node_cpu_s"] if plain["node_cpu_s"] > 0 else float("nan")
    )
    table.rows.append(["node CPU estimating / plain", ratio])
    table.notes += [
        f"fit: {FREE} free, start at the defaults, log {fit['fit_log_s']:g} s at 1 kHz (exact "
        f"model at {TRUTH}, 1 % noise); target <= 30 s wall",
        f"node: 1 kHz, default step_batch, inputs at {node.FEED_HZ:g} Hz; wheel_torque of a road "
        f"at theta {ROAD}; target ratio <= 2",
    ]
    return table
