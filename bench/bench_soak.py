"""Soak benchmark: sensor + monitor + recorder for a long time (default 60 min), started by ``ros2 launch``.

    python bench/bench_soak.py [--minutes 60] [--fs 20000] [--samples-per-message 1000] [--json out.json]

The package is colcon-built into a scratch workspace and started as a ROS user does
(``ros2 launch bearing_sim_ros bearing_sim.launch.py record:=true bag:=DIR``); an independent probe node
subscribes to ``accel/batch`` and counts every sample by its index. Every ``--sample-s`` seconds it reads each
node's resident memory (``/proc/<pid>/status`` VmRSS) and CPU time. At the end (SIGINT to the launch, as Ctrl-C)
it prints:

* samples published (the sensor's last ``/diagnostics``), received by the probe (and its gaps), recorded in the
  bag (read back with ``rosbags``, a reader this project did not write);
* late batches and the maximum publish lag (sensor ``/diagnostics``), skips if the sensor had to skip ahead;
* the monitor's lost samples, bad messages, and its worst result latency;
* memory slope per process in kB/min (least-squares line through the samples after ``--warmup-min``), CPU %.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "test"))
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from bench_ros_pipeline import _launched_node_pids  # noqa: E402
from ros2_cli import Ros2Workspace, ros2_available  # noqa: E402
from ros_harness import Probe, cpu_seconds, pick_domain_id  # noqa: E402

from bearing_sim_ros.io import wire as M  # noqa: E402


def rss_kb(pid: int) -> float:
    """Resident set size of a process in kB (VmRSS of /proc/<pid>/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return float(line.split()[1])
    return float("nan")


def slope_kb_per_min(t_s: np.ndarray, kb: np.ndarray) -> float:
    """Least-squares slope of memory over time, kB per minute."""
    if t_s.size < 3:
        return float("nan")
    return float(np.polyfit(t_s / 60.0, kb, 1)[0])


def bag_sample_count(bag: Path, topic_suffix: str = M.TOPIC_BATCH) -> dict:
    """Samples in the bag's batch stream, read with ``rosbags`` (independent of this project's reader)."""
    from rosbags.highlevel import AnyReader

    n = 0
    first = None
    indexes = []
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic.endswith(topic_suffix)]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            b = M.batch_from_msg(msg)
            indexes.append((b.first_index, b.n))
            n += b.n
            first = b.first_index if first is None else min(first, b.first_index)
    indexes.sort()
    holes = sum(1 for (a, na), (b, _) in zip(indexes, indexes[1:], strict=False) if b > a + na)
    return {"samples": n, "messages": len(indexes), "first_index": first, "holes": holes}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=60.0, help="how long to run (default 60)")
    ap.add_argument("--fs", type=float, default=20000.0, help="sample rate in Hz")
    ap.add_argument("--samples-per-message", type=int, default=1000)
    ap.add_argument("--sample-s", type=float, default=10.0, help="memory sampling period in s")
    ap.add_argument("--warmup-min", type=float, default=2.0, help="minutes left out of the memory slope")
    ap.add_argument("--json", help="also write the figures to this JSON file")
    args = ap.parse_args()
    if args.minutes <= 0 or args.fs <= 0 or args.sample_s <= 0:
        ap.error("--minutes, --fs and --sample-s must be positive")
    if not ros2_available():
        print("bench_soak: the ros2 CLI is not installed (run scripts/setup-venv.sh)", file=sys.stderr)
        return 2

    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2

    root = Path(tempfile.mkdtemp(prefix="bench_soak_"))
    ws = Ros2Workspace(root / "ws")
    domain = (pick_domain_id() + 71) % 100 + 1
    probe = Probe(domain, "soak_probe")
    counter = {"n": 0, "msgs": 0, "expected": None, "gaps": 0, "lost": 0, "first": None}
    latest: dict[str, dict] = {}

    def on_batch(msg) -> None:
        b = M.batch_from_msg(msg)
        if counter["first"] is None:
            counter["first"] = b.first_index
        if counter["expected"] is not None and b.first_index != counter["expected"]:
            counter["gaps"] += 1
            counter["lost"] += b.first_index - counter["expected"]
        counter["expected"] = b.first_index + b.n
        counter["n"] += b.n
        counter["msgs"] += 1

    def on_diag(arr) -> None:
        for st in arr.status:
            key = "sensor" if "bearing_sensor" in st.name else "monitor" if "bearing_monitor" in st.name else None
            if key:
                latest[key] = {kv.key: kv.value for kv in st.values}

    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=500, reliability=ReliabilityPolicy.RELIABLE)
    probe.subscribe(PointCloud2, M.TOPIC_BATCH, on_batch, qos=qos, keep=False)
    probe.subscribe(DiagnosticArray, M.TOPIC_DIAGNOSTICS, on_diag, keep=False)
    params = root / "sensor.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n"
        f"    sample_rate_hz: {args.fs!r}\n    samples_per_message: {args.samples_per_message}\n"
    )
    bag = root / "bag"
    launch = ws.start(
        [
            "ros2",
            "launch",
            "bearing_sim_ros",
            "bearing_sim.launch.py",
            "record:=true",
            f"bag:={bag}",
            f"sensor_params:={params}",
        ],
        domain,
        name="soak_launch",
    )
    series: dict[str, list[tuple[float, float]]] = {}
    try:
        if not probe.wait_for(lambda: counter["msgs"] > 0, timeout=180):
            print(launch.log()[-4000:])
            return 1
        pids = _launched_node_pids(launch.pid)
        cpu0 = {k: cpu_seconds(p) for k, p in pids.items()}
        t0 = time.monotonic()
        end = t0 + args.minutes * 60.0
        next_report = t0 + 300.0
        while time.monotonic() < end:
            now = time.monotonic() - t0
            for name, pid in pids.items():
                series.setdefault(name, []).append((now, rss_kb(pid)))
            if time.monotonic() >= next_report:
                with probe.lock:
                    print(f"  {now / 60:5.1f} min: received {counter['n']} samples, lost {counter['lost']}", flush=True)
                next_report += 300.0
            assert launch.alive(), launch.log()[-4000:]
            time.sleep(min(args.sample_s, max(0.0, end - time.monotonic())))
        wall = time.monotonic() - t0
        cpu1 = {k: cpu_seconds(p) for k, p in pids.items()}
        time.sleep(2.5)  # one more /diagnostics of each node after the measured span
        with probe.lock:
            received, lost, gaps, first = counter["n"], counter["lost"], counter["gaps"], counter["first"]
            sensor, monitor = dict(latest.get("sensor", {})), dict(latest.get("monitor", {}))
    finally:
        code = launch.stop(timeout=30.0)
        probe.close()
    recorded = bag_sample_count(bag)
    figures = {
        "minutes": wall / 60.0,
        "sample_rate_hz": args.fs,
        "samples_per_message": args.samples_per_message,
        "published": sensor.get("samples_published"),
        "received_by_probe": received,
        "probe_first_index": first,
        "probe_lost": lost,
        "probe_gaps": gaps,
        "recorded": recorded["samples"],
        "bag_first_index": recorded["first_index"],
        "bag_holes": recorded["holes"],
        "late_batches": sensor.get("messages_late"),
        "max_lag_s": sensor.get("max_lag_s"),
        "skips": sensor.get("skips"),
        "samples_skipped": sensor.get("samples_skipped"),
        "monitor_lost_samples": monitor.get("lost_samples"),
        "monitor_bad_messages": monitor.get("bad_messages"),
        "monitor_max_latency_s": monitor.get("max_latency_s"),
        "launch_exit_code": code,
        "memory_slope_kb_per_min": {},
        "memory_kb_end": {},
        "cpu_percent": {},
    }
    for name, pts in series.items():
        arr = np.array(pts)
        keep = arr[:, 0] >= args.warmup_min * 60.0
        figures["memory_slope_kb_per_min"][name] = slope_kb_per_min(arr[keep, 0], arr[keep, 1])
        figures["memory_kb_end"][name] = float(arr[-1, 1])
        figures["cpu_percent"][name] = (cpu1[name] - cpu0[name]) / wall * 100.0
    print(
        f"bench_soak: {figures['minutes']:.1f} min at {args.fs:g} Hz, {args.samples_per_message} samples/message "
        "(ros2 launch record:=true)"
    )
    for key in (
        "published",
        "received_by_probe",
        "probe_first_index",
        "probe_lost",
        "probe_gaps",
        "recorded",
        "bag_first_index",
        "bag_holes",
        "late_batches",
        "max_lag_s",
        "skips",
        "samples_skipped",
        "monitor_lost_samples",
        "monitor_bad_messages",
        "monitor_max_latency_s",
        "launch_exit_code",
    ):
        print(f"  {key:24s} {figures[key]}")
    for name in figures["memory_slope_kb_per_min"]:
        print(
            f"  {name:24s} memory slope {figures['memory_slope_kb_per_min'][name]:+.1f} kB/min, "
            f"RSS at end {figures['memory_kb_end'][name] / 1024:.1f} MB, CPU {figures['cpu_percent'][name]:.1f} %"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2, default=str))
    ws.remove()
    return 0


if __name__ == "__main__":
    sys.exit(main())
