"""The node on sim time against replay: a bag played with `lugre-tire play --clock` into the node
(`use_sim_time`), its wrenches recorded, and compared step by step with `replay` of the same bag.

    python -m benchmarks.live BAG --params FILE [--remap FROM:=TO ...] [-p NAME:=VALUE ...]
        [--rate R] [--clock HZ] [--topic tire_force/body ...] [--results DIR]

runs it twice, with input_time arrival and header (the other -p as given), and prints per topic the
steps matched and the difference's RMS and maximum over the replay's RMS and peak; with --results
it keeps the table as a dated result, DIR/<date>/live.{csv,md} (make bench's format). Each run has
its own ROS domain, localhost only.
Guide: doc/inputs.md ("Live is not offline").
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .node import private_domain_id, ros_environment, start_process, stop_processes
from .tables import Table, machine

TIMEOUT_S = 120.0  # s: start-up of the node and subscriptions on a loaded machine
DRAIN_S = 2.0  # s of wall time after the player's end, for the node's last steps
CLI = [sys.executable, "-m", "lugre_tire_ros.cli"]


@dataclass(frozen=True)
class TopicComparison:
    """One output topic, node against replay over the node's steps matched to the replay's (count,
    the largest stamp offset), and the difference of (fx, fy, mz) per component as RMS and maximum,
    each over the replay's RMS / peak of it."""

    topic: str
    replay_steps: int
    matched: int
    offset_ns: int
    rms_ratio: np.ndarray  # (3,)
    max_ratio: np.ndarray  # (3,)
    max_difference: np.ndarray  # (3,) N, N, N m


@dataclass(frozen=True)
class Wrenches:
    """The wrenches received on one topic: stamps (T,) ns and (fx, fy, mz) (T, 3)."""

    stamps_ns: np.ndarray
    values: np.ndarray


def recorded_wrenches(
    bag: Path,
    params_file: Path,
    overrides: dict[str, str],
    remaps: list[str],
    topics: list[str],
    rate: float,
    clock_hz: float,
    domain_id: int,
) -> dict[str, Wrenches]:
    """{topic: its wrenches} of the node's while the bag is played into it."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from lugre_tire_ros.ros.node import make_executor

    env = ros_environment(domain_id)
    arguments = [item for name, value in overrides.items() for item in ("-p", f"{name}:={value}")]
    log = tempfile.TemporaryFile("w+")  # the node's log, for the error message (a pipe could fill)
    node = start_process(
        [
            *CLI,
            "node",
            "--ros-args",
            "--params-file",
            str(params_file),
            "-p",
            "use_sim_time:=true",
            *arguments,
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=log,
    )
    received: dict[str, list[bytes]] = {topic: [] for topic in topics}
    previous = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = str(domain_id)
    context = rclpy.Context()
    rclpy.init(args=[], context=context)
    player = None
    try:
        listener = rclpy.create_node("live_vs_replay", context=context)
        executor = make_executor(
            context
        )  # the node's: the C++ events executor, less CPU per message
        executor.add_node(listener)
        qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)

        subscriptions = [
            listener.create_subscription(
                WrenchStamped, "/" + topic, received[topic].append, qos, raw=True
            )
            for topic in topics
        ]  # raw: the CDR bytes, decoded at the end (less CPU while playing)
        deadline = time.monotonic() + TIMEOUT_S
        while not all(subscription.get_publisher_count() for subscription in subscriptions):
            if node.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"the node did not start: {node_log(log)}")
            executor.spin_once(timeout_sec=0.05)
        player = start_process(
            [
                *CLI,
                "play",
                str(bag),
                "--rate",
                f"{rate:g}",
                "--clock",
                f"{clock_hz:g}",
                "--wait-for-subscribers",
                f"{TIMEOUT_S:g}",
                *(["--remap", *remaps] if remaps else []),
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
        )
        while player.poll() is None:
            executor.spin_once(timeout_sec=0.05)
        if player.returncode:
            raise RuntimeError(f"play failed: {player.communicate()[1][-2000:]}")
        drained = time.monotonic() + DRAIN_S
        while time.monotonic() < drained:
            executor.spin_once(timeout_sec=0.05)
    finally:
        stop_processes([process for process in (node, player) if process is not None])
        if os.environ.get("LIVE_NODE_LOG"):
            print(node_log(log, 20000), file=sys.stderr)
        rclpy.try_shutdown(context=context)
        if previous is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = previous
    return {topic: wrenches(messages) for topic, messages in received.items()}


def wrenches(messages: list[bytes]) -> Wrenches:
    """The stamps and (fx, fy, mz) of WrenchStamped messages (CDR bytes)."""
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import deserialize_message

    decoded = [deserialize_message(data, WrenchStamped) for data in messages]
    return Wrenches(
        np.array(
            [msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec for msg in decoded],
            dtype=np.int64,
        ),
        np.array(
            [(msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.z) for msg in decoded],
            dtype=float,
        ).reshape(-1, 3),
    )


def input_bag(
    bag: Path,
    topics: list[str],
    output: Path,
    start_s: float = 0.0,
    duration_s: float | None = None,
) -> Path:
    """A copy of the bag's messages on topics, from start_s after its first message for duration_s
    (s): the player then waits for subscribers of the node's inputs only."""
    from lugre_tire_ros.bag import BagWriter, open_bag

    first_ns = None
    with BagWriter(output) as writer:
        for block in open_bag(bag).blocks():
            if not len(block):
                continue
            first_ns = int(block.log_time_ns[0]) if first_ns is None else first_ns
            begin = first_ns + round(start_s * 1e9)
            keep = np.isin(
                block.topic, [k for k, name in enumerate(block.topics) if name in topics]
            )
            keep &= block.log_time_ns >= begin
            if duration_s is not None:
                keep &= block.log_time_ns < begin + round(duration_s * 1e9)
            if keep.any():
                writer.write_block(block.take(np.flatnonzero(keep)))
    return output


def node_log(log, characters: int = 2000) -> str:
    """The end of the node's log file."""
    log.seek(0)
    return log.read()[-characters:]


def compared(
    topic: str, live: Wrenches, stamps_ns: np.ndarray, forces: np.ndarray
) -> TopicComparison:
    """The node's wrenches against the replay's forces (R, 3) at stamps_ns (R,), each of the node's
    steps at the replay's nearest one (within half a period: input_time arrival steps on the node's
    own phase)."""
    period_ns = int(np.median(np.diff(stamps_ns)))
    nearest = np.clip(np.searchsorted(stamps_ns, live.stamps_ns), 1, len(stamps_ns) - 1)
    nearest -= live.stamps_ns - stamps_ns[nearest - 1] < stamps_ns[nearest] - live.stamps_ns
    offset_ns = np.abs(live.stamps_ns - stamps_ns[nearest])
    matched = offset_ns <= period_ns // 2
    difference = live.values[matched] - forces[nearest[matched]]
    scale_rms, scale_peak = np.sqrt(np.mean(forces**2, axis=0)), np.abs(forces).max(axis=0)
    if not matched.any():
        return TopicComparison(topic, len(stamps_ns), 0, 0, *(np.full(3, np.nan),) * 3)
    largest = np.abs(difference).max(axis=0)
    return TopicComparison(
        topic,
        len(stamps_ns),
        int(matched.sum()),
        int(offset_ns[matched].max()),
        ratio(np.sqrt(np.mean(difference**2, axis=0)), scale_rms),
        ratio(largest, scale_peak),
        largest,
    )


def ratio(difference: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """difference / scale, 0 where both are 0 (a component the log does not excite)."""
    return np.divide(
        difference, scale, out=np.where(difference == 0, 0.0, np.inf), where=scale > 0
    )


def override_value(name: str, text: str):
    """A -p NAME:=VALUE's text as the schema's type of NAME (float, int, else the text)."""
    from lugre_tire_ros.params import SPECS

    kind = SPECS[name].kind
    return float(text) if kind == "float" else int(text) if kind == "int" else text


def live_against_replay(
    bag: Path,
    params_file: Path,
    overrides: dict[str, str],
    remaps: list[str],
    topics: list[str],
    rate: float = 1.0,
    clock_hz: float = 1000.0,
    start_s: float = 0.0,
    duration_s: float | None = None,
    domain_id: int | None = None,
) -> list[TopicComparison]:
    """Play the bag's inputs (the window start_s, duration_s; s) into the node (parameters: the
    file, then overrides) and compare each output topic with replay of the same messages."""
    from lugre_tire_ros.api.params_file import load_params
    from lugre_tire_ros.api.replay import input_topics, parse_remaps, replay
    from lugre_tire_ros.bag import open_bag
    from lugre_tire_ros.inputs import make_estimator, output_topics

    values = {name: override_value(name, text) for name, text in overrides.items()}
    params = load_params(str(params_file), values)
    routes = make_estimator(params)[1]
    with tempfile.TemporaryDirectory() as directory:
        played = input_bag(
            bag,
            list(input_topics(open_bag(bag), parse_remaps(remaps), routes)),
            Path(directory) / "inputs.mcap",
            start_s,
            duration_s,
        )
        result = replay(played, params, None, parse_remaps(remaps))
        live = recorded_wrenches(
            played,
            params_file,
            overrides,
            remaps,
            topics,
            rate,
            clock_hz,
            private_domain_id() if domain_id is None else domain_id,
        )
    names = [topic for topic, _ in output_topics(params)]
    forces = result.forces if result.forces.ndim == 3 else result.forces[:, None, :]
    return [
        compared(topic, live[topic], result.stamps_ns, forces[:, names.index(topic)])
        for topic in topics
    ]


def table(rows: list[tuple[str, TopicComparison]], about: str) -> Table:
    """The comparisons as a result table (about: the bag and how it was played, for its notes)."""
    result = Table(
        "live",
        "The node on sim time against replay (benchmarks.live)",
        [
            "input_time",
            "topic",
            "steps matched",
            "replay steps",
            "stamp offset (ms)",
            "RMS diff / RMS fx",
            "fy",
            "mz",
            "max diff / peak fx",
            "fy",
            "mz",
        ],
        notes=[
            about,
            "Each of the node's steps against replay's nearest (equal stamps with input_time "
            "header: offset 0); differences over replay's RMS and peak of each component.",
        ],
    )
    for mode, row in rows:
        result.rows.append(
            [
                mode,
                row.topic,
                row.matched,
                row.replay_steps,
                row.offset_ns / 1e6,
                *row.rms_ratio.tolist(),
                *row.max_ratio.tolist(),
            ]
        )
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.live", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("bag", type=Path)
    parser.add_argument("--params", type=Path, required=True, metavar="FILE")
    parser.add_argument("--remap", nargs="+", default=[], metavar="FROM:=TO")
    parser.add_argument("-p", dest="overrides", action="append", default=[], metavar="NAME:=VALUE")
    parser.add_argument("--rate", type=float, default=1.0)
    parser.add_argument("--clock", type=float, default=1000.0, metavar="HZ")
    parser.add_argument("--topic", nargs="+", default=["tire_force/body"])
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="S")
    parser.add_argument("--duration", type=float, metavar="S")
    parser.add_argument("--results", type=Path, metavar="DIR")
    args = parser.parse_args(argv)
    overrides = dict(item.split(":=", 1) for item in args.overrides)
    rows = []
    for mode in ("arrival", "header"):
        for row in live_against_replay(
            args.bag,
            args.params,
            {**overrides, "input_time": mode},
            args.remap,
            args.topic,
            args.rate,
            args.clock,
            args.start_offset,
            args.duration,
        ):
            rows.append((mode, row))
    about = (
        f"{args.bag.name}, its inputs played with lugre-tire play --rate {args.rate:g} "
        f"--clock {args.clock:g} into the node (use_sim_time; {args.params.name}, "
        f"{' '.join(args.overrides) or 'no overrides'}); "
        f"load average {os.getloadavg()[0]:.2f} after the runs"
    )
    result = table(rows, about)
    print(result.markdown())
    if args.results is not None:
        print(f"written to {result.write_result(args.results, machine())}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
