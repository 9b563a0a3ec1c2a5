"""Benchmark: the largest fleet of bearings at 20 kHz that streams in real time (issue 15 item 3).

    python bench/bench_fleet.py [--counts 1,2,4,8] [--duration 60] [--quick] [--fs 20000]
        [--samples-per-message 1000] [--scheme rk4] [--parallel] [--no-monitors] [--all] [--domain 152]

For each count N: ``ros2 launch bearing_sim_ros bearing_fleet.launch.py`` (the real launch system, the package
colcon-built into a scratch workspace, as in bench_ros_pipeline.py) with N bearings ``b0 .. b<N-1>`` (loads
spread over 42.6 .. 400 N, everything else at the defaults) and a ``bearing_monitor`` per bearing (each in its
bearing's namespace). The fleet waits for every bearing's monitor to subscribe; the measurement starts
``--warmup`` seconds after the first batch arrives and lasts ``--duration`` seconds. Real time means, over that
window: 0 late batches and 0 skips ahead (fleet /diagnostics ``messages_late``, ``skips``), 0 samples lost in
any monitor (monitor /diagnostics ``lost_samples``) and in this script's own subscription to every bearing's
accel/batch (gaps in the sample index), and the stream kept pace (samples received >= 99 % of N * fs * duration).

Prints first the fleet model's own cost per count (in this process, no ROS: CPU and wall seconds per simulated
second), then per count: late batches, skips, lost samples (monitors, probe), samples/s per bearing, the fleet's model
real-time factor (simulated s per compute s), CPU of the fleet and of all monitors (from /proc, % of one core)
and wall time; then the largest count that met every condition. Counts are tried in order; it stops after the
first count that fails unless ``--all``. ``--quick``: 15 s windows, 3 s warm-up (a smoke figure, not the
result). Wall-clock figures depend on what else runs on the machine.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "test"))
sys.path.insert(0, str(HERE.parent))

from ros2_cli import Ros2Workspace, ros2_available  # noqa: E402
from ros_harness import Probe, cpu_seconds  # noqa: E402

from bearing_sim_ros.io import wire as M  # noqa: E402


def _counts(text: str) -> list[int]:
    try:
        counts = [int(c) for c in text.split(",") if c.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated whole numbers, got {text!r}") from None
    if not counts or min(counts) < 1 or max(counts) > 64:
        raise argparse.ArgumentTypeError(f"counts must be between 1 and 64, got {text!r}")
    return counts


def fleet_yaml(n: int, fs: float, samples_per_message: int, scheme: str, subscribers: int, parallel: bool) -> str:
    """A parameters file for ``n`` bearings b0..b<n-1>, loads from 42.6 N to 400 N; the fleet streams once
    every accel/batch has ``subscribers`` subscribers."""
    lines = [
        "/**:",
        "  ros__parameters:",
        f'    bearings: "{",".join(f"b{i}" for i in range(n))}"',
        f"    sample_rate_hz: {fs!r}",
        f"    samples_per_message: {samples_per_message}",
        f"    wait_for_subscribers: {subscribers}",
        "    wait_timeout_s: 120.0",
        f"    parallel: {'true' if parallel else 'false'}",
    ]
    for i in range(n):
        load = 42.6 + (400.0 - 42.6) * i / max(1, n - 1)
        lines += [f"    b{i}:", f"      load_n: {load:.1f}", f'      solver.scheme: "{scheme}"']
    return "\n".join(lines) + "\n"


def node_pids(launch_pid: int) -> list[tuple[str, int]]:
    """(executable, pid) of every node a ``ros2 launch`` started (its descendants)."""
    found: list[tuple[str, int]] = []
    parents = {launch_pid}
    for _ in range(4):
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
            if ppid in parents:
                nxt.add(int(proc.name))
                for exe in ("bearing_fleet", "bearing_monitor"):
                    if f"lib/bearing_sim_ros/{exe}" in cmd:
                        found.append((exe, int(proc.name)))
        parents = nxt
    return found


class Watch:
    """This script's subscriptions: every bearing's accel/batch (index gaps) and /diagnostics (latest by name)."""

    def __init__(self, probe: Probe, names: list[str]):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import PointCloud2

        self.probe = probe
        self.samples = dict.fromkeys(names, 0)
        self.lost = dict.fromkeys(names, 0)
        self.expected: dict[str, int | None] = dict.fromkeys(names)
        self.status: dict[str, dict[str, str]] = {}
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.BEST_EFFORT)
        for name in names:
            probe.subscribe(PointCloud2, f"/{name}/{M.TOPIC_BATCH}", self._batch(name), qos=qos, keep=False)
        probe.subscribe(DiagnosticArray, M.TOPIC_DIAGNOSTICS, self._diag, keep=False)

    def _batch(self, name: str):
        def cb(msg) -> None:
            b = M.batch_from_msg(msg)
            with self.probe.lock:
                exp = self.expected[name]
                if exp is not None and b.first_index > exp:
                    self.lost[name] += b.first_index - exp
                self.expected[name] = b.first_index + b.n
                self.samples[name] += b.n

        return cb

    def _diag(self, msg) -> None:
        with self.probe.lock:
            for st in msg.status:
                self.status[st.name] = {kv.key: kv.value for kv in st.values}

    def snapshot(self) -> dict:
        with self.probe.lock:
            fleet = [v for k, v in self.status.items() if k.startswith("/bearing_fleet/")]
            monitors = [v for k, v in self.status.items() if "/bearing_monitor: " in k]
            f = fleet[0] if fleet else {}
            return {
                "late": int(f.get("messages_late", 0)),
                "skips": int(f.get("skips", 0)),
                "rtf": float(f.get("real_time_factor", "nan")),
                "monitor_lost": sum(int(m.get("lost_samples", 0)) for m in monitors),
                "monitors": len(monitors),
                "probe_lost": sum(self.lost.values()),
                "samples": dict(self.samples),
            }


def model_cost(n: int, scheme: str, fs: float, parallel: bool, seconds: float = 0.25) -> tuple[float, float]:
    """The fleet model alone, in this process (no ROS): (CPU s, wall s) per simulated second for ``n``
    bearings (1000-sample chunks, after one warm-up chunk)."""
    from bearing_sim_ros.model.config import SimConfig
    from bearing_sim_ros.model.fleet import FleetSimulator

    configs = {
        f"b{i}": SimConfig({"solver.scheme": scheme, "sample_rate_hz": fs, "load_n": 42.6 + 50.0 * i}) for i in range(n)
    }
    fleet = FleetSimulator(configs, parallel=parallel)
    fleet.advance(1000)
    chunks = max(1, round(seconds * fs / 1000))
    c0, w0 = time.process_time(), time.perf_counter()
    for _ in range(chunks):
        fleet.advance(1000)
    sim_s = chunks * 1000 / fs
    return (time.process_time() - c0) / sim_s, (time.perf_counter() - w0) / sim_s


def run_count(ws: Ros2Workspace, n: int, args, domain: int, root: Path) -> dict:
    names = [f"b{i}" for i in range(n)]
    params = root / f"fleet_{n}.yaml"
    # subscribers of each accel/batch: this script's probe, and the bearing's monitor
    subscribers = 1 if args.no_monitors else 2
    params.write_text(fleet_yaml(n, args.fs, args.samples_per_message, args.scheme, subscribers, args.parallel))
    cmd = ["ros2", "launch", "bearing_sim_ros", "bearing_fleet.launch.py", f"fleet_params:={params}"]
    if args.no_monitors:
        cmd.append("monitors:=false")
    probe = Probe(domain, f"bench_fleet_probe_{n}")
    launch = ws.start(cmd, domain, name=f"bench_fleet_{n}")
    try:
        watch = Watch(probe, names)
        if not probe.wait_for(lambda: min(watch.samples.values()) > 0, timeout=300):
            return {"n": n, "error": "no batches within 300 s:\n" + launch.log()[-2000:]}
        time.sleep(args.warmup)
        pids = node_pids(launch.pid)
        s0 = watch.snapshot()
        cpu0 = {pid: cpu_seconds(pid) for _, pid in pids}
        w0 = time.monotonic()
        time.sleep(args.duration)
        wall = time.monotonic() - w0
        s1 = watch.snapshot()
        cpu1 = {pid: cpu_seconds(pid) for _, pid in pids}
        alive = launch.alive()
    finally:
        probe.close()
        launch.stop(timeout=30.0)
    cpu = {exe: 0.0 for exe, _ in pids}
    for exe, pid in pids:
        cpu[exe] += (cpu1[pid] - cpu0[pid]) / wall * 100.0
    received = [s1["samples"][k] - s0["samples"][k] for k in names]
    r = {
        "n": n,
        "late": s1["late"] - s0["late"],
        "skips": s1["skips"] - s0["skips"],
        "monitor_lost": s1["monitor_lost"] - s0["monitor_lost"] if not args.no_monitors else 0,
        "monitors": s1["monitors"],
        "probe_lost": s1["probe_lost"] - s0["probe_lost"],
        "rate": min(received) / wall,
        "rtf": s1["rtf"],
        "cpu_fleet": cpu.get("bearing_fleet", float("nan")),
        "cpu_monitors": cpu.get("bearing_monitor", 0.0),
        "wall": wall,
        "alive": alive,
    }
    r["ok"] = (
        alive
        and r["late"] == 0
        and r["skips"] == 0
        and r["monitor_lost"] == 0
        and r["probe_lost"] == 0
        and (args.no_monitors or r["monitors"] == n)
        and r["rate"] >= 0.99 * args.fs
    )
    return r


def main() -> int:
    ap = argparse.ArgumentParser(prog="bench_fleet", description=__doc__.split("\n\n")[0])
    ap.add_argument("--counts", type=_counts, default=[1, 2, 4, 8], help="fleet sizes to try, e.g. 1,2,4,8")
    ap.add_argument("--duration", type=float, default=60.0, help="measured window per count (s)")
    ap.add_argument("--warmup", type=float, default=5.0, help="seconds after the first batch before measuring")
    ap.add_argument("--quick", action="store_true", help="15 s windows, 3 s warm-up (smoke figure)")
    ap.add_argument("--fs", type=float, default=20000.0)
    ap.add_argument("--samples-per-message", type=int, default=1000)
    ap.add_argument("--scheme", default="rk4", help="solver.scheme of every bearing (rk4, krogstad_rk4, ...)")
    ap.add_argument("--parallel", action="store_true", help="the fleet's bearings on numba's threads (parallel)")
    ap.add_argument("--no-monitors", action="store_true", help="the fleet alone (no bearing_monitor)")
    ap.add_argument("--all", action="store_true", help="try every count, also after one failed")
    ap.add_argument("--domain", type=int, default=152, help="ROS domain id (localhost only)")
    args = ap.parse_args()
    if args.quick:
        args.duration, args.warmup = 15.0, 3.0
    if args.duration <= 0 or args.warmup < 0:
        print("bench_fleet: --duration must be > 0 and --warmup >= 0", file=sys.stderr)
        return 2
    if not ros2_available():
        print("bench_fleet: the ros2 CLI is not installed (scripts/setup-venv.sh)", file=sys.stderr)
        return 2
    root = Path(tempfile.mkdtemp(prefix="bench_fleet_"))
    ws = Ros2Workspace(root / "ws")
    results = []
    try:
        who = "no monitors" if args.no_monitors else "a monitor per bearing"
        print(
            f"bench_fleet: fs {args.fs:g} Hz, {args.samples_per_message} samples/message, scheme {args.scheme}"
            f"{', parallel' if args.parallel else ''}, "
            f"{who}, {args.duration:g} s measured after {args.warmup:g} s warm-up per count"
        )
        print("  model alone (this process, no ROS): CPU and wall seconds per simulated second of the fleet")
        for n in args.counts:
            cpu, wall = model_cost(n, args.scheme, args.fs, args.parallel)
            print(
                f"  {n:>3} bearings: CPU {cpu:.3f} s/s ({cpu / n * 100:.1f} % of a core per bearing), "
                f"wall {wall:.3f} s/s"
            )
        print(
            f"  {'N':>3} {'late':>5} {'skips':>5} {'lost(mon)':>9} {'lost(probe)':>11} {'samples/s/bearing':>17} "
            f"{'fleet RTF':>9} {'CPU fleet %':>11} {'CPU monitors %':>14}  verdict"
        )
        for n in args.counts:
            r = run_count(ws, n, args, args.domain, root)
            results.append(r)
            if "error" in r:
                print(f"  {n:>3} {r['error']}")
                break
            verdict = "real time" if r["ok"] else "NOT real time"
            print(
                f"  {n:>3} {r['late']:>5} {r['skips']:>5} {r['monitor_lost']:>9} {r['probe_lost']:>11} "
                f"{r['rate']:>17.1f} {r['rtf']:>9.2f} {r['cpu_fleet']:>11.1f} {r['cpu_monitors']:>14.1f}  {verdict}",
                flush=True,
            )
            if not r["ok"] and not args.all:
                break
    finally:
        ws.close()
    ok = [r["n"] for r in results if r.get("ok")]
    best = max(ok) if ok else 0
    print(f"largest real-time fleet: {best} bearings at {args.fs:g} Hz ({args.duration:g} s, 0 lost, 0 late)")
    return 0 if best else 1


if __name__ == "__main__":
    sys.exit(main())
