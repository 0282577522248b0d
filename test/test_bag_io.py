"""Bag I/O on bags written here: roundtrip, rosbag2 compatibility, split bags and damaged files."""

from __future__ import annotations

import heapq
import re
import struct
from pathlib import Path

import pytest
import yaml
from ament_index_python.packages import get_package_share_directory
from geometry_msgs.msg import TwistStamped, WrenchStamped
from hypothesis import given, settings, strategies as st
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk
from mcap_ros2.decoder import DecoderFactory
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState

from lugre_tire_ros.bag import (
    BagError,
    BagMessage,
    BagReader,
    BagWriter,
    message_class,
    message_definition,
    normalize_type_name,
    open_bag,
)
from lugre_tire_ros.bag.typesupport import type_hash
from lugre_tire_ros.bag.writer import OFFERED_QOS_PROFILES

T0 = 1_700_000_000_000_000_000
WHEELS = ["wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"]
TYPES = {
    "/wheel_states": "sensor_msgs/msg/JointState",
    "/vehicle/twist": "geometry_msgs/msg/TwistStamped",
    "/tire/wrench": "geometry_msgs/msg/WrenchStamped",
}


def _stamp(message, log_time_ns):
    message.header.stamp.sec, message.header.stamp.nanosec = divmod(log_time_ns, 10**9)
    return message


def sample_records(n: int = 40) -> list[tuple[str, object, int]]:
    """(topic, message, log time) of three topics, written topic after topic, not in time order."""
    records = []
    for i in range(n):
        t = T0 + i * 10_000_000
        state = _stamp(JointState(name=WHEELS), t)
        state.velocity = [30.0 + i + 0.25 * k for k in range(4)]
        state.position = [0.1 * i * (k + 1) for k in range(4)]
        records.append(("/wheel_states", state, t))
    for i in range(n // 2):
        t = T0 + i * 20_000_000 + 5_000_000
        twist = _stamp(TwistStamped(), t)
        twist.twist.linear.x, twist.twist.angular.z = 9.0 + 0.5 * i, -0.01 * i
        records.append(("/vehicle/twist", twist, t))
    for i in range(n):
        t = T0 + i * 10_000_000 + 2_000_000
        wrench = _stamp(WrenchStamped(), t)
        wrench.wrench.force.x, wrench.wrench.force.z = 100.0 * i, -4000.0 - i
        wrench.wrench.torque.z = 0.5 * i
        records.append(("/tire/wrench", wrench, t))
    return records


def write_bag(path: Path, records, **options) -> Path:
    with BagWriter(path, **options) as writer:
        for topic, message, log_time_ns in records:
            writer.write_message(topic, message, log_time_ns)
    return path


def by_log_time(records):
    return sorted(records, key=lambda record: record[2])


@pytest.fixture(scope="module")
def records():
    return sample_records()


@pytest.fixture(scope="module")
def bag(tmp_path_factory, records) -> Path:
    """A small zstd bag of many chunks."""
    return write_bag(tmp_path_factory.mktemp("bag") / "sample.mcap", records, chunk_size=1024)


def summary_of(path: Path):
    with path.open("rb") as stream:
        return make_reader(stream).get_summary()


# --- roundtrip ------------------------------------------------------------------------------


def test_roundtrip_values_order_and_counts(bag, records):
    reader = open_bag(bag)
    messages = list(reader.messages())
    expected = by_log_time(records)
    assert len(messages) == len(records) == 100
    assert [m.log_time_ns for m in messages] == [t for _, _, t in expected]
    assert [m.topic for m in messages] == [topic for topic, _, _ in expected]
    assert [reader.deserialize(m) for m in messages] == [message for _, message, _ in expected]
    assert all(m.publish_time_ns == m.log_time_ns for m in messages)
    for topic in TYPES:
        assert [m.sequence for m in messages if m.topic == topic] == list(
            range(sum(1 for r in records if r[0] == topic))
        )
    assert reader.warnings == []


def test_topics_list_types_counts_and_qos(bag):
    topics = {topic.name: topic for topic in BagReader(bag).topics()}
    assert {name: t.type_name for name, t in topics.items()} == TYPES
    assert {name: t.message_count for name, t in topics.items()} == {
        "/wheel_states": 40,
        "/vehicle/twist": 20,
        "/tire/wrench": 40,
    }
    for topic in topics.values():
        assert (topic.message_encoding, topic.schema_encoding) == ("cdr", "ros2msg")
        assert topic.offered_qos_profiles == OFFERED_QOS_PROFILES
        (profile,) = yaml.safe_load(topic.offered_qos_profiles)
        assert profile["history"] == "keep_last" and profile["reliability"] == "reliable"
        assert profile["deadline"] == {"sec": 9223372036, "nsec": 854775807}


def test_topic_and_time_filters(bag, records):
    reader = BagReader(bag)
    start, end = T0 + 100_000_000, T0 + 200_000_000
    topics = ["/wheel_states", "/vehicle/twist"]
    window = list(reader.messages(topics=topics, start_ns=start, end_ns=end))
    expected = [r for r in by_log_time(records) if r[0] in topics and start <= r[2] < end]
    assert len(window) == len(expected) == 15
    assert [(m.topic, m.log_time_ns) for m in window] == [(r[0], r[2]) for r in expected]
    assert [m.topic for m in reader.messages(topics="/vehicle/twist")] == ["/vehicle/twist"] * 20


def test_output_is_rosbag2_mcap_and_decodes_with_mcap_ros2(bag, records):
    with bag.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        decoded = list(reader.iter_decoded_messages())
    assert header.profile == "ros2" and header.library.startswith("lugre_tire_ros")
    assert {s.name: s.encoding for s in summary.schemas.values()} == {
        name: "ros2msg" for name in TYPES.values()
    }
    for schema in summary.schemas.values():
        assert schema.data.decode() == message_definition(schema.name)
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert channel.metadata == {
            "offered_qos_profiles": OFFERED_QOS_PROFILES,
            "topic_type_hash": type_hash(summary.schemas[channel.schema_id].name),
        }
        assert re.fullmatch("RIHS01_[0-9a-f]{64}", channel.metadata["topic_type_hash"])
    assert {index.compression for index in summary.chunk_indexes} == {"zstd"}
    assert len(summary.chunk_indexes) > 5
    expected = by_log_time(records)
    assert len(decoded) == 100
    for item, (topic, message, log_time) in zip(decoded, expected):
        assert (item.channel.topic, item.message.log_time) == (topic, log_time)
    states = [item.decoded_message for item in decoded if item.channel.topic == "/wheel_states"]
    assert states[7].name == WHEELS
    assert states[7].velocity == [37.0, 37.25, 37.5, 37.75]
    wrenches = [item.decoded_message for item in decoded if item.channel.topic == "/tire/wrench"]
    assert wrenches[3].wrench.force.z == -4003.0
    assert (wrenches[3].header.stamp.sec, wrenches[3].header.stamp.nanosec) == divmod(
        T0 + 32_000_000, 10**9
    )


def test_rosbag2_metadata_record(bag):
    with bag.open("rb") as stream:
        records = list(make_reader(stream).iter_metadata())
    assert [record.name for record in records] == ["rosbag2"]
    assert list(records[0].metadata) == ["serialized_metadata"]
    info = yaml.safe_load(records[0].metadata["serialized_metadata"])
    first, last = T0, T0 + 39 * 10_000_000 + 2_000_000
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["message_count"] == 100
    assert info["starting_time"] == {"nanoseconds_since_epoch": first}
    assert info["duration"] == {"nanoseconds": last - first}
    assert info["relative_file_paths"] == ["sample.mcap"]
    assert info["files"] == [
        {
            "path": "sample.mcap",
            "starting_time": {"nanoseconds_since_epoch": first},
            "duration": {"nanoseconds": last - first},
            "message_count": 100,
        }
    ]
    assert (info["compression_format"], info["compression_mode"]) == ("", "")
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert {name: t["message_count"] for name, t in topics.items()} == {
        "/wheel_states": 40,
        "/vehicle/twist": 20,
        "/tire/wrench": 40,
    }
    for name, topic in topics.items():
        metadata = topic["topic_metadata"]
        assert (metadata["type"], metadata["serialization_format"]) == (TYPES[name], "cdr")
        assert metadata["offered_qos_profiles"] == yaml.safe_load(OFFERED_QOS_PROFILES)
        assert metadata["type_description_hash"] == type_hash(TYPES[name]) != ""


@pytest.mark.parametrize("compression, chunk_compression", [("lz4", "lz4"), ("none", "")])
def test_other_chunk_compressions(tmp_path, records, compression, chunk_compression):
    path = write_bag(tmp_path / "c.mcap", records, compression=compression, chunk_size=2048)
    assert {i.compression for i in summary_of(path).chunk_indexes} == {chunk_compression}
    reader = BagReader(path)
    assert [reader.deserialize(m) for m in reader.messages()] == [
        message for _, message, _ in by_log_time(records)
    ]


def test_empty_bag(tmp_path):
    path = tmp_path / "empty.mcap"
    BagWriter(path).close()
    reader = BagReader(path)
    assert (reader.topics(), list(reader.messages()), reader.warnings) == ([], [], [])
    with path.open("rb") as stream:
        (record,) = make_reader(stream).iter_metadata()
    info = yaml.safe_load(record.metadata["serialized_metadata"])
    assert info["message_count"] == 0 and info["topics_with_message_count"] == []
    assert info["starting_time"] == {"nanoseconds_since_epoch": 2**63 - 1}


def test_raw_write_with_publish_time_and_short_type_name(tmp_path):
    state = JointState(name=["a"], velocity=[1.5])
    with BagWriter(tmp_path / "raw.mcap") as writer:
        data = serialize_message(state)
        writer.write("/js", "sensor_msgs/JointState", data, 2_000, publish_time_ns=1_500)
    reader = BagReader(tmp_path / "raw.mcap")
    (message,) = reader.messages()
    assert message == BagMessage("/js", "sensor_msgs/msg/JointState", 2_000, 1_500, data, 0)
    assert reader.deserialize(message) == state


# --- writer: atomic output and errors --------------------------------------------------------


def test_exception_inside_with_leaves_no_file(tmp_path, records):
    with pytest.raises(RuntimeError, match="boom"):
        with BagWriter(tmp_path / "out.mcap") as writer:
            for topic, message, log_time in records[:10]:
                writer.write_message(topic, message, log_time)
            (temporary,) = tmp_path.iterdir()
            assert temporary.name.startswith(".out.mcap.")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "write, problem",
    [
        (lambda w: w.write("/x", "JointState", b"", 1), "invalid ROS 2 message type name"),
        (lambda w: w.write("/x", "nonexistent_msgs/msg/Foo", b"", 1), "no definition"),
        (lambda w: w.write("/x", "std_msgs/msg/String", b"", -1), "invalid timestamp"),
        (lambda w: w.write_message("/x", "not a message", 1), "not a ROS 2 message"),
        (
            lambda w: (
                w.write("/x", "std_msgs/msg/String", b"", 1),
                w.write("/x", "std_msgs/msg/Float64", b"", 2),
            ),
            "/x has type std_msgs/msg/String, not std_msgs/msg/Float64",
        ),
    ],
)
def test_writer_errors_name_the_file(tmp_path, write, problem):
    path = tmp_path / "bad.mcap"
    with pytest.raises(BagError, match=problem) as error:
        with BagWriter(path) as writer:
            write(writer)
    assert str(error.value).startswith(f"{path}: ")
    assert list(tmp_path.iterdir()) == []


def test_writer_misuse_errors(tmp_path):
    with pytest.raises(BagError, match="unknown compression 'brotli'"):
        BagWriter(tmp_path / "a.mcap", compression="brotli")
    with pytest.raises(BagError, match="missing does not exist"):
        BagWriter(tmp_path / "missing" / "a.mcap")
    with pytest.raises(BagError, match="is a directory"):
        BagWriter(tmp_path)
    writer = BagWriter(tmp_path / "b.mcap")
    writer.close()
    with pytest.raises(BagError, match="already closed"):
        writer.write("/x", "std_msgs/msg/String", b"", 1)
    assert [p.name for p in tmp_path.iterdir()] == ["b.mcap"]


# --- type support ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "name, normalized",
    [
        ("sensor_msgs/JointState", "sensor_msgs/msg/JointState"),
        ("sensor_msgs/msg/JointState", "sensor_msgs/msg/JointState"),
        ("test_msgs/srv/BasicTypes_Event", "test_msgs/srv/BasicTypes_Event"),
    ],
)
def test_normalize_type_name(name, normalized):
    assert normalize_type_name(name) == normalized


@pytest.mark.parametrize("name", ["", "JointState", "a/b/c/d", "pkg/foo/Type", "pkg//Type"])
def test_normalize_type_name_rejects(name):
    with pytest.raises(ValueError, match="invalid ROS 2 message type name"):
        normalize_type_name(name)


def test_message_class_is_cached_and_missing_types_raise():
    assert message_class("sensor_msgs/JointState") is JointState
    assert message_class("sensor_msgs/JointState") is message_class("sensor_msgs/JointState")
    with pytest.raises(LookupError, match="nonexistent_msgs/msg/Foo is not installed"):
        message_class("nonexistent_msgs/msg/Foo")


def test_message_definition_appends_nested_types_once_like_rosbag2():
    text = message_definition("geometry_msgs/msg/WrenchStamped")
    blocks = text.split("\n" + "=" * 80 + "\n")
    assert [block.splitlines()[0] for block in blocks[1:]] == [
        "MSG: geometry_msgs/Wrench",
        "MSG: geometry_msgs/Vector3",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
    ]
    assert blocks[0] == _msg_file("geometry_msgs", "WrenchStamped")
    assert blocks[2] == "MSG: geometry_msgs/Vector3\n" + _msg_file("geometry_msgs", "Vector3")


def test_message_definition_falls_back_to_sys_prefix_share(monkeypatch):
    expected = _msg_file("geometry_msgs", "Vector3")
    monkeypatch.delenv("AMENT_PREFIX_PATH", raising=False)
    assert message_definition.__wrapped__("geometry_msgs/Vector3") == expected


def _msg_file(package, name):
    return (Path(get_package_share_directory(package)) / "msg" / f"{name}.msg").read_text()


def test_deserialize_errors_name_topic_and_time(bag):
    reader = BagReader(bag)
    garbage = BagMessage("/wheel_states", "sensor_msgs/msg/JointState", 42, 42, b"\x00\x01", 0)
    with pytest.raises(BagError, match=r"/wheel_states message at log time 42 ns") as error:
        reader.deserialize(garbage)
    assert str(error.value).startswith(f"{bag}: ") and "\n" not in str(error.value)
    unknown = BagMessage("/x", "nonexistent_msgs/msg/Foo", 7, 7, b"", 0)
    with pytest.raises(BagError, match="nonexistent_msgs/msg/Foo is not installed"):
        reader.deserialize(unknown)


def test_unknown_topic_is_an_error(bag):
    with pytest.raises(BagError, match=r"no topic /nope \(topics: /tire/wrench, "):
        BagReader(bag).messages(topics=["/nope"])


# --- split bags --------------------------------------------------------------------------------


def split_records(records, parts):
    """Deal records to files by time slot, so that the files' time ranges overlap."""
    ordered = by_log_time(records)
    return [ordered[i::parts] for i in range(parts)]


def test_rosbag2_split_directory_reads_files_in_metadata_order(tmp_path, records):
    names = ["run_0.mcap", "run_1.mcap", "run_2.mcap"]
    for name, part in zip(names, split_records(records, 3)):
        write_bag(tmp_path / name, part)
    (tmp_path / "stray.mcap").write_bytes(b"")  # not listed, so never opened
    (tmp_path / "metadata.yaml").write_text(
        yaml.safe_dump(
            {
                "rosbag2_bagfile_information": {
                    "version": 9,
                    "storage_identifier": "mcap",
                    "relative_file_paths": [names[2], names[0], names[1]],
                }
            }
        )
    )
    reader = BagReader(tmp_path)
    assert [f.name for f in reader.files] == [names[2], names[0], names[1]]
    messages = list(reader.messages())
    assert [(m.topic, m.log_time_ns) for m in messages] == [
        (topic, t) for topic, _, t in by_log_time(records)
    ]
    assert {t.name: t.message_count for t in reader.topics()} == {
        "/wheel_states": 40,
        "/vehicle/twist": 20,
        "/tire/wrench": 40,
    }


def test_directory_of_mcap_files_sorted_naturally(tmp_path, records):
    names = ["part_10.mcap", "part_2.mcap", "part_1.mcap"]
    for name, part in zip(names, split_records(records, 3)):
        write_bag(tmp_path / name, part)
    reader = BagReader(tmp_path)
    assert [f.name for f in reader.files] == ["part_1.mcap", "part_2.mcap", "part_10.mcap"]
    log_times = [m.log_time_ns for m in reader.messages()]
    assert log_times == sorted(t for _, _, t in records) and len(log_times) == 100


def test_bad_bag_directories(tmp_path):
    with pytest.raises(BagError, match="no metadata.yaml and no .mcap files"):
        BagReader(tmp_path)
    (tmp_path / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  storage_identifier: mcap\n"
        "  relative_file_paths: [gone_0.mcap]\n"
    )
    with pytest.raises(BagError, match="metadata.yaml: lists gone_0.mcap, which does not exist"):
        BagReader(tmp_path)
    (tmp_path / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  storage_identifier: sqlite3\n"
        "  relative_file_paths: [a_0.db3]\n"
    )
    with pytest.raises(BagError, match="storage 'sqlite3' is not supported"):
        BagReader(tmp_path)
    (tmp_path / "metadata.yaml").write_text("rosbag2_bagfile_information: [\n")
    with pytest.raises(BagError, match="metadata.yaml: unreadable") as error:
        BagReader(tmp_path)
    assert "\n" not in str(error.value)


# --- damaged files -----------------------------------------------------------------------------


def damaged_copy(tmp_path: Path, source: Path, name: str, edit) -> Path:
    data = bytearray(source.read_bytes())
    path = tmp_path / name
    path.write_bytes(bytes(edit(data)))
    return path


def messages_in_chunks(path: Path, chunk_indexes) -> list[tuple[int, int]]:
    """(channel id, log time) of the messages in the given chunks, read with mcap primitives."""
    found = []
    with path.open("rb") as stream:
        for index in chunk_indexes:
            stream.seek(index.chunk_start_offset + 9)
            chunk = Chunk.read(ReadDataStream(stream))
            found += [
                (r.channel_id, r.log_time) for r in breakup_chunk(chunk) if isinstance(r, Message)
            ]
    return sorted(found, key=lambda item: item[1])


def assert_one_line_naming(error: BagError, path: Path) -> str:
    text = str(error)
    assert text.startswith(f"{path}: ") and "\n" not in text
    return text


def test_truncated_inside_a_chunk_recovers_the_complete_chunks(tmp_path, bag):
    chunks = summary_of(bag).chunk_indexes
    cut = chunks[3].chunk_start_offset + chunks[3].chunk_length // 2
    path = damaged_copy(tmp_path, bag, "cut.mcap", lambda data: data[:cut])
    reader = BagReader(path)
    expected = messages_in_chunks(bag, chunks[:3])
    recovered = list(reader.messages())
    assert 0 < len(recovered) == len(expected) < 100
    assert [m.log_time_ns for m in recovered] == [t for _, t in expected]
    assert reader.warnings == [f"{path}: truncated after {len(expected)} messages; recovered them"]
    assert sum(t.message_count for t in reader.topics()) == len(expected)
    intact = {(m.topic, m.log_time_ns): m for m in BagReader(bag).messages()}
    assert all(intact[(m.topic, m.log_time_ns)] == m for m in recovered)


def test_truncated_in_the_summary_recovers_everything(tmp_path, bag):
    data = bag.read_bytes()
    footer_start = len(data) - 8 - 29  # footer record, then the closing magic
    (summary_start,) = struct.unpack_from("<Q", data, footer_start + 9)
    cut = (summary_start + footer_start) // 2
    path = damaged_copy(tmp_path, bag, "nosummary.mcap", lambda data: data[:cut])
    reader = BagReader(path)
    assert list(reader.messages()) == list(BagReader(bag).messages())
    assert reader.warnings == [
        f"{path}: summary missing or truncated; read 100 messages from the data section"
    ]


def flipped_in_the_summary(data):
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - 8 - 29 + 9)
    data[summary_start + 20] ^= 0x10
    return data


def garbled_header(data):
    data[8:24] = bytes(range(0xE0, 0xF0))
    return data


@pytest.mark.parametrize(
    "damage, warning",
    [
        (
            lambda data: data[:-60],
            "summary missing or truncated; read 100 messages from the data section",
        ),
        (flipped_in_the_summary, "summary damaged; read 100 messages from the data section"),
        (
            garbled_header,
            "header record damaged (its profile and library unknown); read on without it",
        ),
    ],
)
def test_damage_read_around_is_one_warning_and_every_message(tmp_path, bag, damage, warning):
    path = damaged_copy(tmp_path, bag, "damaged.mcap", damage)
    reader = BagReader(path)
    assert list(reader.messages()) == list(BagReader(bag).messages())
    assert reader.warnings == [f"{path}: {warning}"]


def test_truncated_before_any_message_is_an_error(tmp_path, bag):
    path = damaged_copy(tmp_path, bag, "stub.mcap", lambda data: data[:40])
    with pytest.raises(BagError, match="truncated before the first complete message") as error:
        BagReader(path)
    assert_one_line_naming(error.value, path)


def test_flipped_byte_in_a_chunk_fails_the_crc(tmp_path, records):
    source = write_bag(tmp_path / "plain.mcap", records, compression="none", chunk_size=2048)
    chunk = summary_of(source).chunk_indexes[1]

    def flip(data):
        data[chunk.chunk_start_offset + chunk.chunk_length // 2] ^= 0xFF
        return data

    path = damaged_copy(tmp_path, source, "flipped.mcap", flip)
    reader = BagReader(path)
    assert len(reader.topics()) == 3  # the summary is intact
    with pytest.raises(BagError, match="crc validation failed in Chunk") as error:
        list(reader.messages())
    assert_one_line_naming(error.value, path)


@pytest.mark.parametrize(
    "compression, frame_magic", [("zstd", b"\x28\xb5\x2f\xfd"), ("lz4", b"\x04\x22\x4d\x18")]
)
def test_bad_compression_is_an_error(tmp_path, records, compression, frame_magic):
    source = write_bag(tmp_path / "c.mcap", records, compression=compression, chunk_size=2048)
    chunk = summary_of(source).chunk_indexes[0]

    def garble(data):
        start = data.index(frame_magic, chunk.chunk_start_offset)
        data[start : start + 4] = b"\0\0\0\0"
        return data

    path = damaged_copy(tmp_path, source, "garbled.mcap", garble)
    with pytest.raises(BagError, match="corrupt MCAP data") as error:
        list(BagReader(path).messages())
    assert_one_line_naming(error.value, path)


@pytest.mark.parametrize(
    "name, content, problem",
    [
        (
            "lfs.mcap",
            b"version https://git-lfs.github.com/spec/v1\noid sha256:%s\nsize 1\n" % (b"ab" * 32),
            "not an MCAP file (looks like a Git LFS pointer",
        ),
        (
            "wheels.csv",
            b"t,fl,fr,rl,rr\n0.00,31.2,31.1,31.0,31.3\n",
            "not an MCAP file (looks like a text file)",
        ),
        ("random.mcap", bytes(range(200, 256)), "not an MCAP file"),
        ("empty.mcap", b"", "empty file"),
    ],
)
def test_not_mcap_files(tmp_path, name, content, problem):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(BagError) as error:
        BagReader(path)
    assert problem in assert_one_line_naming(error.value, path)


def test_missing_path(tmp_path):
    with pytest.raises(BagError) as error:
        BagReader(tmp_path / "nope.mcap")
    assert str(error.value) == f"{tmp_path / 'nope.mcap'}: no such file or directory"


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("damage") / "damaged.mcap"


def assert_cut_recovers_intact_messages_or_says_why(bag, scratch, size):
    """The bag cut to its first size bytes:
    one-line BagError, or intact messages and one warning."""
    scratch.write_bytes(bag.read_bytes()[:size])
    intact = {(m.topic, m.log_time_ns): m for m in BagReader(bag).messages()}
    try:
        reader = BagReader(scratch)
    except BagError as error:
        assert_one_line_naming(error, scratch)
        return
    recovered = list(reader.messages())
    assert recovered and all(intact[(m.topic, m.log_time_ns)] == m for m in recovered), size
    assert len(reader.warnings) == 1 and reader.warnings[0].startswith(f"{scratch}: "), size


@settings(max_examples=60, deadline=None)
@given(fraction=st.floats(min_value=0.0, max_value=1.0, exclude_max=True))
def test_any_truncation_recovers_intact_messages_or_says_why(bag, scratch, fraction):
    assert_cut_recovers_intact_messages_or_says_why(
        bag, scratch, int(fraction * bag.stat().st_size)
    )


def test_every_cut_in_the_first_records_recovers_or_says_why(bag, scratch):
    """Each cut from the magic through the Header record and 32 bytes past it. A cut inside one of
    the Header's length prefixes raised struct.error from the mcap library; the random cuts above
    reach those ~8 bytes of the 24 kB bag in ~2 % of runs (an estimate from the sizes)."""
    with bag.open("rb") as stream:
        header_end = 8 + 9 + int.from_bytes(stream.read(17)[9:17], "little")
    for size in range(header_end + 32):
        assert_cut_recovers_intact_messages_or_says_why(bag, scratch, size)


@settings(max_examples=80, deadline=None)
@given(position=st.floats(min_value=0.0, max_value=1.0, exclude_max=True), bit=st.integers(0, 7))
def test_any_flipped_bit_reads_or_raises_bag_error(bag, scratch, position, bit):
    data = bytearray(bag.read_bytes())
    data[int(position * len(data))] ^= 1 << bit
    scratch.write_bytes(bytes(data))
    try:
        reader = BagReader(scratch)
        topics = reader.topics()
        read = list(reader.messages())
    except BagError as error:
        assert_one_line_naming(error, scratch)
        return
    damaged = reader.warnings
    assert all(line.startswith(f"{scratch}: ") and "\n" not in line for line in damaged)
    intact = BagReader(bag)
    if not damaged:  # read without a word: exactly the undamaged bag's messages and topics
        assert read == list(intact.messages()) and topics == intact.topics()


# --- blocks: the same order as mcap's reader, whatever the chunks ---------------------------


def mcap_order(files, topics=None, start_ns=None, end_ns=None):
    """(topic, log time, publish time, data, sequence) of the files' messages as mcap's reader
    orders each file (log time, then position), merged over the files by log time (heapq.merge)."""
    per_file = []
    for path in files:
        with path.open("rb") as stream:
            per_file.append(
                [
                    (channel.topic, m.log_time, m.publish_time, bytes(m.data), m.sequence)
                    for _, channel, m in make_reader(stream).iter_messages(
                        topics=topics, log_time_order=True
                    )
                    if (start_ns is None or m.log_time >= start_ns)
                    and (end_ns is None or m.log_time < end_ns)
                ]
            )
    return list(heapq.merge(*per_file, key=lambda row: row[1]))


def as_rows(messages):
    return [(m.topic, m.log_time_ns, m.publish_time_ns, m.data, m.sequence) for m in messages]


@settings(max_examples=40, deadline=None)
@given(
    messages=st.lists(
        st.tuples(st.sampled_from(list(TYPES)), st.integers(0, 30), st.binary(max_size=40)),
        min_size=1,
        max_size=120,
    ),
    chunk_size=st.integers(100, 3000),
    parts=st.integers(1, 3),
    window=st.tuples(st.integers(0, 15), st.integers(10, 31)),
)
def test_blocks_read_in_mcap_order_over_overlapping_chunks_and_files(
    tmp_path_factory, messages, chunk_size, parts, window
):
    """Unsorted writes make chunks whose time ranges overlap, with many equal log times."""
    directory = tmp_path_factory.mktemp("order")
    files = []
    for part in range(parts):
        files.append(directory / f"part_{part}.mcap")
        with BagWriter(files[-1], chunk_size=chunk_size) as writer:
            for topic, log_ms, data in messages[part::parts]:
                writer.write(topic, TYPES[topic], b"\0\1\0\0" + data, T0 + log_ms * 1_000_000)
    reader = BagReader(directory if parts > 1 else files[0])
    assert as_rows(reader.messages()) == mcap_order(files)
    start, end = T0 + window[0] * 1_000_000, T0 + window[1] * 1_000_000
    topics = sorted({topic for topic, _, _ in messages} - {"/vehicle/twist"})
    if topics:
        assert as_rows(reader.messages(topics, start, end)) == mcap_order(
            files, topics, start, end
        )
    blocks = list(reader.blocks())
    assert sum(len(block) for block in blocks) == len(messages)


def message_index_entries(path: Path) -> list[int]:
    """File offsets of the first (log time, offset) entry of each message index record."""
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    return [
        offset + 15
        for index in summary.chunk_indexes
        for offset in index.message_index_offsets.values()
    ]


@pytest.mark.parametrize(
    "damage",
    [
        "offset + 1",
        "offset of another message",
        "huge offset",
        "entries cut",
        "one message left out",
    ],
)
def test_wrong_message_indexes_do_not_change_what_is_read(tmp_path, bag, damage):
    """Message indexes only locate records: where they disagree with a chunk, it is walked."""
    data = bytearray(bag.read_bytes())
    for entry in message_index_entries(bag):
        (offset,) = struct.unpack_from("<Q", data, entry + 8)
        if damage == "offset + 1":
            struct.pack_into("<Q", data, entry + 8, offset + 1)
        elif damage == "offset of another message":
            struct.pack_into(
                "<Q",
                data,
                entry + 8,
                struct.unpack_from("<Q", data, entry + 24)[0]
                if struct.unpack_from("<I", data, entry - 4)[0] > 16
                else 0,
            )
        elif damage == "huge offset":
            struct.pack_into("<Q", data, entry + 8, 2**63 + 5)
        else:  # one entry fewer; the record's length too, unless cut
            struct.pack_into(
                "<I", data, entry - 4, struct.unpack_from("<I", data, entry - 4)[0] - 16
            )
            if damage == "one message left out":
                struct.pack_into(
                    "<Q", data, entry - 14, struct.unpack_from("<Q", data, entry - 14)[0] - 16
                )
    path = tmp_path / "reindexed.mcap"
    path.write_bytes(bytes(data))
    reader = BagReader(path)
    assert (
        list(reader.messages()) == list(BagReader(bag).messages())
        and len(list(reader.messages())) == 100
    )
    assert reader.warnings == []


# --- writer: blocks ---------------------------------------------------------------------------


def chunk_records(path: Path) -> list[bytes]:
    """The chunk records of an MCAP file, in its chunk index order."""
    data = path.read_bytes()
    return [
        data[i.chunk_start_offset : i.chunk_start_offset + i.chunk_length]
        for i in summary_of(path).chunk_indexes
    ]


def write_raw(path: Path, records) -> Path:
    """A bag of (topic, CDR bytes, log time) records, written one by one."""
    with BagWriter(path, chunk_size=1500) as writer:
        for topic, data, log_time_ns in records:
            writer.write(topic, TYPES[topic], data, log_time_ns)
    return path


def test_write_block_writes_what_write_does(tmp_path, records):
    """The blocks of a bag written again: the chunks and summary of its messages written one by
    one in log-time order (blocks of unsorted, overlapping chunks are merged, then re-chunked)."""
    # serialized once
    raw = [(topic, serialize_message(message), t) for topic, message, t in records]
    unsorted = write_raw(tmp_path / "unsorted.mcap", raw)
    blocks = list(BagReader(unsorted).blocks())
    assert len(blocks) > 1
    with BagWriter(tmp_path / "blocks.mcap", chunk_size=1500) as writer:
        for block in blocks:
            writer.write_block(block)
    ordered = write_raw(tmp_path / "ordered.mcap", by_log_time(raw))
    assert (
        chunk_records(tmp_path / "blocks.mcap") == chunk_records(ordered)
        and len(chunk_records(ordered)) > 3
    )
    got, expected = summary_of(tmp_path / "blocks.mcap"), summary_of(ordered)
    assert (got.schemas, got.channels, got.statistics) == (
        expected.schemas,
        expected.channels,
        expected.statistics,
    )
    assert list(BagReader(tmp_path / "blocks.mcap").messages()) == list(
        BagReader(ordered).messages()
    )


def test_written_blocks_give_the_same_chunks_byte_for_byte(tmp_path, records):
    """A bag's blocks written again give its chunks byte for byte (channel ids and sequence
    numbers assigned the same way); with the topics in another order every chunk differs."""
    source = write_bag(tmp_path / "source.mcap", by_log_time(records), chunk_size=1500)
    chunk_bytes = chunk_records

    def copy(target, extra_first=None):
        with BagWriter(target, chunk_size=1500) as writer:
            if extra_first:
                writer.write(
                    extra_first, TYPES[extra_first], serialize_message(TwistStamped()), T0 - 1
                )
            for block in BagReader(source).blocks():
                writer.write_block(block)
        return target

    assert chunk_bytes(copy(tmp_path / "same.mcap")) == chunk_bytes(source)
    other = copy(tmp_path / "other.mcap", extra_first="/vehicle/twist")
    assert not set(chunk_bytes(other)) & set(chunk_bytes(source))
    expected = [(m.topic, m.log_time_ns, m.data) for m in BagReader(source).messages()]
    got = list(BagReader(other).messages())
    assert [(m.topic, m.log_time_ns, m.data) for m in got[1:]] == expected
    assert [m.sequence for m in got if m.topic == "/vehicle/twist"] == list(range(21))


def test_message_on_an_undeclared_channel_is_an_error(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "stray.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2")
        schema = writer.register_schema("std_msgs/msg/String", "ros2msg", b"string data")
        channel = writer.register_channel("/chatter", "cdr", schema)
        writer.add_message(channel, log_time=1, publish_time=1, data=b"\0\1\0\0\1\0\0\0\0")
        writer.add_message(channel + 7, log_time=2, publish_time=2, data=b"")
        writer.finish()
    with pytest.raises(BagError, match="message on undeclared channel 8") as error:
        list(BagReader(path).messages())
    assert_one_line_naming(error.value, path)
