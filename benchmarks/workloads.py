"""The benchmarks' input workloads: the looping excitation and single-wheel input bags of it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lugre_tire_ros import params as schema, scenarios
from lugre_tire_ros.scenarios import Excitation

BAG_START_NS = 1_700_000_000 * 1_000_000_000
#: Samples per block written by write_input_bag (an hour at 1 kHz in bounded memory).
BLOCK_SAMPLES = 65536


def looping_excitation(
    duration: float, wheel_radius: float, rate_hz: float = 1000.0
) -> Excitation:
    """lock_and_release then the 4 deg braking ramp, repeated over duration s at rate_hz."""
    cycle = [
        scenarios.lock_and_release(wheel_radius=wheel_radius, rate_hz=rate_hz),
        scenarios.braking_ramp(4.0, wheel_radius, rate_hz),
    ]
    one = [np.concatenate([getattr(e, key)[:-1] for e in cycle]) for key in ("omega", "vx", "vy")]
    count = int(round(duration * rate_hz)) + 1
    index = np.arange(count) % len(one[0])
    return Excitation(np.arange(count) / rate_hz, *(values[index] for values in one))


def write_input_bag(path: Path, excitation: Excitation) -> None:
    """A single-wheel bag with /joint_states and /wheel_velocity at every sample of excitation,
    written in blocks of BLOCK_SAMPLES samples (an hour at 1 kHz in bounded memory)."""
    from lugre_tire_ros.bag import BagWriter, cdr
    from lugre_tire_ros.bag.block import stacked
    from lugre_tire_ros.estimator import NS
    from lugre_tire_ros.inputs import JOINT_STATE, TWIST

    with BagWriter(path) as writer:
        for first in range(0, len(excitation.t), BLOCK_SAMPLES):
            part = slice(first, first + BLOCK_SAMPLES)
            stamps = BAG_START_NS + np.round(excitation.t[part] * NS).astype(np.int64)
            linear = np.column_stack(
                [excitation.vx[part], excitation.vy[part], np.zeros(len(stamps))]
            )
            writer.write_block(
                stacked(
                    ["/joint_states", "/wheel_velocity"],
                    [JOINT_STATE, TWIST],
                    stamps,
                    [
                        cdr.encode(
                            JOINT_STATE,
                            stamps,
                            joint="wheel",
                            velocity=excitation.omega[part, None],
                        ),
                        cdr.encode(TWIST, stamps, "wheel", linear=linear),
                    ],
                )
            )


def make_bag(directory: Path, duration: float) -> Path:
    path = directory / f"inputs_{duration:g}s.mcap"
    write_input_bag(path, looping_excitation(duration, schema.defaults()["wheel_radius"]))
    return path
