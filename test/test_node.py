"""The lugre_tire node over real rclpy + DDS, started from the command line as its own process.

The test process feeds constant joint_states + wheel_velocity at 100 Hz and listens to
tire_force and /diagnostics. Each session runs on its own ROS domain, localhost only.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import yaml

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from geometry_msgs.msg import TwistStamped, WrenchStamped  # noqa: E402
from rcl_interfaces.srv import SetParameters  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.qos import qos_profile_sensor_data  # noqa: E402
from rclpy.time import Time  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from benchmarks.node import cpu_seconds, private_domain_id, start_process  # noqa: E402
from lugre_tire_ros import params  # noqa: E402
from lugre_tire_ros.estimator import TireForceEstimator  # noqa: E402
from lugre_tire_ros.ros.node import (  # noqa: E402
    STATUS_NAME,
    make_executor,
    spin_until,
    stop_on_signals,
)

CONFIG = os.path.join(os.path.dirname(__file__), os.pardir, "config", "lugre_tire.yaml")
NODE_COMMAND = [sys.executable, "-m", "lugre_tire_ros.cli", "node"]
OMEGA, VX, VY = 30.0, 8.5, 0.3  # rad/s, m/s, m/s: 0.5 m/s longitudinal slip
TEST_PARAMS = {
    "rate_hz": 200.0,
    "input_timeout": 0.3,
    "wheel_joint": "wheel_fl",
    "frame_id": "wheel_fl",
}
TIMEOUT = 60.0  # s, upper bound of every wait (a node starts in ~20 s on a loaded machine)


def steady_state(**changes) -> np.ndarray:
    """[fx, fy, mz] the estimator gives for the test inputs: what the node must publish."""
    estimator = TireForceEstimator({**TEST_PARAMS, **changes})
    estimator.hold_spin(OMEGA)
    estimator.hold_velocity(VX, VY)
    estimator.start(0)
    return estimator.tick().forces[0]


def wrench_forces(msg: WrenchStamped) -> np.ndarray:
    return np.array([msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.z])


def stamps_ns(messages) -> np.ndarray:
    return np.array([msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec for msg in messages])


@pytest.fixture(scope="module")
def ros_env():
    """Environment of this session's ROS processes: own domain, localhost discovery."""
    env = dict(
        os.environ,
        ROS_DOMAIN_ID=str(private_domain_id()),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        AMENT_PREFIX_PATH=os.environ.get("AMENT_PREFIX_PATH") or sys.prefix,
        PYTHONUNBUFFERED="1",
    )
    saved = {
        key: os.environ.get(key) for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")
    }
    os.environ.update({key: env[key] for key in saved})
    yield env
    for key, value in saved.items():
        if value is None:
            os.environ.pop(key, None)
        else:
            os.environ[key] = value


class Bench:
    """The test's own node:
    input feed at 100 Hz, tire_force and diagnostics capture, parameter client."""

    def __init__(self):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("lugre_tire_test", context=self.context)
        self.joint_state = JointState(name=["wheel_fr", "wheel_fl"], velocity=[0.0, OMEGA])
        self.twist = TwistStamped()
        self.twist.twist.linear.x, self.twist.twist.linear.y = VX, VY
        self.extra: list = []  # messages published once each, next to the feed
        self.feeding = True
        self.sim_time_ns: int | None = None  # published on /clock, +10 ms per feed tick, when set
        self.forces: list[WrenchStamped] = []
        self.status: DiagnosticStatus | None = None
        self.status_names: set[str] = set()  # of every status seen on /diagnostics
        self._joint_pub = self.node.create_publisher(
            JointState, "joint_states", qos_profile_sensor_data
        )
        self._twist_pub = self.node.create_publisher(
            TwistStamped, "wheel_velocity", qos_profile_sensor_data
        )
        self._clock_pub = self.node.create_publisher(Clock, "/clock", 10)
        self.node.create_subscription(WrenchStamped, "tire_force", self.forces.append, 100)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)
        self.node.create_timer(0.01, self._feed)
        self.parameter_client = self.node.create_client(
            SetParameters, "/lugre_tire/set_parameters"
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def _feed(self) -> None:
        if self.sim_time_ns is not None:
            self.sim_time_ns += 10_000_000
            self._clock_pub.publish(Clock(clock=Time(nanoseconds=self.sim_time_ns).to_msg()))
        if not self.feeding:
            return
        stamp = self.node.get_clock().now().to_msg()
        self.joint_state.header.stamp = self.twist.header.stamp = stamp
        for msg in (self.joint_state, self.twist, *self.extra):
            (self._joint_pub if isinstance(msg, JointState) else self._twist_pub).publish(msg)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            self.status_names.add(status.name)
            if status.name == STATUS_NAME:
                self.status = status

    def diagnostics(self) -> dict[str, str]:
        return {kv.key: kv.value for kv in self.status.values}

    def wait_for(self, predicate, what: str, timeout: float = TIMEOUT) -> None:
        deadline = time.monotonic() + timeout
        while not predicate():
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            time.sleep(0.02)

    def wait_for_consecutive_steps(self, count: int, period_ns: int) -> list[WrenchStamped]:
        """The first ``count`` tire_force messages from now on whose stamps follow each other one
        period apart (a message lost on a loaded machine only starts the run again)."""
        start, found = len(self.forces), []

        def run_found() -> bool:
            messages = self.forces[start:]
            stamps = stamps_ns(messages)
            edges = [0, *(np.nonzero(np.diff(stamps) != period_ns)[0] + 1), len(stamps)]
            begin = next((a for a, b in zip(edges, edges[1:]) if b - a >= count), None)
            found[:] = [] if begin is None else messages[begin : begin + count]
            return bool(found)

        self.wait_for(run_found, f"{count} tire_force messages one step apart")
        return found

    def wait_for_forces(self, count: int) -> list[WrenchStamped]:
        """The next ``count`` tire_force messages."""
        start = len(self.forces)
        self.wait_for(lambda: len(self.forces) >= start + count, f"{count} tire_force messages")
        return self.forces[start : start + count]

    def set_parameters(self, **values):
        """One plain set_parameters request (in the order given); the first parameter's result."""
        return self.set_parameter_list(**values)[0]

    def set_parameter_list(self, **values):
        """One plain set_parameters request (in the order given); every parameter's result."""
        assert self.parameter_client.wait_for_service(timeout_sec=TIMEOUT)
        request = SetParameters.Request(
            parameters=[
                Parameter(name, value=value).to_parameter_msg() for name, value in values.items()
            ]
        )
        future = self.parameter_client.call_async(request)
        self.wait_for(future.done, "set_parameters response")
        return future.result().results

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=5.0)


@pytest.fixture(scope="module")
def bench(ros_env):
    bench = Bench()
    yield bench
    bench.close()


def write_params(path, values) -> str:
    path.write_text(yaml.safe_dump({"lugre_tire": {"ros__parameters": values}}))
    return str(path)


@contextlib.contextmanager
def beside_the_node(context, node, feed, period_s: float, params_file: str, env: dict):
    """The test's node (its subscriptions made) spun in a thread, feed() published every period_s,
    and the node under test started on params_file; yields its process. Everything is stopped and
    shut down when the block ends (the node by stop())."""
    node.create_timer(period_s, feed)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    thread = threading.Thread(target=executor.spin, daemon=True)
    thread.start()
    process = start_process(
        [*NODE_COMMAND, "--ros-args", "--params-file", params_file],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        yield process
    finally:
        stop(process)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
        thread.join(timeout=5.0)


def stop(process: subprocess.Popen, sig=signal.SIGINT) -> str:
    """Signal the node and wait for it: it must exit 0 without a traceback. Returns its stderr."""
    process.send_signal(sig)
    try:
        _, stderr = process.communicate(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()
        raise AssertionError(f"the node did not exit on {signal.Signals(sig).name}") from None
    assert process.returncode == 0, stderr
    assert "Traceback" not in stderr, stderr
    return stderr


@pytest.fixture
def start_node(bench, ros_env, tmp_path):
    """start_node(*ros_args): the node on TEST_PARAMS, once publishing;
    stopped with SIGINT after the test."""
    processes = []

    def start(*ros_args: str) -> subprocess.Popen:
        bench.feeding, bench.extra, bench.status = True, [], None
        params_file = write_params(tmp_path / "p.yaml", TEST_PARAMS)
        command = [*NODE_COMMAND, "--ros-args", "--params-file", params_file, *ros_args]
        processes.append(
            start_process(
                command, env=ros_env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
            )
        )
        bench.wait_for_forces(5)
        return processes[-1]

    yield start
    for process in processes:
        if process.poll() is None:
            stop(process)


@pytest.fixture
def node(start_node):
    return start_node()


def assert_forces(messages, expected, rtol=1e-6) -> None:
    for msg in messages:
        np.testing.assert_allclose(wrench_forces(msg), expected, rtol=rtol)


@pytest.mark.parametrize("kind", ["node's", "single-threaded"])
def test_spin_until_a_signal_runs_callbacks_then_returns(ros_env, kind):
    """The node's spin loop on either executor:
    ticks run until SIGINT completes the stop future."""
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("spin_until_test", context=context)
    handlers = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    ticks = []

    def tick():
        ticks.append(time.monotonic())
        if len(ticks) == 5:
            os.kill(os.getpid(), signal.SIGINT)

    try:
        stop = stop_on_signals()
        node.create_timer(0.01, tick)
        # A spin that ignored the stop would run on: a timer ends it, with another result.
        node.create_timer(TIMEOUT, lambda: stop.done() or stop.set_result("timed out"))
        executor = (
            make_executor(context) if kind == "node's" else SingleThreadedExecutor(context=context)
        )
        executor.add_node(node)
        spin_until(executor, stop, poll_s=0.05)
        assert stop.result() == "SIGINT"
        assert len(ticks) >= 5
        executor.shutdown()
    finally:
        for sig, handler in handlers.items():
            signal.signal(sig, handler)
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_config_file_is_the_schema_defaults():
    assert params.load_file(CONFIG) == params.defaults()


def test_steady_state_forces_equal_the_estimator(node, bench):
    messages = bench.wait_for_consecutive_steps(40, 5_000_000)  # one step: 1/200 s
    assert_forces(messages, steady_state())
    assert {msg.header.frame_id for msg in messages} == {"wheel_fl"}
    bench.wait_for(
        lambda: bench.status is not None and bench.status.message == "running", "diagnostics"
    )
    assert bench.status.level == DiagnosticStatus.OK
    values = bench.diagnostics()
    assert (
        values["model"] == "exact"
        and float(values["rate_hz"]) == 200.0
        and int(values["steps"]) > 0
    )
    assert (
        float(values["joint_states rate (Hz)"]) > 0
        and float(values["wheel_velocity age (s)"]) < 0.3
    )


def test_diagnostics_report_the_estimator_cpu_within_the_process_cpu(node, bench):
    bench.wait_for(
        lambda: bench.status is not None and int(bench.diagnostics()["steps"]) >= 200, "200 steps"
    )
    estimator_cpu = float(bench.diagnostics()["estimator CPU (s)"])
    assert 0.0 < estimator_cpu < cpu_seconds(node.pid)


def test_parameter_change_moves_to_the_new_steady_state(node, bench):
    applied = {}
    for changes in ({"sigma0": [300.0, 300.0]}, {"mu_k": 0.4}):
        result = bench.set_parameters(**changes)
        assert result.successful, result.reason
        applied.update(changes)
        expected = steady_state(**applied)
        bench.wait_for(
            lambda: np.allclose(wrench_forces(bench.forces[-1]), expected, rtol=1e-6, atol=0),
            f"the steady state after {changes}",
        )
        assert_forces(bench.wait_for_forces(10), expected)


def test_the_integrator_changes_at_run_time_and_its_substeps_reach_the_diagnostics(node, bench):
    """integrator rk4 set live: the state kept (the same steady state), and the
    diagnostics' sub-steps are RK4's (C0 h = 1.8 at 200 Hz: sub-steps per piece) instead of
    the closed form's pieces."""

    def substeps(**changes) -> int:
        estimator = TireForceEstimator({**TEST_PARAMS, **changes})
        estimator.hold_spin(OMEGA)
        estimator.hold_velocity(VX, VY)
        estimator.start(0)
        return [estimator.tick().substeps for _ in range(20)][-1]

    closed, rk4 = substeps(), substeps(integrator="rk4")
    assert rk4 > closed
    bench.wait_for(
        lambda: bench.status is not None and int(bench.diagnostics()["substeps (last)"]) == closed,
        "the closed form's sub-steps",
    )
    result = bench.set_parameters(integrator="rk4")
    assert result.successful, result.reason
    bench.wait_for(
        lambda: int(bench.diagnostics()["substeps (last)"]) == rk4,
        "RK4's sub-steps in the diagnostics",
    )
    assert_forces(bench.wait_for_forces(10), steady_state())


def test_invalid_parameter_change_is_refused(node, bench):
    result = bench.set_parameters(sigma0=[-5.0, 500.0])
    assert not result.successful
    assert "sigma0" in result.reason
    assert_forces(bench.wait_for_forces(20), steady_state())
    result = bench.set_parameters(mu_s=0.3)  # below mu_k: the set is checked as a whole
    assert not result.successful and "mu_s" in result.reason
    result = bench.set_parameters(wheel_joint="other")  # read-only
    assert not result.successful


@pytest.mark.parametrize(
    "changes",
    [{"mu_s": 0.4, "mu_k": 0.3}, {"mu_k": 0.95, "mu_s": 1.0}],
    ids=["lowered, mu_s first", "raised, mu_k first"],
)
def test_coupled_changes_in_one_plain_call_land_together(node, bench, changes):
    """From mu_s 0.9, mu_k 0.5 the first change alone would break mu_s >= mu_k:
    the set does not."""
    results = bench.set_parameter_list(**changes)
    assert [r.successful for r in results] == [True, True], [r.reason for r in results]
    expected = steady_state(**changes)
    bench.wait_for(
        lambda: np.allclose(wrench_forces(bench.forces[-1]), expected, rtol=1e-6, atol=0),
        f"the steady state after {changes}",
    )
    assert_forces(bench.wait_for_forces(10), expected)


def test_a_set_invalid_as_a_whole_is_applied_one_by_one(node, bench):
    """As rclpy's plain set_parameters: each parameter on its own, each result with its reason."""
    results = bench.set_parameter_list(sigma0=[300.0, 300.0], mu_s=0.3)
    assert results[0].successful and not results[1].successful and "mu_s" in results[1].reason
    expected = steady_state(sigma0=[300.0, 300.0])
    bench.wait_for(
        lambda: np.allclose(wrench_forces(bench.forces[-1]), expected, rtol=1e-6, atol=0),
        "the steady state after sigma0",
    )


def test_a_load_shape_is_set_as_one_set_or_not_at_all(node, bench):
    """distribution: piecewise live: the model re-initialised on the new shape; a set
    that is not valid as a whole leaves every load parameter as it was (its coefficients
    would be valid alone)."""
    from test_piecewise_load import SHAPE

    results = bench.set_parameter_list(**SHAPE)
    assert all(r.successful for r in results), [r.reason for r in results]
    expected = steady_state(**SHAPE)
    bench.wait_for(
        lambda: np.allclose(wrench_forces(bench.forces[-1]), expected, rtol=1e-6, atol=0),
        "the steady state of the piecewise load",
    )
    results = bench.set_parameter_list(
        load_coefficients=[0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0],
        load_breakpoints=[0.0, 0.1, 0.2],
    )
    assert [r.successful for r in results] == [False, False] and "load_coefficients" in results[
        1
    ].reason
    assert_forces(bench.wait_for_forces(20), expected)


def test_node_starts_on_the_piecewise_load_file(start_node, bench):
    from test_piecewise_load import SHAPE

    start_node("--params-file", os.path.join(os.path.dirname(CONFIG), "piecewise_load.yaml"))
    expected = steady_state(**SHAPE)
    bench.wait_for(
        lambda: np.allclose(wrench_forces(bench.forces[-1]), expected, rtol=1e-6, atol=0),
        "the steady state of config/piecewise_load.yaml",
    )


def test_other_joint_state_publishers_are_ignored_quietly(node, bench):
    bench.extra = [JointState(name=["arm_shoulder", "arm_elbow"], velocity=[0.5, -0.2])]
    assert_forces(bench.wait_for_forces(40), steady_state())
    bench.wait_for(
        lambda: (
            bench.status is not None
            and int(bench.diagnostics()["joint_states ignored (not for this node)"]) >= 10
        ),
        "ignored counts",
    )
    assert int(bench.diagnostics()["joint_states dropped"]) == 0
    node.send_signal(signal.SIGINT)
    _, stderr = node.communicate(timeout=TIMEOUT)
    assert node.returncode == 0 and "dropped" not in stderr, stderr


def test_names_that_are_not_parameters_are_warned_about_once(start_node, bench, tmp_path):
    extra = write_params(tmp_path / "typo.yaml", {"mu_ss": 0.3, "use_sim_time": False})
    process = start_node("--params-file", extra)
    assert_forces(bench.wait_for_forces(10), steady_state())  # mu_ss changed nothing
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=TIMEOUT)
    warnings = [line for line in stderr.splitlines() if "not parameters of /lugre_tire" in line]
    assert len(warnings) == 1 and warnings[0].endswith("ignored: mu_ss (did you mean mu_s?)"), (
        stderr
    )


def test_bad_input_messages_are_dropped(node, bench):
    nan_spin = JointState(name=["wheel_fl"], velocity=[math.nan])
    no_joint = JointState(name=["wheel_rr"], velocity=[1.0])
    short = JointState(name=["wheel_fl"], velocity=[])
    inf_velocity = TwistStamped()
    inf_velocity.twist.linear.x = math.inf
    bench.extra = [nan_spin, no_joint, short, inf_velocity]
    messages = bench.wait_for_forces(60)
    assert_forces(messages, steady_state())  # no NaN, inputs unchanged
    bench.wait_for(
        lambda: (
            bench.status is not None
            and int(bench.diagnostics()["joint_states dropped"]) > 0
            and int(bench.diagnostics()["wheel_velocity dropped"]) > 0
        ),
        "dropped counts",
    )
    assert bench.status.message == "running"


def test_stale_inputs_stop_the_output_and_it_restarts(node, bench):
    bench.feeding = False
    bench.wait_for(
        lambda: bench.status is not None and bench.status.message == "stale", "diagnostics: stale"
    )
    assert bench.status.level == DiagnosticStatus.ERROR
    # Between two later diagnostics (1 s apart), both stale, no tire_force arrives.
    counts = []
    for _ in range(2):
        seen = bench.status
        bench.wait_for(lambda: bench.status is not seen, "the next diagnostics")
        assert bench.status.message == "stale"
        assert bench.diagnostics()["step timer"] == "off until an input"  # no idle 1 kHz wake-ups
        counts.append(len(bench.forces))
    assert counts[0] == counts[1]
    bench.feeding = True
    assert_forces(bench.wait_for_forces(20), steady_state())
    bench.wait_for(lambda: bench.status.message == "running", "diagnostics: running")
    assert bench.diagnostics()["step timer"] == "on"


def test_sim_time_steps_on_clock(start_node, bench):
    bench.sim_time_ns = 1000 * 10**9
    try:
        start_node("-p", "use_sim_time:=true")
        messages = bench.wait_for_consecutive_steps(20, 5_000_000)
    finally:
        bench.sim_time_ns = None
    stamps = stamps_ns(messages)
    assert 1000 * 10**9 < stamps[0] < 1100 * 10**9  # /clock time, not the wall time
    assert_forces(messages, steady_state())


@pytest.mark.parametrize(
    "sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=["SIGINT", "SIGTERM", "SIGHUP"]
)
def test_signal_exits_cleanly(node, sig):
    assert f"{sig.name}: shutting down" in stop(node, sig)


@pytest.mark.parametrize(
    "ros_args, needle",
    [
        (["--bogus"], "--bogus"),
        (["-p"], "invalid ROS arguments"),
        (["--params-file", "/nonexistent.yaml"], "invalid ROS arguments"),
    ],
)
def test_ros_argument_errors_are_one_line_exit_2(ros_env, ros_args, needle):
    result = subprocess.run(
        [*NODE_COMMAND, "--ros-args", *ros_args],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and needle in lines[0], result.stderr


def test_a_renamed_node_names_its_status_and_its_params_file_without_an_entry(start_node, bench):
    """-r __node / __ns: the diagnostics status is /left/fl_tire's; the params file keyed
    lugre_tire holds nothing for it, which a warning says."""
    process = start_node(
        "-r",
        "__node:=fl_tire",
        "-r",
        "__ns:=/left",
        "-p",
        "wheel_joint:=wheel_fl",
        *(
            arg
            for topic in ("joint_states", "wheel_velocity", "tire_force")
            for arg in ("-r", f"{topic}:=/{topic}")
        ),
    )
    bench.status_names.clear()
    bench.wait_for(
        lambda: "/left/fl_tire: estimator" in bench.status_names, "the renamed node's status"
    )
    assert STATUS_NAME not in bench.status_names
    stderr = stop(process, signal.SIGTERM)
    warnings = [
        line
        for line in stderr.splitlines()
        if "has no entry for /left/fl_tire (its keys: lugre_tire)" in line
    ]
    assert len(warnings) == 1, stderr


def test_a_wrong_wheel_joint_and_a_namesake_are_warned_about_once(bench, ros_env, tmp_path):
    """JointStates naming none of wheel_joint: one warning naming the joints seen, the status
    waiting for joint_states; two nodes of one name: each warns of the other."""
    bench.feeding, bench.extra, bench.status = True, [], None
    params_file = write_params(tmp_path / "p.yaml", dict(TEST_PARAMS, wheel_joint="wheel_rl"))
    processes = [
        start_process(
            [*NODE_COMMAND, "--ros-args", "--params-file", params_file],
            env=ros_env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    try:
        bench.wait_for(
            lambda: (
                bench.status is not None
                and int(bench.diagnostics()["joint_states ignored (not for this node)"]) > 0
            ),
            "ignored counts",
        )
        seen, published = bench.status, len(bench.forces)
        bench.wait_for(lambda: bench.status is not seen, "the next diagnostics")
        assert (
            bench.status.message == "waiting"
            and bench.diagnostics()["waiting for"] == "joint_states"
        )
        assert len(bench.forces) == published and int(bench.diagnostics()["steps"]) == 0
        time.sleep(3.0)  # past NAME_CHECK_DELAY and two diagnostics
    finally:
        outputs = [stop(process) for process in processes]
    for stderr in outputs:
        joint = [
            line
            for line in stderr.splitlines()
            if "none naming wheel_rl; the joints seen: wheel_fr, wheel_fl" in line
        ]
        namesake = [
            line
            for line in stderr.splitlines()
            if "another node named /lugre_tire is running" in line
        ]
        assert len(joint) == 1 and len(namesake) == 1, stderr


@pytest.mark.parametrize(
    "values, named",
    [
        ({"sigma0": [-5.0, 500.0]}, "sigma0"),
        ({"rate_hz": 40}, "rate_hz"),  # an integer for a float
        ({"mu_k": 0.8, "mu_s": 0.6}, "mu_s"),
        ({"model": "magic"}, "model"),
    ],
)
def test_invalid_params_file_exits_2(ros_env, tmp_path, values, named):
    result = subprocess.run(
        [
            *NODE_COMMAND,
            "--ros-args",
            "--params-file",
            write_params(tmp_path / "bad.yaml", values),
        ],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT,
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0], result.stderr
