"""BagWriter output checked by independent readers (rosbags, mcap, mcap_ros2) and open_bag."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from mcap.reader import make_reader
from mcap_ros2.reader import read_ros2_messages
from rclpy.serialization import serialize_message
from rotor_twin.io import msgdef
from rotor_twin.io.bag_reader import open_bag
from rotor_twin.io.bag_writer import BagExistsError, BagWriter
from std_msgs.msg import Float64MultiArray, String

T0 = 1_700_000_000_000_000_000
REQUIRED_KEYS = {
    "version",
    "storage_identifier",
    "duration",
    "starting_time",
    "message_count",
    "topics_with_message_count",
    "compression_format",
    "compression_mode",
    "relative_file_paths",
    "files",
    "custom_data",
    "ros_distro",
}
QOS = [{"history": "keep_last", "depth": 10, "reliability": "reliable", "durability": "volatile"}]


def diag(i: int) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp.sec = i
    msg.status = [
        DiagnosticStatus(
            level=DiagnosticStatus.WARN,
            name="probe: de",
            message=f"n{i}",
            hardware_id="rig",
            values=[KeyValue(key="seq", value=str(i))],
        )
    ]
    return msg


def write_sample(bag_dir: Path, n: int = 300, **kwargs: object) -> dict[str, int]:
    """Write String, DiagnosticArray and Float64MultiArray messages; return counts per topic."""
    counts = {"/chatter": 0, "/diagnostics": 0, "/probe": 0}
    with BagWriter(bag_dir, **kwargs) as w:  # type: ignore[arg-type]
        w.add_topic("/chatter", "std_msgs/msg/String", QOS)
        w.add_topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", QOS)
        w.add_topic("/probe", "std_msgs/msg/Float64MultiArray")
        for i in range(n):
            t = T0 + i * 10_000_000  # 100 Hz
            w.write("/chatter", serialize_message(String(data=f"seq {i}")), t, t - 1000)
            counts["/chatter"] += 1
            if i % 3 == 0:
                w.write("/diagnostics", serialize_message(diag(i)), t + 1)
                counts["/diagnostics"] += 1
            if i % 5 == 0:
                arr = Float64MultiArray(data=[float(i)] * 64)
                w.write("/probe", serialize_message(arr), t + 2)
                counts["/probe"] += 1
    return counts


def test_independent_readers_agree(tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    bag = tmp_path / "run"
    counts = write_sample(bag)
    mcap_file = bag / "run_0.mcap"
    assert mcap_file.is_file()

    # metadata.yaml: all keys rosbag2 requires, counts match
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert REQUIRED_KEYS <= set(meta)
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert meta["ros_distro"] == "jazzy" and meta["compression_format"] == ""
    assert meta["message_count"] == sum(counts.values())
    assert meta["relative_file_paths"] == ["run_0.mcap"]
    assert meta["files"][0]["message_count"] == sum(counts.values())
    by_topic = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert {k: v["message_count"] for k, v in by_topic.items()} == counts
    chatter = by_topic["/chatter"]["topic_metadata"]
    assert chatter["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert chatter["type_description_hash"] == msgdef.type_hash("std_msgs/msg/String")
    assert meta["starting_time"]["nanoseconds_since_epoch"] == T0 - 0
    assert meta["duration"]["nanoseconds"] == 299 * 10_000_000

    # mcap low-level reader: profile, schema encoding, channel metadata, rosbag2 record
    with open(mcap_file, "rb") as fh:
        reader = make_reader(fh)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert summary.statistics.message_count == sum(counts.values())
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg"
            assert schema.data.decode() == msgdef.full_text(schema.name)
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert {"offered_qos_profiles", "topic_type_hash"} <= set(channel.metadata)
            qos = yaml.safe_load(channel.metadata["offered_qos_profiles"])
            assert isinstance(qos, list)
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
        records = [m for m in reader.iter_metadata() if m.name == "rosbag2"]
        assert len(records) == 2  # at open (empty) and at close, as rosbag2 does
        final = yaml.safe_load(records[-1].metadata["serialized_metadata"])
        assert REQUIRED_KEYS <= set(final) and final["message_count"] == sum(counts.values())
        times = [(m.log_time, m.publish_time) for _, c, m in reader.iter_messages("/chatter")]
        assert times[0] == (T0, T0 - 1000)

    # mcap_ros2 dynamic decoding (no ROS types involved)
    seen = {k: 0 for k in counts}
    for m in read_ros2_messages(str(mcap_file)):
        seen[m.channel.topic] += 1
        if m.channel.topic == "/diagnostics":
            assert m.ros_msg.status[0].level == 1
            assert m.ros_msg.status[0].values[0].key == "seq"
    assert seen == counts

    # rosbags on the bag directory
    store = get_typestore(Stores.ROS2_JAZZY)
    with AnyReader([bag], default_typestore=store) as r:
        assert {c.topic: c.msgcount for c in r.connections} == counts
        texts = [
            r.deserialize(raw, c.msgtype).data
            for c, _, raw in r.messages()
            if c.topic == "/chatter"
        ]
    assert texts == [f"seq {i}" for i in range(counts["/chatter"])]

    # our reader
    with open_bag(bag) as b:
        assert not b.truncated
        assert {k: v.message_count for k, v in b.topics().items()} == counts
        msgs = list(b)
        assert [m.log_time_ns for m in msgs] == sorted(m.log_time_ns for m in msgs)
        first_diag = next(m for m in msgs if m.topic == "/diagnostics")
        decoded = b.decode(first_diag)
        assert isinstance(decoded, DiagnosticArray) and decoded.status[0].message == "n0"


def test_split_by_size(tmp_path: Path) -> None:
    bag = tmp_path / "split"
    counts = write_sample(bag, n=3000, chunk_size=8 * 1024, split_size_bytes=40 * 1024)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    files = sorted(p.name for p in bag.glob("*.mcap"))
    assert len(files) >= 3
    assert meta["relative_file_paths"] == [f"split_{i}.mcap" for i in range(len(files))]
    assert sum(f["message_count"] for f in meta["files"]) == sum(counts.values())
    assert meta["message_count"] == sum(counts.values())
    for name in files:
        with open(bag / name, "rb") as fh:
            summary = make_reader(fh).get_summary()
            assert summary is not None and summary.statistics is not None
            entry = next(f for f in meta["files"] if f["path"] == name)
            assert entry["message_count"] == summary.statistics.message_count

    with open_bag(bag) as b:
        assert len(b.files) == len(files)
        msgs = list(b)
        assert len(msgs) == sum(counts.values())
        log_times = [m.log_time_ns for m in msgs]
        assert log_times == sorted(log_times)
        chatter = [b.decode(m).data for m in msgs if m.topic == "/chatter"]
        assert chatter == [f"seq {i}" for i in range(3000)]

    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        assert sum(c.msgcount for c in r.connections) == sum(counts.values())
        assert sum(1 for _ in r.messages()) == sum(counts.values())


def test_split_by_duration(tmp_path: Path) -> None:
    bag = tmp_path / "dur"
    counts = write_sample(bag, n=500, split_duration_s=1.0)  # 5 s of log time
    with open_bag(bag) as b:
        assert len(b.files) == 5
        assert b.message_count == sum(counts.values())


def test_never_overwrites(tmp_path: Path) -> None:
    bag = tmp_path / "once"
    write_sample(bag, n=3)
    before = (bag / "once_0.mcap").read_bytes()
    with pytest.raises(BagExistsError, match="already exists"):
        BagWriter(bag)
    assert (bag / "once_0.mcap").read_bytes() == before
    with BagWriter(bag, if_exists="rename") as w:
        assert w.path == tmp_path / "once_1"


def test_metadata_yaml_written_at_open(tmp_path: Path) -> None:
    w = BagWriter(tmp_path / "early")
    meta = yaml.safe_load((w.path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert REQUIRED_KEYS <= set(meta) and meta["message_count"] == 0
    w.close()
    w.close()  # idempotent


def test_unknown_type_is_a_clear_error(tmp_path: Path) -> None:
    with (
        BagWriter(tmp_path / "x") as w,
        pytest.raises(msgdef.MessageDefinitionError, match="nope_msgs/msg/Thing"),
    ):
        w.add_topic("/t", "nope_msgs/msg/Thing")
