"""The bundled bags: regenerated identically, small, with the documented topics and rates."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lugre_tire_ros.api.bundled_bags import (
    BAGS,
    JOINT_STATES_HZ,
    START_NS,
    WHEEL_VELOCITY_HZ,
    generate,
)
from lugre_tire_ros.bag import open_bag

BAGS_DIR = Path(__file__).resolve().parents[1] / "bags"


def contents(path: Path) -> list[tuple[str, int, int, bytes]]:
    return [(m.topic, m.log_time_ns, m.publish_time_ns, m.data) for m in open_bag(path).messages()]


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory) -> Path:
    directory = tmp_path_factory.mktemp("bags")
    generate(directory)
    return directory


@pytest.mark.parametrize("bag", [b.name for b in BAGS])
def test_regenerating_gives_the_committed_messages(bag, regenerated):
    committed = BAGS_DIR / f"{bag}.mcap"
    assert committed.stat().st_size < 1_000_000
    assert contents(regenerated / f"{bag}.mcap") == contents(committed)


@pytest.mark.parametrize("bag", [b.name for b in BAGS])
def test_topics_rates_and_stamps(bag):
    reader = open_bag(BAGS_DIR / f"{bag}.mcap")
    assert {t.name: t.type_name for t in reader.topics()} == {
        "/joint_states": "sensor_msgs/msg/JointState",
        "/wheel_velocity": "geometry_msgs/msg/TwistStamped",
    }
    for topic, rate in (
        ("/joint_states", JOINT_STATES_HZ),
        ("/wheel_velocity", WHEEL_VELOCITY_HZ),
    ):
        messages = list(reader.messages([topic]))
        log_ns = np.array([m.log_time_ns for m in messages])
        assert log_ns[0] >= START_NS and np.all(np.diff(log_ns) > 0)
        assert np.median(np.diff(log_ns)) == pytest.approx(1e9 / rate, abs=0.5e6)
        assert np.abs(np.diff(log_ns) - 1e9 / rate).max() <= 1.0e6  # +/-0.5 ms jitter each
        for message in messages[:20]:
            msg = reader.deserialize(message)
            assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == message.log_time_ns
            if topic == "/joint_states":
                assert list(msg.name) == ["wheel"] and len(msg.velocity) == 1


def test_readme_describes_every_bag():
    text = (BAGS_DIR / "README.md").read_text()
    assert all(f"{b.name}.mcap" in text for b in BAGS)
