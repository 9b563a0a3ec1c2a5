"""Benchmark: sensor + monitor as processes over DDS at 20 kHz for 60 s (default).

    python bench/bench_ros_pipeline.py [--seconds 60] [--fs 20000] [--samples-per-message 1000]

Prints: samples/s received, lost samples (must be 0), CPU per node (from /proc/<pid>/stat), the monitor's
latency from its window's last sample to the published result (receive time of monitor/fault_metrics minus
its stamp), and the sensor's real-time headroom (model real-time factor and publish lag from its
/diagnostics).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "test"))
sys.path.insert(0, str(HERE.parent))

from ros_harness import NodeProcess, Probe, cpu_seconds, pick_domain_id  # noqa: E402

from bearing_sim_ros.nodes import messages as M  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--fs", type=float, default=20000.0)
    ap.add_argument("--samples-per-message", type=int, default=1000)
    ap.add_argument("--log-dir", default="/tmp")
    args = ap.parse_args()

    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2

    domain = (pick_domain_id() + 50) % 100 + 1
    probe = Probe(domain, "bench_probe")
    procs = []
    try:
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.BEST_EFFORT)
        counter = {"n": 0, "msgs": 0, "first": None, "last": None, "t0": None, "t1": None}

        def on_batch(msg):
            b = M.batch_from_msg(msg)
            now = time.time_ns()
            if counter["first"] is None:
                counter["first"], counter["t0"] = b.first_index, now
            counter["n"] += b.n
            counter["msgs"] += 1
            counter["last"] = b.first_index + b.n
            counter["t1"] = now

        probe.subscribe(PointCloud2, M.TOPIC_BATCH, on_batch, qos=qos, keep=False)
        metrics = probe.subscribe(PointCloud2, M.TOPIC_METRICS)
        diag = probe.subscribe(DiagnosticArray, M.TOPIC_DIAGNOSTICS)
        monitor = NodeProcess("bearing_sim_ros.nodes.monitor", {"publish_rate_hz": 2.0}, domain, args.log_dir,
                              name="bench_monitor")
        sensor = NodeProcess("bearing_sim_ros.nodes.sensor", {
            "sample_rate_hz": args.fs, "samples_per_message": args.samples_per_message,
            "wait_for_subscribers": 2}, domain, args.log_dir, name="bench_sensor")
        procs = [sensor, monitor]
        if not probe.wait_for(lambda: counter["msgs"] > 0, timeout=120):
            print(sensor.log(), monitor.log())
            return 1
        cpu0 = {p.name: cpu_seconds(p.pid) for p in procs}
        w0 = time.monotonic()
        time.sleep(args.seconds)
        wall = time.monotonic() - w0
        cpu1 = {p.name: cpu_seconds(p.pid) for p in procs}
        with probe.lock:
            n, msgs = counter["n"], counter["msgs"]
            span = (counter["t1"] - counter["t0"]) * 1e-9
            expected = counter["last"] - counter["first"]
            met = list(metrics)
            diags = list(diag)
        lat = np.array([(t - M.stamp_ns(m.header.stamp)) * 1e-9 for t, m in met])
        sensor_vals, monitor_vals = {}, {}
        for _, arr in diags:
            for st in arr.status:
                vals = {kv.key: kv.value for kv in st.values}
                if "bearing_sensor" in st.name:
                    sensor_vals = vals
                elif "bearing_monitor" in st.name:
                    monitor_vals = vals
        print(f"bench_ros_pipeline: fs {args.fs:g} Hz, {args.samples_per_message} samples/message, "
              f"{wall:.0f} s measured")
        print(f"  samples received      {n} in {msgs} messages; {n / span:.1f} samples/s "
              f"({(n / span / args.fs - 1) * 100:+.3f} % of fs)")
        print(f"  lost samples          probe {expected - n}, monitor {monitor_vals.get('lost_samples', '?')}")
        for p in procs:
            print(f"  CPU {p.name:14s}    {(cpu1[p.name] - cpu0[p.name]) / wall * 100:.1f} % of one core")
        if lat.size:
            print(f"  monitor latency       median {np.median(lat) * 1e3:.0f} ms, 95th {np.percentile(lat, 95) * 1e3:.0f}"
                  f" ms, max {lat.max() * 1e3:.0f} ms over {lat.size} results (window end -> result received)")
        print(f"  sensor headroom       model real-time factor {sensor_vals.get('real_time_factor', '?')} "
              f"(simulated s per compute s), publish lag max {sensor_vals.get('max_lag_s', '?')} s, "
              f"late batches {sensor_vals.get('messages_late', '?')}")
        return 0 if expected == n else 2
    finally:
        for p in procs:
            p.stop()
        probe.close()


if __name__ == "__main__":
    sys.exit(main())
