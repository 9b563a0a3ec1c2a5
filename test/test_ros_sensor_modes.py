"""The sensor's other modes as a real process: as fast as possible (``realtime:=false``) with one REP 145
``sensor_msgs/Imu`` per sample at a low rate."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import NodeProcess, Probe, pick_domain_id  # noqa: E402

from bearing_sim_ros.nodes import messages as M  # noqa: E402

FS = 2000.0
N_PER = 200


def run_domain() -> int:
    return 1 + (pick_domain_id() + 37) % 100


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    domain = run_domain()
    probe = Probe(domain, name="modes_probe")
    procs = []
    try:
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import Imu, PointCloud2

        reliable = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        batches = probe.subscribe(PointCloud2, M.TOPIC_BATCH, qos=reliable)
        imus = probe.subscribe(Imu, M.TOPIC_IMU, qos=reliable)
        procs.append(
            NodeProcess(
                "bearing_sim_ros.nodes.sensor",
                {
                    "sample_rate_hz": FS,
                    "samples_per_message": N_PER,
                    "publish_imu": True,
                    "realtime": False,
                    "noise_stddev": 0.5,
                    "wait_for_subscribers": 1,
                },
                domain,
                tmp_path_factory.mktemp("modes"),
            )
        )
        if not probe.wait_for(lambda: len(batches) >= 60, timeout=120):
            pytest.fail("too few batches\n" + procs[0].log())
        time.sleep(1.0)
        yield batches, imus
    finally:
        for p in procs:
            p.stop()
        probe.close()


def test_as_fast_as_possible_runs_ahead_of_the_clock(run):
    """The mode seen in the published data, not in wall time (no timing bound a loaded machine can break):
    with realtime:=true a batch is never published before its last sample's stream time, so a batch that
    arrives before that time proves the as-fast-as-possible mode (the figure, simulated seconds per wall
    second, is bench/bench_sensor_rate.py's)."""
    batches, _ = run
    with_recv = [(t, M.batch_from_msg(m)) for t, m in batches[:60]]
    assert any(t_recv < b.last_stamp_ns for t_recv, b in with_recv), "no batch ahead of its stream time"
    decoded = [b for _, b in with_recv]
    first = np.array([b.first_index for b in decoded])
    np.testing.assert_array_equal(np.diff(first), N_PER)  # contiguous, nothing dropped
    stamps = np.array([b.stamp_ns for b in decoded])
    np.testing.assert_array_equal(np.diff(stamps), int(N_PER / FS * 1e9))  # the stream's own time base


def test_imu_per_sample_follows_rep_145(run):
    batches, imus = run
    decoded = {M.batch_from_msg(m).first_index: M.batch_from_msg(m) for _, m in batches}
    batch = decoded[0]
    by_stamp = {M.stamp_ns(m.header.stamp): m for _, m in imus}
    matched = 0
    for i in range(N_PER):
        stamp = M.sample_time_ns(batch.stamp_ns, i, FS)
        if stamp in by_stamp:
            msg = by_stamp[stamp]
            # Specific force: the vibration plus +g on the up axis; x, y not measured.
            assert msg.linear_acceleration.z == pytest.approx(batch.accel[i] + 9.80665, abs=1e-9)
            assert msg.linear_acceleration.x == 0.0 and msg.linear_acceleration.y == 0.0
            matched += 1
    assert matched >= 0.9 * N_PER
    msg = imus[0][1]
    assert msg.orientation_covariance[0] == -1.0 and msg.angular_velocity_covariance[0] == -1.0
    assert msg.linear_acceleration_covariance[0] == pytest.approx(0.25)  # noise_stddev^2


def test_param_tool_sets_gets_and_refuses(run, tmp_path):
    """``bearing_param`` (the stand-in for ``ros2 param``) against the running sensor."""
    import subprocess

    from ros_harness import REPO, ros_env

    env = ros_env(run_domain())

    def tool(*args):
        return subprocess.run(
            [sys.executable, "-m", "bearing_sim_ros.nodes.param_tool", *args],
            env=env,
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=60,
        )

    ok = tool("set", "/bearing_sensor", "load_n", "23", "grease", "LGEV2")
    assert ok.returncode == 0, ok.stderr
    got = tool("get", "/bearing_sensor", "load_n", "grease")
    assert "load_n: 23.0" in got.stdout and "grease: LGEV2" in got.stdout
    bad = tool("set", "/bearing_sensor", "load_n", "-4")
    assert bad.returncode == 1 and "load_n" in bad.stderr and "out of range" in bad.stderr
    assert "load_n: 23.0" in tool("get", "/bearing_sensor", "load_n").stdout  # unchanged
    described = tool("describe", "/bearing_sensor", "load_n")
    assert "[0, 5000]" in described.stdout


BURST_WRITER = """
import sys, time
import numpy as np
import rclpy
from sensor_msgs.msg import PointCloud2
from bearing_sim_ros.nodes import messages as M
rclpy.init()
node = rclpy.create_node("burst_writer")
pub = node.create_publisher(PointCloud2, M.TOPIC_BATCH, M.batch_qos(realtime=sys.argv[1] == "paced"))
deadline = time.monotonic() + 30
while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
    time.sleep(0.05)
time.sleep(1.0)  # the reader's side of discovery
accel = np.zeros(int(sys.argv[3]))
msgs = [M.batch_msg(accel, k * accel.size, 2000.0, k, "burst") for k in range(int(sys.argv[2]))]
for msg in msgs:  # built first: the burst is as fast as publish() goes
    pub.publish(msg)
time.sleep(20.0)  # keep the writer (and its history) alive for the repairs
"""


def test_as_fast_as_possible_batch_qos_loses_nothing_to_a_slow_reader():
    """The writer QoS of ``realtime:=false`` (keep-all), in a process of its own, against a reader that takes
    3 ms per batch: a burst of 2000 batches published back to back (faster than the sensor ever writes)
    arrives complete and in order. The same burst with the paced mode's keep-last 50 (writer argument "paced")
    lost 446 of the 2000 here, and the sensor once lost 2 batches in CI that way, on a loaded machine."""
    import subprocess

    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from ros_harness import REPO, ros_env
    from sensor_msgs.msg import PointCloud2

    domain = 1 + (pick_domain_id() + 59) % 100
    reader = Probe(domain, name="burst_reader")
    n_burst = 2000
    writer = subprocess.Popen(
        [sys.executable, "-c", BURST_WRITER, "afap", str(n_burst), str(N_PER)],
        env=ros_env(domain),
        cwd=REPO,
    )
    try:
        got: list[int] = []

        def slow(msg):
            got.append(M.batch_from_msg(msg).first_index)
            time.sleep(0.003)

        reliable = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        reader.subscribe(PointCloud2, M.TOPIC_BATCH, callback=slow, qos=reliable, keep=False)
        reader.wait_for(lambda: len(got) >= n_burst, timeout=60)
        np.testing.assert_array_equal(np.array(got), N_PER * np.arange(n_burst))
    finally:
        writer.kill()
        writer.wait()
        reader.close()
