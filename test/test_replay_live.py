"""The node on sim time, fed a bag's messages in lock-step with /clock,
gives the forces of the offline replay.

The node (use_sim_time, reliable inputs) runs as its own process on this session's ROS domain,
localhost only; this test plays the bag itself. For each step k of the 10 ms grid of bag time it
publishes the inputs logged since step k-1, then /clock = t_k, and waits for the tire_force of
step k before going on. So the node's clock never runs ahead of an input: one tick at most is
outstanding, published after the inputs by the same thread, and the node's events executor runs
callbacks in arrival order. Pausing the node's process (SIGSTOP 20 ms every 50 ms) does not
change its forces.

This is input_time arrival, the default. Why not `lugre-tire play --clock`, as ros2 bag play would
be used: live delivery does not order
the inputs against /clock. rclpy's /clock subscription keeps only the newest sample (KEEP_LAST 1),
so when the node's process is starved its clock jumps to the newest tick and an input still queued
behind it is received a step late; a starved best-effort subscriber also drops inputs. Either holds
a step on the previous input (0.07-0.3 of the peak force at that step here, on the braking ramp). A
played bag is tested for delivery (every message, by a subscriber) in test_readme_commands.py; with
input_time header the node equals replay under play --clock (test_input_stamps.py).
"""

from __future__ import annotations

import itertools
import signal
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import TwistStamped, WrenchStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from benchmarks.node import start_process  # noqa: E402
from lugre_tire_ros.api.bundled_bags import START_NS  # noqa: E402
from lugre_tire_ros.api.replay import INPUT_TYPES, JOINT_STATES, WHEEL_VELOCITY, replay  # noqa: E402
from lugre_tire_ros.bag import BagWriter, cdr, open_bag  # noqa: E402
from lugre_tire_ros.bag.typesupport import stamp  # noqa: E402
from lugre_tire_ros.estimator import NS  # noqa: E402
from lugre_tire_ros.params import defaults  # noqa: E402

RATE_HZ = 100.0
PERIOD_NS = NS // 100
DURATION = 2.0  # s of bag time
CLI = [sys.executable, "-m", "lugre_tire_ros.cli"]
TIMEOUT = 60.0  # s, upper bound of every wait (generous: a loaded 2-core machine)
VX, VY = 9.0, 0.3  # m/s


def grid_samples() -> tuple[np.ndarray, np.ndarray]:
    """Log times (ns) and omega (rad/s) of the inputs: both at START_NS, then every 10 ms half-way
    between the steps: constant for 0.6 s, then omega falls 30 -> 10 rad/s."""
    log_ns = np.array(
        [
            START_NS + (k * PERIOD_NS + PERIOD_NS // 2 if k else 0)
            for k in range(int(DURATION * RATE_HZ) + 1)
        ],
        dtype=np.int64,
    )
    t = (log_ns - START_NS) / NS
    return log_ns, 30.0 - 20.0 * np.clip((t - 0.6) / 1.4, 0.0, 1.0)


def write_grid_bag(path) -> None:
    with BagWriter(path) as writer:
        for log_ns, omega in zip(*(a.tolist() for a in grid_samples())):
            spin = cdr.encode(
                INPUT_TYPES[JOINT_STATES], [log_ns], joint="wheel", velocity=[[omega]]
            )[0]
            writer.write(JOINT_STATES, INPUT_TYPES[JOINT_STATES], spin.tobytes(), log_ns)
            velocity = cdr.encode(
                INPUT_TYPES[WHEEL_VELOCITY], [log_ns], "wheel", linear=[[VX, VY, 0.0]]
            )[0]
            writer.write(WHEEL_VELOCITY, INPUT_TYPES[WHEEL_VELOCITY], velocity.tobytes(), log_ns)


def stop(process: subprocess.Popen) -> int:
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            return process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            return process.wait()
    return process.returncode


def wait_for(predicate, what: str, deadline: float) -> None:
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.001)


class LockStepFeed:
    """This test's node:
    the bag's inputs (reliable) and /clock out, tire_force and /diagnostics in."""

    def __init__(self):
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node("replay_live_test", context=self.context)
        reliable = QoSProfile(depth=100)
        self.inputs = {
            JOINT_STATES: self.node.create_publisher(JointState, JOINT_STATES, reliable),
            WHEEL_VELOCITY: self.node.create_publisher(TwistStamped, WHEEL_VELOCITY, reliable),
        }
        self.clock = self.node.create_publisher(Clock, "/clock", reliable)
        self.forces: dict[int, np.ndarray] = {}
        self.diagnostics_ns: int | None = (
            None  # stamp of the latest /diagnostics: the node's clock
        )
        self.node.create_subscription(WrenchStamped, "/tire_force", self._on_force, reliable)
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def _on_force(self, msg: WrenchStamped) -> None:
        stamp_ns = msg.header.stamp.sec * NS + msg.header.stamp.nanosec
        self.forces[stamp_ns] = np.array(
            [msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.z]
        )

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        self.diagnostics_ns = msg.header.stamp.sec * NS + msg.header.stamp.nanosec

    def set_clock(self, t_ns: int) -> None:
        self.clock.publish(Clock(clock=stamp(t_ns)))

    def play(
        self, messages, steps_ns, deadline: float, delay_ns: int = 0, lag_ns: int = 0
    ) -> None:
        """For each step: /clock at the step plus delay_ns, after the inputs logged up to that
        clock less lag_ns (delivered lag_ns late); then wait for the step's force."""
        messages = iter(messages)
        pending = next(messages, None)
        for step_ns in steps_ns:
            while pending is not None and pending.log_time_ns <= step_ns + delay_ns - lag_ns:
                self.inputs[pending.topic].publish(pending.data)
                pending = next(messages, None)
            self.set_clock(step_ns + delay_ns)
            wait_for(lambda: step_ns in self.forces, f"the tire_force of step {step_ns}", deadline)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=5.0)


@pytest.mark.parametrize("input_time", ["arrival", "header"])
def test_node_on_sim_time_matches_replay(tmp_path, ros_env, input_time):
    """arrival: the inputs of each step before its /clock tick. header (input_delay 50 ms): each
    input delivered 30 ms after its stamp, the clock 50 ms ahead of the step awaited."""
    bag = tmp_path / "grid.mcap"
    write_grid_bag(bag)
    offline = replay(
        open_bag(bag),
        {**defaults(), "rate_hz": RATE_HZ, "input_time": input_time, "input_delay": 0.05},
    )
    delay_ns, lag_ns = (0, 0) if input_time == "arrival" else (50 * NS // 1000, 30 * NS // 1000)
    feed = LockStepFeed()
    lugre = start_process(
        [
            *CLI,
            "node",
            "--ros-args",
            "-p",
            "use_sim_time:=true",
            "-p",
            f"rate_hz:={RATE_HZ}",
            "-p",
            "input_timeout:=0.5",
            "-p",
            "step_batch:=1",
            "-p",
            "input_qos:=reliable",
            "-p",
            f"input_time:={input_time}",
            "-p",
            "input_delay:=0.05",
        ],
        env=ros_env,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + TIMEOUT
        wait_for(
            lambda: (
                all(p.get_subscription_count() for p in (*feed.inputs.values(), feed.clock))
                and feed.node.count_publishers("/tire_force")
            ),
            "the node's subscriptions",
            deadline,
        )
        # The node's clock one step before the bag, so that the first inputs are received then and
        # step 0 is at the bag's start, as in the replay. Its 1 s diagnostics timer fires on every
        # jump across a whole second, stamped with the node's clock: jumps until one is seen, then
        # the one to that time.
        jumps = (START_NS - (100_000 - i) * NS for i in itertools.count())
        wait_for(
            lambda: feed.set_clock(next(jumps)) or feed.diagnostics_ns is not None,
            "/diagnostics",
            deadline,
        )
        before = START_NS - PERIOD_NS
        feed.set_clock(before)
        wait_for(
            lambda: feed.diagnostics_ns == before, "the node's clock before the bag", deadline
        )
        feed.play(open_bag(bag).messages(), offline.stamps_ns.tolist(), deadline, delay_ns, lag_ns)
    finally:
        stop(lugre)
        feed.close()
        stderr = lugre.stderr.read()
    assert lugre.returncode == 0 and "Traceback" not in stderr, stderr
    assert sorted(feed.forces) == offline.stamps_ns.tolist()  # every step of the replay, none else
    received = np.array([feed.forces[s] for s in offline.stamps_ns.tolist()])
    errors = np.abs(received - offline.forces) / np.abs(offline.forces).max(axis=0)
    assert errors.max() <= 1e-6, (
        f"max relative error {errors.max():.3g} at step {errors.max(axis=1).argmax()}"
    )
    assert (
        np.ptp(offline.forces[:, 0]) > 0.2 * np.abs(offline.forces[:, 0]).max()
    )  # the ramp was covered


def test_play_exits_0_on_sigint(tmp_path, ros_env):
    bag = tmp_path / "grid.mcap"
    write_grid_bag(bag)
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("play_sigint_test", context=context)
    ticks = []
    node.create_subscription(Clock, "/clock", ticks.append, 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    player = start_process(
        [*CLI, "play", str(bag), "--loop", "--clock"],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + TIMEOUT
        while len(ticks) < 10:  # playing: its /clock ticks arrive
            assert time.monotonic() < deadline and player.poll() is None, (
                "the player did not start playing"
            )
            executor.spin_once(timeout_sec=0.05)
        assert stop(player) == 0
        assert "Traceback" not in player.stderr.read()
    finally:
        stop(player)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
