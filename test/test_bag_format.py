"""A bag written by ``bearing_recorder`` (a real recorder process recording a real sensor over DDS) compared
field by field with what ROS 2 Jazzy's rosbag2 writes, then read back by two independent readers (``rosbags``
and ``mcap``), checking the offered QoS policies.

Where each expectation comes from (ros2/rosbag2 sources, read with the project's code search):

* ``rosbag2_storage_mcap/src/mcap_storage.cpp``
  - ``McapWriterOptions() : mcap::McapWriterOptions("ros2")`` -> header profile ``ros2``;
  - ``open_impl``, READ_WRITE: ``options.compression = mcap::Compression::None`` -> chunks uncompressed
    (``options.chunkSize`` stays the mcap C++ default, 768 KiB);
  - ``create_topic``: ``schema.name = datatype``, ``schema.encoding = message_definition.encoding``
    (``ros2msg``), ``channel.messageEncoding = serialization_format`` (``cdr``),
    ``channel.metadata.emplace("offered_qos_profiles", ...)`` and ``channel.metadata.emplace("topic_type_hash",
    type_description_hash)`` -> exactly these two channel metadata keys;
  - ``write``: ``mcap_msg.sequence = 0``; ``logTime`` = receive time;
  - ``update_metadata``: ``metadata.name = "rosbag2"``, ``{{"ROS_DISTRO", ros_distro}}`` -> a Metadata record;
  - ``get_metadata`` reads the Statistics record (message counts per channel) -> a summary with Statistics.
* ``rosbag2_storage/src/rosbag2_storage/qos.cpp``: ``convert<rmw_qos_*_policy_t>::encode(policy, version)``
  -- for version >= 9 the string of ``rmw_qos_*_policy_to_str`` (``keep_last``, ``reliable``, ``volatile``,
  ``automatic``, ...), ``unknown`` for UNKNOWN; ``convert<rmw_time_t>::encode`` -> ``{sec, nsec}``;
  ``convert<Rosbag2QoS>::encode`` -> the nine keys history, depth, reliability, durability, deadline, lifespan,
  liveliness, liveliness_lease_duration, avoid_ros_namespace_conventions.
* ``rosbag2_storage/include/rosbag2_storage/yaml.hpp`` (the version-aware one):
  ``convert<BagMetadata>::encode`` -> top-level keys version .. ros_distro in that order;
  ``convert<TopicMetadata>::encode(topic, version)`` -> ``offered_qos_profiles`` as a YAML *sequence* for
  version >= 9 (a YAML string before); ``convert<FileInformation>``, ``convert<std::chrono::nanoseconds>``
  (``{nanoseconds}``), ``convert<time_point>`` (``{nanoseconds_since_epoch}``).
* ``rmw/src/qos_string_conversions.c``: the policy strings.

The offered QoS is compared with what the graph reports for the sensor's publisher to an independent
in-process node (the probe): Fast DDS reports the history of a remote endpoint as UNKNOWN (depth 0), which
rosbag2 records the same way, so the history expected is the probe's.
"""

from __future__ import annotations

import signal
import sys
from pathlib import Path

import pytest
import yaml

pytest.importorskip("rclpy")
sys.path.insert(0, str(Path(__file__).parent))

from bag_helpers import Rig, domain  # noqa: E402

QOS_KEYS = [
    "history",
    "depth",
    "reliability",
    "durability",
    "deadline",
    "lifespan",
    "liveliness",
    "liveliness_lease_duration",
    "avoid_ros_namespace_conventions",
]
INFINITE = {"sec": 9223372036, "nsec": 854775807}


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bagfmt")
    rig = Rig(tmp, domain(40), tmp / "bag")
    try:
        assert rig.probe.wait_for(lambda: len(rig.batches) >= 60, 60), rig.logs()
        infos = rig.probe.node.get_publishers_info_by_topic("/accel/batch")
        assert infos, "the probe sees no publisher of /accel/batch"
        rig.sensor.signal(signal.SIGINT)
        assert rig.sensor.proc.wait(20) == 0, rig.logs()
        rig.recorder.signal(signal.SIGINT)
        assert rig.recorder.proc.wait(20) == 0, rig.logs()
        yield {"bag": tmp / "bag", "probe_qos": infos[0].qos_profile, "n_probe": rig.n_batches()}
    finally:
        rig.close()


def _summary(path: Path):
    from mcap.reader import make_reader

    (mcap_file,) = sorted(path.glob("*.mcap"))
    fh = open(mcap_file, "rb")
    reader = make_reader(fh)
    return fh, reader, reader.get_summary()


def test_mcap_records_as_rosbag2_storage_mcap(recorded):
    from bearing_sim_ros.io.rosbag import DEFAULT_CHUNK_SIZE, type_description_hash

    fh, reader, summary = _summary(recorded["bag"])
    with fh:
        assert reader.get_header().profile == "ros2"
        assert summary.statistics is not None and summary.statistics.message_count > 0
        types = {}
        for _cid, ch in summary.channels.items():
            schema = summary.schemas[ch.schema_id]
            types[ch.topic] = schema.name
            assert schema.encoding == "ros2msg" and ch.message_encoding == "cdr"
            assert set(ch.metadata) == {"offered_qos_profiles", "topic_type_hash"}
            assert ch.metadata["topic_type_hash"] == type_description_hash(schema.name)
            assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
        assert types["/accel/batch"] == "sensor_msgs/msg/PointCloud2"
        assert types["/speed"] == "sensor_msgs/msg/JointState"
        records = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        assert records["rosbag2"] == {"ROS_DISTRO": "jazzy"}
        assert summary.chunk_indexes
        for ci in summary.chunk_indexes:
            assert ci.compression == ""
        max_message = max(len(m.data) for _s, _c, m in reader.iter_messages())
        assert max(ci.uncompressed_size for ci in summary.chunk_indexes) <= DEFAULT_CHUNK_SIZE + max_message + 4096
        sequences = {m.sequence for _s, _c, m in reader.iter_messages()}
        assert sequences == {0}


def test_offered_qos_in_rosbag2_v9_spelling(recorded):
    """The channel metadata and metadata.yaml carry the offered QoS as rosbag2 v9 writes it, equal to what the
    graph reports for the sensor's publisher (was: history manual_by_topic, reliability automatic, durability
    keep_all)."""
    probe_qos = recorded["probe_qos"]
    expected = {
        "history": "unknown" if probe_qos.history.name == "UNKNOWN" else probe_qos.history.name.lower(),
        "depth": int(probe_qos.depth),
        "reliability": "reliable",
        "durability": "volatile",
        "deadline": INFINITE,
        "lifespan": INFINITE,
        "liveliness": "automatic",
        "liveliness_lease_duration": INFINITE,
        "avoid_ros_namespace_conventions": False,
    }
    fh, _reader, summary = _summary(recorded["bag"])
    with fh:
        (ch,) = [c for c in summary.channels.values() if c.topic == "/accel/batch"]
        from_channel = yaml.safe_load(ch.metadata["offered_qos_profiles"])
    info = yaml.safe_load((recorded["bag"] / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    (topic,) = [
        t["topic_metadata"] for t in info["topics_with_message_count"] if t["topic_metadata"]["name"] == "/accel/batch"
    ]
    for profiles in (from_channel, topic["offered_qos_profiles"]):
        assert isinstance(profiles, list) and len(profiles) == 1
        assert list(profiles[0]) == QOS_KEYS
        assert profiles[0] == expected


def test_metadata_yaml_as_rosbag2_v9(recorded):
    bag = recorded["bag"]
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert list(info) == [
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
    ]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["ros_distro"] == "jazzy"
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert list(info["duration"]) == ["nanoseconds"] and list(info["starting_time"]) == ["nanoseconds_since_epoch"]
    (name,) = info["relative_file_paths"]
    assert (bag / name).is_file() and name == f"{bag.name}_0.mcap"
    (f,) = info["files"]
    assert list(f) == ["path", "starting_time", "duration", "message_count"] and f["path"] == name
    fh, _reader, summary = _summary(bag)
    with fh:
        st = summary.statistics
        counts = {summary.channels[c].topic: n for c, n in st.channel_message_counts.items()}
    assert info["message_count"] == f["message_count"] == st.message_count
    assert info["starting_time"]["nanoseconds_since_epoch"] == st.message_start_time
    assert info["duration"]["nanoseconds"] == st.message_end_time - st.message_start_time
    for t in info["topics_with_message_count"]:
        md = t["topic_metadata"]
        assert list(md) == ["name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash"]
        assert md["serialization_format"] == "cdr" and md["type_description_hash"].startswith("RIHS01_")
        assert t["message_count"] == counts[md["name"]]
    assert isinstance(info["custom_data"], dict) and info["custom_data"]["recorded_by"] == "bearing_recorder"
    # everything the probe received was recorded (reliable subscriptions, the sensor waited for both)
    assert counts["/accel/batch"] == recorded["n_probe"]


def test_rosbags_reads_the_qos_policies(recorded):
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import QosDurability, QosHistory, QosLiveliness, QosReliability

    probe_history = recorded["probe_qos"].history.name
    with AnyReader([recorded["bag"]]) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert conns["/accel/batch"].msgcount == recorded["n_probe"]
        for topic in ("/accel/batch", "/speed"):
            (q,) = conns[topic].ext.offered_qos_profiles
            assert q.reliability == QosReliability.RELIABLE
            assert q.durability == QosDurability.VOLATILE
            assert q.liveliness == QosLiveliness.AUTOMATIC
            assert q.history == QosHistory[probe_history]
            assert q.deadline.sec == INFINITE["sec"] and q.deadline.nsec == INFINITE["nsec"]
        msg = next(reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages([conns["/speed"]]))
        assert list(msg.name) == ["shaft"]


def test_offered_qos_dict_names_each_policy_from_its_own_enum():
    """Unit check of the conversion (no DDS): a KEEP_LAST/RELIABLE/TRANSIENT_LOCAL/MANUAL_BY_TOPIC profile, whose
    int values collide across the rclpy enums, and rosbags parses the result back to the same policies."""
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy
    from rosbags.interfaces import QosDurability, QosHistory, QosLiveliness, QosReliability
    from rosbags.rosbag2.metadata import parse_qos

    from bearing_sim_ros.io.rosbag import _qos_yaml
    from bearing_sim_ros.nodes.recorder import offered_qos_dict

    qos = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=7,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
        liveliness=LivelinessPolicy.MANUAL_BY_TOPIC,
        deadline=Duration(seconds=1, nanoseconds=5),
    )
    d = offered_qos_dict(qos)
    assert (d["history"], d["depth"], d["reliability"], d["durability"], d["liveliness"]) == (
        "keep_last",
        7,
        "reliable",
        "transient_local",
        "manual_by_topic",
    )
    assert d["deadline"] == {"sec": 1, "nsec": 5} and d["lifespan"] == {"sec": 0, "nsec": 0}  # unspecified
    (q,) = parse_qos(_qos_yaml([d]))
    assert (q.history, q.reliability, q.durability, q.liveliness) == (
        QosHistory.KEEP_LAST,
        QosReliability.RELIABLE,
        QosDurability.TRANSIENT_LOCAL,
        QosLiveliness.MANUAL_BY_TOPIC,
    )
    be = offered_qos_dict(
        QoSProfile(depth=3, history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.BEST_EFFORT)
    )
    assert (be["history"], be["reliability"], be["durability"]) == ("keep_all", "best_effort", "volatile")
