"""Online estimate of the road's friction level theta: a scalar EKF over the exact model.

theta scales the Stribeck curve, g_theta = theta g (Canudas de Wit et al., VSD 39(3), 2003). The
filter's state is theta alone, a random walk; its measurement is the impulse of the tire force
over an update block (FrictionLevelTracker), against the model's, linearised about a reference
level that follows the estimate only once they differ by more than RELINEARISE. The estimate
depends only on the held inputs and measured signals of the steps, so the node, replay and
simulate give the same. No rclpy here.
Guide: doc/friction.md (the online friction level: the filter and why).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ..estimator import TireForceEstimator, low_passed_inputs
from ..model import TireInputs
from ..params import SPECS, imu_axis_names, validate

#: Parameters whose change restarts the filter (from friction_level, with friction_level_std).
RESTARTS_FILTER = ("friction_level", "friction_level_std", "friction_level_rate_std")
#: Relative perturbation of theta for the second linearisation model.
RELATIVE_DELTA = 0.01
#: The estimate is kept within [THETA_MIN, the schema's maximum].
THETA_MIN = 0.05
#: The linearisation models move to the estimate when it is more than this
#: (relative) away from them.
RELINEARISE = 0.02
#: After a move (or a change of the friction law) the linearisation models settle for
#: TRANSITS patch lengths rolled and at least MIN_TIME_CONSTANT (s): the bristles then
#: carry the new level only.
TRANSITS = 3.0
MIN_TIME_CONSTANT = 0.03


@dataclass(frozen=True)
class LevelEstimate:
    """The filter after one update: theta, its standard deviation, and the block's excitation.

    step: index of the block's last step (the estimate applies from step + 1); excitation:
    |dh/dtheta| / block duration, N per unit theta: how much the measured force would change
    for a unit change of theta (about 0 when the tire does not slip; below friction_min_excitation
    the block does not update theta).
    """

    step: int
    theta: float
    std: float
    excitation: float


class FrictionLevelFilter:
    """Scalar extended Kalman filter on theta, a random walk of spectral density
    rate_std^2 (1/s)."""

    def __init__(self, theta: float, std: float, rate_std: float, maximum: float):
        self.theta, self.variance = float(theta), float(std) ** 2
        self.rate_std, self.maximum = float(rate_std), float(maximum)

    @property
    def std(self) -> float:
        return float(np.sqrt(self.variance))

    def predict(self, duration: float) -> None:
        """Propagate over duration (s): theta held, its variance grown by rate_std^2 duration."""
        self.variance += self.rate_std**2 * duration

    def update(
        self, innovation: np.ndarray, jacobian: np.ndarray, noise_variance: np.ndarray
    ) -> None:
        """Correct with a measurement of independent components: innovation y - h(theta) (m,),
        H = dh/dtheta (m,), measurement noise variances R (m,); theta is kept in bounds."""
        jacobian, noise = np.asarray(jacobian, float), np.asarray(noise_variance, float)
        # K = P H^T (H P H^T + R)^-1 = P H^T R^-1 / (1 + P H^T R^-1 H) for diagonal R.
        gain = (
            self.variance * jacobian / noise / (1.0 + self.variance * np.sum(jacobian**2 / noise))
        )
        self.theta = float(
            np.clip(self.theta + gain @ np.asarray(innovation, float), THETA_MIN, self.maximum)
        )
        self.variance *= 1.0 - float(gain @ jacobian)


@dataclass(frozen=True)
class Measurement:
    """How the measured impulse is formed from the per-step signals, and its noise.

    project(forces (B, n, 3), extras (B, ...)) -> (B, m) model forces in the measured components
    (N); the measured signals per step: applied (B, m) (N) and momentum (B, m) (N s), so that the
    impulse is int applied dt - (momentum_end - momentum_start). Noise: applied_std (m,) N per
    sample (white, held over a step), momentum_std (m,) N s per sample.
    """

    project: Callable[[np.ndarray, Any], np.ndarray]
    applied_std: np.ndarray
    momentum_std: np.ndarray


def wheel_measurement(params: dict) -> Measurement:
    """Single-wheel mode: applied = T / r (N), momentum = J omega / r (N s); measured fx."""
    radius, inertia = params["wheel_radius"], params["wheel_inertia"]
    return Measurement(
        lambda forces, extras: forces[:, 0, :1],
        np.array([params["wheel_torque_noise"] / radius]),
        np.array([inertia * params["wheel_speed_noise"] / radius]),
    )


def wheel_signals(
    params: dict, torque: np.ndarray, omega: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(applied (B, 1), momentum (B, 1)) of wheel mode from the held torque (B,) N m
    and spin (B,) rad/s."""
    radius = params["wheel_radius"]
    applied = np.asarray(torque, float) / radius
    momentum = params["wheel_inertia"] * np.asarray(omega, float) / radius
    return applied[:, None], momentum[:, None]


def measured_axes(params: dict) -> list[int]:
    """Vehicle mode: the body axes (0 x, 1 y) whose acceleration is measured: imu_axes for an
    accelerometer (imu, topics), both for the twist's derivative."""
    if params["acceleration_source"] == "twist":
        return [0, 1]
    return ["xy".index(axis) for axis in imu_axis_names(params)]


def vehicle_measurement(body_wrench: Callable[[np.ndarray, np.ndarray], np.ndarray]):
    """Vehicle mode, for a tracker: params -> Measurement with applied = m a on the measured axes
    (N), no momentum term, measured: the tires' summed force in the body frame on those axes,
    body_wrench(forces (4, 3), steer (4,)) -> (fx, fy, mz) per step (the vehicle adapter's)."""
    return functools.partial(_vehicle_measurement, body_wrench=body_wrench)


def _vehicle_measurement(params: dict, body_wrench) -> Measurement:
    axes = measured_axes(params)

    def project(forces, steer):
        return np.array([body_wrench(f, s)[axes] for f, s in zip(forces, steer)]).reshape(
            len(forces), len(axes)
        )

    noise = params["mass"] * params["acceleration_noise"]
    return Measurement(project, np.full(len(axes), noise), np.zeros(len(axes)))


def vehicle_signals(params: dict, acceleration: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(applied (B, m), momentum (B, m)) of vehicle mode from the held body
    acceleration (B, 2) m/s^2."""
    applied = (
        params["mass"] * np.asarray(acceleration, float).reshape(-1, 2)[:, measured_axes(params)]
    )
    return applied, np.zeros_like(applied)


def perturbed_level(theta: float, maximum: float) -> float:
    """theta + delta for the second linearisation model (theta - delta near the
    schema's maximum)."""
    delta = RELATIVE_DELTA * theta
    return theta + delta if theta + delta <= maximum else theta - delta


@dataclass
class _Block:
    """The signals of the steps of the current block, with the last step of the block before."""

    applied: list = field(default_factory=list)
    momentum: list = field(default_factory=list)
    reference: list = field(default_factory=list)
    perturbed: list = field(default_factory=list)
    patch_speed: list = field(default_factory=list)  # slowest tire's |omega r|, m/s

    def lists(self) -> tuple[list, list, list, list, list]:
        return self.applied, self.momentum, self.reference, self.perturbed, self.patch_speed


class FrictionLevelTracker:
    """Estimates theta from the held inputs and measured signals of the steps.

    Feed it every step, in order, with add() (in pieces of any size: the result is the same); it
    returns the estimates of the blocks that completed. The caller runs its own model at `theta`.
    measurement_of(params) -> Measurement: wheel_measurement, or vehicle_measurement(body_wrench).

    theta is a random walk (d theta = rate_std dW), so C0 = sigma0 |v_r| / (theta g) (TVS 2004,
    eq. 5). The measurement is an impulse of the tire force over one update block of B steps (N s),
    compared with the model's:

    - wheel mode, J d(omega)/dt = T - r fx (T drive minus brake torque about the axle, J the
      wheel's inertia): y = (int T dt - J (omega_end - omega_start)) / r against int fx dt;
    - vehicle mode, m a = sum F: y = m int a dt (the body accelerations x, y the vehicle adapter
      holds, from the IMU, Float64 topics or the twist) against the integral of the summed tire
      forces in the body frame.

    Both are y = int applied dt - (momentum_end - momentum_start), one or two components; the
    trapezoidal rule integrates over the block's B intervals, from the last step of the block
    before. The measurement function h(theta) is the exact model itself, linearised about a
    reference level theta_r: a pair of model copies (the linearisation models) runs the same held
    inputs at theta_r and theta_r + delta, so h(theta) = h(theta_r) + H (theta - theta_r) with
    H = (h(theta_r + delta) - h(theta_r)) / delta, which includes the state's dependence on theta
    along the whole trajectory (the bristle history), not only the static curve. The pair moves to
    the estimate (re-linearisation) once they differ by more than RELINEARISE; the blocks within
    its settling time after a move (TRANSITS patch lengths rolled, at least MIN_TIME_CONSTANT)
    update nothing: the transient of a model whose theta steps is no part of h(theta) for a road
    at constant theta (doc/friction.md says why).
    """

    def __init__(self, params: dict, n: int, measurement_of: Callable[[dict], Measurement]):
        self.params = dict(params)
        self.n, self.measurement_of = n, measurement_of
        self.measurement = measurement_of(self.params)
        self.maximum = SPECS["friction_level"].maximum
        self.block_steps = max(1, int(round(params["friction_update_period"] * params["rate_hz"])))
        self.filter = self._new_filter()
        self.reference = self.filter.theta  # theta_r of the linearisation models
        self._models: tuple[TireForceEstimator, TireForceEstimator] | None = None
        # last step of the previous block: applied, momentum, h, h'
        self._previous: tuple | None = None
        self._block = _Block()
        self._settling = (0.0, 0.0)  # (m rolled, s) since the linearisation models last moved
        self.steps = 0  # steps added since the tracker was made
        self.last: LevelEstimate | None = None

    def _new_filter(self) -> FrictionLevelFilter:
        p = self.params
        return FrictionLevelFilter(
            p["friction_level"],
            p["friction_level_std"],
            p["friction_level_rate_std"],
            self.maximum,
        )

    @property
    def theta(self) -> float:
        """The estimate, for the model publishing the forces."""
        return self.filter.theta

    @property
    def period(self) -> float:
        return 1.0 / self.params["rate_hz"]

    @property
    def started(self) -> bool:
        return self._models is not None

    @property
    def block_fill(self) -> int:
        """Steps of the current block added so far."""
        return len(self._block.applied)

    def start(self, inputs: TireInputs, t_ns: int = 0) -> None:
        """(Re)start the linearisation models at the estimate, at the steady state of the held
        inputs (the main estimator's start); the filter keeps its estimate, the block restarts."""
        self.reference = self.filter.theta
        self._models = tuple(
            TireForceEstimator(dict(self.params, friction_level=level), self.n)
            for level in (self.reference, perturbed_level(self.reference, self.maximum))
        )
        for estimator in self._models:
            estimator.hold_spin(inputs.omega)
            estimator.hold_velocity(inputs.vx, inputs.vy)
            estimator.hold_normal_force(inputs.normal_force)
            estimator.start(t_ns)
        self._previous, self._block, self._settling = None, _Block(), (np.inf, np.inf)

    def reconfigure(self, changes: dict) -> None:
        """Parameter changes as the user set them (validated as a set): the linearisation models
        follow them (and settle again); friction_level or a filter setting among them restarts the
        filter from friction_level."""
        self.params = validate(changes, base=self.params)
        self.measurement = self.measurement_of(self.params)
        self.block_steps = max(
            1, int(round(self.params["friction_update_period"] * self.params["rate_hz"]))
        )
        if any(name in changes for name in RESTARTS_FILTER):
            self.filter = self._new_filter()
        if "friction_update_period" in changes or "rate_hz" in changes:
            self._previous, self._block = None, _Block()
        if self._models is not None:
            self._move(dict(changes))

    def _move(self, changes: dict) -> None:
        """Apply changes (and the estimate as theta_r) to the linearisation models,
        which then settle."""
        self.reference = self.filter.theta
        for estimator, level in zip(
            self._models, (self.reference, perturbed_level(self.reference, self.maximum))
        ):
            estimator.reconfigure(dict(changes, friction_level=level))
        self._settling = (0.0, 0.0)

    def add(
        self, inputs: TireInputs, applied: np.ndarray, momentum: np.ndarray, extras=None
    ) -> list[LevelEstimate]:
        """Steps in order: held inputs (B, n), measured applied (B, m) and momentum (B, m) (see
        Measurement), extras (B, ...) for the projection. Returns the estimates of the blocks these
        steps completed."""
        if self._models is None:
            raise RuntimeError("start() the tracker first")
        count, out, first = len(inputs.omega), [], 0
        applied, momentum = np.asarray(applied, float), np.asarray(momentum, float)
        while first < count:
            rows = slice(first, min(count, first + self.block_steps - self.block_fill))
            part = TireInputs(*(np.asarray(values)[rows] for values in inputs))
            extra = None if extras is None else extras[rows]
            reference, perturbed = (
                self.measurement.project(estimator.run_held(part)[0], extra)
                for estimator in self._models
            )
            speed = np.abs(part.omega).min(axis=1) * self.params["wheel_radius"]
            for store, values in zip(
                self._block.lists(), (applied[rows], momentum[rows], reference, perturbed, speed)
            ):
                store.extend(values)
            first = rows.stop
            if self.block_fill == self.block_steps:
                estimate = self._update(self.steps + first - 1)
                if estimate is not None:
                    out.append(estimate)
                    self.last = estimate
        self.steps += count
        return out

    def _update(self, step: int) -> LevelEstimate | None:
        """The EKF update with the completed block (None, and no update, if a value is not finite),
        then the linearisation models' move if the estimate left them."""
        applied, momentum, reference, perturbed, patch_speed = (
            np.array(values) for values in self._block.lists()
        )
        self._block = _Block()
        previous, self._previous = (
            self._previous,
            (applied[-1], momentum[-1], reference[-1], perturbed[-1]),
        )
        if previous is not None:
            applied, momentum, reference, perturbed = (
                np.vstack([before, now])
                for before, now in zip(previous, (applied, momentum, reference, perturbed))
            )
        intervals = len(applied) - 1
        duration = intervals * self.period
        settled = self._settled()
        rolled, elapsed = self._settling
        self._settling = (
            rolled + float(np.sum(patch_speed)) * self.period,
            elapsed + len(patch_speed) * self.period,
        )
        self.filter.predict(duration)
        if intervals == 0:
            return None
        impulse = _trapezoid(applied, self.period) - (momentum[-1] - momentum[0])
        h = _trapezoid(reference, self.period)
        delta = perturbed_level(self.reference, self.maximum) - self.reference
        jacobian = (_trapezoid(perturbed, self.period) - h) / delta
        if not (
            np.all(np.isfinite(impulse))
            and np.all(np.isfinite(h))
            and np.all(np.isfinite(jacobian))
        ):
            return None
        excitation = float(np.linalg.norm(jacobian)) / duration
        if settled and excitation >= self.params["friction_min_excitation"]:
            m = self.measurement
            noise = (len(applied) - 0.5) * (
                m.applied_std * self.period
            ) ** 2 + 2.0 * m.momentum_std**2
            # Linearised about the reference: h(theta) = h(theta_r) + H (theta - theta_r).
            self.filter.update(
                impulse - h - jacobian * (self.filter.theta - self.reference), jacobian, noise
            )
        if (
            self._settled()
            and abs(self.filter.theta - self.reference) > RELINEARISE * self.reference
        ):
            self._move({})
        return LevelEstimate(step, self.filter.theta, self.filter.std, excitation)

    def _settled(self) -> bool:
        """Whether the linearisation models have settled since they last moved (their
        transient is over)."""
        rolled, elapsed = self._settling
        return rolled >= TRANSITS * self.params["patch_length"] and elapsed >= MIN_TIME_CONSTANT


def _trapezoid(values: np.ndarray, period: float) -> np.ndarray:
    """Integral over the rows (steps period apart) by the trapezoidal rule, per column."""
    return period * (values.sum(axis=0) - 0.5 * (values[0] + values[-1]))


def run_tracked(
    estimator: TireForceEstimator,
    tracker: FrictionLevelTracker,
    series: TireInputs,
    applied: np.ndarray,
    momentum: np.ndarray,
    extras=None,
):
    """Held series (TireForceEstimator.held_series) with the estimate on, as the node runs it: the
    estimator's forces by run_held in pieces that end at the tracker's block ends, each piece also
    given to the tracker, whose estimate the estimator takes for the next piece. The first call
    after the estimator started starts the tracker too; later calls continue (a series in parts
    gives what the whole gives).

    Returns (forces (T, n, 3), theta (T,) and its standard deviation (T,) applied at each step,
    the estimates (list of LevelEstimate)).
    """
    count = len(series.omega)
    forces = np.empty((count, estimator.n, 3))
    theta, std = np.empty(count), np.empty(count)
    estimates: list[LevelEstimate] = []
    if not tracker.started and count:
        tracker.start(_row(series, 0))
    first = 0
    while first < count:
        rows = slice(first, first + tracker.block_steps - tracker.block_fill)
        part = TireInputs(*(values[rows] for values in series))
        theta[rows], std[rows] = tracker.theta, tracker.filter.std
        forces[rows], _ = estimator.run_held(part)
        estimates += tracker.add(
            part, applied[rows], momentum[rows], None if extras is None else extras[rows]
        )
        apply_estimate(estimator, tracker)
        first = min(count, rows.stop)
    return forces, theta, std, estimates


def apply_estimate(estimator: TireForceEstimator, tracker: FrictionLevelTracker) -> None:
    """Run the estimator's model at the tracker's estimate from its next step (no reset)."""
    if tracker.theta != estimator.params["friction_level"]:
        estimator.reconfigure({"friction_level": tracker.theta})


def _row(series: TireInputs, k: int) -> TireInputs:
    return TireInputs(series.omega[k], series.vx[k], series.vy[k], series.normal_force[k])


class FrictionLevelFeed:
    """The node's side of the estimate: the measured signals held (wheel torque, or the vehicle
    adapter's body acceleration, whatever its source), the steps emitted with their held inputs
    (low-passed as the estimator steps them, with input_lowpass_hz), and the tracker.

    hold_steps(stamps_ns, inputs, steer) as steps are emitted with these held inputs and road-wheel
    angles; update() then feeds the tracker once they complete its block and returns
    [(stamp_ns of the block's last step, LevelEstimate)].
    """

    def __init__(self, estimator: TireForceEstimator, vehicle=None):
        self.estimator, self.vehicle = estimator, vehicle
        measurement_of = (
            wheel_measurement if vehicle is None else vehicle_measurement(vehicle.body_wrench)
        )
        self.tracker = FrictionLevelTracker(estimator.params, estimator.n, measurement_of)
        self.torque = 0.0  # N m, drive minus brake
        self._steps: list[tuple] = []  # (stamp, inputs, signal, steer) of steps not yet fed
        self._smoothed: TireInputs | None = None  # the last step's low-passed inputs

    def hold_torque(self, torque: float) -> None:
        self.torque = float(torque)

    def start(self, inputs: TireInputs) -> None:
        self.tracker.start(inputs)
        self._steps, self._smoothed = [], inputs

    def hold_steps(self, stamps_ns, inputs: TireInputs, steer) -> None:
        signal = self.torque if self.vehicle is None else self.vehicle.acceleration
        self._steps.extend((stamp, inputs, signal, steer) for stamp in stamps_ns)

    def update(self) -> list[tuple[int, LevelEstimate]]:
        """Feed the tracker once the steps complete its block (its models then run them in one
        call)."""
        if len(self._steps) < self.tracker.block_steps - self.tracker.block_fill:
            return []
        stamps, inputs, signal, steer = zip(*self._steps)
        self._steps = []
        series = TireInputs(*(np.stack(values) for values in zip(*inputs)))
        p = self.tracker.params
        if self.vehicle is None:  # the measured spin, not the model's low-passed input
            applied, momentum = wheel_signals(p, np.array(signal), series.omega[:, 0])
        else:
            applied, momentum = vehicle_signals(p, np.array(signal))
        decay = self.estimator.lowpass_decay
        if decay is not None:
            series = low_passed_inputs(series, decay, self._smoothed)
        self._smoothed = _row(series, -1)
        first = self.tracker.steps
        estimates = self.tracker.add(series, applied, momentum, steer)
        return [(stamps[estimate.step - first], estimate) for estimate in estimates]
