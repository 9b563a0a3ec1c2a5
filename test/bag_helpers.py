"""Shared by the test_bag_*.py modules: a sensor and a bearing_recorder as real processes over DDS, with an
in-process probe counting what the sensor published."""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import NodeProcess, Probe, pick_domain_id  # noqa: E402

FS = 20000.0
N_PER = 1000  # samples per accel/batch message: 20 messages/s


def domain(offset: int) -> int:
    """This module's domain id (the session's, shifted so that the bag test modules never share one)."""
    return 1 + (pick_domain_id() - 1 + offset) % 100


class Rig:
    """Probe (reliable, deep queue) + recorder + sensor; the sensor waits for both subscribers so that the
    probe and the recorder both get the stream from sample 0."""

    def __init__(
        self,
        tmp: Path,
        dom: int,
        output: Path,
        recorder_params: dict | None = None,
        sensor_params: dict | None = None,
        start_sensor: bool = True,
    ):
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import PointCloud2

        self.tmp, self.dom, self.output = tmp, dom, output
        self.procs: list[NodeProcess] = []
        self.probe = Probe(dom)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        self.batches = self.probe.subscribe(PointCloud2, "/accel/batch", qos=qos)
        self.recorder = self.start(
            "bearing_sim_ros.nodes.recorder",
            {"output": str(output), "discovery_period_s": 0.05, **(recorder_params or {})},
        )
        self.sensor = None
        if start_sensor:
            self.sensor = self.start(
                "bearing_sim_ros.nodes.sensor",
                {
                    "sample_rate_hz": FS,
                    "samples_per_message": N_PER,
                    "speed_rpm": 1500.0,
                    "wait_for_subscribers": 2,
                    **(sensor_params or {}),
                },
            )

    def start(self, module: str, params: dict, name: str | None = None) -> NodeProcess:
        p = NodeProcess(module, params, self.dom, self.tmp, name=name)
        self.procs.append(p)
        return p

    def n_batches(self) -> int:
        with self.probe.lock:
            return len(self.batches)

    def probe_first_indexes(self) -> list[int]:
        from bearing_sim_ros.io import wire as M

        with self.probe.lock:
            return [M.batch_from_msg(m).first_index for _t, m in self.batches]

    def logs(self) -> str:
        return "\n".join(f"--- {p.name}\n{p.log()[-3000:]}" for p in self.procs)

    def close(self) -> None:
        try:
            for p in self.procs:
                p.stop()
        finally:
            self.probe.close()
