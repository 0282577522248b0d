"""`lugre-tire replay`: output bag contents, equivalence with `simulate`, remaps, bad inputs."""

from __future__ import annotations

import math
import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_ros2.decoder import DecoderFactory

from lugre_tire_ros import cli
from lugre_tire_ros.api.replay import JOINT_STATES, WHEEL_VELOCITY, replay
from lugre_tire_ros.api.simulate import simulate
from lugre_tire_ros.api.tables import read_inputs
from lugre_tire_ros.bag import BagWriter, cdr, open_bag
from lugre_tire_ros.estimator import NS
from lugre_tire_ros.inputs import JOINT_STATE, TWIST
from lugre_tire_ros.params import defaults
from third_party import ROSBAG2_TEST_BAGS, needs_rosbag2_test_bags

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "bags" / "lock_and_release.mcap"
THIRD_PARTY = ROSBAG2_TEST_BAGS
PARAMS = {"rate_hz": 500.0}  # half the default rate: the same logic, half the test time


@pytest.fixture(scope="module")
def params_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("params") / "p.yaml"
    path.write_text("lugre_tire:\n  ros__parameters:\n    rate_hz: 500.0\n")
    return path


def run_cli(capsys, *argv) -> tuple[int, str, str]:
    status = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture(scope="module")
def replayed(tmp_path_factory, params_file):
    """The CLI replay of the bundled bag: (output bag, csv, stdout)."""
    directory = tmp_path_factory.mktemp("replay")
    out, csv = directory / "out.mcap", directory / "out.csv"
    with pytest.MonkeyPatch.context() as patch:
        captured = []
        patch.setattr("builtins.print", lambda *a, **k: captured.append(" ".join(map(str, a))))
        status = cli.main(
            ["replay", str(BAG), "-o", str(out), "--csv", str(csv), "--params", str(params_file)]
        )
    assert status == 0
    return out, csv, "\n".join(captured)


def decoded(path: Path):
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [
            (channel.topic, message, ros)
            for _, channel, message, ros in reader.iter_decoded_messages()
        ]


def contents(path: Path) -> list[tuple[str, int, bytes]]:
    return [(m.topic, m.log_time_ns, m.data) for m in open_bag(path).messages()]


def held_inputs(path: Path) -> tuple[int, np.ndarray]:
    """Rows (t - t0 s, omega, vx, vy) at every input message from when both inputs are known."""
    reader, held, rows, t0 = open_bag(path), {}, [], None
    for message in reader.messages([JOINT_STATES, WHEEL_VELOCITY]):
        msg = reader.deserialize(message)
        if message.topic == JOINT_STATES:
            held["omega"] = msg.velocity[list(msg.name).index("wheel")]
        else:
            held["v"] = (msg.twist.linear.x, msg.twist.linear.y)
        if len(held) == 2:
            t0 = message.log_time_ns if t0 is None else t0
            rows.append(((message.log_time_ns - t0) / NS, held["omega"], *held["v"]))
    return t0, np.array(rows)


def test_output_has_every_input_message_and_one_force_per_step(replayed):
    out, csv, summary = replayed
    inputs = [(m.topic, m.log_time_ns, m.data) for m in open_bag(BAG).messages()]
    messages = decoded(out)
    copied = [
        (topic, m.log_time, bytes(m.data)) for topic, m, _ in messages if topic != "/tire_force"
    ]
    assert copied == inputs
    forces = [(m, ros) for topic, m, ros in messages if topic == "/tire_force"]
    table = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert len(forces) == len(table) and f"steps            {len(table)}" in summary
    for (message, ros), (t, fx, fy, mz) in zip(forces, table):
        assert ros.header.stamp.sec * NS + ros.header.stamp.nanosec == message.log_time
        assert message.log_time / NS == pytest.approx(t, abs=1e-6)
        assert (ros.wrench.force.x, ros.wrench.force.y, ros.wrench.torque.z) == (fx, fy, mz)
        assert ros.header.frame_id == defaults()["frame_id"]
    assert "real-time factor" in summary and "peak |fx|" in summary


def test_replay_equals_simulate_on_the_held_inputs(replayed, tmp_path):
    out, _, _ = replayed
    t0, rows = held_inputs(BAG)
    inputs_csv = tmp_path / "inputs.csv"
    np.savetxt(inputs_csv, rows, delimiter=",", fmt="%.17g", header="t,omega,vx,vy", comments="")
    t, expected, _ = simulate({**defaults(), **PARAMS}, read_inputs(inputs_csv))
    forces = [(m.log_time, ros.wrench) for topic, m, ros in decoded(out) if topic == "/tire_force"]
    assert [stamp for stamp, _ in forces] == list(t0 + np.round(t * NS).astype(np.int64))
    got = np.array([(w.force.x, w.force.y, w.torque.z) for _, w in forces])
    scale = np.abs(expected).max(axis=0)
    assert np.all(np.abs(got - expected).max(axis=0) <= 1e-9 * scale)


def renamed_copy(source: Path, target: Path, renames: dict[str, str], extra=()) -> Path:
    """The source bag with topics renamed, plus extra (topic, type, data, log_ns) messages."""
    messages = [
        (renames.get(m.topic, m.topic), m.type_name, m.data, m.log_time_ns)
        for m in open_bag(source).messages()
    ]
    with BagWriter(target) as writer:
        for topic, type_name, data, log_ns in sorted([*messages, *extra], key=lambda m: m[3]):
            writer.write(topic, type_name, data, log_ns)
    return target


def joint_state(stamp_ns: int, name: str, velocity=()) -> bytes:
    return cdr.encode(JOINT_STATE, [stamp_ns], joint=name, velocity=np.reshape(velocity, (1, -1)))[
        0
    ].tobytes()


def twist(stamp_ns: int, vx: float, vy: float) -> bytes:
    return cdr.encode(TWIST, [stamp_ns], "wheel", linear=[[vx, vy, 0.0]])[0].tobytes()


def test_remap_from_in_bag_and_dropped_inputs(tmp_path, capsys, params_file):
    reference = replay(open_bag(BAG), {**defaults(), **PARAMS})
    first = next(iter(open_bag(BAG).messages())).log_time_ns
    bad = [
        (
            "/robot/js",
            "sensor_msgs/msg/JointState",
            joint_state(first + k * 7_000_001, name, v),
            first + k * 7_000_001,
        )
        for k, (name, v) in enumerate(
            [("wheel", [math.nan]), ("other", [1.0]), ("wheel", [])] * 3, start=1
        )
    ]
    bag = renamed_copy(BAG, tmp_path / "renamed.mcap", {JOINT_STATES: "/robot/js"}, bad)
    status, _, err = run_cli(capsys, "replay", bag, "-o", tmp_path / "none.mcap")
    assert (
        status == 2
        and "no input topic /joint_states" in err
        and not (tmp_path / "none.mcap").exists()
    )
    result = replay(
        open_bag(bag), {**defaults(), **PARAMS}, tmp_path / "out.mcap", {"/robot/js": JOINT_STATES}
    )
    assert result.dropped == {"/robot/js": 9, WHEEL_VELOCITY: 0}
    assert np.array_equal(result.stamps_ns, reference.stamps_ns)
    assert np.array_equal(result.forces, reference.forces)
    status, out, err = run_cli(
        capsys,
        "replay",
        bag,
        "-o",
        tmp_path / "cli.mcap",
        "--params",
        params_file,
        "--remap",
        "/robot/js:=/joint_states",
    )
    assert status == 0 and f"steps            {result.steps}" in out


@pytest.mark.parametrize("verb", ["replay", "play"])
def test_a_remap_of_no_bag_topic_is_refused_naming_the_bag_topics(verb, tmp_path, capsys):
    status, out, err = run_cli(
        capsys,
        verb,
        BAG,
        *(["-o", tmp_path / "out.mcap"] if verb == "replay" else []),
        "--remap",
        "/joint_states:=/robot/joint_states",
        "/robot/js:=/joint_states",
    )
    assert status == 2 and err.count("\n") == 1 and "Traceback" not in err
    assert f"{BAG}: --remap /robot/js:=/joint_states: no topic /robot/js in the bag" in err
    assert any(
        f"(topics: {order})" in err
        for order in ("/joint_states, /wheel_velocity", "/wheel_velocity, /joint_states")
    )
    assert not (tmp_path / "out.mcap").exists()


def test_window(tmp_path):
    result = replay(open_bag(BAG), {**defaults(), **PARAMS}, None, start_offset=0.5, duration=0.5)
    assert 0.49 < result.duration < 0.5 and result.steps == pytest.approx(
        0.5 * PARAMS["rate_hz"], abs=3
    )


def mcap_with(
    path: Path, topic: str, type_name: str, encoding: str = "cdr", data: bytes = b"\0\1\0\0"
) -> Path:
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2")
        schema = writer.register_schema(type_name, "ros2msg", b"string data")
        channel = writer.register_channel(topic, encoding, schema)
        writer.add_message(channel, log_time=1, publish_time=1, data=data)
        writer.finish()
    return path


def first_chunk(data: bytes) -> int:
    """Offset of the first Chunk record of MCAP bytes."""
    position = 8
    while data[position] != 0x06:
        position += 9 + struct.unpack_from("<Q", data, position + 1)[0]
    return position


def bad_inputs(tmp: Path) -> dict[str, tuple[Path, str]]:
    """{case: (input, text the error must contain besides the file name)}."""
    good = BAG.read_bytes()
    (tmp / "lfs.mcap").write_text(
        "version https://git-lfs.github.com/spec/v1\noid sha256:00\nsize 1\n"
    )
    (tmp / "table.mcap").write_text("t,omega,vx,vy\n0,1,2,3\n")
    (tmp / "empty.mcap").write_bytes(b"")
    (tmp / "magic_only.mcap").write_bytes(good[:8])
    damaged = bytearray(good)
    damaged[first_chunk(good) + 1000] ^= 0xFF  # inside the compressed records, under the chunk CRC
    (tmp / "bad_crc.mcap").write_bytes(bytes(damaged))
    return {
        "missing": (tmp / "missing.mcap", "no such file"),
        "lfs pointer": (tmp / "lfs.mcap", "Git LFS"),
        "csv": (tmp / "table.mcap", "not an MCAP file"),
        "empty": (tmp / "empty.mcap", "empty"),
        "truncated to the magic": (tmp / "magic_only.mcap", "truncated"),
        "bad crc": (tmp / "bad_crc.mcap", "crc"),
        "no input topics": (
            mcap_with(tmp / "chatter.mcap", "/chatter", "std_msgs/msg/String"),
            "/chatter",
        ),
        "wrong input type": (
            mcap_with(tmp / "wrong.mcap", JOINT_STATES, "std_msgs/msg/String"),
            "expected sensor_msgs/msg/JointState",
        ),
        "unknown encoding": (
            mcap_with(tmp / "json.mcap", JOINT_STATES, "sensor_msgs/msg/JointState", "json"),
            "'json'",
        ),
    }


BAD_CASES = (
    "missing",
    "lfs pointer",
    "csv",
    "empty",
    "truncated to the magic",
    "bad crc",
    "no input topics",
    "wrong input type",
    "unknown encoding",
)


@pytest.mark.parametrize("case", BAD_CASES)
def test_bad_input_is_one_line_exit_2_no_output(case, tmp_path, capsys):
    path, expected = bad_inputs(tmp_path)[case]
    output = tmp_path / "out.mcap"
    status, _, err = run_cli(capsys, "replay", path, "-o", output, "--csv", tmp_path / "out.csv")
    assert status == 2, err
    assert err.count("\n") == 1 and str(path) in err and expected in err and "Traceback" not in err
    assert not output.exists() and not (tmp_path / "out.csv").exists()
    assert not list(tmp_path.glob(".out.mcap*"))  # no temporary file left behind


def test_truncated_bag_is_recovered_with_a_warning(tmp_path, capsys, params_file):
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(BAG.read_bytes()[: BAG.stat().st_size * 2 // 3])
    status, out, err = run_cli(
        capsys, "replay", cut, "-o", tmp_path / "out.mcap", "--params", params_file
    )
    if status == 2:  # cut inside the only chunk: nothing to recover
        assert str(cut) in err and err.count("\n") == 1 and not (tmp_path / "out.mcap").exists()
    else:
        assert (
            status == 0 and err.startswith(f"warning: {cut}: truncated") and err.count("\n") == 1
        )
        assert (tmp_path / "out.mcap").exists()


@pytest.mark.parametrize(
    "damage, warning",
    [
        (
            lambda data: data[:-60],
            "summary missing or truncated; read {count} messages from the data section",
        ),
        (
            lambda data: data[:8] + bytes(range(0xE0, 0xF0)) + data[24:],
            "header record damaged (its profile and library unknown); read on without it",
        ),
    ],
)
def test_damaged_bag_replays_with_one_warning_line(
    damage, warning, tmp_path, capsys, params_file, replayed
):
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(damage(BAG.read_bytes()))
    status, out, err = run_cli(
        capsys, "replay", damaged, "-o", tmp_path / "out.mcap", "--params", params_file
    )
    count = sum(info.message_count for info in open_bag(BAG).topics())
    assert status == 0 and err == f"warning: {damaged}: {warning.format(count=count)}\n"
    assert contents(tmp_path / "out.mcap") == contents(replayed[0])


@needs_rosbag2_test_bags
@pytest.mark.parametrize(
    "name",
    sorted(p.name for p in THIRD_PARTY.iterdir() if p.is_dir() or p.suffix == ".mcap")
    if THIRD_PARTY.is_dir()
    else [],
)
def test_third_party_bags_fail_cleanly(name, tmp_path, capsys):
    status, _, err = run_cli(capsys, "replay", THIRD_PARTY / name, "-o", tmp_path / "out.mcap")
    assert status == 2 and err.count("\n") == 1 and name in err and "Traceback" not in err
    assert "the bag has" in err or "encoding" in err or "schema" in err, err
    assert not (tmp_path / "out.mcap").exists()


def test_bulk_decoding_equals_decoding_each_message(tmp_path, monkeypatch):
    """Inputs at and beyond the node's limits, non-finite, of other layouts: the same values held,
    messages dropped and forces as when every message is decoded and checked one by one."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from lugre_tire_ros.core import MAX_SPEED, spin_limit

    first = next(iter(open_bag(BAG).messages())).log_time_ns
    spin = next(m for m in open_bag(BAG).messages() if m.topic == JOINT_STATES).data
    limit = spin_limit({**defaults(), **PARAMS}["wheel_radius"])  # a surface speed of MAX_SPEED
    spins = [limit, -limit, np.nextafter(limit, np.inf), math.inf, -math.inf, math.nan]
    early = [
        (JOINT_STATES, JOINT_STATE, joint_state(first - 10 + k, "wheel", [w]), first - 10 + k)
        for k, w in enumerate(spins)
    ]  # before the start: held or dropped
    early.append((JOINT_STATES, JOINT_STATE, spin, first - 1))  # what the estimator starts with
    speeds = [np.nextafter(MAX_SPEED, np.inf), -math.inf, math.nan]
    late = [
        (
            WHEEL_VELOCITY,
            TWIST,
            twist(first + k * 10_000_003, *((v, 0.0) if k % 2 else (1.0, v))),
            first + k * 10_000_003,
        )
        for k, v in enumerate(speeds * 2, start=1)
    ]
    other = [
        (
            JOINT_STATES,
            JOINT_STATE,
            serialize_message(JointState(name=["x", "wheel"], velocity=[0.0, 20.0 + k])),
            first + k * 3_000_007,
        )
        for k in range(1, 6)
    ]
    bag = renamed_copy(BAG, tmp_path / "edges.mcap", {}, early + late + other)
    bulk = replay(open_bag(bag), {**defaults(), **PARAMS})
    decode = cdr.decode

    def undecoded(type_name, records, offsets, sizes, pick, width):
        values, _ = decode(type_name, records, offsets, sizes, pick, width)
        return values, np.zeros(len(offsets), dtype=bool)

    monkeypatch.setattr(cdr, "decode", undecoded)
    single = replay(open_bag(bag), {**defaults(), **PARAMS})
    assert bulk.dropped == single.dropped == {JOINT_STATES: 4, WHEEL_VELOCITY: 6}
    assert bulk.inputs == single.inputs and bulk.inputs == bulk.messages - 10
    assert np.array_equal(bulk.stamps_ns, single.stamps_ns) and len(bulk.stamps_ns) > 400
    assert np.array_equal(bulk.forces, single.forces)


def test_output_bag_is_in_log_time_order_in_chunks_that_do_not_overlap(tmp_path):
    from benchmarks.workloads import make_bag

    out = tmp_path / "out.mcap"
    result = replay(make_bag(tmp_path, 6.0), {**defaults(), **PARAMS}, out)
    with out.open("rb") as stream:
        reader = make_reader(stream)
        chunks = sorted(
            reader.get_summary().chunk_indexes, key=lambda index: index.chunk_start_offset
        )
        in_file_order = [
            (channel.topic, message.log_time)
            for _, channel, message in reader.iter_messages(log_time_order=False)
        ]
    log_times = [log_time for _, log_time in in_file_order]
    assert log_times == sorted(log_times) and len(log_times) == result.messages + result.steps
    assert sum(topic == "/tire_force" for topic, _ in in_file_order) == result.steps > 2900
    assert (
        all(a.message_end_time <= b.message_start_time for a, b in zip(chunks, chunks[1:]))
        and len(chunks) > 1
    )


def test_decimate_writes_every_nth_step_to_bag_and_csv(replayed, tmp_path, capsys, params_file):
    out, csv, _ = replayed
    status, stdout, _ = run_cli(
        capsys,
        "replay",
        BAG,
        "-o",
        tmp_path / "out.mcap",
        "--csv",
        tmp_path / "out.csv",
        "--params",
        params_file,
        "--decimate",
        "10",
    )
    full = np.loadtxt(csv, delimiter=",", skiprows=1)
    every_tenth = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    assert (
        status == 0
        and np.array_equal(every_tenth, full[::10])
        and f"steps            {len(full)}" in stdout
    )
    forces = [
        (m.log_time, ros.wrench.force.x)
        for topic, m, ros in decoded(tmp_path / "out.mcap")
        if topic == "/tire_force"
    ]
    assert np.allclose([stamp / NS for stamp, _ in forces], every_tenth[:, 0], rtol=0, atol=1e-6)
    assert [fx for _, fx in forces] == every_tenth[:, 1].tolist()
    result = replay(BAG, {**defaults(), **PARAMS, "publish_decimation": 10})
    assert np.array_equal(result.forces, full[::10, 1:]) and result.steps == len(full)


def test_phases_split_the_wall_and_cpu_time(tmp_path):
    result = replay(open_bag(BAG), {**defaults(), **PARAMS}, tmp_path / "out.mcap")
    phases = result.phases
    assert 0 < phases.model <= phases.step and 0 < phases.total <= result.wall
    assert set(phases.cpu) == {"read", "deserialize", "step", "model", "serialize", "write"}
    assert 0 < phases.cpu["model"] <= phases.cpu["step"] and all(
        value >= 0 for value in phases.cpu.values()
    )


TIRE_FORCES = [
    "/tire_force",
    *(f"/tire_force/{name}" for name in ("fl", "fr", "rl", "rr", "body")),
]


def vehicle_messages(seconds: float = 1.5) -> list[tuple[str, str, bytes, int]]:
    """Four wheel speeds at 100 Hz, the body twist at 50 Hz and the steering-wheel angle at 20 Hz,
    of a car braking in a turn: (topic, type, CDR, log time)."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    first, messages = 1_700_000_000 * NS, []
    for k in range(int(seconds * 100)):
        t = k / 100
        speeds = [(20.0 - 4.0 * t) / 0.3 * (1 + 0.01 * wheel) for wheel in range(4)]
        state = JointState(name=["wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"], velocity=speeds)
        messages.append(
            ("/joint_states", JOINT_STATE, serialize_message(state), first + k * 10_000_000 + 3)
        )
        if k % 2 == 0:
            messages.append(
                (
                    "/body_twist",
                    TWIST,
                    cdr.encode(
                        TWIST,
                        [first],
                        "base_link",
                        linear=[[20.0 - 4 * t, 0.2, 0]],
                        angular=[[0, 0, 0.1]],
                    )[0].tobytes(),
                    first + k * 10_000_000,
                )
            )
        if k % 5 == 0:
            messages.append(
                (
                    "/steering_wheel_angle",
                    "std_msgs/msg/Float64",
                    serialize_message(Float64(data=0.5 * t)),
                    first + k * 10_000_000 + 7,
                )
            )
    return sorted(messages, key=lambda message: message[3])


def wheel_messages(
    seconds: float = 1.5, velocity_s: float | None = None
) -> list[tuple[str, str, bytes, int]]:
    """The wheel's spin at 100 Hz and its velocity at 25 Hz (for the first velocity_s s only, if
    given), both varying, at unrelated offsets: (topic, type, CDR, log time)."""
    first, messages = 1_700_000_000 * NS, []
    for k in range(int(seconds * 100)):
        t = k / 100
        messages.append(
            (
                JOINT_STATES,
                JOINT_STATE,
                joint_state(0, "wheel", [(20.0 - 5.0 * t + 2.0 * np.sin(7 * t)) / 0.3]),
                first + k * 10_000_000 + 3,
            )
        )
    for k in range(int((velocity_s or seconds) * 25)):
        t = k / 25
        messages.append(
            (
                WHEEL_VELOCITY,
                TWIST,
                twist(0, 20.0 - 5.0 * t, 0.5 * np.sin(3 * t)),
                first + k * 40_000_000 + 11,
            )
        )
    return sorted(messages, key=lambda message: message[3])


@pytest.mark.parametrize(
    "mode, hold",
    [
        ("wheel", "zoh"),
        ("wheel", "linear"),
        ("vehicle", "zoh"),
        ("vehicle", "linear"),
        ("dropout", "linear"),
    ],
)
def test_streaming_does_not_depend_on_where_the_blocks_end(mode, hold, tmp_path):
    """The same bag in chunks of 2 kB (streamed in many blocks) and of 1 MB (one block): the same
    steps, inputs copied and forces (to 1e-12 of the peaks). With input_hold linear the steps after
    an input's latest sample in a block wait for its next sample, as in one run, or, once that is
    over LinearHold.MAX_GAP_NS late (dropout: the velocity stops after 0.5 of 3 s), are held."""
    params = {
        **defaults(),
        **PARAMS,
        "mode": "vehicle" if mode == "vehicle" else "wheel",
        "input_hold": hold,
    }
    messages = {
        "wheel": wheel_messages,
        "vehicle": vehicle_messages,
        "dropout": lambda: wheel_messages(3.0, velocity_s=0.5),
    }[mode]()
    results, outputs = [], []
    for chunk_size in (2000, 1 << 20):
        bag = tmp_path / f"in_{chunk_size}.mcap"
        with BagWriter(bag, chunk_size=chunk_size) as writer:
            for topic, type_name, data, log_ns in messages:
                writer.write(topic, type_name, data, log_ns)
        outputs.append(tmp_path / f"out_{chunk_size}.mcap")
        results.append(replay(bag, params, outputs[-1]))
    small, large = results
    assert len(list(open_bag(tmp_path / "in_2000.mcap").blocks())) > 8
    assert len(list(open_bag(tmp_path / f"in_{1 << 20}.mcap").blocks())) == 1
    assert small.steps == large.steps > 0.9 * PARAMS["rate_hz"] * 1.4 and np.array_equal(
        small.stamps_ns, large.stamps_ns
    )
    scale = np.abs(large.forces).reshape(-1, 3).max(axis=0)
    assert np.all(np.abs(small.forces - large.forces) <= 1e-12 * scale) and np.all(
        np.isfinite(small.forces)
    )
    small_out, large_out = contents(outputs[0]), contents(outputs[1])
    assert [m for m in small_out if m[0] not in TIRE_FORCES] == [
        m for m in large_out if m[0] not in TIRE_FORCES
    ]
    assert [m[:2] for m in small_out] == [m[:2] for m in large_out]


def test_linear_hold_interpolates_each_input_to_its_next_sample(tmp_path):
    """Wheel mode, input_hold linear, the bag in many blocks: at every step each input is on the
    line between its samples around the step (from the value held at the start), not held after a
    block's last sample: the forces are those of the inputs interpolated so, held at each step."""
    from lugre_tire_ros.estimator import TireForceEstimator

    bag = tmp_path / "in.mcap"
    with BagWriter(bag, chunk_size=2000) as writer:
        for topic, type_name, data, log_ns in wheel_messages():
            writer.write(topic, type_name, data, log_ns)
    params = {**defaults(), **PARAMS, "input_hold": "linear"}
    result = replay(bag, params)
    reader, samples = open_bag(bag), {JOINT_STATES: [], WHEEL_VELOCITY: []}
    for message in reader.messages():
        msg = reader.deserialize(message)
        values = (
            [msg.velocity[0]]
            if message.topic == JOINT_STATES
            else [msg.twist.linear.x, msg.twist.linear.y]
        )
        samples[message.topic].append((message.log_time_ns, values))
    start = max(samples[JOINT_STATES][0][0], samples[WHEEL_VELOCITY][0][0])  # both inputs known
    steps = result.stamps_ns
    assert steps[0] == start and len(steps) > 700 and len(list(reader.blocks())) > 8
    columns = []
    for topic in (JOINT_STATES, WHEEL_VELOCITY):
        held = [values for log_ns, values in samples[topic] if log_ns <= start][-1]
        knots = [(start, held)] + [
            (log_ns, values) for log_ns, values in samples[topic] if log_ns > start
        ]
        times = np.array([log_ns - start for log_ns, _ in knots], dtype=float)
        columns += [
            np.interp((steps - start).astype(float), times, [values[j] for _, values in knots])
            for j in range(len(held))
        ]
    expected = TireForceEstimator({**params, "input_hold": "zoh"}).run_series(steps, *columns)[1][
        :, 0
    ]
    scale = np.abs(expected).max(axis=0)
    assert np.all(np.abs(result.forces - expected) <= 1e-9 * scale)
