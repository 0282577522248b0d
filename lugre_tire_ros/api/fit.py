"""`fit`: tire parameters from a log with measured forces (identification.fit on the model's run).

The log: a CSV of simulate's columns plus any of fx, fy, mz; a wheel-mode bag with a measured
WrenchStamped topic; or a vehicle-mode bag, whose summed body forces are fitted to mass times the
body acceleration (and with yaw_inertia the yaw balance). A bag's inputs are held once as the
replay holds them, then each parameter set runs the model over them; the model is compared at
each measured sample with the step at or after it. Long logs are fitted coarse first (windows of
a CSV, a decimated vehicle model); a holdout scores the fit on blocks left out.
Guides: doc/friction.md (fit), doc/vehicle-fit.md.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import UserError
from ..estimator import NS, InputSamples, TireForceEstimator, low_passed
from ..identification.fit import (
    DETERMINED,
    FitResult,
    FreeParameter,
    Problem,
    Verdict,
    fit,
    table_text,
)
from ..identification.level import measured_axes
from ..model import TireInputs
from ..params import NODE_NAME, SPECS, imu_axis_names, tire_groups
from .tables import read_inputs, write_atomically

CHANNELS = ("fx", "fy", "mz")
BODY_CHANNELS = ("fx_body", "fy_body")
#: Vehicle mode's yaw balance: yaw_inertia times the yaw acceleration against the tires' yaw
#: moment about the CG.
YAW_CHANNEL = "mz_body"
#: A log must hold at least this many measured samples per free parameter, and span this long (s).
SAMPLES_PER_PARAMETER = 20
MIN_DURATION = 0.05
#: A CSV log longer than this (s) is fitted first on COARSE_WINDOWS windows of
#: COARSE_WINDOW_S (s) spread over it, each from the steady state at its start, its first
#: COARSE_SETTLE_S (s) not compared.
COARSE_MIN_DURATION = 20.0
COARSE_WINDOWS = 12
COARSE_WINDOW_S = 0.5
COARSE_SETTLE_S = 0.1
#: A vehicle log of COARSE_MIN_DURATION or more is fitted first with the model at
#: rate_hz / COARSE_DECIMATION (every COARSE_DECIMATION-th step's held inputs), then from there on
#: the whole log at rate_hz.
COARSE_DECIMATION = 8
#: Window starts at k GOLDEN mod 1 of the log (k = 0, 1, ...): spread, and no beat with
#: a periodic manoeuvre.
GOLDEN = (5.0**0.5 - 1.0) / 2.0
#: --holdout leaves out interleaved blocks of this length (s): every part of the log is both fitted
#: and tested (a tail held out would test on another manoeuvre), and a block is long against the
#: tire's memory (relaxation length over speed, 0.01-0.1 s) and the body-acceleration filter's, so
#: that a held-out sample is not a near copy of its fitted neighbours.
HOLDOUT_BLOCK_S = 2.0
#: The holdout's fraction of the log lies in (0, MAX_HOLDOUT].
MAX_HOLDOUT = 0.5
#: Friction acts as a clamp when on more than CLAMP_SHARE of the samples a tire sits at
#: CLAMP_UTILISATION of its friction limit (theta mu_s Fn) while the measured force is below
#: CLAMP_MEASURED of the limit (theta mu_k g per unit mass): the limit caps noise, it is not
#: what the log measured. Or on more than CLAMP_SHARE_STIFF of them while a free stiffness
#: (sigma0) is not determined.
CLAMP_SHARE = 0.5
CLAMP_SHARE_STIFF = 0.1
CLAMP_UTILISATION = 0.9
CLAMP_MEASURED = 0.5
#: The friction parameters a clamp makes not determined (and their axles' overrides).
FRICTION = ("mu_k", "mu_s", "friction_level")


@dataclass(frozen=True)
class ModelRun:
    """A parameter set's model at a log's measured samples: values (R, C) in the log's channels,
    and per sample the highest utilisation of a tire's friction limit,
    |(fx, fy)| / (theta mu_s Fn)."""

    values: np.ndarray
    utilisation: np.ndarray


@dataclass(frozen=True)
class FitLog:
    """Measured samples: times t (R,) s from the log's start, values (R, C) in channels (NaN: no
    sample of that channel at the row), what the measured values are per unit of friction limit's
    scale (limit_scale (R,): theta mu_k times it is the friction limit of the measured force's
    magnitude), and run(params) -> ModelRun at the samples."""

    t: np.ndarray
    measured: np.ndarray
    channels: tuple[str, ...]
    run: Callable[[dict], ModelRun]
    limit_scale: np.ndarray
    # params -> Problem on windows of the log (None: none)
    coarse: Callable[[dict], Problem] | None = None

    def model_forces(self, params: dict) -> np.ndarray:
        return self.run(params).values


def step_of(steps: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the step (times steps (T,), s) at or after each time t, the last one beyond."""
    return np.minimum(np.searchsorted(steps, t - 0.5e-9), len(steps) - 1)


def _utilisation(params: dict, forces: np.ndarray, normal_force: np.ndarray) -> np.ndarray:
    """(R,) the highest |(fx, fy)| / (theta mu_s Fn) over the tires (R, n, 3), each
    with its own mu_s."""
    limit = np.empty(forces.shape[1])
    for group in tire_groups(params, forces.shape[1]):
        limit[group.tires] = group.params["friction_level"] * group.params["mu_s"]
    return np.max(np.hypot(forces[..., 0], forces[..., 1]) / (limit * normal_force), axis=1)


def csv_log(path: str | Path, params: dict | None = None) -> FitLog:
    """A CSV's FitLog (the file's normal_force column, else params' normal_force: its friction
    limit)."""
    from .simulate import simulate

    table = read_inputs(path, extra=CHANNELS)
    if table.omega.ndim != 1:
        raise UserError(f"{path}: fit takes one tire's columns (t, omega, vx, vy[, normal_force])")
    channels = tuple(name for name in CHANNELS if name in table.extra)
    if not channels:
        raise UserError(f"{path}: no measured force column (fx, fy or mz)")

    columns = [CHANNELS.index(name) for name in channels]

    def run(p):
        t, forces, _ = simulate(p, table)
        at = step_of(t, table.t)
        load = p["normal_force"] if table.normal_force is None else table.normal_force
        return ModelRun(
            forces[at][:, columns],
            _utilisation(
                p,
                forces[at][:, None, :],
                np.reshape(np.broadcast_to(load, table.t.shape), (-1, 1)),
            ),
        )

    measured = np.column_stack([table.extra[name] for name in channels])
    coarse = (
        None
        if table.t[-1] - table.t[0] < COARSE_MIN_DURATION
        else functools.partial(windows_problem, table, measured, columns)
    )
    load = (
        (params or {}).get("normal_force", SPECS["normal_force"].default)
        if table.normal_force is None
        else table.normal_force
    )
    limit_scale = np.broadcast_to(np.asarray(load, float), table.t.shape)
    return FitLog(table.t - table.t[0], measured, channels, run, limit_scale, coarse)


def held_steps(params: dict, table) -> tuple[np.ndarray, TireInputs]:
    """(step times (T,) s, held inputs (T, 1)) of a one-tire table, as simulate steps it."""
    stamps = table.stamps_ns(params["rate_hz"])
    held = TireForceEstimator(params).held_series(
        InputSamples(stamps, table.omega, table.vx, table.vy, table.normal_force)
    )
    return held.stamps_ns / NS, held.inputs


def windows_problem(
    table,
    measured: np.ndarray,
    columns: list[int],
    params: dict,
    windows: int = COARSE_WINDOWS,
    window_s: float = COARSE_WINDOW_S,
) -> Problem:
    """The fit's problem on `windows` windows of window_s (s) of a one-tire table: the model over
    every window at once (a tire per window, from the steady state at its start), against the
    measured samples (R, C) (channels `columns` of the model's) that fall in the windows after
    their first COARSE_SETTLE_S."""
    steps, series = held_steps(params, table)
    length = min(len(steps), int(round(window_s * params["rate_hz"])))
    settle = int(round(COARSE_SETTLE_S * params["rate_hz"]))
    starts = np.sort(
        np.floor((np.arange(windows) * GOLDEN % 1.0) * (len(steps) - length + 1)).astype(int)
    )
    at = step_of(steps, table.t)
    offset = at[None, :] - starts[:, None]  # (W, R): each sample's step in each window
    window, sample = np.nonzero((offset >= settle) & (offset < length))
    rows = offset[window, sample]
    index = starts[None, :] + np.arange(length)[:, None]  # (L, W) steps of the windows

    def model_forces(p: dict) -> np.ndarray:
        inputs = TireInputs(*(values[index, 0] for values in held_steps(p, table)[1]))
        estimator = TireForceEstimator(p, n=len(starts))
        estimator.hold_spin(inputs.omega[0])
        estimator.hold_velocity(inputs.vx[0], inputs.vy[0])
        estimator.hold_normal_force(inputs.normal_force[0])
        estimator.start(0)
        forces, _ = estimator.run_held(inputs)  # (L, W, 3)
        return forces[rows, window][:, columns]

    return Problem(model_forces, measured[sample])


def _run_held(params: dict, log) -> np.ndarray:
    """The forces (T, n, 3) of params' model over a HeldLog's held inputs, from the steady state of
    the first (as the replay starts)."""
    estimator = TireForceEstimator(params, n=log.inputs.omega.shape[1])
    first = TireInputs(*(values[0] for values in log.inputs))
    estimator.hold_spin(first.omega)
    estimator.hold_velocity(first.vx, first.vy)
    estimator.hold_normal_force(first.normal_force)
    estimator.start(int(log.stamps_ns[0]))
    forces, _ = estimator.run_held(log.inputs)
    return forces


def smoothed(held, cutoff_hz: float, rate_hz: float):
    """The HeldLog with its held inputs low-passed forward and backward (first order at cutoff_hz,
    at rate_hz): zero phase, so the signal is not delayed while the noise of the inputs is cut, for
    fitting (errors in variables: noise in the inputs biases a least-squares fit of the tire)."""
    import dataclasses

    decay = math.exp(-2.0 * math.pi * cutoff_hz / rate_hz)
    both_ways = [
        low_passed(low_passed(values, decay)[::-1], decay)[::-1] for values in held.inputs
    ]
    return dataclasses.replace(
        held, inputs=TireInputs(*(np.ascontiguousarray(v) for v in both_ways))
    )


def fused_sideslip(held, params: dict, cutoff_hz: float):
    """The HeldLog with its wheels' velocities from a lateral velocity fused from the accelerometer
    and the gyro above cutoff_hz and the twist's below it: a complementary filter, exact for the
    signal (its two paths carry the same signal and their gains add to one) and cutting the
    sideslip sensor's noise to what passes a first-order low-pass at cutoff_hz.

    At the twist samples, at the CG: dvy/dt = a_y - r vx - b, with b the accelerometer's bias over
    the log, (integral of (a_y - r vx) dt - (vy_end - vy_start)) / duration; the estimate runs
    y_k = alpha (y_(k-1) + dt dvy/dt) + (1 - alpha) vy_k, alpha = exp(-2 pi f dt), forward and
    backward in time, averaged (each end's start-up transient halved). Its difference from the
    twist's vy, held as the twist is (linearly with input_hold linear), moves each wheel's velocity
    by its steering angle delta: vx_w += sin(delta) d, vy_w += cos(delta) d."""
    import dataclasses

    from ..vehicle import WHEELS

    stamps = held.twist_ns
    vx_ref, vy_ref, rate = held.twist.T
    reference_x, reference_y = params["reference_point"]
    vx, vy = vx_ref + rate * reference_y, vy_ref - rate * reference_x  # at the CG
    lateral = held.acceleration_axes[:, 1]
    a_y = np.interp(stamps, held.acceleration_ns[lateral], held.acceleration[lateral, 1])
    dt = np.diff(stamps) / NS
    predicted = a_y - rate * vx
    increments = 0.5 * (predicted[1:] + predicted[:-1]) * dt
    duration = float(dt.sum())
    bias = (increments.sum() - (vy[-1] - vy[0])) / duration
    increments = increments - bias * dt
    alpha = np.exp(-2.0 * math.pi * cutoff_hz * dt)

    def run(measured, steps, gains):
        out = np.empty_like(measured)
        out[0] = measured[0]
        for k in range(1, len(measured)):
            out[k] = (
                gains[k - 1] * (out[k - 1] + steps[k - 1]) + (1.0 - gains[k - 1]) * measured[k]
            )
        return out

    forward = run(vy, increments, alpha)
    backward = run(vy[::-1], -increments[::-1], alpha[::-1])[::-1]
    correction = 0.5 * (forward + backward) - vy
    at_steps = (
        np.interp(held.stamps_ns, stamps, correction)
        if params["input_hold"] == "linear"
        else correction[
            np.clip(np.searchsorted(stamps, held.stamps_ns, side="right") - 1, 0, len(stamps) - 1)
        ]
    )
    delta = held.steer[:, : len(WHEELS)]
    inputs = held.inputs._replace(
        vx=held.inputs.vx + np.sin(delta) * at_steps[:, None],
        vy=held.inputs.vy + np.cos(delta) * at_steps[:, None],
    )
    return dataclasses.replace(held, inputs=TireInputs(*(np.ascontiguousarray(v) for v in inputs)))


def bag_log(
    path: str | Path,
    params: dict,
    measured_topic: str | None,
    remaps: dict[str, str] | None = None,
    start_offset: float = 0.0,
    duration: float | None = None,
    smoothing_hz: float = 0.0,
    sideslip_hz: float = 0.0,
) -> FitLog:
    """A bag's FitLog: wheel mode against a measured WrenchStamped topic, vehicle mode against mass
    times the body acceleration of the acceleration_source; smoothing_hz > 0: the inputs
    smoothed(); sideslip_hz > 0: the lateral velocity fused_sideslip() (before smoothing)."""
    from ..bag import BagError, open_bag
    from .replay import held_log

    try:
        held = held_log(open_bag(path), params, remaps, start_offset, duration)
        if sideslip_hz > 0.0:
            if (
                params["mode"] != "vehicle"
                or "y" not in imu_axis_names(params)
                or params["acceleration_source"] not in ("imu", "topics")
                or not held.yaw_measured
            ):
                raise UserError(
                    "--fuse-sideslip needs vehicle mode with a measured yaw rate and an "
                    "accelerometer's a_y (acceleration_source imu or topics, imu_axes with y)"
                )
            if not held.acceleration_axes[:, 1].any() or len(held.twist_ns) < 3:
                raise UserError(f"{path}: --fuse-sideslip: too few a_y or body twist samples")
            held = fused_sideslip(held, params, sideslip_hz)
        if smoothing_hz > 0.0:
            held = smoothed(held, smoothing_hz, params["rate_hz"])
        if params["mode"] == "vehicle":
            return _vehicle_log(path, params, held)
        return _wheel_bag_log(path, params, held, measured_topic)
    except BagError as exc:
        raise UserError(str(exc)) from None


def _wheel_bag_log(path, params: dict, held, measured_topic: str | None) -> FitLog:
    from ..bag import open_bag

    if measured_topic is None:
        raise UserError(
            "fit from a wheel-mode bag needs --measured TOPIC (geometry_msgs/msg/WrenchStamped)"
        )
    reader = open_bag(path)
    expected = "geometry_msgs/msg/WrenchStamped"
    names = {info.name: info.type_name for info in reader.topics()}
    if names.get(measured_topic) != expected:
        raise UserError(
            f"{path}: no {expected} topic {measured_topic} (the bag has: "
            f"{', '.join(sorted(names)) or 'none'})"
        )
    stamps, values = [], []
    for message in reader.messages([measured_topic]):
        if held.stamps_ns[0] <= message.log_time_ns <= held.stamps_ns[-1]:
            msg = reader.deserialize(message)
            values.append((msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.z))
            stamps.append(message.log_time_ns)
    at = step_of(held.stamps_ns / NS, np.array(stamps, dtype=np.int64) / NS)

    def run(p):
        forces = _run_held(p, held)[at]
        return ModelRun(forces[:, 0], _utilisation(p, forces, held.inputs.normal_force[at]))

    return FitLog(
        (np.array(stamps, dtype=np.int64) - held.first_ns) / NS,
        np.array(values, float).reshape(-1, 3),
        CHANNELS,
        run,
        held.inputs.normal_force[at, 0],
    )


@dataclass(frozen=True)
class _Stream:
    """One measured channel of a vehicle log: its samples' stamps (S,) ns and values (S,), the
    steps (S,) the model is read at, and the first-order filter gains (S,) of the model's values
    over the samples (a signal derived from the twist, low-passed at accel_filter_hz), or None."""

    channel: int
    stamps_ns: np.ndarray
    values: np.ndarray
    at: np.ndarray
    gains: np.ndarray | None


def _derived(
    stamps_ns: np.ndarray, steps_s: np.ndarray, cutoff_hz: float
) -> tuple[np.ndarray, np.ndarray]:
    """A signal derived over sample intervals (a difference quotient: the interval's mean) is
    compared with the model mid-interval: (the steps at the midpoints (S,), the low-pass gains
    (S,) at cutoff_hz)."""
    times = np.r_[stamps_ns[:1], 0.5 * (stamps_ns[1:] + stamps_ns[:-1])] / NS
    return step_of(steps_s, times), -np.expm1(
        -2.0 * math.pi * cutoff_hz * np.diff(stamps_ns, prepend=stamps_ns[0]) / NS
    )


def _vehicle_log(path, params: dict, held) -> FitLog:
    """Vehicle mode: mass times the acceleration samples on the measured axes against the tires'
    summed body force, and (yaw_inertia given, the yaw rate measured) yaw_inertia times the yaw
    acceleration against their yaw moment about the CG, the yaw balance that tells the front tires
    from the rear ones. Signals derived from the twist (the acceleration with acceleration_source
    twist, the yaw acceleration) are low-passed as the adapter does, the model's values alike; with
    input_lowpass_hz the measured signals are low-passed as the model's inputs are."""
    source = params["acceleration_source"]
    if source == "none":
        raise UserError(
            "fit in vehicle mode measures the tires by the body acceleration: set "
            "acceleration_source (imu, topics or twist) in the parameters"
        )
    steps, cutoff = held.stamps_ns / NS, params["accel_filter_hz"]
    streams = []
    for channel, axis in enumerate(measured_axes(params)):
        rows = held.acceleration_axes[:, axis] & (held.acceleration_ns >= held.stamps_ns[0])
        stamps = held.acceleration_ns[rows]
        at, gains = (
            _derived(stamps, steps, cutoff)
            if source == "twist"
            else (step_of(steps, stamps / NS), None)
        )
        streams.append(
            _Stream(channel, stamps, params["mass"] * held.acceleration[rows, axis], at, gains)
        )
    channels = [BODY_CHANNELS[axis] for axis in measured_axes(params)]
    if params["yaw_inertia"] > 0.0 and held.yaw_measured and len(held.twist_ns) > 2:
        inertia = params["yaw_inertia"]
        rows = held.twist_ns >= held.stamps_ns[0]
        stamps, rate = held.twist_ns[rows], held.twist[rows, 2]
        quotient = np.diff(rate, prepend=rate[0]) / np.maximum(
            np.diff(stamps, prepend=stamps[0]) / NS, 1e-9
        )
        at, gains = _derived(stamps, steps, cutoff)
        streams.append(
            _Stream(
                len(channels),
                stamps,
                inertia * _low_passed_samples(quotient[:, None], gains)[:, 0],
                at,
                gains,
            )
        )
        channels.append(YAW_CHANNEL)
    if not sum(len(stream.stamps_ns) for stream in streams):
        raise UserError(
            f"{path}: no {source} acceleration samples in the window (the measurement of fit in "
            "vehicle mode)"
        )
    order = np.argsort(np.concatenate([stream.stamps_ns for stream in streams]), kind="stable")
    measured = np.full((len(order), len(channels)), np.nan)
    offset = 0
    for stream in streams:
        values = stream.values
        # the model's inputs are low-passed: its forces lag as the signal would
        if params["input_lowpass_hz"] > 0.0:
            values = _low_passed_columns(
                values[:, None], stream.stamps_ns, params["input_lowpass_hz"]
            )[:, 0]
        measured[offset : offset + len(values), stream.channel] = values
        offset += len(values)
    stamps = np.concatenate([stream.stamps_ns for stream in streams])[order]
    at = np.concatenate([stream.at for stream in streams])[order]
    yaw = len(channels) - 1 if channels[-1] == YAW_CHANNEL else None
    run = functools.partial(_vehicle_run, held=held, streams=streams, order=order, yaw=yaw)
    coarse = None
    if len(held.stamps_ns) / params["rate_hz"] >= COARSE_MIN_DURATION:

        def coarse(p: dict) -> Problem:
            return Problem(lambda q: run(q, decimation=COARSE_DECIMATION).values, measured[order])

    return FitLog(
        (stamps - held.first_ns) / NS,
        measured[order],
        tuple(channels),
        run,
        held.inputs.normal_force[at].sum(axis=1),
        coarse,
    )


def _vehicle_run(
    params: dict,
    held,
    streams: list[_Stream],
    order: np.ndarray,
    yaw: int | None,
    decimation: int = 1,
) -> ModelRun:
    """A vehicle log's ModelRun of params: the tires over the held inputs (every
    decimation-th step, at rate_hz / decimation: the coarse problem's cheaper model), their
    body wrench at the streams' steps, each stream's values (low-passed where it is derived),
    rows in the log's order."""
    import dataclasses

    from ..vehicle.adapter import VehicleInputs

    if decimation > 1:
        held = dataclasses.replace(
            held,
            stamps_ns=held.stamps_ns[::decimation],
            steer=held.steer[::decimation],
            airspeed=held.airspeed[::decimation],
            inputs=TireInputs(*(np.ascontiguousarray(v[::decimation]) for v in held.inputs)),
        )
        params = dict(params, rate_hz=params["rate_hz"] / decimation)
    steps = [
        np.minimum((stream.at + decimation - 1) // decimation, len(held.stamps_ns) - 1)
        for stream in streams
    ]
    needed = np.unique(np.concatenate(steps))
    forces = _run_held(params, held)[needed]
    vehicle = VehicleInputs(TireForceEstimator(params, n=4))
    body = np.array(
        [
            vehicle.body_wrench(f, steer, airspeed)
            for f, steer, airspeed in zip(forces, held.steer[needed], held.airspeed[needed])
        ]
    )
    reference_x, reference_y = params["reference_point"]
    body[:, 2] += reference_x * body[:, 1] - reference_y * body[:, 0]  # the moment about the CG
    values = np.full((len(order), len(streams)), np.nan)
    offset = 0
    for stream, at in zip(streams, steps):
        component = body[
            np.searchsorted(needed, at),
            2 if stream.channel == yaw else measured_axes(params)[stream.channel],
        ]
        if stream.gains is not None:
            component = _low_passed_samples(component[:, None], stream.gains)[:, 0]
        values[offset : offset + len(component), stream.channel] = component
        offset += len(component)
    rows = np.concatenate(steps)[order]
    return ModelRun(
        values[order],
        _utilisation(
            params, forces[np.searchsorted(needed, rows)], held.inputs.normal_force[rows]
        ),
    )


def _low_passed_columns(values: np.ndarray, stamps_ns: np.ndarray, cutoff_hz: float) -> np.ndarray:
    """Each column of values (R, C) (NaN: no sample) low-passed first-order at cutoff_hz over
    its own samples (stamps (R,) ns): the input low-pass (input_lowpass_hz) of the model, on
    the measured signal."""
    out = np.full_like(values, np.nan)
    for column in range(values.shape[1]):
        rows = np.flatnonzero(np.isfinite(values[:, column]))
        if len(rows):
            dt = np.diff(stamps_ns[rows], prepend=stamps_ns[rows[0]]) / NS
            out[rows, column] = _low_passed_samples(
                values[rows, column : column + 1], -np.expm1(-2.0 * math.pi * cutoff_hz * dt)
            )[:, 0]
    return out


def _low_passed_samples(values: np.ndarray, gains: np.ndarray) -> np.ndarray:
    """y_k = y_(k-1) + gains_k (u_k - y_(k-1)) over the rows of values (R, C), from y_0 = u_0."""
    out = np.empty_like(values)
    out[0] = values[0]
    for k in range(1, len(values)):
        out[k] = out[k - 1] + gains[k] * (values[k] - out[k - 1])
    return out


def check_log(
    path, log: FitLog, free: list[FreeParameter], fitted_rows: np.ndarray | None = None
) -> None:
    """UserError for a log that cannot be fitted: non-finite values, too few samples, too short."""
    if not np.all(np.isfinite(log.measured) | np.isnan(log.measured)) or np.all(
        np.isnan(log.measured)
    ):
        raise UserError(f"{path}: no finite measured sample")
    if not np.any(np.isfinite(log.measured), axis=1).all():
        row = int(np.flatnonzero(~np.any(np.isfinite(log.measured), axis=1))[0])
        raise UserError(f"{path}: measured sample {row + 1} is not finite")
    rows = np.ones(len(log.t), bool) if fitted_rows is None else fitted_rows
    needed, count = SAMPLES_PER_PARAMETER * len(free), int(rows.sum())
    duration = float(np.ptp(log.t[rows])) if count else 0.0
    if count < needed or duration < MIN_DURATION:
        held_out = "" if fitted_rows is None else " outside the holdout"
        raise UserError(
            f"{path}: too short to fit {len(free)} parameter(s): {count} measured "
            f"samples{held_out} over {duration:.3g} s (need {needed} over {MIN_DURATION} s)"
        )


def holdout_rows(t: np.ndarray, fraction: float) -> np.ndarray:
    """(R,) bool: the samples (times t, s from the log's start) in the held-out blocks,
    every HOLDOUT_BLOCK_S block b with floor((b + 1) f) > floor(b f), i.e. a share f of the
    blocks, evenly spread."""
    block = np.floor(t / HOLDOUT_BLOCK_S)
    return np.floor((block + 1.0) * fraction) > np.floor(block * fraction)


def clamped(
    log: FitLog, params: dict, free: list[FreeParameter], verdicts: list[Verdict]
) -> dict[str, str]:
    """{free friction parameter: reason} when friction acts as a clamp on the log: on more than
    CLAMP_SHARE of the samples a tire sits at its friction limit while the measured force is far
    below it; or a free stiffness is not determined while the tires sit at the limit on more than
    CLAMP_SHARE_STIFF of the samples (the limit, not the tire, shapes the modelled forces)."""
    names = [p.name for p in free if (SPECS[p.parameter].fallback or p.parameter) in FRICTION]
    if not names:
        return {}
    run = log.run(params)
    limit = params["friction_level"] * params["mu_k"] * log.limit_scale
    measured = np.sqrt(
        np.nansum(
            log.measured[
                :,
                [c for c, n in enumerate(log.channels) if n in CHANNELS[:2] or n in BODY_CHANNELS],
            ]
            ** 2,
            axis=1,
        )
    )
    at_limit = run.utilisation >= CLAMP_UTILISATION
    capped = at_limit & (measured < CLAMP_MEASURED * limit)
    stiffness = [
        v.status
        for p, v in zip(free, verdicts)
        if (SPECS[p.parameter].fallback or p.parameter) == "sigma0"
    ]
    if capped.mean() > CLAMP_SHARE:
        why = f"the measured force is below {CLAMP_MEASURED:.0%} of it"
    elif at_limit.mean() > CLAMP_SHARE_STIFF and any(status != DETERMINED for status in stiffness):
        why = (
            "the stiffness is not determined: the limit, not the tire, shapes the modelled forces"
        )
    else:
        return {}
    share = 100 * (capped if capped.mean() > CLAMP_SHARE else at_limit).mean()
    return dict.fromkeys(
        names,
        f"friction acts as a clamp: on {share:.0f} % of the samples a tire sits at its "
        f"friction limit and {why}",
    )


@dataclass(frozen=True)
class Score:
    """A predictor's errors on samples, per channel: RMS (measured units), correlation with the
    measured signal (NaN for a constant predictor) and bias (mean of predicted minus measured)."""

    rms: np.ndarray
    correlation: np.ndarray
    bias: np.ndarray

    @classmethod
    def of(cls, predicted: np.ndarray, measured: np.ndarray) -> "Score":
        error = predicted - measured
        rms = np.sqrt(np.nanmean(error**2, axis=0))
        correlation = np.array(
            [
                np.corrcoef(p[np.isfinite(m)], m[np.isfinite(m)])[0, 1]
                if np.ptp(p[np.isfinite(m)]) > 0
                else np.nan
                for p, m in zip(predicted.T, measured.T)
            ]
        )
        return cls(rms, correlation, np.nanmean(error, axis=0))


@dataclass(frozen=True)
class Holdout:
    """The held-out samples' scores of the start, the fitted parameters and the
    zero-force predictor."""

    samples: int
    fraction: float
    start: Score
    fitted: Score
    zero: Score


@dataclass(frozen=True)
class FitOutcome:
    """A fit: the log, the result, each free parameter's verdict and, with a holdout, its
    scores."""

    log: FitLog
    result: FitResult
    verdicts: list[Verdict]
    holdout: Holdout | None = None

    @property
    def determined(self) -> bool:
        return all(verdict.status == DETERMINED for verdict in self.verdicts)


def fitted_file_text(params: dict, outcome: FitOutcome, source: str) -> str:
    """FITTED.yaml: the input parameters with the fitted values, as a node parameter file."""
    import yaml

    result = outcome.result
    header = [
        f"# lugre-tire fit of {source}: {', '.join(p.name for p in result.free)}",
        "# residual RMS "
        + ", ".join(f"{b:.6g} -> {a:.6g}" for b, a in zip(result.rms_before, result.rms_after)),
    ]
    header += [
        f"# {p.name}: {v.status}: {v.reason}"
        for p, v in zip(result.free, outcome.verdicts)
        if v.reason
    ]
    values = {
        name: list(value) if isinstance(value, tuple) else value
        for name, value in params.items()
        if value is not None
    }
    body = yaml.safe_dump(
        {NODE_NAME: {"ros__parameters": values}}, sort_keys=False, default_flow_style=None
    )
    return "\n".join(header) + "\n" + body


def report_text(outcome: FitOutcome) -> str:
    log, result = outcome.log, outcome.result
    lines = [table_text(result, outcome.verdicts)]
    lines += [
        f"residual RMS {name}: {before:.6g} -> {after:.6g}"
        for name, before, after in zip(log.channels, result.rms_before, result.rms_after)
    ]
    lines += [
        f"explained {name} (1 - SS_residual / SS_measured, vs the zero-force predictor): "
        f"{before:.3f} -> {after:.3f}"
        for name, before, after in zip(
            log.channels, result.explained_before, result.explained_after
        )
    ]
    if outcome.holdout is not None:
        held = outcome.holdout
        lines.append(
            f"holdout: {held.samples} samples in interleaved {HOLDOUT_BLOCK_S:g} s blocks "
            f"({held.fraction:.0%} of the log), not fitted:"
        )
        for k, name in enumerate(log.channels):
            for label, score in (
                ("start", held.start),
                ("fitted", held.fitted),
                ("zero", held.zero),
            ):
                rho = "n/a" if math.isnan(score.correlation[k]) else f"{score.correlation[k]:.3f}"
                lines.append(
                    f"  {name:<8} {label:<7} RMS {score.rms[k]:<12.6g} correlation {rho:<7} "
                    f"bias {score.bias[k]:+.6g}"
                )
    lines.append(f"model runs: {result.evaluations}")
    return "\n".join(lines)


def run_fit(
    input_path: str,
    params: dict,
    free: list[FreeParameter],
    output: str,
    measured_topic: str | None = None,
    plot: str | None = None,
    *,
    remaps: dict[str, str] | None = None,
    start_offset: float = 0.0,
    duration: float | None = None,
    holdout: float | None = None,
    force: bool = False,
    smoothing_hz: float = 0.0,
    sideslip_hz: float = 0.0,
) -> FitOutcome:
    """Fit, then write FITTED.yaml (and the plot) if every free parameter is determined (or force):
    nothing is written if the input is bad."""
    for path in filter(None, (output, plot)):
        if not Path(path).resolve().parent.is_dir():
            raise UserError(f"{path}: directory {Path(path).parent} does not exist")
    if not Path(input_path).exists():
        raise UserError(f"{input_path}: no such file")
    if holdout is not None and not 0.0 < holdout <= MAX_HOLDOUT:
        raise UserError(f"--holdout must be in (0, {MAX_HOLDOUT:g}], got {holdout:g}")
    vehicle = params["mode"] == "vehicle"
    fixed = [p.name for p in free if vehicle and p.parameter in ("normal_force", "wheel_radius")]
    if fixed:
        raise UserError(
            f"--free: {fixed[0]} is set by the car in vehicle mode (loads from mass and geometry, "
            "wheel speeds through the radius); free the tire's parameters"
        )
    is_csv = Path(input_path).suffix.lower() == ".csv"
    if is_csv and (
        vehicle or remaps or start_offset or duration is not None or smoothing_hz or sideslip_hz
    ):
        raise UserError(
            "fit reads a CSV in wheel mode, whole (vehicle mode, --remap, the window, "
            "--smooth-inputs and --fuse-sideslip take a bag)"
        )
    for option, value in (("--smooth-inputs", smoothing_hz), ("--fuse-sideslip", sideslip_hz)):
        if not 0.0 <= value <= 0.5 * params["rate_hz"]:
            raise UserError(
                f"{option} must be in [0, rate_hz / 2 = {0.5 * params['rate_hz']:g}] Hz"
            )
    log = (
        csv_log(input_path, params)
        if is_csv
        else bag_log(
            input_path,
            params,
            measured_topic,
            remaps,
            start_offset,
            duration,
            smoothing_hz,
            sideslip_hz,
        )
    )
    held_out = None if holdout is None else holdout_rows(log.t, holdout)
    check_log(input_path, log, free, None if held_out is None else ~held_out)
    if held_out is not None and int(held_out.sum()) < SAMPLES_PER_PARAMETER:
        raise UserError(
            f"{input_path}: --holdout {holdout:g} leaves {int(held_out.sum())} samples to test "
            f"(need {SAMPLES_PER_PARAMETER}): the log is {float(np.ptp(log.t)):.3g} s, in "
            f"{HOLDOUT_BLOCK_S:g} s blocks"
        )
    if held_out is None:
        result = fit(
            params,
            free,
            log.model_forces,
            log.measured,
            coarse=None if log.coarse is None else log.coarse(params),
        )
        scores = None
    else:
        rows = ~held_out
        coarse = None if log.coarse is None or is_csv else log.coarse(params)
        result = fit(
            params,
            free,
            lambda p: log.model_forces(p)[rows],
            log.measured[rows],
            coarse=None
            if coarse is None
            else Problem(lambda p: coarse.model_forces(p)[rows], coarse.measured[rows]),
        )
        measured = log.measured[held_out]
        scores = Holdout(
            int(held_out.sum()),
            holdout,
            Score.of(log.model_forces(params)[held_out], measured),
            Score.of(log.model_forces(result.params)[held_out], measured),
            Score.of(np.zeros_like(measured), measured),
        )
    outcome = FitOutcome(
        log, result, result.verdicts(clamped(log, result.params, free, result.verdicts())), scores
    )
    if plot:
        plot_fit(plot, log, params, result)
    if outcome.determined or force:
        write_atomically(
            output,
            lambda handle: handle.write(fitted_file_text(result.params, outcome, input_path)),
        )
    return outcome


def plot_fit(path: str, log: FitLog, initial: dict, result: FitResult) -> None:
    """Measured against the start's and the fitted model's forces, one panel per channel, on time
    from the log's start."""
    try:
        import matplotlib
    except ImportError:
        raise UserError("--plot needs matplotlib (pip install 'lugre_tire_ros[plot]')") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    before, after = log.model_forces(initial), log.model_forces(result.params)
    figure, axes = plt.subplots(
        len(log.channels), 1, sharex=True, figsize=(8, 2.6 * len(log.channels)), squeeze=False
    )
    for k, (axis, name) in enumerate(zip(axes[:, 0], log.channels)):
        rows = np.isfinite(log.measured[:, k])
        axis.plot(log.t[rows], log.measured[rows, k], ".", ms=1.5, color="0.6", label="measured")
        axis.plot(log.t[rows], before[rows, k], "--", lw=1, label="start")
        axis.plot(log.t[rows], after[rows, k], lw=1.2, label="fitted")
        axis.set_ylabel(f"{name} ({'N m' if name.startswith('mz') else 'N'})")
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("t from the log's start (s)")
    axes[-1, 0].ticklabel_format(axis="x", useOffset=False)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
