"""`replay`: run the estimator over a recorded bag in bag log time (offline, deterministic).

Inputs are handled as the node handles them on receipt, with the log time as the clock: for
each good input message in log-time order the estimator steps up to (not including) its log
time with the inputs held so far, then holds the new input. It starts at the log time of the
message that completes the inputs (spin and velocity both seen) and, at the end, steps up to
and including the last good input's log time. Every publish_decimation-th step (from the
first) is written, as the node publishes.

The bag streams through in blocks (about a chunk each), so memory does not grow with the log:
a block's inputs are decoded in columns where their layout allows (bag.cdr; else one by one by
rclpy), checked by lugre_tire_ros.core, and the estimator steps up to the block's last good
input (TireForceEstimator.held_series, run_held); the block's messages and the /tire_force of
those steps go to the output bag in log-time order, and the steps to the CSV.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from ..bag import BagError, BagReader, BagWriter, cdr, open_bag
from ..bag.block import MessageBlock, interleaved, stacked
from ..core import MAX_SPEED, spin_limit, within
from ..errors import UserError
from ..estimator import NS, InputSamples, LinearHold, sample_rows
from ..inputs import (
    FLOAT64,
    JOINT_STATE,
    TWIST,
    WRENCH,
    Route,
    friction_routes,
    held_time_ns,
    make_estimator,
    output_topics,
    output_values,
    required_topics,
)
from ..model import TireInputs
from ..params import imu_axis_names
from .tables import ForcesCsv

if TYPE_CHECKING:  # imported where estimate_friction needs it (identification's import cost)
    from .friction_level import LevelSeries

JOINT_STATES = "/joint_states"
WHEEL_VELOCITY = "/wheel_velocity"
TIRE_FORCE = "/tire_force"
#: The CSV's columns of the friction-level estimate (estimate_friction):
#: theta and its standard deviation.
LEVEL_COLUMNS = ("friction_level", "friction_level_std")
#: Wheel-mode input topics (default names) and their types.
INPUT_TYPES = {JOINT_STATES: JOINT_STATE, WHEEL_VELOCITY: TWIST}
PHASES = ("read", "deserialize", "step", "serialize", "write")


def parse_remaps(specs: Iterable[str]) -> dict[str, str]:
    """{FROM_IN_BAG: TO} of "FROM_IN_BAG:=TO" arguments, as `ros2 bag play --remap` takes them."""
    remaps = {}
    for spec in specs:
        source, sep, target = spec.partition(":=")
        if not sep or not source or not target:
            raise UserError(
                f"--remap {spec!r}: expected FROM_IN_BAG:=TO, e.g. "
                "/robot/joint_states:=/joint_states"
            )
        remaps[source] = target
    return remaps


def check_remaps(reader: BagReader, remaps: dict[str, str]) -> None:
    """BagError naming the bag's topics if a remap's FROM_IN_BAG is none of them."""
    topics = [info.name for info in reader.topics()]
    unknown = [source for source in remaps if source not in topics]
    if unknown:
        raise BagError(
            reader.path,
            f"--remap {unknown[0]}:={remaps[unknown[0]]}: no topic {unknown[0]} in the bag "
            f"(topics: {', '.join(topics) or 'none'})",
        )


@dataclass
class PhaseTimes:
    """Wall time (s) spent in each phase of a replay, and CPU time (s) by phase name in cpu."""

    read: float = 0.0  # reading and decompressing the input bag, the window
    deserialize: float = 0.0  # CDR -> input values, input checks
    step: float = 0.0  # the estimator: sample-and-hold and the model
    model: float = 0.0  # of step: the model's own run over the held inputs
    serialize: float = 0.0  # forces -> WrenchStamped CDR records
    write: float = 0.0  # the output bag and CSV (incl. compression and closing)
    cpu: dict[str, float] = field(default_factory=lambda: dict.fromkeys((*PHASES, "model"), 0.0))

    @property
    def total(self) -> float:
        return sum(getattr(self, name) for name in PHASES)

    @contextlib.contextmanager
    def timed(self, name: str):
        """Add the wall and CPU time of the with block to phase name."""
        wall, cpu = time.perf_counter(), time.process_time()
        try:
            yield
        finally:
            setattr(self, name, getattr(self, name) + time.perf_counter() - wall)
            self.cpu[name] += time.process_time() - cpu


@dataclass
class ReplayResult:
    """What a replay read and computed. stamps_ns and forces (fx, fy (N), mz (N m); (T, 3) in
    wheel mode, (T, 5, 3) in vehicle mode: fl, fr, rl, rr, body) of the steps written, if kept."""

    messages: int  # messages read (all topics, within the window)
    inputs: int  # input messages held
    dropped: dict[str, int]  # bad input messages skipped, by topic
    first_ns: int | None  # log time of the first / last message read
    last_ns: int | None
    steps: int  # steps run (written: every decimation-th)
    peaks: np.ndarray  # max |fx|, |fy| (N), |mz| (N m) over every step and tire
    stamps_ns: np.ndarray | None
    forces: np.ndarray | None
    wall: float  # s
    phases: PhaseTimes = field(default_factory=PhaseTimes)
    warnings: list[str] = field(default_factory=list)
    friction_level: dict[str, np.ndarray] = field(
        default_factory=dict
    )  # estimate_friction: theta, std (T,)

    @property
    def t(self) -> np.ndarray:
        return self.stamps_ns / NS

    @property
    def duration(self) -> float:
        """Bag time covered, s."""
        return 0.0 if self.first_ns is None else (self.last_ns - self.first_ns) / NS

    @property
    def real_time_factor(self) -> float:
        return self.duration / self.wall if self.wall > 0 else float("inf")

    def summary(self) -> str:
        dropped = sum(self.dropped.values())
        fx, fy, mz = self.peaks
        return "\n".join(
            [
                f"messages read    {self.messages} ({self.inputs} inputs held, {dropped} dropped"
                + (
                    ": " + ", ".join(f"{n} {topic}" for topic, n in self.dropped.items() if n)
                    if dropped
                    else ""
                )
                + ")",
                f"steps            {self.steps}",
                f"bag duration     {self.duration:.3f} s",
                f"wall time        {self.wall:.3f} s",
                f"real-time factor {self.real_time_factor:.1f}",
                f"peak |fx| {fx:.6g} N, |fy| {fy:.6g} N, |mz| {mz:.6g} N m",
            ]
        )


def input_topics(
    reader: BagReader, remaps: dict[str, str], routes: list[Route]
) -> dict[str, Route]:
    """{bag topic: route}: each bag topic under its remapped name; BagError if a required input
    is absent, or any is mistyped."""
    topics = {info.name: info for info in reader.topics()}
    by_name = {"/" + route.topic: route for route in routes}
    roles = {
        topic: by_name[remaps.get(topic, topic)]
        for topic in topics
        if remaps.get(topic, topic) in by_name
    }
    for topic, route in roles.items():
        if topics[topic].type_name != route.type_name:
            raise BagError(
                reader.path,
                f"input topic {topic} has type {topics[topic].type_name or 'unknown'}, "
                f"expected {route.type_name}",
            )
    missing = [
        name
        for name, route in by_name.items()
        if route.topic in required_topics(routes) and route not in roles.values()
    ]
    if missing:
        listed = ", ".join(f"{name} ({info.type_name})" for name, info in topics.items()) or "none"
        raise BagError(
            reader.path,
            f"no input topic {' or '.join(missing)} (remap with --remap FROM_IN_BAG:=TO); "
            f"the bag has: {listed}",
        )
    if any(name == TIRE_FORCE or name.startswith(TIRE_FORCE + "/") for name in topics):
        raise BagError(reader.path, f"already has a {TIRE_FORCE} topic (is it a replay output?)")
    return roles


class StampOrder:
    """input_time header in a replay: each block's input messages with their log times replaced by
    the times they are held from (inputs.held_time_ns: the header stamp, no earlier than
    input_delay before the log time; a message without a header at its log time), in that order
    across blocks, as the node holds them. A message is released once no later one can be held
    before it: at most input_delay before the latest log time. One stamped more than input_timeout
    after its log time is dropped, as the node drops it (inputs.stamp_ahead_problem); one held
    later than its stamp is counted late."""

    def __init__(self, roles: dict[str, Route], params: dict, dropped: dict[str, int]):
        self.roles, self.dropped = (
            roles,
            dropped,
        )  # dropped: the counts by topic, those stamped ahead added
        self.delay_ns, self.ahead_ns = (
            round(params["input_delay"] * NS),
            round(params["input_timeout"] * NS),
        )
        self.late = dict.fromkeys(roles, 0)
        self._pending: MessageBlock | None = None

    def add(self, block: MessageBlock) -> MessageBlock:
        """The messages the block releases (its own and earlier blocks'),
        at their held times, in order."""
        if not len(block):
            return block
        horizon_ns = int(block.log_time_ns.max()) - self.delay_ns
        merged = (
            self._timed(block)
            if self._pending is None
            else interleaved(self._pending, self._timed(block))
        )
        cut = int(np.searchsorted(merged.log_time_ns, horizon_ns, side="right"))
        self._pending = merged.rows(cut, len(merged))
        return merged.rows(0, cut)

    def flush(self) -> MessageBlock | None:
        """The messages still held back, at the bag's end (None if there are none)."""
        pending, self._pending = self._pending, None
        return pending

    def _timed(self, block: MessageBlock) -> MessageBlock:
        """The block's input messages at their held times, in held-time order (equal times in log
        order), their records copied once."""
        held, keep = block.log_time_ns.copy(), np.zeros(len(block), dtype=bool)
        for topic, route in self.roles.items():
            rows = block.on(topic)
            keep[rows] = True
            if not route.stamped or not len(rows):
                continue
            stamps = cdr.header_stamps(
                block.records, block.data_offsets[rows], block.data_sizes[rows]
            )
            ahead = stamps - held[rows] > self.ahead_ns
            self.dropped[topic] += int(ahead.sum())
            keep[rows[ahead]] = False
            held[rows] = held_time_ns(stamps, held[rows], self.delay_ns)
            self.late[topic] += int((held[rows] > stamps).sum())
        rows = np.flatnonzero(keep)
        order = rows[np.lexsort((rows, held[rows]))]
        return dataclasses.replace(block.take(order), log_time_ns=held[order])

    def warnings(self) -> list[str]:
        """One line per input topic with samples held late."""
        return [
            f"input_time header: {count} {topic} messages logged more than input_delay after "
            "their stamps, held late"
            for topic, count in self.late.items()
            if count
        ]


def replay(
    bag: BagReader | str | os.PathLike,
    params: dict,
    output: str | os.PathLike | None = None,
    remaps: dict[str, str] | None = None,
    start_offset: float = 0.0,
    duration: float | None = None,
    progress: Callable[[int, int], None] | None = None,
    *,
    csv: str | os.PathLike | None = None,
    decimate: int | None = None,
    keep_forces: bool = True,
) -> ReplayResult:
    """Replay a bag's inputs through the estimator; write the bag plus /tire_force to output
    and the steps to csv (t,fx,fy,mz; either may be None).

    remaps {FROM_IN_BAG: TO} rename bag topics as the estimator sees them. start_offset and
    duration (s) select the window of log times from the bag's first message; only messages
    within it are read and copied. decimate: write every N-th step (default the parameters'
    publish_decimation). keep_forces: hold the written steps in the result (memory grows with
    the log; the CLI does not). progress(done, total) is called about every 1 % of the bag's
    messages (at most every 1000) and once at the end.
    """
    began = time.perf_counter()
    reader = bag if isinstance(bag, BagReader) else open_bag(bag)
    for path in filter(None, (output, csv)):
        check_output(reader.path, path)
    blocks = reader.blocks()  # checks every topic's encoding first
    check_remaps(reader, remaps or {})
    estimator, routes, vehicle = make_estimator(params)
    if estimator.params["estimate_friction"]:
        from ..identification.level import FrictionLevelFeed

        routes = friction_routes(routes, FrictionLevelFeed(estimator, vehicle))
    roles = input_topics(reader, remaps or {}, routes)
    total = sum(info.message_count for info in reader.topics())
    every = max(1, min(1000, total // 100))  # progress calls: about every 1 %
    phases = PhaseTimes()
    samples = (
        _WheelSamples(reader, roles, estimator)
        if vehicle is None
        else _VehicleSamples(reader, roles, vehicle)
    )
    if estimator.params["estimate_friction"]:
        from .friction_level import OfflineLevel

        samples.level = OfflineLevel(estimator, vehicle)
    outputs = output_topics(estimator.params)
    level_frame = estimator.params["frame_id" if vehicle is None else "body_frame_id"]
    with contextlib.ExitStack() as stack:
        writer = None if output is None else stack.enter_context(BagWriter(output))
        table = (
            None
            if csv is None
            else stack.enter_context(
                ForcesCsv(
                    csv,
                    [topic.rsplit("/", 1)[-1] for topic, _ in outputs],
                    per_name=vehicle is not None,
                    extra=LEVEL_COLUMNS if samples.level is not None else (),
                )
            )
        )
        sink = _Sink(
            writer,
            table,
            outputs,
            vehicle,
            decimate or estimator.params["publish_decimation"],
            keep_forces,
            phases,
            level_frame,
        )
        messages, first_ns, last_ns, windowed = (
            0,
            None,
            None,
            _windowed(blocks, start_offset, duration),
        )
        while True:
            with phases.timed("read"):
                block = next(windowed, None)
            if block is None:
                break
            if len(block):
                if progress is not None:
                    for done in range(
                        (messages // every + 1) * every, messages + len(block) + 1, every
                    ):
                        progress(done, total)
                messages += len(block)
                first_ns = int(block.log_time_ns[0]) if first_ns is None else first_ns
                last_ns = int(block.log_time_ns[-1])
            with phases.timed("deserialize"):
                samples.add(block)
            sink.emit(block, samples.run(phases, inclusive=False), settled_ns=samples.settled_ns)
        with phases.timed("deserialize"):
            samples.finish()
        sink.emit(None, samples.run(phases, inclusive=True), settled_ns=None)
        if writer is not None:
            with phases.timed("write"):
                writer.close()
    if progress is not None:
        progress(total, total)
    kept = sink.kept() if keep_forces else (None, None)
    return ReplayResult(
        messages=messages,
        inputs=samples.count,
        dropped=samples.dropped,
        first_ns=first_ns,
        last_ns=last_ns,
        steps=sink.steps,
        peaks=sink.peaks,
        stamps_ns=kept[0],
        forces=kept[1],
        wall=time.perf_counter() - began,
        phases=phases,
        warnings=list(reader.warnings) + samples.warnings(),
        friction_level=sink.kept_level() if keep_forces else {},
    )


@dataclass(frozen=True)
class HeldLog:
    """A log's inputs as the replay holds them, not yet run through a model: the steps (stamps (T,)
    ns, held inputs (T, n), vehicle mode's road-wheel angles (T, 4) and airspeeds (T,)), the log's
    first message time (ns), and in vehicle mode the body acceleration the adapter held after each
    acceleration sample (imu, acceleration_x / _y, or the body twist for acceleration_source
    twist): its stamps (S,) ns, values (S, 2) m/s^2 and which axes (S, 2) that sample measured; and
    each body twist as the adapter uses it, stamps (Y,) ns and (vx, vy, yaw rate) (Y, 3), whether
    the yaw rate is measured (not kinematic_yaw_rate)."""

    stamps_ns: np.ndarray
    inputs: TireInputs
    steer: np.ndarray | None
    airspeed: np.ndarray | None
    first_ns: int
    acceleration_ns: np.ndarray | None = None
    acceleration: np.ndarray | None = None
    acceleration_axes: np.ndarray | None = None
    twist_ns: np.ndarray | None = None
    twist: np.ndarray | None = None
    yaw_measured: bool = False


def held_log(
    bag: BagReader | str | os.PathLike,
    params: dict,
    remaps: dict[str, str] | None = None,
    start_offset: float = 0.0,
    duration: float | None = None,
) -> HeldLog:
    """The held inputs of every step a replay of the bag (window, remaps) would run, for fitting: a
    model is then run over them as often as wanted (TireForceEstimator.run_held from the first
    row's steady state gives the replay's forces)."""
    reader = bag if isinstance(bag, BagReader) else open_bag(bag)
    blocks = reader.blocks()
    check_remaps(reader, remaps or {})
    estimator, routes, vehicle = make_estimator(params)
    roles = input_topics(reader, remaps or {}, routes)
    samples = (
        _WheelSamples(reader, roles, estimator)
        if vehicle is None
        else _VehicleSamples(reader, roles, vehicle)
    )
    if vehicle is not None:
        samples.record_accelerations()
    parts, first_ns = [], None
    for block in _windowed(blocks, start_offset, duration):
        if len(block) and first_ns is None:
            first_ns = int(block.log_time_ns[0])
        samples.add(block)
        parts.append(samples.held_steps(inclusive=False))
    samples.finish()
    parts = [
        part
        for part in parts + [samples.held_steps(inclusive=True)]
        if part is not None and len(part.stamps_ns)
    ]
    if not parts:
        raise BagError(reader.path, "no complete inputs in the window (wheel speeds and velocity)")
    inputs = TireInputs(
        *(np.concatenate(values) for values in zip(*(part.inputs for part in parts)))
    )
    steer = airspeed = None
    if vehicle is not None:
        steer, airspeed = (
            np.concatenate(values) for values in zip(*(part.steering for part in parts))
        )
    log = HeldLog(
        np.concatenate([part.stamps_ns for part in parts]), inputs, steer, airspeed, first_ns
    )
    if vehicle is None:
        return log
    stamps, values, axes = samples.accelerations()
    twist_ns, twist = samples.twists()
    return dataclasses.replace(
        log,
        acceleration_ns=stamps,
        acceleration=values,
        acceleration_axes=axes,
        twist_ns=twist_ns,
        twist=twist,
        yaw_measured=not params["kinematic_yaw_rate"],
    )


def _windowed(
    blocks: Iterable[MessageBlock], start_offset: float, duration: float | None
) -> Iterator[MessageBlock]:
    """The blocks' messages within the window of log times, start_offset to start_offset + duration
    (s) after the first message, block by block (none after the window ends)."""
    window = None
    for block in blocks:
        block, beyond, window = _in_window(block, window, start_offset, duration)
        yield block
        if beyond:
            return


def _in_window(block: MessageBlock, window, start_offset: float, duration: float | None):
    """(the block's messages in the window, whether the window ends in it, the window (start, end
    or None) ns, set from the first message)."""
    log_ns = block.log_time_ns
    if window is None:
        if not len(block):
            return block, False, None
        start = int(log_ns[0]) + round(start_offset * NS)
        window = (start, None if duration is None else start + round(duration * NS))
    inside = log_ns >= window[0]
    beyond = window[1] is not None and len(block) > 0 and int(log_ns[-1]) >= window[1]
    if beyond:
        inside &= log_ns < window[1]
    return (block if inside.all() else block.take(np.flatnonzero(inside))), beyond, window


class _Sink:
    """Where the steps go: the output bag (with the input messages, in log-time order), the CSV,
    the running peaks and, if kept, the result's arrays."""

    def __init__(
        self,
        writer: BagWriter | None,
        table: ForcesCsv | None,
        outputs,
        vehicle,
        decimation: int,
        keep: bool,
        phases: PhaseTimes,
        level_frame: str = "",
    ):
        self.writer, self.table, self.outputs, self.vehicle = writer, table, outputs, vehicle
        self.decimation, self.keep, self.phases, self.level_frame = (
            decimation,
            keep,
            phases,
            level_frame,
        )
        self.steps, self.peaks = 0, np.zeros(3)
        self._kept: list[tuple[np.ndarray, np.ndarray]] = []
        self._kept_level: list[tuple[np.ndarray, np.ndarray]] = []
        self._held: MessageBlock | None = (
            None  # messages after the settled steps, written with later steps
        )

    def emit(self, block: MessageBlock | None, part: SteppedPart, settled_ns) -> None:
        """A part's steps and the block's messages up to settled_ns (all if None: no step before
        them is to come)."""
        stamps, level = part.stamps_ns, part.level
        with self.phases.timed("serialize"):
            values = _output_values(part.forces, part.steering, self.vehicle)  # (T, topics, 3)
            if len(values):
                self.peaks = np.maximum(self.peaks, np.abs(values).reshape(-1, 3).max(axis=0))
            written = np.flatnonzero((self.steps + np.arange(len(stamps))) % self.decimation == 0)
            self.steps += len(stamps)
            stamps, values = stamps[written], values[written]
            forces_block = stacked(
                ["/" + topic for topic, _ in self.outputs],
                [WRENCH] * len(self.outputs),
                stamps,
                [
                    cdr.encode(
                        WRENCH,
                        stamps,
                        frame_id,
                        force=np.column_stack([values[:, j, :2], np.zeros(len(stamps))]),
                        torque=np.column_stack([np.zeros((len(stamps), 2)), values[:, j, 2]]),
                    )
                    for j, (_, frame_id) in enumerate(self.outputs)
                ],
            )
            columns = () if level is None else (level.theta[written], level.std[written])
            if level is not None and len(level.estimate_stamps_ns):
                from .friction_level import level_block

                forces_block = interleaved(
                    forces_block,
                    level_block(level.estimate_stamps_ns, self.level_frame, level.estimates),
                )
        with self.phases.timed("write"):
            if self.writer is not None:
                pending = [part for part in (self._held, block) if part is not None]
                messages = (
                    interleaved(*pending) if len(pending) == 2 else pending[0] if pending else None
                )
                cut = (
                    0
                    if messages is None
                    else len(messages)
                    if settled_ns is None
                    else int(np.searchsorted(messages.log_time_ns, settled_ns, side="right"))
                )
                self._held = (
                    None
                    if messages is None or cut == len(messages)
                    else messages.rows(cut, len(messages))
                )
                self.writer.write_block(
                    forces_block
                    if messages is None
                    else interleaved(messages.rows(0, cut), forces_block)
                )
            if self.table is not None:
                self.table.write(
                    stamps / NS, values if self.vehicle is not None else values[:, 0], *columns
                )
        if self.keep:
            self._kept.append((stamps, values if self.vehicle is not None else values[:, 0]))
            if columns:
                self._kept_level.append(columns)

    def kept(self) -> tuple[np.ndarray, np.ndarray]:
        stamps, values = zip(*self._kept)
        return np.concatenate(stamps), np.concatenate(values)

    def kept_level(self) -> dict[str, np.ndarray]:
        """{friction_level: theta (T,), friction_level_std:
        (T,)} of the steps kept, with the estimate on."""
        if not self._kept_level:
            return {}
        return {
            name: np.concatenate(parts)
            for name, parts in zip(LEVEL_COLUMNS, zip(*self._kept_level))
        }


def _output_values(forces: np.ndarray, steering: Steering | None, vehicle) -> np.ndarray:
    """(T, topics, 3) values of the output topics from the tires' forces (T, n, 3) and, in vehicle
    mode, the steps' steering."""
    if vehicle is None:
        return forces
    if not len(forces):
        return np.zeros((0, 5, 3))
    return np.array(
        [
            output_values(tire_forces, vehicle, steer, airspeed)
            for tire_forces, steer, airspeed in zip(forces, steering.angles, steering.airspeeds)
        ]
    )


class Steering(NamedTuple):
    """Vehicle mode: what the body wrench of each step is computed with."""

    angles: np.ndarray  # (T, 4) road-wheel angles, rad
    airspeeds: np.ndarray  # (T,) m/s


class HeldSteps(NamedTuple):
    """Steps settled by the samples: stamps (T,) ns, the held inputs (T, n) the model steps with,
    and in vehicle mode their steering (else None)."""

    stamps_ns: np.ndarray
    inputs: TireInputs
    steering: Steering | None


class SteppedPart(NamedTuple):
    """Steps run: stamps (T,) ns, the tires' forces (T, n, 3), vehicle mode's steering (else None),
    and with estimate_friction the friction-level estimate (else None)."""

    stamps_ns: np.ndarray
    forces: np.ndarray
    steering: Steering | None
    level: LevelSeries | None


class SampleSeries(NamedTuple):
    """A block's complete samples in time order: the estimator's (InputSamples: sampled says which
    rows sample which of omega, vx, vy, normal_force, road-wheel angles, airspeed, (R, 6), for
    input_hold linear) and vehicle mode's steering at each (else None)."""

    inputs: InputSamples
    steering: Steering | None


class _Samples:
    """The good input messages of a replay, block by block, as a time-ordered series of held
    inputs from the message that completes the inputs on; run() steps the estimator over it."""

    vehicle = None  # the vehicle adapter, in vehicle mode

    def __init__(self, reader: BagReader, roles: dict[str, Route], estimator):
        self.reader, self.roles, self.estimator = reader, roles, estimator
        self.dropped = dict.fromkeys(roles, 0)
        self.count = 0  # input messages held
        self.latest_ns = None  # log time of the latest sample
        self._series: SampleSeries | None = (
            None  # the block's samples, until run() or held_steps()
        )
        self.level = None  # api.friction_level.OfflineLevel with estimate_friction
        self._order = (
            StampOrder(roles, estimator.params, self.dropped)
            if estimator.params["input_time"] == "header"
            else None
        )

    def add(self, block: MessageBlock) -> None:
        """The block's input messages (with input_time header,
        those it releases, at their held times)."""
        self._add(block if self._order is None else self._order.add(block))

    def finish(self) -> None:
        """At the bag's end: the messages input_time header holds back."""
        rest = None if self._order is None else self._order.flush()
        if rest is not None:
            self._add(rest)

    def warnings(self) -> list[str]:
        """One line per input topic with samples held late (input_time header)."""
        return [] if self._order is None else self._order.warnings()

    def decoded(self, block: MessageBlock, rows: np.ndarray, routes: list[Route]):
        """(row, route, value) of the good messages at rows (on routes), deserialised by rclpy
        and checked by their routes one by one, as the node does; counts the others as dropped."""
        for row, route, message in zip(
            rows.tolist(), routes, block.take(rows).messages() if len(rows) else ()
        ):
            try:
                value, problem = route.read(self.reader.deserialize(message))
            except BagError as exc:
                value, problem = None, exc.problem
            if problem:
                self.dropped[message.topic] += 1
            else:
                yield row, route, value

    @property
    def settled_ns(self) -> int | None:
        """The log time through which the messages can be written: no step before it is to come
        (None: none at all yet)."""
        return self.estimator.next_step_ns

    def run(self, phases: PhaseTimes, inclusive: bool) -> SteppedPart:
        """The steps the samples so far settle, run: before the latest sample's log time (through
        it if inclusive; with input_hold linear, before the earliest of the inputs' latest samples
        unless inclusive)."""
        with phases.timed("step"):
            held = self.held_steps(inclusive, low_pass=self.level is None)
            if held is None:
                return SteppedPart(
                    np.zeros(0, dtype=np.int64), np.zeros((0, self.estimator.n, 3)), None, None
                )
            with phases.timed("model"):
                if self.level is not None:
                    forces, level = self.level.run(
                        held.stamps_ns,
                        held.inputs,
                        None if held.steering is None else held.steering.angles,
                    )
                    return SteppedPart(held.stamps_ns, forces, held.steering, level)
                forces = (
                    self.estimator.run_held(held.inputs)[0]
                    if len(held.stamps_ns)
                    else np.zeros((0, self.estimator.n, 3))
                )
            return SteppedPart(held.stamps_ns, forces, held.steering, None)

    def held_steps(self, inclusive: bool, low_pass: bool = True) -> HeldSteps | None:
        """The steps the samples so far settle (as run() says) with their held inputs, not yet run;
        None before the estimator starts."""
        series, self._series = self._series, None
        if not self.estimator.running and series is None:
            return None
        series = series or SampleSeries(
            InputSamples(np.zeros(0, dtype=np.int64), None, None, None), None
        )
        end_ns, extras_ns = self.latest_ns, self.extras_settled_ns(series)
        if extras_ns is not None and not inclusive:
            end_ns = min(end_ns, extras_ns)
        hold = self.estimator.held_series if low_pass else self.estimator.sample_and_hold
        steps, rows, held = hold(series.inputs, end_ns, inclusive)
        return HeldSteps(steps, held, self.steering(steps, rows, series))

    def extras_settled_ns(self, series: SampleSeries) -> int | None:
        """Vehicle mode with input_hold linear: the time before which the road-wheel
        angles' and airspeed's steps are settled (LinearHold.settled_ns), the block's
        samples added; else None."""
        return None

    def steering(
        self, steps: np.ndarray, rows: np.ndarray, series: SampleSeries
    ) -> Steering | None:
        """Vehicle mode: the steering of the steps (rows:
        the sample of the series each holds); else None."""
        return None

    def hold(self, series: SampleSeries) -> None:
        """The block's complete samples, for run()."""
        if len(series.inputs.stamps_ns):
            self._series, self.latest_ns = series, int(series.inputs.stamps_ns[-1])


class _WheelSamples(_Samples):
    """Wheel mode: spin and velocity messages decoded in columns (those of a fixed layout whose
    values pass the node's checks), the rest one by one; held by forward filling."""

    def __init__(self, reader: BagReader, roles: dict[str, Route], estimator):
        super().__init__(reader, roles, estimator)
        self._latest = {JOINT_STATE: None, TWIST: None}  # the latest good values of each input
        self._spin_limit = spin_limit(estimator.params["wheel_radius"])
        joint = estimator.params["wheel_joint"].encode()
        self._pick = {
            JOINT_STATE: lambda rows: (
                rows["velocity"][:, :1]
                if rows["name"][0] == joint and "velocity" in rows.dtype.names
                else None
            ),
            TWIST: lambda rows: rows["linear"][:, :2],
        }

    def _add(self, block: MessageBlock) -> None:
        found = {
            JOINT_STATE: [],
            TWIST: [],
        }  # per input type: (rows, values (R, 1 or 2)) of the good messages
        for topic, route in self.roles.items():
            rows = block.on(topic)
            if not len(rows):
                continue
            if route.type_name == FLOAT64:  # wheel_torque (estimate_friction)
                for row, _, value in self.decoded(block, rows, [route] * len(rows)):
                    self.level.hold_signal(block.log_time_ns[row], value)
                    self.count += 1
                continue
            width = 1 if route.type_name == JOINT_STATE else 2
            values, read = cdr.decode(
                route.type_name,
                block.records,
                block.data_offsets[rows],
                block.data_sizes[rows],
                self._pick[route.type_name],
                width,
            )
            good = read & within(values, self._spin_limit if width == 1 else MAX_SPEED).all(axis=1)
            single = list(self.decoded(block, rows[~good], [route] * int((~good).sum())))
            found[route.type_name].append((rows[good], values[good]))
            if single:
                single_rows, _, single_values = zip(*single)
                found[route.type_name].append(
                    (np.array(single_rows), np.array(single_values, float).reshape(-1, width))
                )
            self.count += int(good.sum()) + len(single)
        order = np.sort(
            np.concatenate(
                [rows for parts in found.values() for rows, _ in parts] or [np.zeros(0, int)]
            )
        )
        columns, complete = [], np.ones(len(order), dtype=bool)
        is_spin = np.isin(
            order, np.concatenate([rows for rows, _ in found[JOINT_STATE]] or [np.zeros(0, int)])
        )
        for type_name, width in ((JOINT_STATE, 1), (TWIST, 2)):
            rows = np.concatenate([rows for rows, _ in found[type_name]] or [np.zeros(0, int)])
            values = np.concatenate(
                [values for _, values in found[type_name]] or [np.zeros((0, width))]
            )
            by_row = np.argsort(rows, kind="stable")
            before = self._latest[type_name]
            table = np.vstack(
                [np.full((1, width), np.nan) if before is None else before[None], values[by_row]]
            )
            latest = np.searchsorted(
                rows[by_row], order, side="right"
            )  # 0: the value held before the block
            complete &= (latest > 0) | (before is not None)
            columns.append(table[latest])
            self._latest[type_name] = table[-1] if len(values) else before
        spin, velocity = (column[complete] for column in columns)
        is_spin = is_spin[complete]
        sampled = np.column_stack(
            [is_spin, ~is_spin, ~is_spin, is_spin]
        )  # which rows sample which input
        self.hold(
            SampleSeries(
                InputSamples(
                    block.log_time_ns[order[complete]],
                    spin[:, 0],
                    velocity[:, 0],
                    velocity[:, 1],
                    None,
                    sampled,
                ),
                None,
            )
        )


class _VehicleSamples(_Samples):
    """Vehicle mode: each good message held through its route (the vehicle adapter), one by one;
    the estimator's inputs and the road-wheel angles recorded after each."""

    def __init__(self, reader: BagReader, roles: dict[str, Route], vehicle):
        super().__init__(reader, roles, vehicle.estimator)
        self.vehicle = vehicle
        self._extras = Steering(
            np.zeros(4), np.zeros(1)
        )  # the road-wheel angles and airspeed held before the block
        self._extra_holds: list[LinearHold] | None = None  # input_hold linear: theirs
        self._changing = [
            set() for _ in range(6)
        ]  # sample_rows: the sources known to change each input
        self._acceleration_axes: dict[str, tuple[bool, bool]] | None = (
            None  # record_accelerations: by route
        )
        self._accelerations: list[tuple[int, tuple[float, float], tuple[bool, bool]]] = []
        self._twists: list[
            tuple[int, tuple[float, float, float]]
        ] = []  # (log ns, body_twist) of the twists

    def record_accelerations(self) -> None:
        """From now on record the body acceleration held after each acceleration sample
        (accelerations())."""
        p = self.estimator.params
        if p["acceleration_source"] == "twist":
            self._acceleration_axes = {"body_twist": (True, True)}
        else:
            measured = tuple(axis in imu_axis_names(p) for axis in "xy")
            self._acceleration_axes = {
                "imu": measured,
                "acceleration_x": (True, False),
                "acceleration_y": (False, True),
            }
        self._accelerations = []

    def twists(self) -> tuple[np.ndarray, np.ndarray]:
        """The recorded body twists' stamps (S,) ns and values (S, 3): vx, vy (m/s), yaw rate
        (rad/s), as the adapter uses them (VehicleInputs.body_twist)."""
        if not self._twists:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 3))
        stamps, values = zip(*self._twists)
        return np.array(stamps, dtype=np.int64), np.array(values, float)

    def accelerations(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The recorded samples:
        stamps (S,) ns, the held acceleration (S, 2) m/s^2, the axes measured (S, 2)."""
        if not self._accelerations:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 2)), np.zeros((0, 2), bool)
        stamps, values, axes = zip(*self._accelerations)
        return np.array(stamps, dtype=np.int64), np.array(values, float), np.array(axes, bool)

    def _add(self, block: MessageBlock) -> None:
        before = self.estimator.inputs() if self.estimator.running else None
        routes = [self.roles.get(name) for name in block.topics]
        rows = np.flatnonzero(
            np.array([route is not None for route in routes], dtype=bool)[block.topic]
        )
        held = []
        for row, route, value in self.decoded(
            block, rows, [routes[topic] for topic in block.topic[rows].tolist()]
        ):
            route.hold(value, int(block.log_time_ns[row]))
            self.count += 1
            if self._acceleration_axes is not None and route.topic in self._acceleration_axes:
                self._accelerations.append(
                    (
                        int(block.log_time_ns[row]),
                        self.vehicle.acceleration,
                        self._acceleration_axes[route.topic],
                    )
                )
            if self._acceleration_axes is not None and route.topic == "body_twist":
                self._twists.append((int(block.log_time_ns[row]), self.vehicle.body_twist))
            if self.level is not None:  # the body acceleration, whatever its source
                self.level.hold_signal(block.log_time_ns[row], self.vehicle.acceleration)
            if self.estimator.ready:
                inputs = self.estimator.inputs()
                held.append(
                    (
                        int(block.log_time_ns[row]),
                        inputs.omega,
                        inputs.vx,
                        inputs.vy,
                        inputs.normal_force,
                        self.vehicle.steer.copy(),
                        self.vehicle.airspeed,
                        route.topic,
                    )
                )
        if before is not None:  # the steps before the block's samples hold what was held before it
            self.estimator.hold_spin(before.omega)
            self.estimator.hold_velocity(before.vx, before.vy)
            self.estimator.hold_normal_force(before.normal_force)
        if held:
            log_ns, omega, vx, vy, normal_force, steer, airspeed, sources = (
                np.array(column) for column in zip(*held)
            )
            sampled = sample_rows(
                sources,
                [omega, vx, vy, normal_force, steer, airspeed],
                None if before is None else [*before, *self._extras],
                self._changing,
            )
            self.hold(
                SampleSeries(
                    InputSamples(log_ns, omega, vx, vy, normal_force, sampled),
                    Steering(steer, airspeed),
                )
            )

    def extras_settled_ns(self, series: SampleSeries) -> int | None:
        if self.estimator.params["input_hold"] != "linear" or (
            series.steering is None and self._extra_holds is None
        ):
            return None
        if series.steering is not None:
            stamps = series.inputs.stamps_ns
            if self._extra_holds is None:  # from the first sample on
                self._extra_holds = [
                    LinearHold(stamps[0], values[0]) for values in series.steering
                ]
            for hold, values, column in zip(self._extra_holds, series.steering, (4, 5)):
                hold.add(stamps, values, series.inputs.sampled[:, column])
        return min(hold.settled_ns(self.latest_ns) for hold in self._extra_holds)

    def steering(self, steps: np.ndarray, rows: np.ndarray, series: SampleSeries) -> Steering:
        """The road-wheel angles and airspeeds of the steps, held or (input_hold linear)
        interpolated between their own samples as the estimator's inputs are."""
        extras = series.steering
        if self._extra_holds is not None:
            angles, airspeeds = (hold.at(steps) for hold in self._extra_holds)
        else:
            angles, airspeeds = (
                np.vstack(
                    [np.reshape(before, (1, -1))]
                    + (
                        []
                        if extras is None
                        else [np.reshape(values, (len(series.inputs.stamps_ns), -1))]
                    )
                )[rows + 1]
                for before, values in zip(self._extras, extras or (None, None))
            )
        if extras is not None:
            self._extras = Steering(extras.angles[-1], np.reshape(extras.airspeeds, -1)[-1:])
        return Steering(angles, airspeeds[:, 0])


def check_output(input_path: str | os.PathLike, output: str | os.PathLike) -> None:
    """UserError if the output would overwrite the input bag."""
    source, target = Path(input_path).resolve(), Path(output).resolve()
    if target == source or source in target.parents:
        raise UserError(f"{output}: is the input bag; give another output file")
