"""`simulate`: step the estimator through a time-ordered input table (the verb and the Python
API).

One tire or four (vehicle columns), the inputs zero-order held (or linearly, input_hold), from
the steady state at the first row; with estimate_friction, the friction level from a torque
column as the node estimates it.
Guides: doc/offline.md, doc/api.md (simulating a tire).
"""

from __future__ import annotations

import os

import numpy as np

from .. import params as schema
from ..core import MAX_SPEED, column_problem, spin_limit
from ..errors import UserError
from ..estimator import NS, InputSamples, TireForceEstimator
from .tables import InputTable


def simulate(params: dict, table: InputTable):
    """Forces at every step from the first row's t to the last, inputs zero-order held. UserError
    for a spin whose surface speed exceeds core.MAX_SPEED (core.spin_limit).

    Returns (t (T,), forces (T, 3) or (T, 4, 3) for a four-tire table, substeps (T,)). The
    initial state is the steady state at the first row; the row at t_k is the state at t_k
    with the inputs held at t_k (the latest row at or before it).
    """
    tires = 1 if table.omega.ndim == 1 else table.omega.shape[1]
    problem = column_problem("omega", table.omega, spin_limit(params["wheel_radius"]))
    if problem:
        raise UserError(
            f"row {problem.row + 1}: {problem.reason} (a surface speed |omega r| over "
            f"{MAX_SPEED:g} m/s at wheel_radius {np.max(params['wheel_radius']):g} m)"
        )
    estimator = TireForceEstimator(params, n=tires)
    stamps = table.stamps_ns(params["rate_hz"])
    run = estimator.run_series(stamps, table.omega, table.vx, table.vy, table.normal_force)
    return run.stamps_ns / NS, run.forces[:, 0] if tires == 1 else run.forces, run.substeps


def simulate_arrays(t, omega, vx, vy, params=None, **overrides) -> dict[str, np.ndarray]:
    """lugre_tire_ros.simulate: see its docstring. Raises ValueError with the reason."""
    p = _parameters(params, overrides)
    columns = {}
    for name, values in (("t", t), ("omega", omega), ("vx", vx), ("vy", vy)):
        try:
            array = np.asarray(values, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name}: expected a 1-D array of numbers") from None
        if array.ndim != 1 or not array.size:
            raise ValueError(f"{name}: expected a non-empty 1-D array, got shape {array.shape}")
        columns[name] = array
    lengths = {name: len(a) for name, a in columns.items()}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"t, omega, vx, vy must have the same length, got {lengths}")
    bad = np.flatnonzero(np.diff(columns["t"]) <= 0.0)
    if len(bad):
        raise ValueError(
            f"t must increase: t[{bad[0] + 1}] = {columns['t'][bad[0] + 1]!r} is not after "
            f"t[{bad[0]}] = {columns['t'][bad[0]]!r}"
        )
    table = InputTable(columns["t"], columns["omega"], columns["vx"], columns["vy"])
    problem = table.problem()
    if problem:
        raise ValueError(f"{problem.reason} (index {problem.row})")
    try:
        steps, forces, _ = simulate(p, table)
    except UserError as exc:
        raise ValueError(str(exc)) from None
    return {
        "t": steps,
        "fx": forces[:, 0].copy(),
        "fy": forces[:, 1].copy(),
        "mz": forces[:, 2].copy(),
    }


def _parameters(params, overrides: dict) -> dict:
    """Defaults, then params (a parameters YAML path or a dict of names), then
    overrides, validated."""
    try:
        if params is None or isinstance(params, dict):
            return schema.validate({**(params or {}), **overrides})
        if isinstance(params, (str, os.PathLike)):
            from .params_file import load_params

            return load_params(os.fspath(params), overrides)
    except UserError as exc:
        raise ValueError(str(exc)) from None
    raise ValueError(
        f"params: expected a parameters YAML path or a dict, got {type(params).__name__}"
    )


#: The measured column the friction-level estimate needs in a one-tire table (N
#: m, drive minus brake).
TORQUE = "torque"


def simulate_friction_level(params: dict, table: InputTable):
    """simulate() with the friction-level estimate on (estimate_friction), as the node runs it:
    wheel mode, from the table's torque column. Returns (t (T,), forces (T, 3),
    {"friction_level": theta (T,), "friction_level_std": its standard deviation (T,)}), theta as
    applied at each step."""
    from ..identification.level import (
        FrictionLevelTracker,
        run_tracked,
        wheel_measurement,
        wheel_signals,
    )

    if table.omega.ndim != 1 or TORQUE not in table.extra:
        raise UserError(
            f"estimate_friction: the input needs a '{TORQUE}' column (wheel torque about the "
            "axle, N m, drive minus brake) and one tire's columns"
        )
    estimator = TireForceEstimator(params)
    p = estimator.params
    stamps = table.stamps_ns(p["rate_hz"])
    held = estimator.held_series(
        InputSamples(stamps, table.omega, table.vx, table.vy, table.normal_force)
    )
    applied, momentum = wheel_signals(p, table.extra[TORQUE][held.rows], table.omega[held.rows])
    forces, theta, std, _ = run_tracked(
        estimator, FrictionLevelTracker(p, 1, wheel_measurement), held.inputs, applied, momentum
    )
    return (
        held.stamps_ns / NS,
        forces[:, 0],
        {"friction_level": theta, "friction_level_std": std},
    )
