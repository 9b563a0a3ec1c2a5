"""Crash-safe recording: a real ``bearing_recorder`` recording a real sensor over DDS, killed with SIGKILL
mid-run or running out of disk space, and the bag read back, repaired and re-read.

The bound (``bearing_sim_ros.io.rosbag.BagWriter``): the open chunk is closed, written and fsync'ed at least
every ``flush_period_s`` (1 s; the recorder checks every 0.1 s even when idle) or when it reaches 768 KiB, and
``metadata.yaml`` is rewritten then with the counts flushed. So after a SIGKILL everything counted in the last
``metadata.yaml`` is in the file; what is lost is at most the open chunk -- the messages received since the last
flush. The test checks exactly that guarantee (recovered >= flushed before the kill), that nothing is invented
(recovered <= what an independent subscriber, the probe, received) and that the recovered stream is the probe's
stream from sample 0 without gaps; the loss relative to the probe is printed, not asserted (it depends on
timing).
"""

from __future__ import annotations

import errno
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("rclpy")
sys.path.insert(0, str(Path(__file__).parent))

from bag_helpers import FS, N_PER, Rig, domain  # noqa: E402

from bearing_sim_ros.io.rosbag import BagWriteError, BagWriter, inspect_mcap, read_acceleration_mcap  # noqa: E402
from bearing_sim_ros.nodes import messages as M  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def _flushed_batches(bag: Path) -> int:
    try:
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    except (OSError, yaml.YAMLError, TypeError, KeyError):
        return 0
    return sum(
        t["message_count"] for t in info["topics_with_message_count"] if t["topic_metadata"]["name"] == "/accel/batch"
    )


def _bag_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "bearing_sim_ros.cli.main", "bag", *args],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )


def _check_repaired(bag: Path, n_recovered: int) -> None:
    """After ``bearing-sim bag reindex``: complete, and mcap's seeking reader and rosbags count the same."""
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    (f,) = sorted(bag.glob("*.mcap"))
    assert inspect_mcap(f).complete
    assert not list(bag.glob("*.tmp"))
    with open(f, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        n_seek = sum(1 for _s, c, _m in reader.iter_messages(topics=["/accel/batch"]))
    assert n_seek == n_recovered
    with AnyReader([bag]) as reader:
        (conn,) = [c for c in reader.connections if c.topic == "/accel/batch"]
        assert conn.msgcount == n_recovered
        assert sum(1 for _ in reader.messages([conn])) == n_recovered
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == summary.statistics.message_count
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]}
    assert counts["/accel/batch"] == n_recovered


def _check_stream_is_probe_prefix(accel: np.ndarray, meta: dict, rig: Rig) -> int:
    assert meta["first_index"] == 0 and meta["missing_samples"] == 0
    assert accel.size % N_PER == 0
    n = accel.size // N_PER
    with rig.probe.lock:
        probe = [M.batch_from_msg(m) for _t, m in rig.batches[:n]]
    assert [b.first_index for b in probe] == list(range(0, n * N_PER, N_PER))
    np.testing.assert_array_equal(accel, np.concatenate([b.accel for b in probe]))
    return n


def test_sigkill_mid_run_bag_readable_then_reindexed(tmp_path):
    bag = tmp_path / "bag"
    rig = Rig(tmp_path, domain(41), bag)
    try:
        # mid-run: the stream has been going for >= 4 s and the recorder has flushed at least twice
        assert rig.probe.wait_for(lambda: rig.n_batches() >= 80 and _flushed_batches(bag) >= 40, 90), rig.logs()
        flushed = _flushed_batches(bag)
        rig.recorder.signal(signal.SIGKILL)
        assert rig.recorder.proc.wait(10) == -signal.SIGKILL
        n_probe = rig.n_batches()
        assert rig.sensor.alive()

        (f,) = sorted(bag.glob("*.mcap"))
        state = inspect_mcap(f)
        assert not state.complete and state.problem == "no footer"
        warnings: list[str] = []
        accel, fs, meta = read_acceleration_mcap(bag, warn=warnings.append)
        assert fs == FS
        n = _check_stream_is_probe_prefix(accel, meta, rig)
        assert flushed <= n <= n_probe, (flushed, n, n_probe)
        assert any(
            re.search(r"truncated bag: no footer; recovered \d+ messages up to \d{4}-\d\d-\d\dT", w) for w in warnings
        ), warnings
        assert meta["speed_rpm"] == pytest.approx(1500.0)
        print(
            f"SIGKILL: flushed before the kill {flushed}, recovered {n}, probe {n_probe} batches "
            f"(lost {n_probe - n} = {(n_probe - n) * N_PER / FS:.2f} s of stream)"
        )

        # the analysis CLI reads the cut-off bag directory too, with the warning on stderr, rpm from /speed
        out = subprocess.run(
            [sys.executable, "-m", "bearing_sim_ros.cli.main", "analyze", str(bag), "--bearing", "6204"],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert out.returncode == 0, out.stderr
        assert "truncated bag: no footer" in out.stderr and "Traceback" not in out.stderr
        assert "1500 r/min" in out.stdout

        res = _bag_cli("reindex", str(bag))
        assert res.returncode == 0, res.stderr
        assert "rewritten" in res.stdout and f"/accel/batch={n}" in res.stdout
        _check_repaired(bag, n)
        warnings.clear()
        accel2, _fs, _meta = read_acceleration_mcap(bag, warn=warnings.append)
        assert warnings == [] and np.array_equal(accel2, accel)
        res = _bag_cli("reindex", str(bag))
        assert res.returncode == 0 and "already complete" in res.stdout
    finally:
        rig.close()


def _mount_tmpfs(mnt: Path, size: str = "3m") -> bool:
    mnt.mkdir()
    try:
        res = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mnt)],
            capture_output=True,
            text=True,
            timeout=30,
        )
    except (OSError, subprocess.SubprocessError):
        return False
    return res.returncode == 0


def test_full_disk_one_line_nonzero_exit_bag_readable_sensor_unaffected(tmp_path):
    """A 3 MB tmpfs (or, where mounting is not permitted, a 3 MB file-size limit on the recorder process:
    writes then fail with EFBIG instead of ENOSPC)."""
    import resource

    mnt = tmp_path / "small"
    mounted = _mount_tmpfs(mnt)
    if not mounted:
        mnt.mkdir(exist_ok=True)
    bag = mnt / "bag"
    rig = None
    try:
        rig = Rig(tmp_path, domain(42), bag)
        if not mounted:
            resource.prlimit(rig.recorder.pid, resource.RLIMIT_FSIZE, (3 << 20, 3 << 20))
        try:
            rc = rig.recorder.proc.wait(180)
        except subprocess.TimeoutExpired:
            pytest.fail("the recorder did not stop on the full disk\n" + rig.logs())
        log = rig.recorder.log()
        assert rc == 1, log
        assert "Traceback" not in log, log
        lines = [ln for ln in log.splitlines() if "recording stopped" in ln]
        assert len(lines) == 1, log
        reason = "No space left on device" if mounted else "File too large"
        assert lines[0].startswith("bearing_recorder: recording stopped: cannot write") and reason in lines[0]
        assert "bearing-sim bag reindex" in lines[0]
        # the other nodes are unaffected: the sensor keeps publishing, the probe keeps receiving
        n_at_stop = rig.n_batches()
        assert rig.probe.wait_for(lambda: rig.n_batches() >= n_at_stop + 10, 60), rig.logs()
        assert rig.sensor.alive()
        # the bag up to the failure is readable, then (copied off the full disk) reindexable
        copy = tmp_path / "copy"
        shutil.copytree(bag, copy)
        warnings: list[str] = []
        accel, _fs, meta = read_acceleration_mcap(copy, warn=warnings.append)
        n = _check_stream_is_probe_prefix(accel, meta, rig)
        assert n >= 1 and any("truncated bag" in w for w in warnings), warnings
        res = _bag_cli("reindex", str(copy))
        assert res.returncode == 0, res.stderr
        _check_repaired(copy, n)
        print(
            f"full disk ({'tmpfs 3 MB' if mounted else 'RLIMIT_FSIZE 3 MB'}): {n} batches recovered "
            f"({n * N_PER / FS:.1f} s of stream)"
        )
    finally:
        if rig is not None:
            rig.close()
        if mounted:
            subprocess.run(["umount", "-l", str(mnt)], capture_output=True, timeout=30)


class _FullFile:
    """A binary file that fails with ENOSPC once ``limit`` bytes have been written (a full disk)."""

    def __init__(self, path: Path, limit: int):
        self._fh = open(path, "wb")
        self.limit = limit
        self.written = 0

    def write(self, data) -> int:
        if self.written + len(data) > self.limit:
            room = self.limit - self.written
            self._fh.write(bytes(data[:room]))  # a partial write, as a filling disk does
            self.written = self.limit
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.written += len(data)
        return self._fh.write(data)

    def flush(self) -> None:
        self._fh.flush()

    def fileno(self) -> int:
        return self._fh.fileno()

    def tell(self) -> int:
        return self._fh.tell()

    def close(self) -> None:
        self._fh.close()


def test_writer_on_full_disk_fails_once_with_one_line(tmp_path):
    from bearing_sim_ros.io.rosbag import _cdr_pointcloud2, reindex_bag

    x = np.sin(np.arange(200_000) * 0.01)
    bag = tmp_path / "bag"
    w = BagWriter(
        bag, custom_data={"a": 1}, chunk_size=64 * 1024, flush_period_s=None, opener=lambda p: _FullFile(p, 400_000)
    )
    w.add_topic("/accel/batch", M.TYPE_POINTCLOUD2)
    errors = []
    for k in range(200):
        a = k * 1000
        data = _cdr_pointcloud2(a * 50_000, "f", M.BATCH_FIELDS, 1000, M.encode_batch_payload(x[a : a + 1000], a, FS))
        try:
            w.write("/accel/batch", data, 10**18 + a * 50_000)
        except BagWriteError as exc:
            errors.append(exc)
            break
    assert len(errors) == 1
    (err,) = errors
    assert err.errno == errno.ENOSPC and "\n" not in str(err) and "No space left on device" in str(err)
    with pytest.raises(BagWriteError):  # it stays failed
        w.write("/accel/batch", data, 10**18)
    w.close()  # does not raise: only closes the file
    warnings: list[str] = []
    accel, _fs, meta = read_acceleration_mcap(bag, warn=warnings.append)
    assert meta["first_index"] == 0 and meta["missing_samples"] == 0 and meta["a"] == 1
    n = accel.size // 1000
    assert n >= 1 and np.array_equal(accel, x[: accel.size]) and len(warnings) == 1
    out = reindex_bag(bag, warn=lambda m: None)
    assert out["rewritten"] and out["topics"]["/accel/batch"] == n


def test_recorder_refuses_existing_output_unless_overwrite(tmp_path):
    from ros_harness import NodeProcess

    dom = domain(43)
    old = tmp_path / "old.mcap"
    old.write_bytes(b"precious")
    existing_dir = tmp_path / "olddir"
    existing_dir.mkdir()
    (existing_dir / "notes.txt").write_text("mine")
    for target in (old, existing_dir):
        p = NodeProcess(
            "bearing_sim_ros.nodes.recorder", {"output": str(target)}, dom, tmp_path, name=f"refuse_{target.name}"
        )
        try:
            rc = p.proc.wait(60)
        finally:
            p.stop()
        log = p.log()
        assert rc == 2, log
        assert "Traceback" not in log
        (line,) = [ln for ln in log.splitlines() if "exists" in ln]
        assert str(target) in line and "overwrite:=true" in line
    assert old.read_bytes() == b"precious" and (existing_dir / "notes.txt").read_text() == "mine"
    # overwrite:=true replaces the file (a directory that holds more than a bag is still refused)
    p = NodeProcess(
        "bearing_sim_ros.nodes.recorder",
        {"output": str(old), "overwrite": True, "duration_s": 0.5},
        dom,
        tmp_path,
        name="overwrite",
    )
    try:
        assert p.proc.wait(60) == 0, p.log()
    finally:
        p.stop()
    assert inspect_mcap(old).complete
    p = NodeProcess(
        "bearing_sim_ros.nodes.recorder",
        {"output": str(existing_dir), "overwrite": True},
        dom,
        tmp_path,
        name="overwrite_dir",
    )
    try:
        assert p.proc.wait(60) == 2, p.log()
    finally:
        p.stop()
    assert (existing_dir / "notes.txt").read_text() == "mine"
