"""The bundled example bags in bags/: scenario inputs as a wheel's sensors would publish them.

Each bag has /joint_states (sensor_msgs/msg/JointState, name ["wheel"], velocity = omega,
rad/s) at 250 Hz and /wheel_velocity (geometry_msgs/msg/TwistStamped, linear.x/y = vx, vy,
m/s, frame "wheel") at 100 Hz. Sample times jitter by up to +/-0.5 ms (seeded, so every
generation is identical); values are the scenario at the jittered time; header stamp =
publish time = log time, from START_NS.
Guide: bags/README.md.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import params as schema, scenarios
from ..bag import BagWriter, cdr
from ..estimator import NS
from ..inputs import JOINT_STATE, TWIST
from ..scenarios import Excitation
from .replay import INPUT_TYPES, JOINT_STATES, WHEEL_VELOCITY

START_NS = 1_700_000_000 * NS
JOINT_STATES_HZ = 250.0
WHEEL_VELOCITY_HZ = 100.0
JITTER = 0.5e-3  # s, half-width of the uniform timing jitter
SEED = 20041005


@dataclass(frozen=True)
class BundledBag:
    """One bundled bag: its file name, what it shows and its excitation
    (of the wheel radius, m)."""

    name: str
    description: str
    excitation: Callable[[float], Excitation]


BAGS = (
    BundledBag(
        "braking_ramp_4deg",
        "braking ramp (omega 32 -> 0 rad/s in 2 s) at 4 deg slip angle",
        lambda r: scenarios.braking_ramp(4.0, r),
    ),
    BundledBag(
        "braking_ramp_15deg",
        "braking ramp (omega 32 -> 0 rad/s in 2 s) at 15 deg slip angle",
        lambda r: scenarios.braking_ramp(15.0, r),
    ),
    BundledBag(
        "lane_change_6deg",
        "single lane change at 20 m/s, slip angle a sine to +/-6 deg, free rolling",
        lambda r: scenarios.lane_change(wheel_radius=r, peak_deg=6.0),
    ),
    BundledBag(
        "lock_and_release",
        "20 m/s, 1 deg: brake to wheel lock in 0.15 s, locked 0.5 s, released",
        lambda r: scenarios.lock_and_release(wheel_radius=r),
    ),
)


def sample_times(duration: float, rate_hz: float, rng: np.random.Generator) -> np.ndarray:
    """Jittered sample times (s) at rate_hz within [0, duration], increasing."""
    nominal = np.arange(int(np.floor(duration * rate_hz)) + 1) / rate_hz
    return np.clip(nominal + rng.uniform(-JITTER, JITTER, nominal.shape), 0.0, duration)


def write_bag(path: str | Path, excitation: Excitation, seed: int = SEED) -> int:
    """Write one bag of an excitation; returns its message count."""
    rng = np.random.default_rng(seed)
    duration = float(excitation.t[-1])
    streams = []
    for topic, rate in ((JOINT_STATES, JOINT_STATES_HZ), (WHEEL_VELOCITY, WHEEL_VELOCITY_HZ)):
        t = sample_times(duration, rate, rng)
        log_ns = START_NS + np.round(t * NS).astype(np.int64)
        omega, vx, vy = (
            np.interp(t, excitation.t, v) for v in (excitation.omega, excitation.vx, excitation.vy)
        )
        data = (
            cdr.encode(JOINT_STATE, log_ns, joint="wheel", velocity=omega[:, None])
            if topic == JOINT_STATES
            else cdr.encode(
                TWIST, log_ns, "wheel", linear=np.column_stack([vx, vy, np.zeros(len(t))])
            )
        )
        streams += [(int(ns), topic, row.tobytes()) for ns, row in zip(log_ns, data)]
    streams.sort(key=lambda item: item[:2])
    with BagWriter(path) as writer:
        for log_ns, topic, data in streams:
            writer.write(topic, INPUT_TYPES[topic], data, log_ns)
    return len(streams)


def generate(directory: str | Path) -> list[Path]:
    """Write every bundled bag into directory; returns their paths."""
    directory = Path(directory)
    radius = schema.defaults()["wheel_radius"]
    paths = []
    for bag in BAGS:
        path = directory / f"{bag.name}.mcap"
        write_bag(path, bag.excitation(radius))
        paths.append(path)
    return paths
