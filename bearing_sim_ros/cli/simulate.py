"""``bearing-sim simulate``: run the model offline and write the housing acceleration to a file.

With ``--scenario FILE`` the conditions change over time as the scenario file says
(:mod:`bearing_sim_ros.workflows.scenario`); the output then also holds the conditions over time (``.npz``:
``conditions.t_s`` and ``conditions.<name>`` arrays; ``.csv``: one column per controlled parameter, the value in
force at each sample; ``.mcap`` / bag directory: a sidecar ``<out>.conditions.csv``), and ``--record-every``
keeps only snapshots for runs of hours."""

from __future__ import annotations

import argparse
import csv
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..model.config import ConfigError, SimConfig
from ..model.simulator import BearingSimulator, SimulationDiverged
from ..workflows.scenario import MAX_DURATION_S, Scenario, ScenarioRun, load_scenario, run_scenario
from .common import (
    add_config_args,
    add_force_arg,
    check_output_bag_dir,
    check_output_file,
    config_from_args,
    int_range,
    plot_suffixes,
    positive_float,
    remove_bag_dir,
)
from .errors import UserError

FORMATS = (".npz", ".csv", ".mcap")
#: Longest full-rate output (s of samples); beyond it a scenario needs --record-every (at 20 kHz an hour is
#: 72 M samples, 576 MB of float64 in memory and about 1.7 GB as CSV).
MAX_FULL_RATE_S = 3600.0


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "simulate",
        help="simulate the bearing and write the housing acceleration (.npz, .csv, .mcap)",
        description="Simulate the defective bearing and write the housing's vertical acceleration (m/s^2), as "
        "the sensor sees it: realism realistic (a machine's background, structural modes, acquisition filters, "
        "noise, cage slip) unless --config or --set gives realism; --set realism=clean is the paper's clean "
        "model.",
    )
    parser.add_argument(
        "--duration",
        type=positive_float(3600.0, "s"),
        default=None,
        metavar="S",
        help="simulated seconds, (0, 3600]; required unless --scenario gives duration_s",
    )
    parser.add_argument(
        "--out",
        required=True,
        metavar="FILE",
        help="output: .npz (t, accel, sample_rate_hz, metadata), .csv (t,accel) or .mcap "
        "(rosbag2-compatible, sensor_msgs/PointCloud2 batches on accel/batch); a path without "
        "a suffix is written as a rosbag2 directory (metadata.yaml + .mcap)",
    )
    add_config_args(parser)
    parser.add_argument("--plot", metavar="PNG", help="also draw the signal, its spectrum and envelope spectrum")
    parser.add_argument(
        "--samples-per-message",
        type=int_range(2, 1_000_000),
        default=None,
        help="MCAP batch size, samples per message (default 1000; 2 to 1000000)",
    )
    parser.add_argument(
        "--scenario",
        metavar="YAML",
        help="a scenario file: load, speed, grease, ... and a growing defect over time (README, 'Scenario files'); "
        "runs on the configuration of --config / --set",
    )
    parser.add_argument(
        "--record-every",
        type=positive_float(MAX_DURATION_S, "s"),
        default=None,
        metavar="S",
        help="with --scenario: keep only a snapshot of --record-length seconds every S seconds (.npz/.csv; the "
        "model still runs through every sample); needed beyond 3600 s of full-rate output",
    )
    parser.add_argument(
        "--record-length",
        type=positive_float(3600.0, "s"),
        default=1.0,
        metavar="S",
        help="length of each --record-every snapshot (s, default 1)",
    )
    add_force_arg(parser)
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def simulate(
    config: SimConfig, duration_s: float, progress: bool = True, chunk_s: float = 0.25, timings: dict | None = None
) -> np.ndarray:
    """Simulate ``duration_s`` seconds; returns the acceleration (m/s^2) at ``config['sample_rate_hz']``.

    ``timings``, if given, receives ``build_s`` (set-up: kernels, static equilibrium, settling) and ``run_s``."""
    from tqdm import tqdm

    t0 = time.perf_counter()
    sim = BearingSimulator(config)
    t1 = time.perf_counter()
    fs = sim.sample_rate_hz
    total = int(round(duration_s * fs))
    chunk = max(1, int(chunk_s * fs))
    out = np.empty(total)
    with tqdm(total=total, unit="sample", unit_scale=True, disable=not progress, desc="simulate") as bar:
        done = 0
        while done < total:
            n = min(chunk, total - done)
            out[done : done + n] = sim.advance(n)
            done += n
            bar.update(n)
    if timings is not None:
        timings.update(build_s=t1 - t0, run_s=time.perf_counter() - t1)
    return out


def check_outputs(args: argparse.Namespace) -> tuple[Path, str]:
    """Check ``--out``, ``--plot`` and the output options before simulating; returns (path, suffix)."""
    if not args.out.strip():
        raise UserError("--out: empty path")
    out = Path(args.out)
    suffix = out.suffix.lower()
    if out.name.lower() in FORMATS:
        raise UserError(f"--out {args.out}: needs a file name before {out.name}")
    if suffix and suffix not in FORMATS:
        raise UserError(f"--out: unknown format {suffix!r}; allowed {', '.join(FORMATS)} or a bag directory")
    if suffix:
        check_output_file(out, "--out", args.force)
    else:
        check_output_bag_dir(out, "--out", args.force)
    if suffix in (".csv", ".npz") and args.samples_per_message is not None:
        raise UserError(f"--samples-per-message applies to .mcap and bag-directory outputs, not to {suffix}")
    if args.scenario and suffix not in (".npz", ".csv"):
        check_output_file(conditions_path(out), "--out (its conditions file)", args.force)
    if args.plot:
        check_output_file(args.plot, "--plot", args.force, plot_suffixes())
        if os.path.abspath(args.plot) == os.path.abspath(out):
            raise UserError(f"--plot {args.plot}: the same file as --out")
    return out, suffix


def conditions_path(out: Path) -> Path:
    """The sidecar file of the conditions over time for an .mcap or bag-directory output."""
    return out.with_name(out.name + ".conditions.csv")


def _scenario_args(args: argparse.Namespace, config: SimConfig, suffix: str) -> Scenario | None:
    """Check --scenario, --record-every and the duration before anything runs; returns the scenario (or None)
    and sets ``args.duration``."""
    if not args.scenario:
        if args.record_every is not None:
            raise UserError("--record-every applies to --scenario runs")
        if args.duration is None:
            raise UserError("--duration is required (or give --scenario with its duration_s)")
        return None
    try:
        scenario = load_scenario(args.scenario, config)
    except ConfigError as exc:
        raise UserError(str(exc)) from None
    if args.duration is None:
        args.duration = scenario.duration_s
    if args.record_every is not None:
        if suffix not in (".npz", ".csv"):
            raise UserError("--record-every: snapshots are written to .npz or .csv outputs only")
        if args.record_length > args.record_every:
            raise UserError(
                f"--record-length {args.record_length:g} s is longer than --record-every {args.record_every:g} s"
            )
    kept = args.duration if args.record_every is None else args.duration * args.record_length / args.record_every
    if kept > MAX_FULL_RATE_S:
        raise UserError(
            f"--scenario {args.scenario}: {args.duration:g} s at full rate is more than the {MAX_FULL_RATE_S:g} s "
            "an output may hold; give --record-every S (snapshots of --record-length seconds every S seconds)"
        )
    return scenario


def run(args: argparse.Namespace) -> int:
    config = config_from_args(args, realism="realistic")  # the sensor's default, as bearing_sensor's
    out, suffix = check_outputs(args)
    scenario = _scenario_args(args, config, suffix)
    if scenario is not None:
        return run_with_scenario(args, config, scenario, out, suffix)
    fs = float(config["sample_rate_hz"])
    if (suffix == ".mcap" or not suffix) and int(round(args.duration * fs)) < 2:
        raise UserError(
            f"--duration: {args.duration:g} s at {fs:g} Hz is fewer than the 2 samples an MCAP output needs"
        )
    if int(round(args.duration * fs)) < 1:
        raise UserError(f"--duration: {args.duration:g} s is shorter than one sample at {fs:g} Hz")
    timings: dict = {}
    try:
        accel = simulate(config, args.duration, progress=not args.quiet, timings=timings)
    except (SimulationDiverged, ConfigError) as exc:
        raise UserError(str(exc)) from None
    t = np.arange(accel.size) / fs
    metadata = config.to_dict()
    out.parent.mkdir(parents=True, exist_ok=True)
    if not suffix and args.force:
        remove_bag_dir(out)
    if suffix == ".npz":
        with out.open("wb") as fh:  # a file object: np.savez would append ".npz" to "X.NPZ"
            np.savez(fh, t=t, accel=accel, sample_rate_hz=fs, metadata=json.dumps(metadata))
    elif suffix == ".csv":
        with out.open("w", newline="") as fh:
            fh.write(
                f"# bearing-sim simulate; housing vertical acceleration in m/s^2; metadata={json.dumps(metadata)}\n"
            )
            writer = csv.writer(fh)
            writer.writerow(["t", "accel"])
            writer.writerows(zip(np.char.mod("%.9f", t), np.char.mod("%.9g", accel), strict=False))
    else:
        from ..io.rosbag import write_acceleration_mcap

        write_acceleration_mcap(
            out, accel, fs, samples_per_message=args.samples_per_message or 1000, start_time_ns=0, metadata=metadata
        )
    if args.plot:
        from ..plotting import plot_signal_overview

        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        plot_signal_overview(
            accel,
            fs,
            args.plot,
            title=f"bearing-sim simulate ({config['bearing']}, "
            f"{config['speed_rpm']:g} r/min, {config['load_n']:g} N, {config['grease']})",
        )
    rms = float(np.sqrt(np.mean(accel**2)))
    print(
        f"wrote {out}: {accel.size} samples at {fs:g} Hz; {args.duration:g} s simulated in {timings['run_s']:.2f} s "
        f"(real-time factor {args.duration / timings['run_s']:.1f}, set-up {timings['build_s']:.1f} s); "
        f"RMS {rms:.4g} m/s^2"
    )
    return 0


def run_with_scenario(args: argparse.Namespace, config: SimConfig, scenario: Scenario, out: Path, suffix: str) -> int:
    """``simulate --scenario``: run it, write the acceleration and the conditions over time."""
    fs = float(config["sample_rate_hz"])
    n = int(round(args.duration * fs))
    if n < 2:
        raise UserError(f"--duration: {args.duration:g} s at {fs:g} Hz is fewer than 2 samples")
    try:
        result = run_scenario(
            scenario,
            args.duration,
            progress=not args.quiet,
            record_every_s=args.record_every,
            record_length_s=args.record_length,
        )
    except (SimulationDiverged, ConfigError) as exc:
        raise UserError(str(exc)) from None
    names = scenario.controlled
    metadata = config.to_dict()
    metadata["scenario"] = {
        "file": os.fspath(args.scenario),
        "description": scenario.description,
        "duration_s": args.duration,
        "chunk_s": scenario.chunk_s,
        "controlled": list(names),
        "record_every_s": args.record_every,
        "record_length_s": args.record_length if args.record_every is not None else None,
        "text": Path(args.scenario).read_text(encoding="utf-8-sig"),
    }
    accel, index = result.accel, result.index
    t = index / fs
    out.parent.mkdir(parents=True, exist_ok=True)
    if not suffix and args.force:
        remove_bag_dir(out)
    cond_t = np.array([c["t_s"] for c in result.conditions])
    if suffix == ".npz":
        arrays: dict[str, Any] = {
            "t": t,
            "accel": accel,
            "sample_rate_hz": fs,
            "metadata": json.dumps(metadata),
            "index": index,
            "conditions.t_s": cond_t,
        }
        arrays.update({f"conditions.{name}": np.array([c[name] for c in result.conditions]) for name in names})
        with out.open("wb") as fh:
            np.savez(fh, **arrays)
    elif suffix == ".csv":
        _write_scenario_csv(out, metadata, result, names)
    else:
        from ..io.rosbag import write_acceleration_mcap

        write_acceleration_mcap(
            out, accel, fs, samples_per_message=args.samples_per_message or 1000, start_time_ns=0, metadata=metadata
        )
        _write_conditions_csv(conditions_path(out), result, names)
    if args.plot:
        from ..plotting import plot_signal_overview

        Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
        plot_signal_overview(accel, fs, args.plot, title=f"bearing-sim simulate --scenario {Path(args.scenario).name}")
    tm = result.timings
    rms = float(np.sqrt(np.mean(accel**2))) if accel.size else float("nan")
    print(
        f"wrote {out}: {accel.size} samples at {fs:g} Hz ({args.duration:g} s simulated, "
        f"{len(result.conditions)} condition changes of {', '.join(names) or 'nothing'}); "
        f"simulated in {tm['run_s']:.2f} s wall, {tm['cpu_s']:.2f} s CPU (real-time factor "
        f"{args.duration / tm['run_s']:.1f} wall, {args.duration / max(tm['cpu_s'], 1e-9):.1f} CPU; set-up "
        f"{tm['build_s']:.1f} s); RMS {rms:.4g} m/s^2"
    )
    return 0


def _write_scenario_csv(out: Path, metadata: dict, result: ScenarioRun, names: tuple[str, ...]) -> None:
    """CSV with t, accel and the value of each controlled parameter in force at each sample."""
    starts = np.array([c["index"] for c in result.conditions], dtype=np.int64)
    row = np.searchsorted(starts, result.index, side="right") - 1
    columns = [np.char.mod("%.9f", result.index / result.sample_rate_hz), np.char.mod("%.9g", result.accel)]
    for name in names:
        values = np.array([c[name] for c in result.conditions])
        col = values[row]
        columns.append(np.char.mod("%.9g", col) if col.dtype.kind == "f" else col.astype(str))
    with out.open("w", newline="") as fh:
        fh.write(
            f"# bearing-sim simulate --scenario; housing vertical acceleration in m/s^2; "
            f"metadata={json.dumps(metadata)}\n"
        )
        writer = csv.writer(fh)
        writer.writerow(["t", "accel", *names])
        writer.writerows(zip(*columns, strict=True))


def _write_conditions_csv(path: Path, result: ScenarioRun, names: tuple[str, ...]) -> None:
    """The conditions over time: one row per change (t_s, sample index, every controlled parameter)."""
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["t_s", "index", *names])
        for c in result.conditions:
            writer.writerow([f"{c['t_s']:.9f}", c["index"], *(c[n] for n in names)])
