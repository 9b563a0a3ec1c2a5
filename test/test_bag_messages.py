"""Clear messages for bags (issue 11, item 7), on bags written here with :class:`BagWriter` (the CDR bytes
rclpy would put on the wire): a cut-off MCAP says "truncated bag: no footer" (was ``RecordLengthLimitExceeded
... length 13237986517313655836``), a stream across a sensor restart is read as segments (was "N samples
missing"), and ``bearing-sim analyze BAG_DIR`` reads a bag directory and takes the shaft speed from the
recorded ``speed`` topic (was: "is a directory"; on the ``.mcap``: "shaft speed unknown; give --rpm")."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bearing_sim_ros.io.recordings import RecordingError, read_recording
from bearing_sim_ros.io.rosbag import (
    BagReadError,
    BagWriter,
    _cdr_pointcloud2,
    read_acceleration_mcap,
    read_acceleration_segments,
)
from bearing_sim_ros.nodes import messages as M

REPO = Path(__file__).resolve().parents[1]
FS = 20000.0
N = 1000
T0 = 1_800_000_000_000_000_000


def _signal(n: int, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.sin(2 * np.pi * 87.0 * np.arange(n) / FS) + 0.2 * rng.standard_normal(n)


def _speed_cdr(shaft_hz: float, stamp: int) -> bytes:
    ser = pytest.importorskip("rclpy.serialization")
    return ser.serialize_message(M.speed_msg(shaft_hz, stamp, "bearing_accel"))


def _write_runs(path: Path, runs: list[tuple[int, np.ndarray, float | None]], chunk_size: int = 1 << 20) -> None:
    """Each run: (time of its sample 0 in ns, samples, shaft speed in Hz or None), as a sensor publishes them
    (sample index from 0, one batch of N and one speed message per batch); log time = last sample's time."""
    with BagWriter(path, chunk_size=chunk_size, flush_period_s=None) as bag:
        bag.add_topic("/accel/batch", M.TYPE_POINTCLOUD2)
        if any(hz is not None for _t, _x, hz in runs):
            bag.add_topic("/speed", M.TYPE_JOINTSTATE)
        for t0, x, hz in runs:
            for a in range(0, x.size, N):
                stamp = M.sample_time_ns(t0, a, FS)
                data = _cdr_pointcloud2(
                    stamp, "bearing_accel", M.BATCH_FIELDS, N, M.encode_batch_payload(x[a : a + N], a, FS)
                )
                bag.write("/accel/batch", data, M.sample_time_ns(t0, a + N - 1, FS), stamp)
                if hz is not None:
                    bag.write("/speed", _speed_cdr(hz, stamp), M.sample_time_ns(t0, a + N - 1, FS), stamp)


def _analyze(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "bearing_sim_ros.cli.main", "analyze", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_truncated_mcap_says_truncated_not_record_length(tmp_path):
    x = _signal(40 * N)
    full = tmp_path / "full.mcap"
    _write_runs(full, [(T0, x, None)], chunk_size=64 * 1024)  # several chunks
    data = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])  # in the middle of a chunk, no summary, no footer
    warnings: list[str] = []
    accel, fs, meta = read_acceleration_mcap(cut, warn=warnings.append)
    assert fs == FS and meta["first_index"] == 0 and meta["missing_samples"] == 0
    assert 0 < accel.size < x.size and np.array_equal(accel, x[: accel.size])
    (w,) = warnings
    assert "truncated bag: no footer; recovered" in w and "bearing-sim bag reindex" in w
    res = _analyze(str(cut), "--rpm", "1800", "--bearing", "6204")
    assert res.returncode == 0, res.stderr
    assert "truncated bag: no footer" in res.stderr
    assert "RecordLengthLimitExceeded" not in res.stderr + res.stdout and "Traceback" not in res.stderr
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all" * 10)
    with pytest.raises(RecordingError, match=r"junk.mcap: not an MCAP file \(bad magic\)$"):
        read_recording(junk)


def test_sensor_restart_gives_segments_not_missing_samples(tmp_path):
    """A sensor restarted during the recording starts again at sample index 0 with a new time base: two
    segments, the longest returned, and a warning -- never "samples missing"."""
    a, b = _signal(12 * N, 1), _signal(30 * N, 2)
    path = tmp_path / "restart.mcap"
    t1 = T0 + 10 * 10**9
    _write_runs(path, [(T0, a, 25.0), (t1, b, 20.0)])
    segments, _meta = read_acceleration_segments(path, warn=lambda m: None)
    assert [s.first_index for s in segments] == [0, 0]
    assert [s.accel.size for s in segments] == [a.size, b.size]
    assert [s.start_time_ns for s in segments] == [T0, t1]
    assert [s.missing_samples for s in segments] == [0, 0]
    warnings: list[str] = []
    accel, _fs, meta = read_acceleration_mcap(path, warn=warnings.append)
    np.testing.assert_array_equal(accel, b)
    assert meta["segment"] == 1 and meta["missing_samples"] == 0 and meta["start_time_ns"] == t1
    assert len(meta["segments"]) == 2 and meta["speed_rpm"] == pytest.approx(1200.0)
    (w,) = warnings
    assert "restarts 1 time(s)" in w and "2 segments" in w and "using segment 1" in w
    assert "missing" not in w
    first, _fs, meta0 = read_acceleration_mcap(path, segment=0, warn=warnings.append)
    np.testing.assert_array_equal(first, a)
    assert meta0["speed_rpm"] == pytest.approx(1500.0)
    with pytest.raises(BagReadError, match="no segment 2; the stream has 2"):
        read_acceleration_mcap(path, segment=2, warn=warnings.append)


def test_gap_inside_a_segment_is_still_reported(tmp_path):
    x = _signal(6 * N)
    path = tmp_path / "gap.mcap"
    with BagWriter(path) as bag:
        bag.add_topic("/accel/batch", M.TYPE_POINTCLOUD2)
        for k in (0, 1, 2, 4, 5):  # batch 3 lost, same time base: a gap, not a restart
            a = k * N
            stamp = M.sample_time_ns(T0, a, FS)
            bag.write(
                "/accel/batch",
                _cdr_pointcloud2(stamp, "f", M.BATCH_FIELDS, N, M.encode_batch_payload(x[a : a + N], a, FS)),
                stamp,
            )
    with pytest.raises(BagReadError, match=r"1000 samples missing from the stream \(gaps"):
        read_acceleration_mcap(path, warn=lambda m: None)


def test_analyze_bag_directory_takes_rpm_from_the_speed_topic(tmp_path):
    bag = tmp_path / "bag"
    x = _signal(int(1.5 * FS))
    _write_runs(bag, [(T0, x, 25.0)])  # 25 Hz = 1500 r/min, as rad/s in JointState.velocity
    rec = read_recording(bag)
    assert rec.rpm == pytest.approx(1500.0) and rec.sample_rate_hz == FS
    np.testing.assert_array_equal(rec.signal, x)
    res = _analyze(str(bag), "--bearing", "6204")
    assert res.returncode == 0, res.stderr
    assert "1500 r/min" in res.stdout
    res = _analyze(str(next(bag.glob("*.mcap"))), "--bearing", "6204")  # the .mcap alone as well
    assert res.returncode == 0 and "1500 r/min" in res.stdout, res.stderr
    not_a_bag = tmp_path / "empty_dir"
    not_a_bag.mkdir()
    with pytest.raises(RecordingError, match="is a directory but not a bag"):
        read_recording(not_a_bag)


def test_bag_info_says_complete_or_truncated(tmp_path):
    bag = tmp_path / "bag"
    _write_runs(bag, [(T0, _signal(20 * N), 25.0)], chunk_size=64 * 1024)

    def info() -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "bearing_sim_ros.cli.main", "bag", "info", str(bag)],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=120,
        )

    res = info()
    assert res.returncode == 0, res.stderr
    assert ": complete," in res.stdout and "/accel/batch [sensor_msgs/msg/PointCloud2] 20 messages" in res.stdout
    assert "offered QoS: reliable, volatile" in res.stdout
    (f,) = bag.glob("*.mcap")
    data = f.read_bytes()
    f.write_bytes(data[: len(data) // 2])
    res = info()
    assert res.returncode == 0, res.stderr
    assert "TRUNCATED (no footer)" in res.stdout and "truncated bag: no footer; recovered" in res.stderr
