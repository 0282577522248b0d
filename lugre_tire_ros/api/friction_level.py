"""The friction-level estimate offline (replay): the node's estimate over a bag's held series.

The measured signal (wheel mode: wheel_torque, N m; vehicle mode: the body acceleration x, y,
m/s^2, the vehicle adapter holds after each message, from its acceleration_source) is held at each
step like the other inputs (the latest message at or before the step's time; 0 before the first);
then identification.level.run_tracked steps the estimator in the node's update blocks. The
estimates go to the output bag as /friction_level (geometry_msgs/msg/Vector3Stamped, fields as the
node's) and to the CSV as columns.
Guide: doc/friction.md (the online friction level).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..bag.block import MessageBlock, stacked
from ..identification.level import (
    FrictionLevelTracker,
    run_tracked,
    vehicle_measurement,
    vehicle_signals,
    wheel_measurement,
    wheel_signals,
)
from ..model import TireInputs

TOPIC = "/friction_level"
TYPE = "geometry_msgs/msg/Vector3Stamped"


class LevelSeries(NamedTuple):
    """The friction-level estimate over a part of a replay's steps."""

    theta: np.ndarray  # (T,) the level the model ran at, each step
    std: np.ndarray  # (T,) its standard deviation
    estimate_stamps_ns: np.ndarray  # (E,) the estimates published (the node's updates)
    estimates: np.ndarray  # (E, 3) theta, std, excitation (N per unit theta)


def held_signal(
    log_ns: np.ndarray, values: np.ndarray, steps_ns: np.ndarray, width: int
) -> np.ndarray:
    """(T, width): the latest of the messages (log_ns (E,), values (E, width)) at or
    before each step."""
    values = np.asarray(values, float).reshape(-1, width)
    latest = np.searchsorted(np.asarray(log_ns, np.int64), steps_ns, side="right") - 1
    return np.where(
        (latest >= 0)[:, None], values[np.maximum(latest, 0)] if len(values) else 0.0, 0.0
    )


class OfflineLevel:
    """The estimate over a replay's held series in parts (the replay streams): the
    measured signal's messages as they are read (hold_signal), then run() per part of
    steps with the estimator started. The tracker continues across parts, so the parts
    give what the whole gives."""

    def __init__(self, estimator, vehicle):
        self.estimator, self.vehicle = estimator, vehicle
        self.width = 1 if vehicle is None else 2
        measurement_of = (
            wheel_measurement if vehicle is None else vehicle_measurement(vehicle.body_wrench)
        )
        self.tracker = FrictionLevelTracker(estimator.params, estimator.n, measurement_of)
        # (log ns, value) from the one held before the next part
        self._signal: list[tuple[int, tuple]] = []

    def hold_signal(self, log_ns: int, value) -> None:
        self._signal.append((int(log_ns), value))

    def run(
        self, steps_ns: np.ndarray, held_inputs: TireInputs, steer: np.ndarray | None = None
    ) -> tuple[np.ndarray, LevelSeries]:
        """Forces (T, n, 3) and the estimate of the steps' held inputs
        (TireForceEstimator.sample_and_hold): the wheel's momentum from the held spin, the model's
        inputs low-passed (input_lowpass_hz), as the node's feed does."""
        p = self.estimator.params
        log_ns, values = zip(*self._signal) if self._signal else ((), ())
        held = held_signal(log_ns, values, steps_ns, self.width)
        if len(steps_ns) and self._signal:
            latest = (
                int(np.searchsorted(np.asarray(log_ns, np.int64), steps_ns[-1], side="right")) - 1
            )
            del self._signal[: max(latest, 0)]
        if self.vehicle is None:
            applied, momentum = wheel_signals(p, held[:, 0], held_inputs.omega[:, 0])
        else:
            applied, momentum = vehicle_signals(p, held)
        series = self.estimator.low_passed_steps(held_inputs)
        first = self.tracker.steps
        forces, theta, std, estimates = run_tracked(
            self.estimator, self.tracker, series, applied, momentum, steer
        )
        stamps = np.array([steps_ns[e.step - first] for e in estimates], np.int64)
        values = np.array([(e.theta, e.std, e.excitation) for e in estimates], float).reshape(
            -1, 3
        )
        return forces, LevelSeries(theta, std, stamps, values)


def level_block(stamps_ns: np.ndarray, frame_id: str, values: np.ndarray) -> MessageBlock:
    """/friction_level messages (Vector3Stamped: x theta, y its standard deviation, z the
    excitation)."""
    from geometry_msgs.msg import Vector3, Vector3Stamped
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Header

    from ..bag.typesupport import stamp

    data = b"".join(
        serialize_message(
            Vector3Stamped(
                header=Header(stamp=stamp(int(t)), frame_id=frame_id),
                vector=Vector3(x=x, y=y, z=z),
            )
        )
        for t, (x, y, z) in zip(stamps_ns.tolist(), values.tolist())
    )
    rows = np.frombuffer(data, np.uint8).reshape(len(stamps_ns), -1)
    return stacked([TOPIC], [TYPE], stamps_ns, [rows])
