"""The sensor's stream is the offline model, sample for sample (``ros2 run``), with the random slip effect too.

numba's random generator is per thread: a simulator built in the node's main thread and advanced in its stream
thread drew the slip jitter from an unseeded generator, so ``seed`` did not make the stream reproducible.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import Probe, pick_domain_id  # noqa: E402

from bearing_sim_ros.nodes import messages as M  # noqa: E402

pytestmark = [pytest.mark.ros]
DOM = int(os.environ.get("BEARING_TEST_DOMAIN", pick_domain_id())) + 4
N_PER = 1000
N_BATCHES = 5


@pytest.mark.parametrize("realism", ["clean", None])
def test_stream_equals_offline_simulation(ros2_ws, realism):
    """The stream is the library's simulation, sample for sample: with ``realism:=clean`` the paper's model,
    and on the sensor's default (no ``realism`` given) the realistic one (background, modes, acquisition
    filters, noise and cage slip, all seeded)."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2

    from bearing_sim_ros.model.config import SimConfig
    from bearing_sim_ros.model.simulator import BearingSimulator

    overrides = {"seed": 11} if realism is None else {"realism": realism, "seed": 11}
    probe = Probe(DOM, name="stream_probe")
    try:
        reliable = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
        batches = probe.subscribe(PointCloud2, M.TOPIC_BATCH, qos=reliable)
        args = [
            "ros2",
            "run",
            "bearing_sim_ros",
            "bearing_sensor",
            "--ros-args",
            "-p",
            "wait_for_subscribers:=1",
            "-p",
            f"samples_per_message:={N_PER}",
        ]
        for k, v in overrides.items():
            args += ["-p", f"{k}:={str(v).lower()}"]
        sensor = ros2_ws.start(args, DOM, name=f"stream_sensor_{realism}")
        try:
            assert probe.wait_for(lambda: len(batches) >= N_BATCHES, timeout=120), sensor.log()[-3000:]
        finally:
            assert sensor.stop() == 0, sensor.log()[-3000:]
        decoded = sorted((M.batch_from_msg(m) for _, m in batches), key=lambda b: b.first_index)[:N_BATCHES]
    finally:
        probe.close()
    assert [b.first_index for b in decoded] == [i * N_PER for i in range(N_BATCHES)]
    streamed = np.concatenate([b.accel for b in decoded])
    # in the stream's batch sizes: the chain's filters carry their state, equal to one long call to ~1e-15 only
    sim = BearingSimulator(SimConfig({"realism": "realistic", **overrides}))
    offline = np.concatenate([sim.advance(N_PER) for _ in range(N_BATCHES)])
    np.testing.assert_array_equal(streamed, offline.astype(streamed.dtype))  # the encoding's precision
