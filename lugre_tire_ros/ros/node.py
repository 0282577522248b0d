"""lugre_tire: contact-patch forces of one tire (or a vehicle's four), estimated at a fixed rate.

Subscribes to wheel speed and wheel-centre velocity (vehicle mode: wheel speeds, body twist,
steering, accelerations; lugre_tire_ros.inputs), steps one TireForceEstimator on a timer of the
node clock, holding each input from its receipt (input_time arrival) or from its header stamp
input_delay behind the clock (input_time header, as replay holds it), and publishes a
WrenchStamped per step, the friction level with estimate_friction, and /diagnostics at 1 Hz.
Parameters: lugre_tire_ros.params.SCHEMA, changed at run time as validated sets.
Guide: doc/node.md (topics, states, diagnostics), doc/inputs.md (checks, warnings, timing).
"""

from __future__ import annotations

import argparse
import difflib
import gc
import math
import os
import random
import signal
import sys
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Vector3, Vector3Stamped, WrenchStamped
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future
from rclpy.utilities import remove_ros_args
from std_msgs.msg import Header

from ..bag import cdr
from ..bag.typesupport import message_class, stamp
from ..estimator import ForceSample
from ..identification.level import FrictionLevelFeed, apply_estimate
from ..inputs import (
    WRENCH,
    StampQueue,
    friction_routes,
    header_ns,
    held_time_ns,
    make_estimator,
    output_topics,
    output_values,
    required_topics,
    stamp_ahead_problem,
)
from ..params import NODE_NAME, SPECS, ParameterError, validate
from .messages import NS, InputMonitor, diagnostic_status
from .parameters import (
    add_parameter_callbacks,
    declare_schema,
    serve_set_parameters_as_sets,
    values_from_node,
)

#: The status name of the diagnostics after the node's fully qualified name, as
#: diagnostic_updater's.
STATUS_SUFFIX = ": estimator"
#: The status name of the node under its default name, /lugre_tire.
STATUS_NAME = f"/{NODE_NAME}{STATUS_SUFFIX}"
#: s after start-up: then the graph is asked whether another node has this node's name.
NAME_CHECK_DELAY = 2.0
#: The estimator's CPU time is measured in one call of its stepping in 2**CPU_SAMPLE_BITS.
CPU_SAMPLE_BITS = 4


class TireForceNode(Node):
    """The lugre_tire node: one TireForceEstimator on ROS topics, parameters and diagnostics."""

    def __init__(self, params_files: tuple[str, ...] = (), **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self.status_name = self.get_fully_qualified_name() + STATUS_SUFFIX
        self._clock_handle = self.get_clock().handle
        declare_schema(self)
        self.estimator, routes, self._vehicle = make_estimator(validate(values_from_node(self)))
        params = self.estimator.params
        self._friction = None  # identification.level.FrictionLevelFeed with estimate_friction
        if params["estimate_friction"]:
            self._friction = FrictionLevelFeed(self.estimator, self._vehicle)
            routes = friction_routes(routes, self._friction)
            self._friction_publisher = self.create_publisher(Vector3Stamped, "friction_level", 10)
            self._friction_frame = (
                params["frame_id"] if self._vehicle is None else params["body_frame_id"]
            )
            self.friction_cpu_ns = 0
        # input_time header: the checked samples,
        # until the steps (input_delay behind the clock) reach their stamps
        self._queue = StampQueue() if params["input_time"] == "header" else None
        self.state = "waiting"
        self.steps = self.overruns = self.restarts = self.non_finite = 0
        self.substeps_last = self.substeps_max = 0
        self.estimator_cpu_ns = 0  # CPU time of this thread in the estimator's stepping (sampled)
        qos = (
            qos_profile_sensor_data
            if params["input_qos"] == "sensor_data"
            else QoSProfile(depth=10)
        )
        self._inputs = {route.topic: InputMonitor(route.topic) for route in routes}
        self._required = [self._inputs[topic] for topic in required_topics(routes)]
        for route in routes:
            self.create_subscription(
                message_class(route.type_name),
                route.topic,
                lambda msg, route=route: self._on_input(route, msg),
                qos,
            )
        depth = max(10, params["step_batch"])  # a batch's steps are published together
        self._outputs = [
            (self.create_publisher(WrenchStamped, topic, depth), frame)
            for topic, frame in output_topics(params)
        ]
        self._diagnostics_publisher = self.create_publisher(DiagnosticArray, "/diagnostics", 10)
        self._steps_per_tick = params["step_batch"]
        self._step_timer = self.create_timer(
            self._steps_per_tick * self.estimator.period, self._on_step
        )
        self._diagnostics_timer = self.create_timer(1.0, self._publish_diagnostics)
        add_parameter_callbacks(self, self._reconfigure)
        serve_set_parameters_as_sets(self)
        self._log_start(routes, params_files)
        self._name_check = self.create_timer(NAME_CHECK_DELAY, self._warn_of_namesakes)

    def _log_start(self, routes, params_files: tuple[str, ...]) -> None:
        """One line: rate, model, load and topics (as remapped); one warning for overrides that
        name no parameter of this node (rclpy ignores them silently), one per params file with no
        entry for the node."""
        params, logger = self.estimator.params, self.get_logger()
        load = (
            f"{params['normal_force']:g} N {params['distribution']} load"
            if self._vehicle is None
            else f"{params['distribution']} loads of a {params['mass']:g} kg vehicle"
        )
        inputs = ", ".join(self.resolve_topic_name(route.topic) for route in routes)
        outputs = ", ".join(self.resolve_topic_name(topic) for topic, _ in output_topics(params))
        held = (
            "on receipt"
            if params["input_time"] == "arrival"
            else f"at their header stamps, {params['input_delay']:g} s behind the clock"
        )
        logger.info(
            f"started: {params['rate_hz']:g} Hz, model {params['model']}, {load}, step_batch "
            f"{params['step_batch']}; in: {inputs} (held {held}); out: {outputs}, /diagnostics"
        )
        # Node._parameter_overrides: what rcl matched to this node from --params-file and -p.
        unknown = sorted(
            name for name in self._parameter_overrides if not self.has_parameter(name)
        )
        if unknown:
            named = [
                name
                + "".join(
                    f" (did you mean {match}?)"
                    for match in difflib.get_close_matches(name, SPECS, 1)
                )
                for name in unknown
            ]
            logger.warning(
                f"not parameters of {self.get_fully_qualified_name()}, ignored: {', '.join(named)}"
            )
        for path in params_files:
            keys = params_file_keys(path)
            if keys is not None and not any(
                names_node(key, self.get_fully_qualified_name()) for key in keys
            ):
                logger.warning(
                    f"--params-file {path} has no entry for {self.get_fully_qualified_name()} "
                    f"(its keys: {', '.join(keys) or 'none'}); none of its parameters apply"
                )

    def _warn_of_namesakes(self) -> None:
        """Once, NAME_CHECK_DELAY after start-up:
        a warning if another node in the graph has this name."""
        self._name_check.cancel()
        me = (self.get_name(), self.get_namespace())
        if self.get_node_names_and_namespaces().count(me) > 1:
            self.get_logger().warning(
                f"another node named {self.get_fully_qualified_name()} is running: both publish "
                "on the same topics (remap one: -r __node:=NAME)"
            )

    def _now_ns(self) -> int:
        """The node clock's time, ns:
        read from its rcl handle (Clock.now() builds a Time, 3x the cost)."""
        return self._clock_handle.get_now().nanoseconds

    # --- inputs
    def _on_input(self, route, msg) -> None:
        monitor = self._inputs[route.topic]
        if not route.addressed(msg):
            monitor.ignore(msg)
            return
        value, problem = route.read(msg)
        if self._queue is None:
            received = self._accept(monitor, problem)
            if received is not None:
                route.hold(value, received)
            return
        now = self._now_ns()
        stamp_ns = header_ns(msg) if route.stamped else now
        clocked = now > 0  # sim time before the first /clock reads 0: no receipt time to check
        if clocked:
            problem = problem or stamp_ahead_problem(
                stamp_ns, now, round(self.estimator.params["input_timeout"] * NS)
            )
        if self._dropped(monitor, problem):
            return
        held_ns = int(held_time_ns(stamp_ns, now, self._delay_ns()))
        if held_ns > stamp_ns:
            monitor.late += 1
            self.get_logger().warning(
                f"a {monitor.topic} message stamped {(now - stamp_ns) / NS:.3g} s before its "
                f"receipt, more than input_delay: held late",
                throttle_duration_sec=1.0,
            )
        monitor.received(now, now - stamp_ns if clocked else None)
        self._queue.push(held_ns, route, value)
        self._wake()

    def _dropped(self, monitor: InputMonitor, problem: str | None) -> bool:
        """Count and warn of a bad message (problem: why it is bad); False for a good one."""
        if not problem:
            return False
        monitor.dropped += 1
        self.get_logger().warning(
            f"dropped a {monitor.topic} message: {problem}", throttle_duration_sec=1.0
        )
        return True

    def _wake(self) -> None:
        """Waiting for inputs (the step timer off): wake the step timer."""
        if self._step_timer.is_canceled():
            self._step_timer.reset()

    def _accept(self, monitor: InputMonitor, problem: str | None) -> int | None:
        """input_time arrival: drop a bad message (None); else complete the steps due before its
        receipt, for the caller to hold it, and return the receipt time (ns, node clock)."""
        if self._dropped(monitor, problem):
            return None
        now = self._now_ns()
        self._emit(self._advance(now, inclusive=False))
        monitor.received(now)
        self._wake()
        return now

    # --- stepping
    def _on_step(self) -> None:
        if not due(self._step_timer):
            return
        now, estimator = self._now_ns(), self.estimator
        timeout_ns = estimator.params["input_timeout"] * NS
        if max(monitor.age(now) for monitor in self._required) * NS > timeout_ns:
            if estimator.running:
                estimator.stop()
                self.state = "stale"
                self.get_logger().warning("inputs stale: tire_force stopped")
            if self._queue is not None:  # held, not stepped: the queue stays short
                self._hold_queued(now - self._delay_ns())
            self._step_timer.cancel()  # until the next input (_on_input)
            return
        if self._queue is not None:
            self._step_on_stamps(now - self._delay_ns())
            return
        # At a tick the next step is due (lag >= 0) or,
        # if an input callback emitted it, one step ahead.
        if (
            estimator.running
            and not -self._step_timer.timer_period_ns <= now - estimator.next_step_ns <= timeout_ns
        ):
            self._restart()
        if not estimator.running:
            # Step 0 at this tick's scheduled time,
            # so that each later tick is due its share of steps.
            scheduled = (
                now + self._step_timer.time_until_next_call() - self._step_timer.timer_period_ns
            )
            self._start(min(now, scheduled))
        self.overruns += max(
            0, self._emit(self._advance(now, inclusive=True)) - self._steps_per_tick
        )

    def _step_on_stamps(self, through_ns: int) -> None:
        """input_time header: hold the queued samples of through_ns or before in their order,
        each after the steps before it, then step through through_ns (input_delay behind the
        clock), as replay steps a bag. The estimator starts at the sample that completes its
        inputs; after a restart (the steps more than input_timeout behind through_ns, or ahead of
        it by more than input_timeout plus input_delay: the clock jumped back) at through_ns,
        with the samples before it held."""
        estimator = self.estimator
        timeout_ns = estimator.params["input_timeout"] * NS
        if (
            estimator.running
            and not -(timeout_ns + self._delay_ns())
            <= through_ns - estimator.next_step_ns
            <= timeout_ns
        ):
            self._restart()
            self._hold_queued(through_ns)
            self._start(through_ns)
        steps = 0
        for sample in self._queue.release(through_ns):
            if estimator.running:
                steps += self._emit(self._advance(sample.held_ns, inclusive=False))
            sample.route.hold(sample.value, sample.held_ns)
            if not estimator.running and estimator.ready:
                self._start(sample.held_ns)
        if estimator.running:
            steps += self._emit(self._advance(through_ns, inclusive=True))
        self.overruns += max(0, steps - self._steps_per_tick)

    def _hold_queued(self, through_ns: int) -> None:
        """input_time header: hold the queued samples of through_ns or before, in order, with no
        steps between them (the estimator stopped)."""
        for sample in self._queue.release(through_ns):
            sample.route.hold(sample.value, sample.held_ns)

    def _delay_ns(self) -> int:
        """input_delay, ns."""
        return round(self.estimator.params["input_delay"] * NS)

    def _restart(self) -> None:
        """Stop the estimator (counted), for a start at steady state: it fell behind the clock or
        the clock jumped."""
        self.estimator.stop()
        self.restarts += 1
        self.get_logger().warning(
            "estimator fell behind the clock (or the clock jumped): restarting",
            throttle_duration_sec=1.0,
        )

    def _start(self, t_ns: int) -> None:
        """Start the estimator (and the friction level) at the steady state of the held
        inputs, step 0 at t_ns."""
        self.estimator.start(t_ns)
        if self._friction is not None:
            self._friction.start(self.estimator.inputs())
        self.state = "running"
        self.get_logger().info("estimator started at the steady state of the held inputs")

    def _advance(self, now_ns: int, inclusive: bool) -> list[ForceSample]:
        """estimator.advance_to, its CPU time counted in one call of 2**CPU_SAMPLE_BITS at random
        (times that count): reading a thread's CPU clock is a system call, 4-15 µs on a VM."""
        if random.getrandbits(CPU_SAMPLE_BITS):
            return self.estimator.advance_to(now_ns, inclusive)
        start = time.thread_time_ns()
        samples = self.estimator.advance_to(now_ns, inclusive)
        self.estimator_cpu_ns += (time.thread_time_ns() - start) << CPU_SAMPLE_BITS
        return samples

    def _emit(self, samples: list[ForceSample]) -> int:
        """Publish the samples (with the road-wheel angles they were computed with);
        returns their count."""
        steering = None if self._vehicle is None else self._vehicle.steer.copy()
        if self._friction is not None and samples:
            self._friction.hold_steps(
                [sample.stamp_ns for sample in samples], self.estimator.inputs(), steering
            )
        for sample in samples:
            self._publish(sample, steering)
        self._track_friction()
        return len(samples)

    def _track_friction(self) -> None:
        """Update the friction-level estimate with the steps just computed, publish it and run the
        model at it."""
        if self._friction is None:
            return
        start = time.thread_time_ns()
        estimates = self._friction.update()
        apply_estimate(self.estimator, self._friction.tracker)
        self.friction_cpu_ns += time.thread_time_ns() - start
        for stamp_ns, estimate in estimates:
            self._friction_publisher.publish(
                Vector3Stamped(
                    header=Header(stamp=stamp(stamp_ns), frame_id=self._friction_frame),
                    vector=Vector3(x=estimate.theta, y=estimate.std, z=estimate.excitation),
                )
            )

    def _publish(self, sample: ForceSample, steering: np.ndarray | None) -> None:
        """Count one step and publish its wrenches (steering:
        the road-wheel angles it was computed with)."""
        self.steps += 1
        self.substeps_last = sample.substeps
        self.substeps_max = max(self.substeps_max, sample.substeps)
        if sample.step % self.estimator.params["publish_decimation"]:
            return
        rows = output_values(sample.forces, self._vehicle, steering).tolist()
        if not all(math.isfinite(value) for row in rows for value in row):
            self.non_finite += 1
            self.get_logger().error("non-finite forces not published", throttle_duration_sec=1.0)
            return
        for (publisher, frame), (fx, fy, mz) in zip(self._outputs, rows):
            publisher.publish(
                cdr.encode_one(WRENCH, sample.stamp_ns, frame, (fx, fy, 0.0, 0.0, 0.0, mz))
            )

    # --- parameters and diagnostics
    def _reconfigure(self, changes: dict) -> None:
        outcome = self.estimator.reconfigure(changes)
        if self._friction is not None:
            self._friction.tracker.reconfigure(changes)
        if self._vehicle is not None:
            self._vehicle.reconfigure()
        if "rate_hz" in changes:
            self._step_timer.timer_period_ns = round(
                self._steps_per_tick * self.estimator.period * NS
            )
        self.get_logger().info(f"parameters {', '.join(sorted(changes))} set: {outcome}")

    def _publish_diagnostics(self) -> None:
        if not due(self._diagnostics_timer):
            return
        now, params = self._now_ns(), self.estimator.params
        values: dict[str, object] = {}
        waiting = [monitor.topic for monitor in self._required if monitor.last_ns is None]
        if waiting:
            values["waiting for"] = ", ".join(waiting)
        for monitor in self._inputs.values():
            self._warn_of_ignored(monitor)
            values[f"{monitor.topic} age (s)"] = monitor.age(now)
            values[f"{monitor.topic} rate (Hz)"] = monitor.take_rate(now)
            values[f"{monitor.topic} dropped"] = monitor.dropped
            values[f"{monitor.topic} ignored (not for this node)"] = monitor.ignored
            if self._queue is not None:
                latency = monitor.take_latency_max()
                values[f"{monitor.topic} latency max (s)"] = (
                    "none yet" if latency is None else latency
                )
                values[f"{monitor.topic} late"] = monitor.late
        values.update(
            {
                "rate_hz": params["rate_hz"],
                "model": params["model"],
                "distribution": params["distribution"],
                "input_time": params["input_time"]
                + ("" if self._queue is None else f", {params['input_delay']:g} s delay"),
                "steps": self.steps,
                "substeps (last)": self.substeps_last,
                "substeps (max)": self.substeps_max,
                "overruns": self.overruns,
                "restarts": self.restarts,
                "non-finite outputs": self.non_finite,
                "estimator CPU (s)": self.estimator_cpu_ns / NS,
                "step timer": "off until an input" if self._step_timer.is_canceled() else "on",
            }
        )
        if self._friction is not None:
            last = self._friction.tracker.last
            values.update(
                {
                    "friction level": "none yet" if last is None else last.theta,
                    "friction level std": "none yet" if last is None else last.std,
                    "friction excitation (N per unit theta)": "none yet"
                    if last is None
                    else last.excitation,
                    "friction level updating": last is not None
                    and last.excitation >= params["friction_min_excitation"],
                    "friction CPU (s)": self.friction_cpu_ns / NS,
                }
            )
        diagnostics = DiagnosticArray()
        diagnostics.header.stamp = stamp(now)
        hardware = (
            params["wheel_joint"] if self._vehicle is None else ",".join(params["wheel_joints"])
        )
        diagnostics.status = [diagnostic_status(self.status_name, self.state, hardware, values)]
        self._diagnostics_publisher.publish(diagnostics)

    def _warn_of_ignored(self, monitor) -> None:
        """Once per input: a warning if it has had messages,
        all meant for others (the joints seen)."""
        if monitor.warned_ignored or not monitor.ignored or monitor.last_ns is not None:
            return
        monitor.warned_ignored = True
        params = self.estimator.params
        wanted = (
            params["wheel_joint"] if self._vehicle is None else ", ".join(params["wheel_joints"])
        )
        self.get_logger().warning(
            f"{monitor.ignored} {monitor.topic} messages, none naming {wanted}; the joints "
            f"seen: {', '.join(monitor.ignored_joints) or 'none'} (check wheel_joint"
            f"{'' if self._vehicle is None else 's'})"
        )


def params_file_keys(path: str) -> list[str] | None:
    """The top-level keys (node names) of a ROS parameter file, None if it cannot be read as one
    (rcl has refused such a file before the node starts)."""
    import yaml

    try:
        document = yaml.safe_load(open(path, encoding="utf-8"))
    except (OSError, ValueError, yaml.YAMLError):
        return None
    return [str(key) for key in document] if isinstance(document, dict) else None


def names_node(key: str, fully_qualified_name: str) -> bool:
    """Whether a parameter file's node key applies to the node, as rcl matches it: the name with or
    without its leading slash, or a pattern whose * stands for one name token and ** for any."""
    import re

    key = key if key.startswith("/") else "/" + key
    pattern = "".join(
        ".*" if part == "**" else "[^/]*" if part == "*" else re.escape(part)
        for part in re.split(r"(\*\*|\*)", key)
    )
    return re.fullmatch(pattern, fully_qualified_name) is not None


def due(timer) -> bool:
    """False for a call of timer that was not due, after putting its next call one period ahead.

    rclpy 7.1.x's EventsExecutor can dispatch a ready timer more than once: on ROS time each
    /clock jump and each finished dispatch re-evaluate the timers, and when two evaluations run
    before the dispatch both enqueue it. rcl_timer_call does not check readiness, so each extra
    call runs the callback and pushes the next call a period later; on sim time in lock-step the
    timer then misses the next /clock tick and the node stalls (seen under load before the first
    step). A due call leaves the next call at most a period ahead; an extra one, more.
    """
    if timer.time_until_next_call() <= timer.timer_period_ns:
        return True
    timer.reset()
    return False


def make_executor(context=None):
    """rclpy's EventsExecutor (C++ event queue and timers) where this rclpy has it, else the
    SingleThreadedExecutor, which rebuilds its wait set in Python at every callback."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        return SingleThreadedExecutor(context=context)
    return EventsExecutor(context=context)


def freeze_start_up_objects() -> None:
    """Move every object alive after start-up (modules, rclpy, NumPy, the model's set-up: some
    10^5) out of the cyclic garbage collector's reach (gc.freeze), so that its full collections
    scan only what the node allocates later: a full collection of the start-up heap takes
    30-45 ms here, 30-45 steps late at 1 kHz."""
    gc.collect()
    gc.freeze()


def stop_on_signals() -> Future:
    """A future that SIGINT, SIGTERM or SIGHUP (a closed terminal) completes with the signal's
    name, by Python handlers in place of rclpy's: those shut the context down from their own
    thread, under a callback that may be publishing."""
    stop = Future()

    def request_stop(signum, frame) -> None:
        if not stop.done():
            stop.set_result(signal.Signals(signum).name)

    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, request_stop)
    return stop


def spin_until(executor, stop: Future, poll_s: float = 1.0) -> None:
    """Spin the executor until stop is done, in spins of at most poll_s (s): without a timeout,
    rclpy 7.1.6's EventsExecutor busy-waits."""
    while not stop.done():
        executor.spin_until_future_complete(stop, timeout_sec=poll_s)


def params_files(argv: list[str]) -> tuple[str, ...]:
    """The --params-file arguments of the ROS arguments in argv."""
    return tuple(argv[k + 1] for k, arg in enumerate(argv[:-1]) if arg == "--params-file")


def argument_parser(prog: str) -> argparse.ArgumentParser:
    """The node's own (non-ROS) command line: only --help."""
    return argparse.ArgumentParser(
        prog=prog,
        usage=f"{prog} [-h] [--ros-args ROS_ARGUMENT ...]",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="The lugre_tire node: forces and aligning moment of a tire's contact patch, "
        "estimated at a fixed rate with the exact aggregate LuGre model.",
        epilog="ROS arguments follow --ros-args, e.g.\n"
        f"  {prog} --ros-args --params-file config/lugre_tire.yaml -p use_sim_time:=true -r "
        "joint_states:=/robot/joint_states\n"
        "--params-file FILE: a lugre_tire: ros__parameters: file (config/lugre_tire.yaml "
        "documents every parameter)\n"
        "-p NAME:=VALUE: one parameter; -r FROM:=TO: remap a topic\n"
        "\n"
        "in:  joint_states (sensor_msgs/msg/JointState), wheel_velocity "
        "(geometry_msgs/msg/TwistStamped)\n"
        "out: tire_force (geometry_msgs/msg/WrenchStamped), /diagnostics (1 Hz)",
    )


def main(args: list[str] | None = None) -> int:
    """Run the node until SIGINT / SIGTERM (exit 0); an invalid parameter exits 2 with one line.
    --help prints the usage (exit 0); other arguments outside --ros-args exit 2."""
    argv = sys.argv if args is None else args
    prog = os.path.basename(argv[0]) if argv else NODE_NAME
    try:
        own = remove_ros_args(argv)[1:]
    except Exception as exc:  # noqa: BLE001 - rclpy's RCLInvalidROSArgsError and kin, which it does not export
        print(
            f"{NODE_NAME}: error: invalid ROS arguments: {str(exc).split(', at ')[0]}",
            file=sys.stderr,
        )
        return 2
    try:
        _, unknown = argument_parser(prog).parse_known_args(own)
    except SystemExit as exit_request:  # --help
        return int(exit_request.code or 0)
    if unknown:
        print(
            f"{prog}: error: unrecognized arguments: {' '.join(unknown)} (ROS arguments go "
            "after --ros-args)",
            file=sys.stderr,
        )
        return 2
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as exc:  # rcl: unreadable params file, unknown ROS arguments
        print(
            f"{NODE_NAME}: error: invalid ROS arguments: {str(exc).split(', at ')[0]}",
            file=sys.stderr,
        )
        return 2
    stop = stop_on_signals()
    node = None
    try:
        node = TireForceNode(params_files(argv))
        executor = make_executor()
        executor.add_node(node)
        freeze_start_up_objects()
        spin_until(executor, stop)
        if stop.done():
            node.get_logger().info(f"{stop.result()}: shutting down")
    except ParameterError as exc:
        print(f"{NODE_NAME}: error: {exc}", file=sys.stderr)
        return 2
    except ExternalShutdownException:
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
