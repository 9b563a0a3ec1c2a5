"""Benchmark of a scenario run offline: simulated seconds per wall second and per CPU second.

Runs the first ``--duration`` seconds of a scenario file (default ``config/scenarios/load_speed_grease.yaml``, the
two-hour example: a load step, a speed ramp, a re-greasing and a growing outer-race defect, so the simulator
takes an ``update()`` every ``chunk_s`` = 0.1 s) with :func:`bearing_sim_ros.workflows.scenario.run_scenario`,
once per ``--scheme``, keeping one 1-s snapshot every 60 s (as ``bearing-sim simulate --record-every 60``). Prints
the set-up time, the run's wall and CPU (this process) time, the real-time factors, the number of updates and
the load average before and after: on a shared machine the wall figures are inflated, CPU much less so.

The whole scenario runs faster than real time when the factor is above 1; its full length takes
``duration_s / factor``. Run: ``python bench/bench_scenario.py [--duration 300] [--scheme rk4 krogstad_rk4]``
(about a minute alone on 2 cores at the defaults).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.workflows.scenario import load_scenario, run_scenario

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(REPO / "config" / "scenarios" / "load_speed_grease.yaml"))
    ap.add_argument("--duration", type=float, default=300.0, help="simulated seconds run (default 300)")
    ap.add_argument("--scheme", nargs="+", default=["rk4", "krogstad_rk4"])
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()}")
    for scheme in args.scheme:
        scenario = load_scenario(args.scenario, SimConfig({"solver.scheme": scheme}))
        run = run_scenario(scenario, args.duration, record_every_s=60.0, record_length_s=1.0)
        t = run.timings
        print(
            f"{scheme}: {args.duration:g} s of {Path(args.scenario).name} ({len(run.conditions)} updates, "
            f"{run.accel.size} samples kept): set-up {t['build_s']:.2f} s, run {t['run_s']:.1f} s wall / "
            f"{t['cpu_s']:.1f} s CPU -> real-time factor {args.duration / t['run_s']:.1f} wall, "
            f"{args.duration / t['cpu_s']:.1f} CPU; the full {scenario.duration_s:g} s would take about "
            f"{scenario.duration_s / (args.duration / t['run_s']) / 60:.1f} min wall"
        )
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
