"""Input checks on plain values, shared by the node, replay, simulate (API and CLI), the CSV reader
and fit (no ROS, no model).

A message check returns ``(value, None)`` for an input to hold, or ``(None, reason)`` for a message
to drop. ``within`` is the one rule behind them all (finite and within a limit); the replay applies
it to whole columns of decoded inputs, the node to one message's values, and ``column_problem``
to a whole input column of a table (simulate, the CSV reader, fit), which is refused rather than
dropped.
Guide: doc/inputs.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .params import SPECS

MAX_SPIN = 1.0e4  # rad/s: |omega| above this is a corrupt message, not a wheel
# m/s: likewise for |vx|, |vy|, and for the wheel's surface speed |omega r| (spin_limit)
MAX_SPEED = 1.0e3
#: s: |t| of an input table; 1e9 s is 31 years, and the integer nanoseconds the estimator steps in
#: overflow at 9.22e9 s.
MAX_TIME = 1.0e9
#: Steps one table may span (t[-1] - t[0] times rate_hz): 10 h at 1 kHz, some 3 GB of four tires'
#: forces; a longer span is a unit mistake (ms for s) rather than a log.
MAX_STEPS = 36_000_000


@dataclass(frozen=True)
class ColumnLimit:
    """The check of one input column: finite, |value| <= limit, and >= minimum when one is
    given."""

    limit: float
    unit: str
    minimum: float | None = None


#: Every numeric input a table or a message may hold, by column name: the node's checks.
COLUMN_LIMITS = {
    "t": ColumnLimit(MAX_TIME, "s"),
    "omega": ColumnLimit(MAX_SPIN, "rad/s"),
    "vx": ColumnLimit(MAX_SPEED, "m/s"),
    "vy": ColumnLimit(MAX_SPEED, "m/s"),
    "normal_force": ColumnLimit(SPECS["normal_force"].maximum, "N", SPECS["normal_force"].minimum),
}


def within(values, limit: float):
    """|values| <= limit elementwise (False for NaN and infinities); a bool or a bool array."""
    return np.abs(values) <= limit


def magnitude_problem(label: str, value: float, limit: float, unit: str) -> str | None:
    """None if the value passes `within`, else why it does not."""
    if within(value, limit):
        return None
    if not np.isfinite(value):
        return f"{label} is {value}"
    return f"|{label}| = {abs(value):g} {unit} exceeds {limit:g} {unit}"


class ColumnProblem(NamedTuple):
    """The first bad value of an input column: its row (first-axis index) and why it is refused."""

    row: int
    reason: str


def column_problem(name: str, values, limit: float | None = None) -> ColumnProblem | None:
    """None if every value of the input column `name` (a key of COLUMN_LIMITS; (T,) or
    (T, tires)) passes its check (limit: a tighter bound on |value|, e.g. spin_limit for omega),
    else the first bad one."""
    check = COLUMN_LIMITS[name]
    if limit is not None:
        check = ColumnLimit(min(limit, check.limit), check.unit, check.minimum)
    values = np.asarray(values, dtype=float)
    good = within(values, check.limit) & (
        True if check.minimum is None else values >= check.minimum
    )
    if good.all():
        return None
    index = np.unravel_index(int(np.argmin(good)), values.shape)
    value = float(values[index])
    if check.minimum is not None and np.isfinite(value) and value < check.minimum:
        return ColumnProblem(
            int(index[0]),
            f"{name} = {value:g} {check.unit} is below {check.minimum:g} {check.unit}",
        )
    return ColumnProblem(int(index[0]), magnitude_problem(name, value, check.limit, check.unit))


def steps_problem(first_s: float, last_s: float, rate_hz: float) -> str | None:
    """None if stepping at rate_hz from first_s to last_s (s) takes at most MAX_STEPS steps, else
    why."""
    steps = (last_s - first_s) * rate_hz
    if steps <= MAX_STEPS:
        return None
    return (
        f"t spans {last_s - first_s:g} s: {steps:.3g} steps at rate_hz {rate_hz:g} Hz, more than "
        f"{MAX_STEPS:.3g} (10 h at 1 kHz; is t in seconds?)"
    )


def spin_limit(wheel_radius) -> float:
    """The largest |omega| (rad/s) of a wheel of this radius (m; one or several): MAX_SPIN, and a
    surface speed |omega r| of at most MAX_SPEED, a speed as |vx| is (above it the approximate
    models' transport sub-steps, |omega r| / L per step, would run into the thousands)."""
    return min(MAX_SPIN, MAX_SPEED / float(np.max(wheel_radius)))


def wheel_spin(
    names: Sequence[str], velocity: Sequence[float], joint: str, limit: float = MAX_SPIN
) -> tuple[float | None, str | None]:
    """The spin rate omega (rad/s) of ``joint`` in a joint state: velocity[i] where
    names[i] == joint, |omega| at most limit (spin_limit of the wheel)."""
    names = list(names)
    try:
        i = names.index(joint)
    except ValueError:
        return None, f"joint '{joint}' not in name {names}"
    if i >= len(velocity):
        return None, f"joint '{joint}' is name[{i}] but velocity has {len(velocity)} entries"
    omega = float(velocity[i])
    problem = magnitude_problem(f"velocity of '{joint}'", omega, limit, "rad/s")
    return (None, problem) if problem else (omega, None)


def wheel_velocity(vx: float, vy: float) -> tuple[tuple[float, float] | None, str | None]:
    """(vx, vy), m/s: the wheel-centre velocity over ground in the wheel frame."""
    vx, vy = float(vx), float(vy)
    problem = magnitude_problem("linear.x", vx, MAX_SPEED, "m/s") or magnitude_problem(
        "linear.y", vy, MAX_SPEED, "m/s"
    )
    return (None, problem) if problem else ((vx, vy), None)
