"""input_time header: inputs held from their header stamps, input_delay behind the clock, in the
node and in replay alike (doc/inputs.md, "Live is not offline").

The replay tests build bags whose messages are logged with a latency after their stamps (out of
stamp order across topics, and within one) and check that the held times, not the log times,
decide the forces; the node test plays the comma2k19 minute (third-party, read from
../shared/data, skipped when absent) into the node on sim time and checks the node's forces
against replay's, step by step.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from lugre_tire_ros.api.bundled_bags import START_NS
from lugre_tire_ros.api.replay import (
    INPUT_TYPES,
    JOINT_STATES,
    WHEEL_VELOCITY,
    held_log,
    replay,
)
from lugre_tire_ros.bag import BagWriter, cdr
from lugre_tire_ros.estimator import NS, TireForceEstimator, grid_ns
from lugre_tire_ros.inputs import StampQueue, held_time_ns, stamp_ahead_problem
from lugre_tire_ros.params import defaults

MS = 1_000_000
PERIOD_NS = 10 * MS  # the inputs' sample period
SAMPLES = 120
RAV4 = (
    Path(__file__).resolve().parents[1].parent
    / "shared"
    / "data"
    / "comma2k19"
    / "comma2k19_rav4_2018-08-02_seg40"
)


def input_series() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stamps (R,) ns every 10 ms, omega (R,) rad/s and vy (R,) m/s: a braking ramp and a steer."""
    stamps = START_NS + 1_234_567 + PERIOD_NS * np.arange(SAMPLES)
    k = np.arange(SAMPLES)
    omega = np.where(k < 30, 30.0, np.maximum(10.0, 30.0 - 0.5 * (k - 30)))
    vy = 0.02 * np.clip(k - 50, 0, 40)
    return stamps, omega, vy


def write_bag(
    path: Path,
    latency_ns: dict[str, np.ndarray],
    ahead: int | None = None,
    shift_ns: dict[str, np.ndarray] | None = None,
) -> None:
    """Both wheel-mode inputs at input_series' stamps (moved by shift_ns[topic][i], if given),
    each message logged latency_ns[topic][i] after its stamp; ahead: that wheel_velocity
    message's stamp put 1 s after its log time instead."""
    stamps, omega, vy = input_series()
    rows = []
    for topic, latency in latency_ns.items():
        shift = np.zeros(SAMPLES) if shift_ns is None else shift_ns[topic]
        for i, sample_ns in enumerate(stamps.tolist()):
            stamp_ns = sample_ns + int(shift[i])
            header_ns = (
                stamp_ns + NS + int(latency[i])
                if (topic == WHEEL_VELOCITY and i == ahead)
                else stamp_ns
            )
            if topic == JOINT_STATES:
                data = cdr.encode(
                    INPUT_TYPES[topic], [header_ns], joint="wheel", velocity=[[omega[i]]]
                )[0]
            else:
                data = cdr.encode(
                    INPUT_TYPES[topic], [header_ns], "wheel", linear=[[9.0, vy[i], 0.0]]
                )[0]
            rows.append((stamp_ns + int(latency[i]), topic, data.tobytes()))
    with BagWriter(path) as writer:
        for log_ns, topic, data in sorted(rows, key=lambda row: row[0]):
            writer.write(topic, INPUT_TYPES[topic], data, log_ns)


def header_params(**changes) -> dict:
    return dict(defaults(), input_time="header", rate_hz=1000.0, **changes)


def test_a_sample_is_held_from_its_stamp_but_no_earlier_than_input_delay_before_its_arrival():
    assert held_time_ns(100, 110, 20) == 100  # in time: its stamp
    assert held_time_ns(100, 150, 20) == 130  # late: input_delay before its arrival
    np.testing.assert_array_equal(
        held_time_ns(np.array([5, 50]), np.array([10, 100]), 10), [5, 90]
    )
    assert stamp_ahead_problem(200, 100, 100) is None
    assert "s after its receipt" in stamp_ahead_problem(201 + NS, 100, NS // 10)


def test_the_queue_releases_samples_in_held_order_equal_times_in_arrival_order():
    queue = StampQueue()
    for held_ns, value in ((30, "c"), (10, "a"), (30, "d"), (20, "b"), (40, "e")):
        queue.push(held_ns, None, value)
    assert [sample.value for sample in queue.release(30)] == ["a", "b", "c", "d"]
    assert len(queue) == 1 and [sample.value for sample in queue.release(39)] == []


def test_header_stamps_are_read_from_little_and_big_endian_cdr():
    stamps = np.array([START_NS, START_NS + 987_654_321], dtype=np.int64)
    rows = cdr.encode(INPUT_TYPES[WHEEL_VELOCITY], stamps, "wheel", linear=[[1.0, 2.0, 3.0]] * 2)
    big = rows[1].copy()
    big[1] = 0  # CDR_BE, then the stamp in big-endian order
    big[4:8] = np.frombuffer(np.array([stamps[1] // NS], ">i4").tobytes(), np.uint8)
    big[8:12] = np.frombuffer(np.array([stamps[1] % NS], ">u4").tobytes(), np.uint8)
    records = np.concatenate([rows[0], big, np.zeros(5, np.uint8)])
    offsets = np.array([0, rows.shape[1], 2 * rows.shape[1]])
    sizes = np.array([rows.shape[1], rows.shape[1], 5])
    np.testing.assert_array_equal(
        cdr.header_stamps(records, offsets, sizes), [stamps[0], stamps[1], -1]
    )


def test_steps_fall_on_the_clock_grid_whatever_the_start():
    assert grid_ns(1_000_000_001, 1000.0) == 1_001_000_000
    assert grid_ns(1_001_000_000, 1000.0) == 1_001_000_000
    assert grid_ns(10, 300.0) == 3_333_333  # 1 / 300 s, exactly rounded
    estimator = TireForceEstimator(header_params())
    estimator.hold_spin(30.0)
    estimator.hold_velocity(9.0, 0.0)
    estimator.start(START_NS + 1_234_567)
    assert estimator.next_step_ns == START_NS + 2 * MS


def test_replay_holds_inputs_at_their_stamps_whatever_their_latency(tmp_path):
    """Logged 0-15 ms after their stamps (wheel speeds after the velocities of later
    stamps, and out of stamp order among themselves), the inputs give the forces of a bag
    logged at its stamps."""
    rng = np.random.default_rng(7)
    ideal, late = tmp_path / "ideal.mcap", tmp_path / "late.mcap"
    write_bag(ideal, {JOINT_STATES: np.zeros(SAMPLES), WHEEL_VELOCITY: np.zeros(SAMPLES)})
    latency = {
        JOINT_STATES: rng.uniform(0, 15 * MS, SAMPLES),
        WHEEL_VELOCITY: rng.uniform(0, 4 * MS, SAMPLES),
    }
    write_bag(late, latency)
    assert np.any(
        np.diff(input_series()[0] + latency[JOINT_STATES]) < 0
    )  # logged out of stamp order
    params = header_params(input_delay=0.02)
    expected, got = replay(ideal, params), replay(late, params)
    assert got.steps == expected.steps > 1000
    np.testing.assert_array_equal(got.stamps_ns, expected.stamps_ns)
    np.testing.assert_array_equal(got.forces, expected.forces)
    assert not got.warnings and sum(got.dropped.values()) == 0
    assert np.all(got.stamps_ns % MS == 0)  # on the clock's 1 ms grid
    arrival = replay(late, dict(params, input_time="arrival"))
    assert (
        np.abs(arrival.forces[:1000] - expected.forces[:1000]).max() > 50.0
    )  # what the latency does to it
    held = held_log(late, params)  # fit holds them the same way
    np.testing.assert_array_equal(held.stamps_ns, expected.stamps_ns)


def test_replay_holds_a_sample_later_than_input_delay_at_input_delay_before_its_log_time(tmp_path):
    """A late sample is held as the node holds it (input_delay before its receipt), and counted."""
    latency = {JOINT_STATES: np.zeros(SAMPLES), WHEEL_VELOCITY: np.zeros(SAMPLES)}
    latency[JOINT_STATES][60] = 25 * MS  # 25 ms late, against a 20 ms delay
    late, moved = tmp_path / "late.mcap", tmp_path / "moved.mcap"
    write_bag(late, latency)
    params = header_params(input_delay=0.02)
    got = replay(late, params)
    assert got.warnings == [
        "input_time header: 1 /joint_states messages logged more than input_delay after "
        "their stamps, held late"
    ]
    # The same sample stamped (and logged) 5 ms after its stamp gives the same forces.
    zeros = {JOINT_STATES: np.zeros(SAMPLES), WHEEL_VELOCITY: np.zeros(SAMPLES)}
    shift = {JOINT_STATES: np.zeros(SAMPLES), WHEEL_VELOCITY: np.zeros(SAMPLES)}
    shift[JOINT_STATES][60] = 5 * MS
    write_bag(moved, zeros, shift_ns=shift)
    np.testing.assert_array_equal(got.forces, replay(moved, params).forces)


def test_replay_drops_a_sample_stamped_beyond_input_timeout_after_its_log_time(tmp_path):
    bag = tmp_path / "ahead.mcap"
    write_bag(bag, {JOINT_STATES: np.zeros(SAMPLES), WHEEL_VELOCITY: np.zeros(SAMPLES)}, ahead=70)
    got = replay(bag, header_params())
    assert got.dropped == {JOINT_STATES: 0, WHEEL_VELOCITY: 1}
    assert got.inputs == 2 * SAMPLES - 1


@pytest.mark.skipif(not RAV4.exists(), reason="the third-party comma2k19 log is absent")
@pytest.mark.parametrize("steering", ["none", "steering_wheel"])
def test_the_node_on_sim_time_gives_replays_forces_on_the_comma2k19_minute(steering):
    """15 s of a real car's log played with `lugre-tire play --clock 1000` into the node
    (use_sim_time, input_time header): with the stamped inputs (wheel speeds, twist) every step the
    node publishes is one of replay's, bit for bit; the steering-wheel angle (std_msgs/Float64, no
    stamp) is held at its receipt, which under play --clock is the /clock tick before its log time,
    so some of its jumps are held a step early: the node's forces then differ from replay's
    (bounded here; measured figures on doc/inputs.md). 200 Hz, a generous delay and timeout,
    reliable inputs: the test must hold on a loaded machine."""
    from benchmarks.live import live_against_replay

    remaps = ["/vehicle/wheel_speeds:=/joint_states", "/vehicle/twist:=/body_twist"]
    if steering != "none":
        remaps.append("/vehicle/steering_wheel_angle:=/steering_wheel_angle")
    overrides = {
        "input_time": "header",
        "input_delay": "0.2",
        "input_timeout": "1.0",
        "input_qos": "reliable",
        "rate_hz": "200.0",
        "steering_source": steering,
    }
    config = Path(__file__).resolve().parents[1] / "config" / "rav4_2018.yaml"
    body, wheel = live_against_replay(
        RAV4,
        config,
        overrides,
        remaps,
        ["tire_force/body", "tire_force/fl"],
        start_s=20.0,
        duration_s=15.0,
    )
    for row in (body, wheel):
        assert row.offset_ns == 0  # every step of the node's is one of replay's
        assert row.matched >= 0.95 * row.replay_steps  # all but the first and the last input_delay
        if steering == "none":
            np.testing.assert_array_equal(row.max_difference, 0.0)
        else:
            assert np.all(row.rms_ratio < 0.2)
