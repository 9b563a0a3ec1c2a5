"""Benchmark of ``bearing-sim dataset``: throughput in simulated seconds per wall second.

On one fixed small spec (a 32-record grid: fault none / outer race x 2 loads x 2 speeds x 2 greases x
slip off / on, ``--duration`` s per record, default 2 s, ``--scheme`` default krogstad_rk4, 8 records per
shard) the whole dataset is built (:func:`bearing_sim_ros.workflows.dataset.build_dataset`: simulation, HDF5 shards,
manifest) three times into fresh directories:

- 1 worker (serial, in this process: the reference);
- 2 local worker processes (``make_executor(2)``);
- a Dask ``LocalCluster`` with 2 worker processes (``make_executor(2, scheduler="local")``).

For each it prints the executor's start-up time, the build's wall time, the throughput (simulated s per
wall s, of the build alone and with the start-up), the CPU time of this process and of its worker
processes (sampled every 0.2 s with psutil: a worker's last < 0.2 s may be missed; worker start-up, imports
and the kernels' warm-up included), simulated s per CPU s, and the speed-up over 1 worker (start-up:
making the executor and running 2 tiny tasks per worker, which starts the workers and their warm-up); then checks that
the three datasets hold identical signals. The load average is printed before and after: on a shared
machine the wall figures are inflated, the CPU figures much less so.

Run: ``python bench/bench_dataset.py [--duration 2] [--scheme krogstad_rk4] [--no-dask]`` (about a
minute alone on 2 cores, 3-4 minutes on a heavily shared one).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import psutil

from bearing_sim_ros.batch.executor import make_executor
from bearing_sim_ros.workflows.dataset import build_dataset, parse_spec


def bench_spec(duration_s: float, scheme: str) -> dict:
    """The fixed benchmark spec (32 records)."""
    return {
        "name": "bench",
        "seed": 2026,
        "records_per_shard": 8,
        "record": {"duration_s": duration_s, "sample_rate_hz": 20000},
        "base": {"solver.scheme": scheme, "noise_stddev": 0.05},
        "design": {
            "kind": "grid",
            "parameters": {
                "fault": ["none", "outer_race"],
                "load_n": [23.0, 42.6],
                "speed_rpm": [1200.0, 1800.0],
                "grease": ["LGHP2", "LGEV2"],
                "effects.slip.enabled": [False, True],
            },
        },
    }


class ChildCpu:
    """CPU time (user + system, s) of this process's descendants, sampled in a thread while it runs."""

    def __init__(self, interval_s: float = 0.2):
        self.interval_s = interval_s
        self.seen: dict[tuple[int, float], float] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _sample(self) -> None:
        for p in psutil.Process().children(recursive=True):
            try:
                t = p.cpu_times()
                self.seen[(p.pid, p.create_time())] = t.user + t.system
            except psutil.Error:
                pass

    def _run(self) -> None:
        while not self._stop.is_set():
            self._sample()
            self._stop.wait(self.interval_s)

    def __enter__(self) -> ChildCpu:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._sample()
        self._stop.set()
        self._thread.join()

    @property
    def total_s(self) -> float:
        return sum(self.seen.values())


def run_one(label: str, spec, out: Path, workers: int, scheduler: str | None) -> dict:
    before = {(p.pid, p.create_time()) for p in psutil.Process().children(recursive=True)}
    cpu0 = time.process_time()
    with ChildCpu() as children:
        t0 = time.perf_counter()
        ex = make_executor(workers, scheduler=scheduler, warm_schemes=(spec.records[0].params["solver.scheme"],))
        if ex.n_workers > 1:  # start the workers (and their kernel warm-up) before the clock of the build starts
            ex.map(time.sleep, [0.05] * (2 * ex.n_workers))
        t1 = time.perf_counter()
        try:
            result = build_dataset(spec, out, executor=ex, progress=False, log=None)
        finally:
            t2 = time.perf_counter()
            ex.close()
    child_cpu = sum(v for k, v in children.seen.items() if k not in before)
    own_cpu = time.process_time() - cpu0
    row = {
        "label": label,
        "n_workers": ex.n_workers,
        "startup_s": t1 - t0,
        "wall_s": t2 - t1,
        "simulated_s": result.simulated_s,
        "throughput": result.simulated_s / (t2 - t1),
        "throughput_with_startup": result.simulated_s / (t2 - t0),
        "cpu_main_s": own_cpu,
        "cpu_workers_s": child_cpu,
        "throughput_cpu": result.simulated_s / max(own_cpu + child_cpu, 1e-9),
    }
    print(
        f"{label:<28} workers {row['n_workers']}  start-up {row['startup_s']:5.1f} s  "
        f"build {row['wall_s']:6.1f} s wall  "
        f"{row['throughput']:5.2f} sim s / wall s ({row['throughput_with_startup']:5.2f} with start-up)  "
        f"CPU main {own_cpu:5.1f} s + workers {child_cpu:5.1f} s ({row['throughput_cpu']:.2f} sim s / CPU s)",
        flush=True,
    )
    return row


def signals(out: Path) -> list[np.ndarray]:
    arrays = []
    for path in sorted((out / "shards").glob("shard-*.h5")):
        with h5py.File(path, "r") as f:
            arrays.append(f["signals"][()])
    return arrays


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="seconds per record (default 2)")
    parser.add_argument("--scheme", default="krogstad_rk4", help="solver.scheme of every record (default krogstad_rk4)")
    parser.add_argument("--no-dask", action="store_true", help="skip the Dask LocalCluster run")
    args = parser.parse_args()
    spec = parse_spec(bench_spec(args.duration, args.scheme), "bench_dataset")
    print(
        f"bench_dataset: {len(spec.records)} records x {spec.duration_s:g} s at {spec.sample_rate_hz:g} Hz "
        f"({spec.simulated_s:g} s simulated, {spec.n_shards} shards), solver.scheme {args.scheme}; "
        f"{os.cpu_count()} CPUs; load average before {os.getloadavg()[0]:.2f}",
        flush=True,
    )
    runs = [("1 worker (serial)", 1, None), ("2 local worker processes", 2, None)]
    if not args.no_dask:
        runs.append(("Dask LocalCluster, 2 procs", 2, "local"))
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_dataset_") as tmp:
        for i, (label, workers, scheduler) in enumerate(runs):
            rows.append(run_one(label, spec, Path(tmp) / f"run{i}", workers, scheduler))
        ref = signals(Path(tmp) / "run0")
        same = all(
            len(ref) == len(other) and all(np.array_equal(a, b) for a, b in zip(ref, other, strict=True))
            for other in (signals(Path(tmp) / f"run{i}") for i in range(1, len(runs)))
        )
    base = rows[0]["throughput"]
    print()
    print("throughput, simulated s per wall s (speed-up over 1 worker); simulated s per CPU s:")
    for row in rows:
        print(
            f"  {row['label']:<28} {row['throughput']:6.2f}  (x{row['throughput'] / base:.2f});  "
            f"{row['throughput_cpu']:.2f} per CPU s"
        )
    print(f"identical signals across the runs: {same}")
    print(f"load average after {os.getloadavg()[0]:.2f} (shared machine: wall figures inflated; CPU figures above)")


if __name__ == "__main__":
    main()
