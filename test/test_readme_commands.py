"""Every command the README shows, run as a user runs it (a subprocess), and what each writes.

`test_every_readme_command_is_tested` reads the README's commands and fails on one that no test
here (or the named test elsewhere) runs.
"""

from __future__ import annotations

import csv
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from lugre_tire_ros import scenarios
from lugre_tire_ros.api.replay import INPUT_TYPES, JOINT_STATES, WHEEL_VELOCITY
from lugre_tire_ros.api.simulate import simulate
from lugre_tire_ros.api.tables import InputTable
from lugre_tire_ros.bag import BagWriter, cdr
from lugre_tire_ros.estimator import NS
from lugre_tire_ros.params import NODE_NAME, load_file

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "config" / "lugre_tire.yaml"
BAGS = ROOT / "bags"
TIMEOUT = 60.0  # s, upper bound of every wait on a ROS process
# The console scripts a user types, next to this Python (the venv's bin); else the module.
SCRIPTS = Path(sys.executable).parent
LUGRE_TIRE = (
    [str(SCRIPTS / "lugre-tire")]
    if (SCRIPTS / "lugre-tire").is_file()
    else [sys.executable, "-m", "lugre_tire_ros.cli"]
)
TIRE_FORCE_NODE = (
    [str(SCRIPTS / "tire_force_node")]
    if (SCRIPTS / "tire_force_node").is_file()
    else [
        sys.executable,
        "-c",
        "import sys; from lugre_tire_ros.cli import tire_force_node; sys.exit(tire_force_node())",
    ]
)

#: README command -> the test that runs it (in this module unless named "file::test").
COVERED = {
    "lugre-tire demo": "test_demo_writes_an_mcap_a_csv_and_a_png",
    "lugre-tire replay": "test_replay_with_the_readme_options",
    "lugre-tire replay-many": (
        "test_replay_many.py::test_outputs_are_replays_and_bad_bags_fail_alone"
    ),
    "lugre-tire simulate": "test_simulate_with_the_readme_options",
    "lugre-tire play": "test_play_publishes_every_message_of_a_short_bag",
    "lugre-tire node": "test_node_starts_on_the_readme_params_file",
    "ros2 run lugre_tire_ros tire_force_node": "test_node_starts_on_the_readme_params_file",
    "lugre-tire figures": "test_figures.py::test_figures_are_written",
    "python -m benchmarks": "test_bench_quick_writes_every_section",
    "lugre-tire bench": "test_bench_verb_points_to_the_benchmarks",
    "lugre-tire fit": "test_fit.py::test_friction_level_recovered_within_2_percent",
    "lugre-tire calibrate": (
        "test_vehicle_real_logs.py::"
        "test_calibrate_finds_a_wheel_speed_offset_and_removes_its_force_bias"
    ),
    "ros2 launch lugre_tire_ros lugre_tire.launch.py": (
        "test_launch.py::test_launch_file_compiles_and_starts_the_node_with_its_arguments"
    ),
    "rosdep install": (
        "test_dependencies.py::test_package_xml_declares_every_import_with_a_rosdep_key"
    ),
    "python scripts/rav4_check.py": (
        "needs the third-party comma2k19 log and replays a minute of a car: run by hand"
    ),
    "python scripts/standstill_cost.py": (
        "a minute at rest against one at speed, CPU seconds: run by hand"
    ),
    "colcon build": "needs colcon and a ROS workspace: run by hand",
    "scripts/test_under_load.sh": "the suite itself, three times under load: run by hand",
}
MAKE_TARGETS = {
    "demo": "lugre-tire demo",
    "figures": "lugre-tire figures",
    "bench": "python -m benchmarks",
    "test": "the suite itself",
    "docs": "run by .ci/run",
}
#: Make targets that run no verb: the suite itself, and the docs build that CI
#: runs (sphinx-build -W).
NOT_A_VERB = {"the suite itself", "run by .ci/run"}


def run(command: list[str], timeout: float = 600.0, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, **kwargs)


def output_mode() -> int:
    """The mode a new file gets from this process's umask (0o666 & ~umask)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def read_mcap(path: Path) -> dict[str, list]:
    """{topic: [(log time ns, decoded message)]} read with the mcap library."""
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_summary() is not None
        topics: dict[str, list] = {}
        for _, channel, message, ros in reader.iter_decoded_messages():
            topics.setdefault(channel.topic, []).append((message.log_time, ros))
    return topics


def stamp_ns(ros) -> int:
    return ros.header.stamp.sec * NS + ros.header.stamp.nanosec


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(newline="") as handle:
        header = next(csv.reader(handle))
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def assert_forces_one_step_apart(forces, rate_hz: float) -> np.ndarray:
    """The /tire_force stamps, each 1/rate_hz after the one before; returns them."""
    stamps = np.array([stamp_ns(ros) for _, ros in forces])
    assert set(np.diff(stamps).tolist()) == {round(NS / rate_hz)}
    assert [log for log, _ in forces] == stamps.tolist()  # logged at the step time
    return stamps


def assert_csv_is_the_bag(csv_path: Path, forces) -> None:
    header, table = read_csv(csv_path)
    assert header == ["t", "fx", "fy", "mz"]
    assert len(table) == len(forces)
    wrenches = np.array(
        [[r.wrench.force.x, r.wrench.force.y, r.wrench.torque.z] for _, r in forces]
    )
    np.testing.assert_array_equal(table[:, 1:], wrenches)  # %.17g: the same doubles
    np.testing.assert_allclose(
        table[:, 0], [stamp_ns(r) / NS for _, r in forces], rtol=0, atol=1e-6
    )


def test_demo_writes_an_mcap_a_csv_and_a_png(tmp_path):
    out = tmp_path / "demo_output"
    result = run([*LUGRE_TIRE, "demo", "--out", str(out)])
    assert result.returncode == 0, result.stderr
    mcap, csv_path, png = out / "tire_force.mcap", out / "tire_force.csv", out / "tire_force.png"
    assert result.stdout.split()[-3:] == [str(mcap), str(csv_path), str(png)]
    written, bag = read_mcap(mcap), read_mcap(BAGS / "braking_ramp_4deg.mcap")
    # Every input message unchanged, and /tire_force at every step of the default 1 kHz from the
    # first complete inputs to the last message.
    for topic, messages in bag.items():
        assert [log for log, _ in written[topic]] == [log for log, _ in messages]
    assert set(written) == set(bag) | {"/tire_force"}
    forces = written["/tire_force"]
    stamps = assert_forces_one_step_apart(forces, 1000.0)
    start = max(messages[0][0] for messages in bag.values())
    end = max(messages[-1][0] for messages in bag.values())
    assert stamps[0] == start and len(forces) == (end - start) * 1000 // NS + 1
    # the ramp brakes: fx < 0 of the road
    assert min(r.wrench.force.x for _, r in forces) < -1000.0
    assert_csv_is_the_bag(csv_path, forces)
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    for path in (mcap, csv_path, png):
        assert path.stat().st_mode & 0o777 == output_mode(), path


def test_replay_with_the_readme_options(tmp_path):
    params = tmp_path / "p.yaml"
    params.write_text(
        f"{NODE_NAME}:\n  ros__parameters:\n    rate_hz: 500.0\n    distribution: uniform\n"
    )
    out, csv_path = tmp_path / "out.mcap", tmp_path / "out.csv"
    source = BAGS / "lock_and_release.mcap"
    result = run(
        [
            *LUGRE_TIRE,
            "replay",
            str(source),
            "-o",
            str(out),
            "--params",
            str(params),
            "--csv",
            str(csv_path),
            "--start-offset",
            "0.5",
            "--duration",
            "1.0",
        ]
    )
    assert result.returncode == 0, result.stderr
    written, bag = read_mcap(out), read_mcap(source)
    begin = min(messages[0][0] for messages in bag.values()) + NS // 2
    for topic, messages in bag.items():  # the window's input messages, unchanged
        assert [log for log, _ in written[topic]] == [
            log for log, _ in messages if begin <= log <= begin + NS
        ]
    forces = written["/tire_force"]
    stamps = assert_forces_one_step_apart(forces, 500.0)
    assert begin <= stamps[0] and stamps[-1] <= begin + NS and abs(len(forces) - 500) <= 3
    assert re.search(rf"^steps\s+{len(forces)}$", result.stdout, re.MULTILINE), result.stdout
    assert_csv_is_the_bag(csv_path, forces)
    for path in (out, csv_path):
        assert path.stat().st_mode & 0o777 == output_mode(), path


def test_simulate_with_the_readme_options(tmp_path):
    excitation = scenarios.braking_ramp(4.0, rate_hz=200.0, duration=0.5)
    source, out = tmp_path / "in.csv", tmp_path / "out.csv"
    rows = (",".join(repr(float(v)) for v in row) for row in excitation.rows())
    source.write_text("t,omega,vx,vy\n" + "".join(row + "\n" for row in rows))
    result = run(
        [
            *LUGRE_TIRE,
            "simulate",
            "--params",
            str(CONFIG),
            "--input",
            str(source),
            "--output",
            str(out),
            "--model",
            "kappa",
        ],
        preexec_fn=lambda: os.umask(0o027),
    )
    assert result.returncode == 0, result.stderr
    header, table = read_csv(out)
    assert header == ["t", "fx", "fy", "mz"]
    # 1 kHz over 0.5 s
    np.testing.assert_allclose(table[:, 0], np.arange(501) / 1000.0, rtol=0, atol=1e-12)
    _, expected, _ = simulate(
        {**load_file(CONFIG), "model": "kappa"},
        InputTable(excitation.t, excitation.omega, excitation.vx, excitation.vy),
    )
    np.testing.assert_array_equal(table[:, 1:], expected)
    assert table[-1, 1] < 0.0
    assert out.stat().st_mode & 0o777 == 0o640  # what umask 027 gives a new file


def test_bench_verb_points_to_the_benchmarks():
    result = run([*LUGRE_TIRE, "bench"])
    assert result.returncode == 2 and "make bench" in result.stderr, result.stderr


BENCH = [sys.executable, "-m", "benchmarks"]  # from the repository's root: not an installed module


@pytest.mark.slow
def test_bench_quick_writes_every_section(tmp_path):
    help_text = run([*BENCH, "--help"], cwd=ROOT).stdout
    assert "--quick" in help_text, (
        f"`bench --quick`, which the docs and this test run, is gone:\n{help_text}"
    )
    from benchmarks.tables import SECTIONS

    # --memory-s 2: each memory workload 2 s instead of --quick's 30 (the figures
    # are not judged here).
    result = run(
        [*BENCH, "--quick", "--memory-s", "2", "--out", str(tmp_path)], timeout=1800, cwd=ROOT
    )
    assert result.returncode == 0, result.stderr
    written = sorted(p.name for p in tmp_path.iterdir())
    # a section may add tables of its own
    tables = sorted({name.rsplit(".", 1)[0] for name in written})
    assert set(SECTIONS) <= set(tables) and written == sorted(
        f"{t}.{ext}" for t in tables for ext in ("csv", "md")
    )
    for section in tables:
        with (tmp_path / f"{section}.csv").open(newline="") as handle:
            rows = list(csv.DictReader(handle))
        assert rows, section
        failed = [
            cell
            for row in rows
            for cell in row.values()
            if re.match(r"[A-Z]\w*(Error|Exception): ", cell or "")
        ]
        assert not failed, (section, failed)  # a run the suite caught and reported
        assert (tmp_path / f"{section}.md").read_text().count("\n|") >= len(rows), section


# --- ROS commands: each on its own ROS domain, localhost only


class Listener:
    """A node of this test, spun by the caller with spin_until(predicate)."""

    def __init__(self, name: str):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy

        self.context = self.rclpy.Context()
        self.rclpy.init(context=self.context)
        self.node = self.rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, what: str, process: subprocess.Popen | None = None) -> None:
        deadline = time.monotonic() + TIMEOUT
        while not predicate():
            assert time.monotonic() < deadline, f"timed out waiting for {what}"
            assert process is None or process.poll() is None, (
                f"exited before {what}: {process.communicate()}"
            )
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.rclpy.try_shutdown(context=self.context)


def interrupt(process: subprocess.Popen) -> tuple[str, str]:
    """SIGINT, then (stdout, stderr); the process must exit 0 without a traceback."""
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=TIMEOUT)
    assert process.returncode == 0 and "Traceback" not in stderr, stderr
    return stdout, stderr


def write_short_bag(path: Path) -> dict[str, list[bytes]]:
    """0.3 s of both inputs at 100 Hz; {topic: the messages' CDR bytes in order}."""
    start, data = 1_700_000_000 * NS, {JOINT_STATES: [], WHEEL_VELOCITY: []}
    with BagWriter(path) as writer:
        for k in range(31):
            log_ns = start + k * NS // 100
            data[JOINT_STATES].append(
                cdr.encode(
                    INPUT_TYPES[JOINT_STATES], [log_ns], joint="wheel", velocity=[[30.0 - k]]
                )[0].tobytes()
            )
            data[WHEEL_VELOCITY].append(
                cdr.encode(
                    INPUT_TYPES[WHEEL_VELOCITY], [log_ns], "wheel", linear=[[9.0, 0.1 * k, 0.0]]
                )[0].tobytes()
            )
            for topic in data:
                writer.write(topic, INPUT_TYPES[topic], data[topic][-1], log_ns)
    return data


def test_play_publishes_every_message_of_a_short_bag(tmp_path, ros_env):
    listener = Listener("readme_play_test")
    from rclpy.qos import QoSProfile

    from lugre_tire_ros.bag import message_class

    bag = tmp_path / "short.mcap"
    sent = write_short_bag(bag)
    received: dict[str, list[bytes]] = {topic: [] for topic in sent}
    try:
        for topic in sent:
            listener.node.create_subscription(
                message_class(INPUT_TYPES[topic]),
                topic,
                received[topic].append,
                QoSProfile(depth=1000),
                raw=True,
            )
        player = subprocess.Popen(
            [
                *LUGRE_TIRE,
                "play",
                str(bag),
                "--rate",
                "2",
                "--clock",
                "200",
                "--wait-for-subscribers",
                str(TIMEOUT),
            ],
            env=ros_env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        listener.spin_until(
            lambda: (
                player.poll() is not None and all(len(received[t]) == len(sent[t]) for t in sent)
            ),
            "every message",
        )
        stdout, stderr = player.communicate(timeout=TIMEOUT)
    finally:
        listener.close()
    assert player.returncode == 0, stderr
    assert received == sent  # every message, in order, byte for byte
    # /clock at 200 Hz of bag time from the first message to before the last (0.3 s).
    assert re.search(r"^published 62 messages, 60 /clock ticks$", stdout, re.MULTILINE), stdout


@pytest.mark.parametrize(
    "command", [[*LUGRE_TIRE, "node"], TIRE_FORCE_NODE], ids=["lugre-tire node", "tire_force_node"]
)
def test_node_starts_on_the_readme_params_file(ros_env, command):
    listener = Listener("readme_node_test")
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus

    statuses = []
    try:
        listener.node.create_subscription(
            DiagnosticArray, "/diagnostics", lambda m: statuses.extend(m.status), 10
        )
        node = subprocess.Popen(
            [*command, "--ros-args", "--params-file", str(CONFIG)],
            env=ros_env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        listener.spin_until(lambda: statuses, "the node's diagnostics", node)
        _, stderr = interrupt(node)
    finally:
        listener.close()
    # no inputs yet
    assert statuses[0].message == "waiting" and statuses[0].level == DiagnosticStatus.WARN
    startup = [line for line in stderr.splitlines() if "started:" in line]
    assert len(startup) == 1, stderr
    for fact in (
        "1000 Hz",
        "exact",
        "quartic",
        "4000 N",
        "joint_states",
        "wheel_velocity",
        "tire_force",
    ):
        assert fact in startup[0], startup[0]


def test_tire_force_node_help_prints_help():
    result = run([*TIRE_FORCE_NODE, "--help"], timeout=60)
    assert result.returncode == 0, result.stderr
    assert (
        "usage:" in result.stdout
        and "--ros-args" in result.stdout
        and "--params-file" in result.stdout
    )


def readme_commands() -> set[str]:
    """The commands the README shows: lines of its code blocks, and `...` spans in its text."""
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"^```\n(.*?)^```", text, flags=re.MULTILINE | re.DOTALL)
    lines = [line.split("#")[0].strip() for block in blocks for line in block.splitlines()]
    lines += re.findall(
        r"`([^`\n]+)`", re.sub(r"^```\n.*?^```", "", text, flags=re.MULTILINE | re.DOTALL)
    )
    patterns = [
        r"lugre-tire [\w-]+",
        r"ros2 run lugre_tire_ros tire_force_node",
        r"ros2 launch lugre_tire_ros \S+",
        r"python scripts/\w+\.py",
        r"python -m benchmarks",
        r"scripts/\w+\.sh",
        r"rosdep install",
        r"colcon build",
        r"make \w+",
    ]
    return {match for line in lines for pattern in patterns for match in re.findall(pattern, line)}


def test_every_readme_command_is_tested():
    commands = readme_commands()
    # the reader works
    assert {"make demo", "lugre-tire replay", "lugre-tire play", "lugre-tire node"} <= commands
    makefile = (ROOT / "Makefile").read_text()
    for command in sorted(commands):
        if command.startswith("make "):
            target = command.split()[1]
            assert target in MAKE_TARGETS, command
            assert MAKE_TARGETS[target] in NOT_A_VERB or MAKE_TARGETS[target] in COVERED, command
            recipe = re.search(rf"^{target}:.*\n\t(.*)", makefile, flags=re.MULTILINE).group(1)
            assert (
                MAKE_TARGETS[target] in NOT_A_VERB or MAKE_TARGETS[target].split()[-1] in recipe
            ), recipe
            continue
        assert command in COVERED, f"README command `{command}` has no test"
        test = COVERED[command]
        if test.startswith("test_") and "::" not in test:
            assert test in globals(), test
        elif "::" in test:
            module, name = test.split("::")
            assert f"def {name}(" in (ROOT / "test" / module).read_text(), test


def test_ci_builds_the_docs():
    assert re.search(r"^make docs$", (ROOT / ".ci" / "run").read_text(), flags=re.MULTILINE)
