"""``bearing-sim simulate``: run the model offline and write the housing acceleration to a file."""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import numpy as np

from ..model.config import SimConfig
from ..model.simulator import BearingSimulator, SimulationDiverged
from .common import add_config_args, config_from_args
from .errors import UserError

FORMATS = (".npz", ".csv", ".mcap")


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "simulate", help="simulate the bearing and write the housing acceleration (.npz, .csv, .mcap)",
        description="Simulate the defective bearing and write the housing's vertical acceleration (m/s^2).")
    parser.add_argument("--duration", type=float, required=True, metavar="S", help="simulated seconds")
    parser.add_argument("--out", required=True, metavar="FILE",
                        help="output: .npz (t, accel, sample_rate_hz, metadata), .csv (t,accel) or .mcap "
                        "(rosbag2-compatible, sensor_msgs/PointCloud2 batches on accel/batch); a path without "
                        "a suffix is written as a rosbag2 directory (metadata.yaml + .mcap)")
    add_config_args(parser)
    parser.add_argument("--plot", metavar="PNG", help="also draw the signal, its spectrum and envelope spectrum")
    parser.add_argument("--samples-per-message", type=int, default=1000, help="MCAP batch size (default 1000)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def simulate(config: SimConfig, duration_s: float, progress: bool = True, chunk_s: float = 0.25,
             timings: dict | None = None) -> np.ndarray:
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
            out[done:done + n] = sim.advance(n)
            done += n
            bar.update(n)
    if timings is not None:
        timings.update(build_s=t1 - t0, run_s=time.perf_counter() - t1)
    return out


def run(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    if not 0 < args.duration <= 3600:
        raise UserError(f"--duration: {args.duration:g} s is out of range; allowed (0, 3600] s")
    out = Path(args.out)
    suffix = out.suffix.lower()
    if suffix and suffix not in FORMATS:
        raise UserError(f"--out: unknown format {suffix!r}; allowed {', '.join(FORMATS)} or a bag directory")
    timings: dict = {}
    try:
        accel = simulate(config, args.duration, progress=not args.quiet, timings=timings)
    except SimulationDiverged as exc:
        raise UserError(str(exc)) from None
    fs = float(config["sample_rate_hz"])
    t = np.arange(accel.size) / fs
    metadata = config.to_dict()
    out.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".npz":
        np.savez(out, t=t, accel=accel, sample_rate_hz=fs, metadata=json.dumps(metadata))
    elif suffix == ".csv":
        with out.open("w", newline="") as fh:
            fh.write(f"# bearing-sim simulate; housing vertical acceleration in m/s^2; metadata={json.dumps(metadata)}\n")
            writer = csv.writer(fh)
            writer.writerow(["t", "accel"])
            writer.writerows(zip(np.char.mod("%.9f", t), np.char.mod("%.9g", accel)))
    else:
        from ..io.rosbag import write_acceleration_mcap

        write_acceleration_mcap(out, accel, fs, samples_per_message=args.samples_per_message,
                                start_time_ns=0, metadata=metadata)
    if args.plot:
        from ..plotting import plot_signal_overview

        plot_signal_overview(accel, fs, args.plot, title=f"bearing-sim simulate ({config['bearing']}, "
                             f"{config['speed_rpm']:g} r/min, {config['load_n']:g} N, {config['grease']})")
    rms = float(np.sqrt(np.mean(accel**2)))
    print(f"wrote {out}: {accel.size} samples at {fs:g} Hz; {args.duration:g} s simulated in {timings['run_s']:.2f} s "
          f"(real-time factor {args.duration / timings['run_s']:.1f}, set-up {timings['build_s']:.1f} s); "
          f"RMS {rms:.4g} m/s^2")
    return 0
