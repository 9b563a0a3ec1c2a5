"""The CWRU 130 discrepancy fit (README, docs/discrepancy.md), serial vs on the batch executor, in one run.

    python bench/bench_discrepancy_parallel.py                  # 130 fit + 132 held out: serial, then 2 workers
    python bench/bench_discrepancy_parallel.py --quick          # a reduced check: 1 s of 130, one effect, no holdout
    python bench/bench_discrepancy_parallel.py --scheme krogstad_rk4 --scheme rk4   # both kernels, side by side
    python bench/bench_discrepancy_parallel.py --scheduler local  # the parallel run on a Dask LocalCluster

Each run is the user's command (``bearing-sim discrepancy`` in this process, ``--workers 1`` then ``--workers N``
or ``--scheduler``) on the record and conditions of docs/discrepancy.md. Printed per run: wall time, CPU time
(this process, and its worker processes sampled with psutil every 0.25 s: a worker's last < 0.25 s may be
missed), the number of simulations, and the result: named effects, their fitted parameters, the gap before ->
after on 130 and on the held-out 132. The parallel result must equal the serial one exactly (same simulations,
same floating-point numbers); the script says SAME or DIFFERENT and exits 1 on a difference.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
COND = {
    "bearing": "6205",
    "sample_rate_hz": 12000,
    "defect": {"width_mm": 0.178, "depth_mm": 0.279, "angle_deg": 90},
    "solver": {"antialias_cutoff": 0.47},
}


class ChildCpu:
    """CPU seconds (user + system) of this process's descendants, sampled in a thread (psutil)."""

    def __init__(self, period_s: float = 0.25):
        import psutil

        self._psutil = psutil
        self.period_s = period_s
        self.seen: dict = {}
        self._stop = threading.Event()
        self._before = self._sample(record=False)
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def _sample(self, record: bool = True) -> set:
        keys = set()
        for p in self._psutil.Process().children(recursive=True):
            try:
                key = (p.pid, p.create_time())
                t = p.cpu_times()
            except self._psutil.Error:
                continue
            keys.add(key)
            if record:
                self.seen[key] = max(self.seen.get(key, 0.0), t.user + t.system)
        return keys

    def _loop(self) -> None:
        while not self._stop.wait(self.period_s):
            self._sample()

    def __enter__(self) -> ChildCpu:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._sample()
        self._stop.set()
        self._thread.join()

    @property
    def seconds(self) -> float:
        """CPU of the descendants started after this object was made (s)."""
        return sum(v for k, v in self.seen.items() if k not in self._before)


def _result_of(report: dict) -> dict:
    """What must not depend on the executor: effects, fitted values, gaps, nuisances, simulation count."""
    return {
        "conclusion": report["conclusion"],
        "parameters": [s["parameters"] for s in report["steps"]],
        "uncertainty": [s["parameter_uncertainty"] for s in report["steps"]],
        "delta_bic": [s["evidence"]["delta_bic"] for s in report["steps"]],
        "gap_before": report["gap_before"],
        "gap_after": report["gap_after"],
        "nuisances": report["nuisances"],
        "holdouts": [(h["name"], h["gap_before"], h["gap_after"], h["load_n"]) for h in report["holdouts"]],
        "n_simulations": report["n_simulations"],
    }


def run_once(args: argparse.Namespace, scheme: str, executor_args: list[str], label: str) -> dict:
    """One ``bearing-sim discrepancy`` run; returns timing and the result."""
    import yaml

    from bearing_sim_ros.cli.main import main as cli

    data = Path(args.data_dir)
    measured = data / "12k_Drive_End_OR007@6_0_130.mat"
    holdout = data / "12k_Drive_End_OR007@6_2_132.mat"
    with tempfile.TemporaryDirectory() as d:
        cond = dict(COND, solver={**COND["solver"], "scheme": scheme})
        cond_path = Path(d) / "cond.yaml"
        cond_path.write_text(yaml.safe_dump(cond))
        argv = ["discrepancy", "--measured", str(measured), "--conditions", str(cond_path)]
        argv += ["--out", str(Path(d) / "out"), "--quiet", "--duration", str(args.duration)]
        if not args.quick:
            argv += ["--holdout", str(holdout)]
        else:
            argv += ["--max-effects", "1"]
        argv += executor_args
        print(f"[{label}] bearing-sim {' '.join(argv)}", flush=True)
        t0, c0 = time.perf_counter(), time.process_time()
        with ChildCpu() as children:
            rc = cli(argv)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        if rc != 0:
            raise SystemExit(f"bench_discrepancy_parallel: the {label} run failed (exit {rc})")
        report = json.loads((Path(d) / "out" / "report.json").read_text())
    out = {
        "label": label,
        "scheme": scheme,
        "executor": executor_args,
        "wall_s": wall,
        "cpu_main_s": cpu,
        "cpu_workers_s": children.seconds,
        "result": _result_of(report),
        "parallel_simulations": report.get("n_simulations_parallel"),
    }
    r = out["result"]
    print(
        f"[{label}] wall {wall:7.1f} s  CPU {cpu + children.seconds:7.1f} s (main {cpu:.1f}, workers "
        f"{children.seconds:.1f})  {r['n_simulations']} simulations  named {r['conclusion']}  "
        f"gap {r['gap_before']:.3f} -> {r['gap_after']:.3f}"
        + "".join(f"  holdout {h[0]}: {h[1]:.3f} -> {h[2]:.3f}" for h in r["holdouts"]),
        flush=True,
    )
    for p in r["parameters"]:
        print(f"[{label}]   " + ", ".join(f"{k} = {v:.6g}" for k, v in p.items()), flush=True)
    par = out["parallel_simulations"]
    if par and (par["batched"] or par["side_by_side_refines"]):
        n = r["n_simulations"]
        seq = n - par["batched"] - par["side_by_side_refines"]
        print(
            f"[{label}]   of {n} simulations: {par['batched']} in parallel batches, {par['side_by_side_refines']} in "
            f"refines run side by side, {seq} sequential in this process",
            flush=True,
        )
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="1 s of 130, one effect, no holdout (a few minutes)")
    ap.add_argument("--workers", type=int, default=2, help="worker processes of the parallel run (default 2)")
    ap.add_argument("--scheduler", help="the parallel run on Dask instead: 'local' or tcp://host:8786")
    ap.add_argument(
        "--scheme",
        action="append",
        choices=("rk4", "krogstad_rk4", "etd_rk4", "lawson_rk4"),
        help="solver.scheme (repeatable; default rk4, the reference)",
    )
    ap.add_argument("--no-serial", action="store_true", help="skip the serial reference run")
    ap.add_argument("--data-dir", default=os.environ.get("BEARING_DATA_DIR", str(REPO.parent / "shared" / "data")))
    ap.add_argument("--json", help="write every run's figures here")
    args = ap.parse_args()
    args.data_dir = str(Path(args.data_dir) / "cwru") if (Path(args.data_dir) / "cwru").is_dir() else args.data_dir
    args.duration = 1.0 if args.quick else 2.0
    if not (Path(args.data_dir) / "12k_Drive_End_OR007@6_0_130.mat").is_file():
        print(f"bench_discrepancy_parallel: CWRU record 130 not found in {args.data_dir}", file=sys.stderr)
        return 2
    par = ["--scheduler", args.scheduler] if args.scheduler else ["--workers", str(args.workers)]
    par_label = f"scheduler {args.scheduler}" if args.scheduler else f"{args.workers} workers"
    print(
        f"CWRU 130 discrepancy fit{' (quick)' if args.quick else ''}: {args.duration:g} s records, "
        f"{os.cpu_count()} cores; machine load {os.getloadavg()[0]:.1f} at start (a shared machine inflates wall "
        "times)",
        flush=True,
    )
    runs = []
    ok = True
    for scheme in args.scheme or ["rk4"]:
        serial = None if args.no_serial else run_once(args, scheme, ["--workers", "1"], f"{scheme}, serial")
        parallel = run_once(args, scheme, par, f"{scheme}, {par_label}")
        runs += [r for r in (serial, parallel) if r]
        if serial:
            same = serial["result"] == parallel["result"]
            ok &= same
            print(
                f"{scheme}: serial {serial['wall_s']:.1f} s wall vs {par_label} {parallel['wall_s']:.1f} s wall "
                f"(speed-up {serial['wall_s'] / parallel['wall_s']:.2f}x); CPU {serial['cpu_main_s']:.1f} s vs "
                f"{parallel['cpu_main_s'] + parallel['cpu_workers_s']:.1f} s; result "
                f"{'SAME' if same else 'DIFFERENT'}" + ("" if args.quick else "; target < 300 s wall"),
                flush=True,
            )
            if not same:
                for k in serial["result"]:
                    if serial["result"][k] != parallel["result"][k]:
                        print(f"  {k}: serial {serial['result'][k]} vs parallel {parallel['result'][k]}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"runs": runs, "quick": args.quick, "load_at_end": os.getloadavg()}, fh, indent=2, default=float)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
