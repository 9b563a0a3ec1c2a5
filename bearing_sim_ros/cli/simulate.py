"""``bearing-sim simulate``: run the model offline and write the housing acceleration to a file."""

from __future__ import annotations

import argparse
import csv
import json
import os
import time
from pathlib import Path

import numpy as np

from ..model.config import ConfigError, SimConfig
from ..model.simulator import BearingSimulator, SimulationDiverged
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


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "simulate",
        help="simulate the bearing and write the housing acceleration (.npz, .csv, .mcap)",
        description="Simulate the defective bearing and write the housing's vertical acceleration (m/s^2).",
    )
    parser.add_argument(
        "--duration", type=positive_float(3600.0, "s"), required=True, metavar="S", help="simulated seconds, (0, 3600]"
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
    if args.plot:
        check_output_file(args.plot, "--plot", args.force, plot_suffixes())
        if os.path.abspath(args.plot) == os.path.abspath(out):
            raise UserError(f"--plot {args.plot}: the same file as --out")
    return out, suffix


def run(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    out, suffix = check_outputs(args)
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
