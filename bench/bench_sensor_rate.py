"""How fast the sensor streams: simulated seconds per wall second, as fast as possible and in real time.

    .venv/bin/python bench/bench_sensor_rate.py [--fs 2000] [--samples-per-message 200] [--batches 60]

The timing figures that tests must not assert (a loaded machine changes them): ``realtime:=false`` runs the
model as fast as it can (the figure is its real-time factor through ROS, publishing included); ``realtime:=true``
should give 1.00 and a small lag. Each mode runs the sensor as a process (``python -m``) and an in-process
probe that counts the batches; ``ROS_DOMAIN_ID`` from ``--domain`` (default: from the pid).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "test"))
sys.path.insert(0, str(HERE.parent))

from ros_harness import NodeProcess, Probe, pick_domain_id  # noqa: E402

from bearing_sim_ros.io import wire as M  # noqa: E402


def run_mode(realtime: bool, fs: float, n_per: int, batches: int, domain: int) -> dict:
    """Stream ``batches`` batches in one mode; simulated seconds per wall second and the lag (s)."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2

    probe = Probe(domain, name="bench_rate_probe")
    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
    got = probe.subscribe(PointCloud2, M.TOPIC_BATCH, qos=qos)
    with tempfile.TemporaryDirectory() as tmp:
        node = NodeProcess(
            "bearing_sim_ros.nodes.sensor",
            {"sample_rate_hz": fs, "samples_per_message": n_per, "realtime": realtime, "wait_for_subscribers": 1},
            domain,
            tmp,
        )
        try:
            if not probe.wait_for(lambda: len(got) >= batches + 5, timeout=300):
                raise SystemExit("bench_sensor_rate: too few batches\n" + node.log()[-2000:])
        finally:
            node.stop()
            probe.close()
    items = [(t, M.batch_from_msg(m)) for t, m in got[5 : batches + 5]]  # after the start-up transient
    recv = np.array([t for t, _ in items], dtype=np.float64) * 1e-9
    first = np.array([b.first_index for _, b in items])
    lag = recv - np.array([b.last_stamp_ns for _, b in items]) * 1e-9
    signal_s = (first[-1] - first[0]) / fs
    return {
        "realtime": realtime,
        "signal_s": signal_s,
        "wall_s": recv[-1] - recv[0],
        "rate": signal_s / (recv[-1] - recv[0]),
        "lag_median_s": float(np.median(lag)),
        "lag_max_s": float(lag.max()),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fs", type=float, default=2000.0, help="sample rate (Hz)")
    ap.add_argument("--samples-per-message", type=int, default=200)
    ap.add_argument("--batches", type=int, default=60)
    ap.add_argument("--domain", type=int, default=None)
    args = ap.parse_args(argv)
    domain = args.domain if args.domain is not None else pick_domain_id()
    for realtime in (False, True):
        t0 = time.monotonic()
        r = run_mode(realtime, args.fs, args.samples_per_message, args.batches, domain)
        print(
            f"realtime={str(realtime).lower():5s}: {r['signal_s']:.2f} s of signal in {r['wall_s']:.2f} s "
            f"wall -> {r['rate']:.2f} simulated s per s; lag median {r['lag_median_s'] * 1e3:.1f} ms, "
            f"max {r['lag_max_s'] * 1e3:.1f} ms (run {time.monotonic() - t0:.0f} s)",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
