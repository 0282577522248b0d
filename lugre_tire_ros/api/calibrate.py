"""`calibrate`: wheel-speed scales and the steering zero offset of vehicle mode, from a log.

The log's inputs are held as the replay holds them, with the file's wheel_speed_scale and
steering_offset set aside; the scales come from free rolling, the offset from straight driving
(calibrate), each a median with its spread. The report also gives each signal's white noise and
what the bristle damping makes of it, with a remedy for fit where that is large (noise_of).
Guides: doc/vehicle.md (calibrate), doc/vehicle-fit.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..bag import BagReader
from ..errors import UserError
from ..inputs import JOINT_STATE, make_estimator
from ..params import imu_axis_names
from .replay import input_topics

MIN_SPEED = 5.0  # m/s
FREE_ROLLING_ACCEL = 0.2  # m/s^2
FREE_ROLLING_YAW = 0.02  # rad/s
STRAIGHT_ACCEL = 0.2  # m/s^2
STRAIGHT_YAW = 0.01  # rad/s
MIN_SAMPLES = 10
MIN_SECONDS = 2.0  # s
#: Slip-velocity noise times sigma1 above this share of the load is worth smoothing for fit.
NOISY_DAMPING = 0.05
SMOOTHING_FACTOR = 4.0
#: The complementary filter's crossover (Hz): below it the twist's lateral velocity, above it
#: the accelerometer's and gyro's; its noise is the sensor's low-passed there
#: (0.1 m/s -> about 0.011 m/s at 50 Hz), the accelerometer's bias after calibration a
#: constant error of bias / (2 pi f).
FUSION_HZ = 0.2
#: A periodogram bin counts as signal above this many times the white noise's level (its bins
#: scatter exponentially about sigma^2: above 3 sigma^2 a noise bin leaves e^-3 of its power).
NOISE_FLOOR_MARGIN = 3.0
SMOOTHING_RANGE = (1.0, 10.0)  # Hz


@dataclass(frozen=True)
class Estimate:
    """Median of the selected samples (shape () or (4,)), half interquartile range, sample count
    and the log time they span (s); value None when there were fewer than MIN_SAMPLES."""

    value: np.ndarray | None
    spread: np.ndarray | None
    samples: int
    seconds: float


@dataclass(frozen=True)
class Noise:
    """The log's signals' white-noise standard deviations {signal: (sigma, unit)}, the
    slip-velocity noise (m/s), what the bristle damping makes of it per unit load (sigma1 sigma_v),
    and the suggested smoothing of the inputs for fit (Hz; None: not needed or not known)."""

    signals: dict[str, tuple[float, str]]
    slip_velocity: float
    damping_share: float
    smoothing_hz: float | None
    fusion_hz: float | None = None  # suggested --fuse-sideslip (then smoothing_hz is None)


@dataclass(frozen=True)
class Calibration:
    wheel_speed_scale: Estimate
    steering_offset: Estimate
    yaw_rate_measured: bool
    duration: float  # log time covered, s
    noise: Noise | None = None

    def changes(self) -> dict:
        """The parameters estimated, as a parameter file holds them."""
        out = {}
        if self.wheel_speed_scale.value is not None:
            out["wheel_speed_scale"] = [round(float(v), 6) for v in self.wheel_speed_scale.value]
        if self.steering_offset.value is not None:
            out["steering_offset"] = round(float(self.steering_offset.value), 7)
        return out

    def summary(self) -> str:
        lines = [f"log duration {self.duration:.1f} s"]
        scale = self.wheel_speed_scale
        if scale.value is None:
            lines.append(
                f"wheel_speed_scale: too little free rolling ({scale.samples} samples, "
                f"{scale.seconds:.1f} s; need {MIN_SAMPLES} over {MIN_SECONDS:g} s with |a_x| < "
                f"{FREE_ROLLING_ACCEL} m/s^2, |r| < {FREE_ROLLING_YAW} rad/s, v > {MIN_SPEED} "
                "m/s): not estimated"
            )
        else:
            cells = ", ".join(
                f"{w} {v:.5f} ± {s:.5f}"
                for w, v, s in zip(("fl", "fr", "rl", "rr"), scale.value, scale.spread)
            )
            lines.append(
                f"wheel_speed_scale: {cells} ({scale.samples} free-rolling samples, "
                f"{scale.seconds:.1f} s)"
            )
        offset = self.steering_offset
        if offset.value is None:
            lines.append(
                f"steering_offset: too little straight driving ({offset.samples} samples, "
                f"{offset.seconds:.1f} s; need {MIN_SAMPLES} over {MIN_SECONDS:g} s): "
                "not estimated"
            )
        else:
            lines.append(
                f"steering_offset: {float(offset.value):.6f} ± {float(offset.spread):.6f} rad "
                f"({offset.samples} straight samples, {offset.seconds:.1f} s)"
            )
        if self.noise is not None:
            noise = self.noise
            lines.append(
                "noise (white, from second differences): "
                + ", ".join(
                    f"{name} {sigma:.3g} {unit}" for name, (sigma, unit) in noise.signals.items()
                )
            )
            lines.append(
                f"slip-velocity noise {noise.slip_velocity:.3g} m/s: the bristle damping makes "
                f"{100 * noise.damping_share:.2g} % of the load of it at every sample"
            )
            if noise.fusion_hz is not None:
                lines.append(
                    f"suggestion: fit with --fuse-sideslip {noise.fusion_hz:g}: the lateral "
                    f"velocity from the accelerometer and gyro above {noise.fusion_hz:g} Hz and "
                    "the twist's below (most of the slip noise is the twist's "
                    "lateral velocity's)"
                )
            if noise.smoothing_hz is not None:
                lines.append(
                    f"suggestion: fit with --smooth-inputs {noise.smoothing_hz:g} (zero phase, "
                    f"for fitting); input_lowpass_hz: {noise.smoothing_hz:g} smooths the node's "
                    "forces too, at a lag of 1 / (2 pi f) = "
                    f"{1000 / (2 * np.pi * noise.smoothing_hz):.0f} ms"
                )
        if not self.yaw_rate_measured:
            lines.append(
                "note: the yaw rate is not measured (kinematic_yaw_rate): straight driving is "
                "judged by the lateral acceleration alone"
            )
        return "\n".join(lines)


def _estimate(values: np.ndarray, selected: np.ndarray, stamps_ns: np.ndarray) -> Estimate:
    chosen = values[selected]
    seconds = float(np.ptp(stamps_ns[selected]) / 1e9) if selected.any() else 0.0
    if len(chosen) < MIN_SAMPLES or seconds < MIN_SECONDS:
        return Estimate(None, None, len(chosen), seconds)
    quartiles = np.percentile(chosen, [25.0, 50.0, 75.0], axis=0)
    return Estimate(quartiles[1], 0.5 * (quartiles[2] - quartiles[0]), len(chosen), seconds)


def calibrate(
    reader: BagReader, params: dict, remaps: dict[str, str] | None = None
) -> Calibration:
    """Estimate wheel_speed_scale and steering_offset from the log (vehicle mode parameters).

    The log's inputs are held as the replay holds them (the vehicle adapter, log time as the
    clock), with the file's wheel_speed_scale and steering_offset set aside. At every wheel-speed
    sample:

    - free rolling (|a_x| < FREE_ROLLING_ACCEL, yaw rate below FREE_ROLLING_YAW where measured,
      forward speed above MIN_SPEED; no brake signal is read, so braking is excluded by its
      deceleration): the scale of wheel i is the wheel centre's speed along the wheel over the
      measured linear wheel speed, v_x,i / (speed_i [times r_i for rad/s]), since a free-rolling
      wheel has omega r = v_x;
    - straight driving (|a_y| < STRAIGHT_ACCEL, yaw rate below STRAIGHT_YAW where measured, speed
      above MIN_SPEED): the steering input is its zero offset.

    Each estimate is the median of its samples, with the half interquartile range as its spread;
    it needs MIN_SAMPLES samples spanning MIN_SECONDS (a 5 Hz steering signal gives 48 samples in
    9.6 s). Accelerations are the log's (acceleration_source) or, without one, derived from the
    body twist.
    """
    if params["mode"] != "vehicle":
        raise UserError("calibrate needs mode: vehicle in the parameter file")
    neutral = dict(params, wheel_speed_scale=(1.0, 1.0, 1.0, 1.0), steering_offset=0.0)
    if neutral["acceleration_source"] == "none":
        neutral["acceleration_source"] = "twist"
    estimator, routes, vehicle = make_estimator(neutral)
    roles = input_topics(reader, remaps or {}, routes)
    unit_radius = (
        vehicle.geometry.wheel_radii if neutral["wheel_speed_unit"] == "rad/s" else np.ones(4)
    )
    # (log ns, measured linear (4), wheel vx (4), ax, ay, yaw rate, body vx, steering input)
    rows = []
    raw: dict[str, list] = {}  # {route topic: [(log ns, value)]}: the signals, for their noise
    first = last = None
    for message in reader.messages(topics=list(roles)):
        first = message.log_time_ns if first is None else first
        last = message.log_time_ns
        route = roles[message.topic]
        value, problem = route.read(reader.deserialize(message))
        if problem:
            continue
        raw.setdefault(route.topic, []).append((message.log_time_ns, value))
        route.hold(value, message.log_time_ns)
        if route.type_name != JOINT_STATE or not estimator.ready:
            continue
        speeds = value[0]
        ax, ay = vehicle.acceleration
        rows.append(
            (
                message.log_time_ns,
                np.asarray(speeds, float) * unit_radius,
                estimator.inputs().vx.copy(),
                ax,
                ay,
                vehicle.yaw_rate,
                vehicle.airspeed,
                vehicle.steering_input,
            )
        )
    duration = 0.0 if first is None else (last - first) / 1e9
    yaw_measured = not neutral["kinematic_yaw_rate"]
    if not rows:
        empty = Estimate(None, None, 0, 0.0)
        return Calibration(
            empty, empty, yaw_measured, duration, noise_of(raw, neutral, unit_radius)
        )
    stamps, linear, wheel_vx, ax, ay, yaw, speed, steering = (
        np.array(column) for column in zip(*rows)
    )
    moving = (speed > MIN_SPEED) & np.all(linear > 0.5 * MIN_SPEED, axis=1)
    yaw_ignored = np.full(len(stamps), not yaw_measured)
    free = (
        moving
        & (np.abs(ax) < FREE_ROLLING_ACCEL)
        & (yaw_ignored | (np.abs(yaw) < FREE_ROLLING_YAW))
    )
    straight = (
        moving & (np.abs(ay) < STRAIGHT_ACCEL) & (yaw_ignored | (np.abs(yaw) < STRAIGHT_YAW))
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = wheel_vx / linear
    has_steering = not np.all(np.isnan(steering))
    return Calibration(
        _estimate(ratios, free, stamps),
        _estimate(steering, straight & has_steering & ~np.isnan(steering), stamps),
        yaw_measured,
        duration,
        noise_of(raw, neutral, unit_radius),
    )


def white_noise(values: np.ndarray) -> float:
    """The white-noise standard deviation of samples (S,): 1.4826 MAD of the second
    differences / sqrt(6), and for a quantised signal at least its step q's q / sqrt(12) (the MAD
    of a signal that mostly stays on one step is 0)."""
    if len(values) < 5:
        return float("nan")
    second = np.diff(values, 2)
    sigma = float(1.4826 * np.median(np.abs(second - np.median(second))) / np.sqrt(6.0))
    steps = np.abs(np.diff(values))
    steps = steps[steps > 0.0]
    if len(steps) and np.allclose(steps / steps.min(), np.round(steps / steps.min()), atol=1e-6):
        sigma = max(sigma, float(steps.min()) / np.sqrt(12.0))
    return sigma


def band_95(stamps_ns: np.ndarray, values: np.ndarray, noise: float) -> float | None:
    """The frequency (Hz) below which 95 % of a signal's variance above its white-noise
    floor lies (its periodogram over the mean sample interval); None when the signal is no
    more than its noise."""
    if len(values) < 16:
        return None
    step = float(np.mean(np.diff(stamps_ns))) / 1e9
    power = np.abs(np.fft.rfft(values - values.mean())) ** 2 / len(values)
    # a white noise's periodogram, exponential about sigma^2
    floor = NOISE_FLOOR_MARGIN * noise**2
    excess = np.maximum(power[1:] - floor, 0.0)
    if excess.sum() <= 0.0:
        return None
    frequencies = np.fft.rfftfreq(len(values), step)[1:]
    return float(frequencies[np.searchsorted(np.cumsum(excess), 0.95 * excess.sum())])


def noise_of(raw: dict[str, list], params: dict, unit_radius: np.ndarray) -> Noise | None:
    """The Noise of the log's signals (raw: {route topic: [(log ns, value)]}, values as the
    routes read them).

    Each signal's white noise is sigma = 1.4826 MAD(second differences) / sqrt(6) over its own
    samples (white_noise), and the slip-velocity noise they make sqrt(sigma_vy^2 +
    sigma_wheel^2). Answered by the bristle damping at every sample, that noise is sigma1 sigma_v
    per unit load in the force: above NOISY_DAMPING the report suggests a remedy for fit: where the
    lateral velocity's noise is most of it and an accelerometer measures a_y and the yaw rate is
    measured, fusing the lateral velocity from them (--fuse-sideslip FUSION_HZ, a complementary
    filter that is exact for the signal); else smoothing the inputs (--smooth-inputs) at
    SMOOTHING_FACTOR times the frequency below which 95 % of the sideslip's and the steering's
    variance lies (band_95), within SMOOTHING_RANGE.
    """

    def series(topic: str, pick) -> tuple[np.ndarray, np.ndarray] | None:
        samples = raw.get(topic)
        if not samples or len(samples) < 5:
            return None
        return np.array([ns for ns, _ in samples]), np.array(
            [pick(value) for _, value in samples], float
        )

    streams = {
        "wheel speed": (
            series("joint_states", lambda v: np.asarray(v[0], float) * unit_radius),
            "m/s",
        ),
        "body vx": (series("body_twist", lambda v: v[0]), "m/s"),
        "body vy": (series("body_twist", lambda v: v[1]), "m/s"),
        "yaw rate": (series("body_twist", lambda v: v[2]), "rad/s"),
        "steering": (
            series("steering_wheel_angle", lambda v: v[0])
            or series("road_wheel_angle", lambda v: v[0]),
            "rad",
        ),
    }
    for axis in imu_axis_names(params):
        if "imu" in raw:
            streams[f"acceleration {axis}"] = (
                series("imu", lambda v, k="xy".index(axis): v[k]),
                "m/s^2",
            )
        elif f"acceleration_{axis}" in raw:
            streams[f"acceleration {axis}"] = (
                series(f"acceleration_{axis}", lambda v: v[0]),
                "m/s^2",
            )
    signals, bands = {}, []
    for name, (found, unit) in streams.items():
        if found is None:
            continue
        stamps, values = found
        sigma = float(
            np.median([white_noise(column) for column in np.reshape(values, (len(values), -1)).T])
        )
        signals[name] = (sigma, unit)
        if name in ("body vy", "steering"):
            bands.append(band_95(stamps, values, sigma))
    if not signals:
        return None
    slip = float(
        np.hypot(signals.get("body vy", (0.0, ""))[0], signals.get("wheel speed", (0.0, ""))[0])
    )
    share = slip * max(params["sigma1"])
    known = [band for band in bands if band is not None]
    smoothing = fusion = None
    lateral = signals.get("body vy", (0.0, ""))[0]
    fusable = (
        "acceleration y" in signals
        and "y" in imu_axis_names(params)
        and not params["kinematic_yaw_rate"]
        and params["acceleration_source"] in ("imu", "topics")
    )
    if share > NOISY_DAMPING and fusable and lateral**2 > 0.5 * slip**2:
        fusion = FUSION_HZ
    elif share > NOISY_DAMPING and known:
        smoothing = float(
            np.clip(np.ceil(2.0 * SMOOTHING_FACTOR * max(known)) / 2.0, *SMOOTHING_RANGE)
        )
    return Noise(signals, slip, share, smoothing, fusion)


def calibrated_file_text(path: str, changes: dict, node_name: str) -> str:
    """The parameter file at path with the changes set in its node's ros__parameters (YAML)."""
    import yaml

    with open(path) as handle:
        document = yaml.safe_load(handle) or {}
    key = next((k for k in (node_name, "/" + node_name, "/**") if k in document), node_name)
    document.setdefault(key, {}).setdefault("ros__parameters", {}).update(changes)
    return (
        "# written by lugre-tire calibrate from "
        + path
        + "\n"
        + yaml.safe_dump(document, sort_keys=False, default_flow_style=None)
    )
