"""Bag reading on bags written by others: rosbag2's test bags and a rosbags-converted drive.

The data is third-party (test/third_party.py); the tests skip when it is absent.
"""

from __future__ import annotations

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from lugre_tire_ros.bag import BagError, BagReader
from third_party import (
    RAV4_MINUTE,
    ROSBAG2_TEST_BAGS,
    needs_rav4_minute,
    needs_rosbag2_test_bags,
)

DATA = ROSBAG2_TEST_BAGS
pytestmark = needs_rosbag2_test_bags

TOPIC_COUNTS = {
    "bag_with_topics_and_service_events": {
        "/test_topic2": 1,
        "/test_topic1": 1,
        "/test_service2/_service_event": 4,
        "/test_service1/_service_event": 4,
        "/events/write_split": 0,
    },
    "cdr_test": {"/test_topic": 3, "/array_topic": 4},
    "multiple_files": {"/chatter": 3177},
    "only_topics.mcap": {"/rosout": 0, "/parameter_events": 7, "/events/write_split": 0},
    "talker": {"/rosout": 10, "/parameter_events": 0, "/topic": 10},
    "test_bag_for_seek": {"topic1": 5},
    "wbag": dict(
        zip("AAA BBB CCC DDD EEE FFF GGG HHH".split(), (804, 742, 742, 753, 804, 772, 731, 726))
    ),
    "wrong_rmw_test": {"/test_topic": 3, "/array_topic": 4},
}
MCAP_FILES = sorted(p.relative_to(DATA).as_posix() for p in DATA.glob("**/*.mcap"))


def log_times(reader: BagReader, **query) -> list[int]:
    return [message.log_time_ns for message in reader.messages(**query)]


@pytest.mark.parametrize("name", sorted(TOPIC_COUNTS))
def test_every_bag_lists_its_topics(name):
    reader = BagReader(DATA / name)
    assert {t.name: t.message_count for t in reader.topics()} == TOPIC_COUNTS[name]
    assert reader.warnings == []
    metadata = DATA / name / "metadata.yaml"
    if metadata.is_file():
        info = yaml.safe_load(metadata.read_text())["rosbag2_bagfile_information"]
        assert sum(TOPIC_COUNTS[name].values()) == info["message_count"]
        assert [f.name for f in reader.files] == info["relative_file_paths"]


@pytest.mark.parametrize("name", MCAP_FILES)
def test_every_file_opens_on_its_own(name):
    topics = BagReader(DATA / name).topics()
    assert topics and all(t.type_name.count("/") == 2 for t in topics)


@pytest.mark.parametrize("name", sorted(set(TOPIC_COUNTS) - {"wrong_rmw_test"}))
def test_every_cdr_bag_reads_in_log_time_order(name):
    times = log_times(BagReader(DATA / name))
    assert len(times) == sum(TOPIC_COUNTS[name].values())
    assert times == sorted(times)


def test_cdr_test_payloads_are_intact_cdr():
    messages = list(BagReader(DATA / "cdr_test").messages())
    with (DATA / "cdr_test" / "cdr_test_0.mcap").open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        decoded = list(reader.iter_decoded_messages())
    assert [m.data for m in messages] == [bytes(item.message.data) for item in decoded]
    assert [m.type_name for m in messages[:2]] == [
        "test_msgs/msg/BasicTypes",
        "test_msgs/msg/Arrays",
    ]
    basic = [item.decoded_message for item in decoded if item.channel.topic == "/test_topic"]
    assert [value.int32_value for value in basic] == [123] * 3


def test_cdr_test_deserializes():
    reader = BagReader(DATA / "cdr_test")
    basic = [reader.deserialize(m) for m in reader.messages(topics=["/test_topic"])]
    arrays = [reader.deserialize(m) for m in reader.messages(topics=["/array_topic"])]
    assert [value.int32_value for value in basic] == [123] * 3
    assert [list(value.bool_values) for value in arrays] == [[True, False, True]] * 4


def test_talker_deserializes():
    reader = BagReader(DATA / "talker")
    strings = [reader.deserialize(m).data for m in reader.messages(topics=["/topic"])]
    assert strings == [f"Hello, world! {i}" for i in range(10)]
    logs = [reader.deserialize(m) for m in reader.messages(topics=["/rosout"])]
    assert [log.msg for log in logs] == [f"Publishing: 'Hello, world! {i}'" for i in range(10)]
    assert {log.name for log in logs} == {"minimal_publisher"}


def test_wrong_rmw_test_names_the_encoding():
    reader = BagReader(DATA / "wrong_rmw_test")
    assert {t.message_encoding for t in reader.topics()} == {"wrong_format"}
    for topics in (None, ["/array_topic"]):
        with pytest.raises(BagError, match="message encoding 'wrong_format'") as error:
            reader.messages(topics=topics)
        assert str(error.value).startswith(str(DATA / "wrong_rmw_test" / "wrong_rmw_test_0.mcap"))


def test_service_event_topics_are_plain_topics():
    reader = BagReader(DATA / "bag_with_topics_and_service_events")
    types = {t.name: t.type_name for t in reader.topics()}
    assert types["/test_service1/_service_event"] == "test_msgs/srv/BasicTypes_Event"
    events = list(reader.messages(topics=["/test_service1/_service_event"]))
    assert len(events) == 4 and all(m.data for m in events)


def test_type_name_without_msg_is_normalized():
    reader = BagReader(DATA / "test_bag_for_seek")
    assert [t.type_name for t in reader.topics()] == ["test_msgs/msg/BasicTypes"]
    assert log_times(reader, start_ns=1_100_000_000, end_ns=1_300_000_000) == [
        1_100_000_000,
        1_200_000_000,
    ]


def test_wbag_split_files_merge_in_log_time_order():
    reader = BagReader(DATA / "wbag")
    assert [f.name for f in reader.files] == [f"wbag_{i}.mcap" for i in range(5)]
    merged = [(m.log_time_ns, m.topic, m.data) for m in reader.messages()]
    per_file = [
        [(m.log_time_ns, m.topic, m.data) for m in BagReader(file).messages()]
        for file in reader.files
    ]
    assert [len(part) for part in per_file] == [1246, 1240, 1240, 1240, 1108]
    assert merged == sorted((item for part in per_file for item in part), key=lambda i: i[0])
    assert (merged[0][0], merged[-1][0]) == (1000, 2998)


def test_multiple_files_without_metadata_read_in_order():
    reader = BagReader(DATA / "multiple_files")
    assert [f.name for f in reader.files] == [f"multiple_files_{i}.mcap" for i in range(3)]
    messages = list(reader.messages())
    assert len(messages) == 1324 + 1324 + 529
    assert [m.log_time_ns for m in messages] == sorted(m.log_time_ns for m in messages)
    assert (messages[0].log_time_ns, messages[-1].log_time_ns) == (
        1616653333034080451,
        1616653339386193357,
    )
    first = reader.deserialize(messages[0]).data
    assert isinstance(first, str) and first


@needs_rav4_minute
def test_comma2k19_drive_written_by_rosbags():
    reader = BagReader(RAV4_MINUTE)
    assert {t.name: (t.type_name, t.message_count) for t in reader.topics()} == {
        "/vehicle/wheel_speeds": ("sensor_msgs/msg/JointState", 4974),
        "/vehicle/twist": ("geometry_msgs/msg/TwistStamped", 4974),
        "/vehicle/steering_wheel_angle": ("std_msgs/msg/Float64", 4974),
        "/imu": ("sensor_msgs/msg/Imu", 6256),
        "/gnss/speed": ("std_msgs/msg/Float64", 579),
    }
    speeds = [reader.deserialize(m) for m in reader.messages(topics=["/vehicle/wheel_speeds"])]
    assert len(speeds) == 4974
    assert speeds[0].name == ["wheel_fl", "wheel_fr", "wheel_rl", "wheel_rr"]
    assert all(len(s.velocity) == 4 for s in speeds)


def test_type_hashes_are_the_ones_rosbag2_records():
    """rosbag2 (Jazzy) stored each channel's RIHS01 type hash; ours, from the message packages'
    type descriptions, are the same for every type installed here."""
    from lugre_tire_ros.bag.typesupport import type_hash

    recorded = {}
    for name in MCAP_FILES:
        with (DATA / name).open("rb") as stream:
            summary = make_reader(stream).get_summary()
        for channel in summary.channels.values():
            if channel.metadata.get("topic_type_hash"):
                recorded[summary.schemas[channel.schema_id].name] = channel.metadata[
                    "topic_type_hash"
                ]
    assert {
        "test_msgs/msg/Strings",
        "rcl_interfaces/msg/Log",
        "test_msgs/srv/BasicTypes_Event",
    } <= set(recorded)
    compared = {type_name: type_hash(type_name) for type_name in recorded if type_hash(type_name)}
    assert compared == {type_name: recorded[type_name] for type_name in compared}
    assert {"test_msgs/msg/Strings", "rcl_interfaces/msg/Log"} <= set(compared)
