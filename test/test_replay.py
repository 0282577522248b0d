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
from lugre_tire_ros.api import cdr
from lugre_tire_ros.api.replay import JOINT_STATES, WHEEL_VELOCITY, replay
from lugre_tire_ros.api.simulate import simulate
from lugre_tire_ros.api.tables import read_inputs
from lugre_tire_ros.bag import BagWriter, open_bag
from lugre_tire_ros.estimator import NS
from lugre_tire_ros.params import defaults

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "bags" / "lock_and_release.mcap"
THIRD_PARTY = ROOT.parent / "shared" / "data" / "rosbag2"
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
        status = cli.main(["replay", str(BAG), "-o", str(out), "--csv", str(csv), "--params", str(params_file)])
    assert status == 0
    return out, csv, "\n".join(captured)


def decoded(path: Path):
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [(channel.topic, message, ros) for _, channel, message, ros in reader.iter_decoded_messages()]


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
    copied = [(topic, m.log_time, bytes(m.data)) for topic, m, _ in messages if topic != "/tire_force"]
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
    messages = [(renames.get(m.topic, m.topic), m.type_name, m.data, m.log_time_ns)
                for m in open_bag(source).messages()]
    with BagWriter(target) as writer:
        for topic, type_name, data, log_ns in sorted([*messages, *extra], key=lambda m: m[3]):
            writer.write(topic, type_name, data, log_ns)
    return target


def test_remap_and_dropped_inputs(tmp_path):
    reference = replay(open_bag(BAG), {**defaults(), **PARAMS})
    first = next(iter(open_bag(BAG).messages())).log_time_ns
    bad = [("/robot/js", "sensor_msgs/msg/JointState", cdr.joint_state(first + k * 7_000_001, names, velocity=v),
            first + k * 7_000_001) for k, (names, v) in enumerate(
                [(["wheel"], [math.nan]), (["other"], [1.0]), (["wheel"], [])] * 3, start=1)]
    bag = renamed_copy(BAG, tmp_path / "renamed.mcap", {JOINT_STATES: "/robot/js"}, bad)
    status = cli.main(["replay", str(bag), "-o", str(tmp_path / "none.mcap")])
    assert status == 2 and not (tmp_path / "none.mcap").exists()
    result = replay(open_bag(bag), {**defaults(), **PARAMS}, tmp_path / "out.mcap", {JOINT_STATES: "/robot/js"})
    assert result.dropped == {"/robot/js": 9, WHEEL_VELOCITY: 0}
    assert np.array_equal(result.stamps_ns, reference.stamps_ns)
    assert np.array_equal(result.forces, reference.forces)


def test_window(tmp_path):
    result = replay(open_bag(BAG), {**defaults(), **PARAMS}, None, start_offset=0.5, duration=0.5)
    assert 0.49 < result.duration < 0.5 and result.steps == pytest.approx(0.5 * PARAMS["rate_hz"], abs=3)


def mcap_with(path: Path, topic: str, type_name: str, encoding: str = "cdr", data: bytes = b"\0\1\0\0") -> Path:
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
    (tmp / "lfs.mcap").write_text("version https://git-lfs.github.com/spec/v1\noid sha256:00\nsize 1\n")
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
        "no input topics": (mcap_with(tmp / "chatter.mcap", "/chatter", "std_msgs/msg/String"), "/chatter"),
        "wrong input type": (mcap_with(tmp / "wrong.mcap", JOINT_STATES, "std_msgs/msg/String"),
                             "expected sensor_msgs/msg/JointState"),
        "unknown encoding": (mcap_with(tmp / "json.mcap", JOINT_STATES, "sensor_msgs/msg/JointState", "json"),
                             "'json'"),
    }


BAD_CASES = ("missing", "lfs pointer", "csv", "empty", "truncated to the magic", "bad crc", "no input topics",
             "wrong input type", "unknown encoding")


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
    status, out, err = run_cli(capsys, "replay", cut, "-o", tmp_path / "out.mcap", "--params", params_file)
    if status == 2:  # cut inside the only chunk: nothing to recover
        assert str(cut) in err and err.count("\n") == 1 and not (tmp_path / "out.mcap").exists()
    else:
        assert status == 0 and "truncated" in out and (tmp_path / "out.mcap").exists()


@pytest.mark.skipif(not THIRD_PARTY.is_dir(), reason=f"{THIRD_PARTY} is absent")
@pytest.mark.parametrize("name", sorted(p.name for p in THIRD_PARTY.iterdir() if p.is_dir() or p.suffix == ".mcap")
                         if THIRD_PARTY.is_dir() else [])
def test_third_party_bags_fail_cleanly(name, tmp_path, capsys):
    status, _, err = run_cli(capsys, "replay", THIRD_PARTY / name, "-o", tmp_path / "out.mcap")
    assert status == 2 and err.count("\n") == 1 and name in err and "Traceback" not in err
    assert "the bag has" in err or "encoding" in err or "schema" in err, err
    assert not (tmp_path / "out.mcap").exists()


@pytest.mark.parametrize("names, position, velocity, effort, frame_id", [
    (["wheel"], [], [3.5], [], ""), (["a", "bcd"], [1.0, 2.0], [3.0, 4.0], [5.0, 6.0], "xy"),
    ([], [], [], [], "q"), (["ab"], [], [], [1.0], ""), (["w"], [1.0], [2.0], [], "abcdefg")])
def test_cdr_joint_state_agrees_with_rclpy(names, position, velocity, effort, frame_id):
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    msg = JointState(name=names, position=position, velocity=velocity, effort=effort)
    msg.header.frame_id, msg.header.stamp.sec, msg.header.stamp.nanosec = frame_id, 1_700_000_000, 123
    data = cdr.joint_state(1_700_000_000 * NS + 123, names, position, velocity, effort, frame_id)
    assert deserialize_message(data, JointState) == msg
    assert cdr.read_joint_state(serialize_message(msg)) == (names, tuple(velocity))


@pytest.mark.parametrize("frame_id", ["", "w", "wheel", "wheel_fl", "abcdefghijk"])
def test_cdr_stamped_six_agrees_with_rclpy(frame_id):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import deserialize_message, serialize_message

    from lugre_tire_ros.ros.messages import stamp

    msg = WrenchStamped()              # as a node publishing message objects would fill it
    msg.header.stamp = stamp(1_700_000_000 * NS + 5)
    msg.header.frame_id = frame_id
    msg.wrench.force.x, msg.wrench.force.y, msg.wrench.torque.z = 1.5, -2.0, 0.25
    data = cdr.stamped_six(1_700_000_000 * NS + 5, frame_id, (1.5, -2.0, 0.0, 0.0, 0.0, 0.25))
    assert deserialize_message(data, WrenchStamped) == msg
    assert cdr.read_stamped_six(serialize_message(msg)) == (1.5, -2.0, 0.0, 0.0, 0.0, 0.25)


def test_malformed_cdr_is_rejected():
    with pytest.raises(ValueError):
        cdr.read_joint_state(b"\x00\x01\x00\x00\x01")
    with pytest.raises(ValueError):
        cdr.read_stamped_six(b"\x00\x00\x00\x00" + bytes(64))  # big endian: left to rclpy


# --- bulk decoding: the same values and decisions as decoding one by one -------------------


def cdr_rows(messages: list[bytes]):
    """(records, offsets, sizes) of messages laid one after the other with 31-byte gaps (as in
    MCAP message records)."""
    records, offsets = bytearray(), []
    for data in messages:
        records += bytes(31)
        offsets.append(len(records))
        records += data
    return (np.frombuffer(bytes(records), dtype=np.uint8), np.array(offsets, dtype=np.int64),
            np.array([len(data) for data in messages], dtype=np.int64))


def test_bulk_joint_velocities_read_what_read_joint_state_reads():
    messages = [cdr.joint_state(NS + k, ["wheel"], velocity=[1.5 * k]) for k in range(5)]      # one layout
    messages += [cdr.joint_state(7, ["a", "wheel"], position=[1.0, 2.0], velocity=[3.0, -4.0]),
                 cdr.joint_state(8, ["other"], velocity=[1.0]),                               # no joint
                 cdr.joint_state(9, ["wheel"], velocity=[]),                                  # no velocity
                 cdr.joint_state(10, ["wheel"], velocity=[2.5], frame_id="abcdefghij"),      # other size
                 cdr.joint_state(10, ["wheel"], velocity=[2.5], frame_id="x"),               # same size, unlike
                 cdr.joint_state(11, ["wheek"], velocity=[1.0]),                              # same size, no joint
                 b"\x00\x01\x00\x00\x01"]                                                       # malformed
    velocity, read = cdr.joint_velocities(*cdr_rows(messages), "wheel")
    assert len({len(m) for m in messages[:5] + messages[9:11]}) == 1  # the first layout's size
    assert read.tolist() == [True] * 5 + [True, False, False, True, False, False, False]
    assert velocity[read].tolist() == [0.0, 1.5, 3.0, 4.5, 6.0, -4.0, 2.5]


def test_bulk_stamped_six_values_read_what_read_stamped_six_reads():
    messages = [cdr.stamped_six(NS * k, "wheel", (k, -k, 0.5, 0.0, 0.0, 2.0 * k)) for k in range(4)]
    messages += [cdr.stamped_six(3, "", (9.0, 8.0, 7.0, 6.0, 5.0, 4.0)), b"\x00\x00\x00\x00" + bytes(64)]
    values, read = cdr.stamped_six_values(*cdr_rows(messages))
    assert read.tolist() == [True] * 5 + [False]
    assert [tuple(row) for row in values[read]] == [cdr.read_stamped_six(m) for m in messages[:5]]


def test_stamped_six_rows_are_stamped_six():
    stamps = np.array([0, 5, 1_700_000_000 * NS + 123_456_789])
    values = np.arange(18.0).reshape(3, 6) - 7.25
    for frame_id in ("", "w", "wheel", "wheel_fl_extra"):
        rows = cdr.stamped_six_rows(stamps, frame_id, values)
        assert [row.tobytes() for row in rows] == [cdr.stamped_six(int(t), frame_id, v) for t, v in zip(stamps, values)]


def test_bulk_decoding_equals_decoding_each_message(tmp_path, monkeypatch):
    """Inputs at and beyond the node's limits, non-finite, of other layouts: the same values held,
    messages dropped and forces as when every message is decoded and checked one by one."""
    from lugre_tire_ros.api import replay as replay_module
    from lugre_tire_ros.ros.messages import MAX_SPEED, MAX_SPIN

    first = next(iter(open_bag(BAG).messages())).log_time_ns
    spin = next(m for m in open_bag(BAG).messages() if m.topic == JOINT_STATES).data
    spins = [MAX_SPIN, -MAX_SPIN, np.nextafter(MAX_SPIN, np.inf), math.inf, -math.inf, math.nan]
    early = [(JOINT_STATES, "sensor_msgs/msg/JointState", cdr.joint_state(first - 10 + k, ["wheel"], velocity=[w]),
              first - 10 + k) for k, w in enumerate(spins)]        # before the start: held or dropped
    early.append((JOINT_STATES, "sensor_msgs/msg/JointState", spin, first - 1))   # what the estimator starts with
    speeds = [np.nextafter(MAX_SPEED, np.inf), -math.inf, math.nan]
    late = [(WHEEL_VELOCITY, "geometry_msgs/msg/TwistStamped", cdr.stamped_six(first + k * 10_000_003, "wheel",
             (v, 0.0, 0, 0, 0, 0) if k % 2 else (1.0, v, 0, 0, 0, 0)), first + k * 10_000_003)
            for k, v in enumerate(speeds * 2, start=1)]
    other = [(JOINT_STATES, "sensor_msgs/msg/JointState", cdr.joint_state(first + k * 3_000_007, ["x", "wheel"],
              velocity=[0.0, 20.0 + k]), first + k * 3_000_007) for k in range(1, 6)]
    bag = renamed_copy(BAG, tmp_path / "edges.mcap", {}, early + late + other)
    bulk = replay(open_bag(bag), {**defaults(), **PARAMS})

    def unread(records, offsets, sizes, *args):
        values, read = original[len(args)](records, offsets, sizes, *args)
        return values, np.zeros_like(read)

    original = {1: cdr.joint_velocities, 0: cdr.stamped_six_values}
    monkeypatch.setattr(replay_module, "joint_velocities", unread)
    monkeypatch.setattr(replay_module, "stamped_six_values", unread)
    single = replay(open_bag(bag), {**defaults(), **PARAMS})
    assert bulk.dropped == single.dropped == {JOINT_STATES: 4, WHEEL_VELOCITY: 6}
    assert bulk.inputs == single.inputs and bulk.inputs == bulk.messages - 10
    assert np.array_equal(bulk.stamps_ns, single.stamps_ns) and len(bulk.stamps_ns) > 400
    assert np.array_equal(bulk.forces, single.forces)


def test_phases_split_the_wall_and_cpu_time(tmp_path):
    result = replay(open_bag(BAG), {**defaults(), **PARAMS}, tmp_path / "out.mcap")
    phases = result.phases
    assert 0 < phases.model <= phases.step and 0 < phases.total <= result.wall
    assert set(phases.cpu) == {"read", "deserialize", "step", "model", "serialize", "write"}
    assert 0 < phases.cpu["model"] <= phases.cpu["step"] and all(value >= 0 for value in phases.cpu.values())
