"""MCAP / rosbag2 writing and reading of the acceleration stream, checked with the independent ``rosbags``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from bearing_sim_ros.io.rosbag import (
    BagWriter,
    _cdr_pointcloud2,
    read_acceleration_mcap,
    ros2msg_definition,
    write_acceleration_mcap,
)
from bearing_sim_ros.nodes import messages as M

FS = 20000.0


def _signal(n: int) -> np.ndarray:
    rng = np.random.default_rng(1)
    t = np.arange(n) / FS
    return np.sin(2 * np.pi * 92.19 * t) + 0.1 * rng.standard_normal(n)


@pytest.mark.parametrize("name", ["bag_dir", "single.mcap"])
def test_round_trip_and_rosbags_reads_it(tmp_path: Path, name: str):
    x = _signal(50_123)  # not a multiple of the batch size: last message shorter
    start = 1_700_000_000_000_000_000
    path = tmp_path / name
    write_acceleration_mcap(path, x, FS, 1000, start, "bearing_accel", {"config": {"speed_rpm": 1800.0}})
    y, fs, meta = read_acceleration_mcap(path)
    assert fs == FS
    np.testing.assert_array_equal(x, y)
    assert meta["config"] == {"speed_rpm": 1800.0}
    assert meta["start_time_ns"] == start and meta["frame_id"] == "bearing_accel"

    from rosbags.highlevel import AnyReader

    with AnyReader([path]) as reader:
        (conn,) = reader.connections
        assert conn.topic == "/accel/batch" and conn.msgtype == "sensor_msgs/msg/PointCloud2"
        assert conn.msgcount == 51
        got, stamps = [], []
        for c, _t, raw in reader.messages():
            msg = reader.deserialize(raw, c.msgtype)
            b = M.batch_from_msg(msg)
            assert b.sample_rate_hz == FS
            got.append(b.accel)
            stamps.append((b.stamp_ns, b.first_index))
    np.testing.assert_array_equal(np.concatenate(got), x)
    for stamp, first in stamps:  # stamps exact: start + n / fs
        assert stamp == start + round(first * 1e9 / FS)


def test_metadata_yaml_v9_complete(tmp_path: Path):
    path = tmp_path / "bag"
    write_acceleration_mcap(path, _signal(5000), FS, 1000, 10**18, "f", {"a": 1})
    info = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    for key in (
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
    ):
        assert key in info, key
    assert info["version"] == 9 and info["storage_identifier"] == "mcap" and info["message_count"] == 5
    topic = info["topics_with_message_count"][0]["topic_metadata"]
    assert topic["type_description_hash"].startswith("RIHS01_")
    assert topic["offered_qos_profiles"][0]["reliability"] == "reliable"
    assert (path / info["relative_file_paths"][0]).is_file()


def test_mcap_records_profile_schema_statistics(tmp_path: Path):
    from mcap.reader import make_reader

    path = tmp_path / "x.mcap"
    write_acceleration_mcap(path, _signal(3000), FS, 1000, 10**18)
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == "ros2"
    (schema,) = summary.schemas.values()
    assert schema.encoding == "ros2msg" and schema.name == "sensor_msgs/msg/PointCloud2"
    text = schema.data.decode()
    assert "=" * 80 + "\nMSG: std_msgs/Header" in text and "MSG: sensor_msgs/PointField" in text
    assert "MSG: builtin_interfaces/Time" in text
    (channel,) = summary.channels.values()
    assert channel.message_encoding == "cdr" and "offered_qos_profiles" in channel.metadata
    assert summary.statistics.message_count == 3


def test_cdr_matches_rclpy_serialisation():
    rclpy_ser = pytest.importorskip("rclpy.serialization")
    x = _signal(1000)
    msg = M.batch_msg(x, 4000, FS, 1_700_000_000_123_456_789, "bearing_accel")
    ours = _cdr_pointcloud2(
        1_700_000_000_123_456_789, "bearing_accel", M.BATCH_FIELDS, 1000, M.encode_batch_payload(x, 4000, FS)
    )
    theirs = rclpy_ser.serialize_message(msg)
    assert len(theirs) == len(ours)  # same layout (padding bytes are not zeroed by Fast CDR)
    from sensor_msgs.msg import PointCloud2

    assert rclpy_ser.deserialize_message(ours, PointCloud2) == msg
    b = M.batch_from_msg(msg)
    assert (b.first_index, b.sample_rate_hz, b.n) == (4000, FS, 1000)
    np.testing.assert_array_equal(b.accel, x)


def test_gap_detected_and_filled(tmp_path: Path):
    path = tmp_path / "gap.mcap"
    x = _signal(4000)
    with BagWriter(path) as bag:
        bag.add_topic("/accel/batch", "sensor_msgs/msg/PointCloud2")
        for k in (0, 1, 3):  # batch 2 lost
            a = k * 1000
            data = _cdr_pointcloud2(
                a * 50_000, "f", M.BATCH_FIELDS, 1000, M.encode_batch_payload(x[a : a + 1000], a, FS)
            )
            bag.write("/accel/batch", data, a * 50_000)
    with pytest.raises(ValueError, match="1000 samples missing"):
        read_acceleration_mcap(path)
    y, _, meta = read_acceleration_mcap(path, allow_gaps=True)
    assert meta["missing_samples"] == 1000 and np.isnan(y[2000:3000]).all()
    np.testing.assert_array_equal(y[3000:], x[3000:])


def test_ros2msg_definition_of_other_types():
    text = ros2msg_definition("diagnostic_msgs/msg/DiagnosticArray")
    assert "MSG: diagnostic_msgs/DiagnosticStatus" in text and "MSG: diagnostic_msgs/KeyValue" in text
    assert "MSG: std_msgs/Header" in text


def test_flushed_messages_survive_without_close(tmp_path: Path):
    """What a kill -9 leaves: the file as it is after the last flush (copied while the writer is open), read
    by the streaming fallback with a warning; metadata.yaml already counts the flushed messages."""
    import shutil

    x = _signal(10_000)
    bag = tmp_path / "bag"
    w = BagWriter(bag, custom_data={"k": "v"}, flush_period_s=0.0)  # period 0: every write is flushed
    w.add_topic("/accel/batch", "sensor_msgs/msg/PointCloud2")
    for k in range(6):
        a = k * 1000
        w.write(
            "/accel/batch",
            _cdr_pointcloud2(a * 50_000, "f", M.BATCH_FIELDS, 1000, M.encode_batch_payload(x[a : a + 1000], a, FS)),
            a * 50_000,
        )
    copy = tmp_path / "copy"
    shutil.copytree(bag, copy)
    w.close()
    info = yaml.safe_load((copy / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == 6
    warnings: list[str] = []
    y, _fs, meta = read_acceleration_mcap(copy, warn=warnings.append)
    np.testing.assert_array_equal(y, x[:6000])
    assert meta["k"] == "v" and len(warnings) == 1 and "truncated bag: no footer; recovered 6 messages" in warnings[0]
    y2, _fs, _meta = read_acceleration_mcap(bag, warn=warnings.append)  # the closed one: complete, no warning
    assert len(warnings) == 1 and np.array_equal(y2, x[:6000])


def test_writer_overwrite_semantics(tmp_path: Path):
    f = tmp_path / "x.mcap"
    f.write_bytes(b"old")
    with pytest.raises(FileExistsError):
        BagWriter(f, overwrite=False)
    assert f.read_bytes() == b"old"
    BagWriter(f).close()  # default for a .mcap file: replaced (bearing-sim simulate --out)
    assert f.read_bytes()[:8] == b"\x89MCAP0\r\n"
    d = tmp_path / "bagdir"
    BagWriter(d).close()
    with pytest.raises(FileExistsError):
        BagWriter(d)  # default for a directory: refused
    BagWriter(d, overwrite=True).close()  # a bag directory may be replaced
    (d / "notes.txt").write_text("mine")
    with pytest.raises(FileExistsError, match="holds more than a bag"):
        BagWriter(d, overwrite=True)
    assert (d / "notes.txt").read_text() == "mine"
