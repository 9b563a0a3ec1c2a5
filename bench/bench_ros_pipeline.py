"""Benchmark: sensor + monitor (+ recorder) over DDS at 20 kHz for 60 s (default), started as a ROS user does.

    python bench/bench_ros_pipeline.py [--seconds 60] [--fs 20000] [--samples-per-message 1000] [--no-record]
        [--python-m]

By default the package is built with ``colcon build`` into a scratch workspace and the three nodes are started
by ``ros2 launch bearing_sim_ros bearing_sim.launch.py record:=true`` (the real launch system, installed from
``../shared/ros2cli`` by ``scripts/setup-venv.sh``); ``--python-m`` starts sensor and monitor as
``python -m`` processes instead (no ros2 CLI needed).

Prints: samples/s received, lost samples (must be 0), CPU per node (from /proc/<pid>/stat), the monitor's
latency from its window's last sample to the published result (receive time of monitor/indicators minus
its stamp), the sensor's real-time headroom (model real-time factor and publish lag from its
/diagnostics) and, with the recorder, the samples in the bag against those the sensor published.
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

from ros2_cli import Ros2Workspace, ros2_available  # noqa: E402
from ros_harness import NodeProcess, Probe, cpu_seconds, pick_domain_id  # noqa: E402

from bearing_sim_ros.io import wire as M  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--fs", type=float, default=20000.0)
    ap.add_argument("--samples-per-message", type=int, default=1000)
    ap.add_argument("--log-dir", default="/tmp")
    ap.add_argument("--no-record", action="store_true", help="without the recorder")
    ap.add_argument("--python-m", action="store_true", help="python -m processes instead of ros2 launch")
    args = ap.parse_args()
    if not args.python_m and not ros2_available():
        print(
            "bench_ros_pipeline: the ros2 CLI is not installed (scripts/setup-venv.sh); use --python-m", file=sys.stderr
        )
        return 2

    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState, PointCloud2

    domain = (pick_domain_id() + 50) % 100 + 1
    probe = Probe(domain, "bench_probe")
    procs = []
    ws = None
    bag = None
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
        metrics = probe.subscribe(JointState, M.TOPIC_INDICATORS)
        diag = probe.subscribe(DiagnosticArray, M.TOPIC_DIAGNOSTICS)
        if args.python_m:
            monitor = NodeProcess(
                "bearing_sim_ros.nodes.monitor", {"publish_rate_hz": 2.0}, domain, args.log_dir, name="bench_monitor"
            )
            sensor = NodeProcess(
                "bearing_sim_ros.nodes.sensor",
                {"sample_rate_hz": args.fs, "samples_per_message": args.samples_per_message, "wait_for_subscribers": 2},
                domain,
                args.log_dir,
                name="bench_sensor",
            )
            procs = [sensor, monitor]
            node_pids = {"bearing_sensor": sensor.pid, "bearing_monitor": monitor.pid}
            launch = None
        else:
            import tempfile

            root = Path(tempfile.mkdtemp(prefix="bench_ros_pipeline_"))
            ws = Ros2Workspace(root / "ws")
            params = root / "sensor.yaml"
            params.write_text(
                "/**:\n  ros__parameters:\n"
                f"    sample_rate_hz: {args.fs!r}\n"
                f"    samples_per_message: {args.samples_per_message}\n"
            )
            cmd = ["ros2", "launch", "bearing_sim_ros", "bearing_sim.launch.py", f"sensor_params:={params}"]
            if not args.no_record:
                bag = root / "bag"
                cmd += ["record:=true", f"bag:={bag}"]
            launch = ws.start(cmd, domain, name="bench_launch")
            procs = [launch]
        if not probe.wait_for(lambda: counter["msgs"] > 0, timeout=120):
            print("\n".join(p.log()[-3000:] for p in procs))
            return 1
        if launch is not None:
            node_pids = _launched_node_pids(launch.pid)
        cpu0 = {name: cpu_seconds(pid) for name, pid in node_pids.items()}
        w0 = time.monotonic()
        time.sleep(args.seconds)
        wall = time.monotonic() - w0
        cpu1 = {name: cpu_seconds(pid) for name, pid in node_pids.items()}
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
        how = "python -m" if args.python_m else "ros2 launch" + ("" if args.no_record else " record:=true")
        print(
            f"bench_ros_pipeline ({how}): fs {args.fs:g} Hz, {args.samples_per_message} samples/message, "
            f"{wall:.0f} s measured"
        )
        print(
            f"  samples received      {n} in {msgs} messages; {n / span:.1f} samples/s "
            f"({(n / span / args.fs - 1) * 100:+.3f} % of fs)"
        )
        print(f"  lost samples          probe {expected - n}, monitor {monitor_vals.get('lost_samples', '?')}")
        for name in node_pids:
            print(f"  CPU {name:16s}  {(cpu1[name] - cpu0[name]) / wall * 100:.1f} % of one core")
        if lat.size:
            print(
                f"  monitor latency       median {np.median(lat) * 1e3:.0f} ms, 95th {np.percentile(lat, 95) * 1e3:.0f}"
                f" ms, max {lat.max() * 1e3:.0f} ms over {lat.size} results (window end -> result received)"
            )
        print(
            f"  sensor headroom       model real-time factor {sensor_vals.get('real_time_factor', '?')} "
            f"(simulated s per compute s), publish lag max {sensor_vals.get('max_lag_s', '?')} s, "
            f"late batches {sensor_vals.get('messages_late', '?')}"
        )
        ok = expected == n
        if bag is not None:
            published = int(float(sensor_vals.get("samples_published", "nan")))
            for p in procs:
                p.stop()
            recorded = _bag_samples(bag)
            # the recorder stops after the sensor (SIGINT to the launch reaches all nodes together), so it
            # holds at least what the probe saw, from sample 0
            print(
                f"  bag                   {recorded['samples']} samples from index {recorded['first_index']}, "
                f"{recorded['missing']} missing inside; sensor had published {published} at its last "
                f"/diagnostics, probe received {n}"
            )
            ok = ok and recorded["missing"] == 0 and recorded["first_index"] == 0
        return 0 if ok else 2
    finally:
        for p in procs:
            p.stop()
        probe.close()
        if ws is not None:
            ws.close()


def _launched_node_pids(launch_pid: int) -> dict[str, int]:
    """The node processes a ``ros2 launch`` started (its descendants), by executable name."""
    pids: dict[str, int] = {}
    children = {launch_pid}
    for _ in range(4):  # launch -> node processes (possibly through a shell)
        nxt = set()
        for proc in Path("/proc").iterdir():
            if not proc.name.isdigit():
                continue
            try:
                stat = (proc / "stat").read_text()
                ppid = int(stat.rsplit(")", 1)[1].split()[1])
                cmd = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            except (OSError, ValueError, IndexError):
                continue
            if ppid in children:
                nxt.add(int(proc.name))
                for exe in ("bearing_sensor", "bearing_monitor", "bearing_recorder"):
                    if f"lib/bearing_sim_ros/{exe}" in cmd:
                        pids[exe] = int(proc.name)
        children = nxt
    return pids


def _bag_samples(bag: Path) -> dict:
    from bearing_sim_ros.io.rosbag import read_acceleration_mcap

    accel, _fs, meta = read_acceleration_mcap(bag, allow_gaps=True)
    return {
        "samples": int(np.isfinite(accel).sum()),
        "first_index": int(meta["first_index"]),
        "missing": int(meta["missing_samples"]),
    }


if __name__ == "__main__":
    sys.exit(main())
