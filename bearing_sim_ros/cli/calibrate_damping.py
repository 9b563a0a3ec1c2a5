"""``bearing-sim calibrate-damping``: the paper's figure-7 loop.

    bearing-sim calibrate-damping --target-zeta 0.03 [--config YAML] [--set KEY=VALUE ...] [--json OUT]
    bearing-sim calibrate-damping --measured FILE [--channel NAME] [--fs HZ] [--rpm RPM] [--band LO HI] ...
    bearing-sim calibrate-damping --table [--json OUT]      # the figure-9 table (grease model, verified)

Finds the ball-raceway damping coefficient c_b whose simulated damping ratio (estimated from the model's
signal by the same estimator) matches the target or the recording's; prints c_b, the ratio reached and
the iterations. Pass the result back as ``--set damping_ns_per_m=<c_b>``.
"""

from __future__ import annotations

import argparse
import json
import math
import os

from .common import (
    add_config_args,
    add_force_arg,
    check_output_file,
    config_from_args,
    float_range,
    positive_float,
    read_input_recording,
)
from .errors import UserError
from .executor_args import add_executor_args, executor_from_args


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "calibrate-damping",
        help="find the ball-raceway damping c_b that reproduces a damping ratio",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    src = parser.add_mutually_exclusive_group(required=True)
    src.add_argument("--target-zeta", type=positive_float(1.0), metavar="Z", help="target damping ratio, e.g. 0.03")
    src.add_argument("--measured", metavar="FILE", help="recording (.mat/.npz/.csv/.mcap) to take zeta from")
    src.add_argument(
        "--table",
        action="store_true",
        help="print the figure-9 table (c_b per grease and "
        "working point, from the grease model, each entry verified by simulation)",
    )
    parser.add_argument("--channel", help="channel of the recording")
    parser.add_argument(
        "--fs", type=positive_float(None, "Hz"), metavar="HZ", help="sampling rate of the recording (override)"
    )
    parser.add_argument("--rpm", type=positive_float(None, "r/min"), help="shaft speed of the recording (override)")
    parser.add_argument(
        "--bearing-of-recording",
        metavar="PRESET",
        help="bearing of the recording (for its BPFO impact spacing); default: file hint",
    )
    parser.add_argument(
        "--band",
        type=float_range(0.0, 1e7, "Hz"),
        nargs=2,
        metavar=("LO", "HI"),
        help="estimation band for the recording (Hz); default: around its spectral peak",
    )
    parser.add_argument(
        "--method",
        choices=("fit", "log_decrement"),
        default="fit",
        help="damping estimator (default: the robust damped-sinusoid fit)",
    )
    parser.add_argument(
        "--duration",
        type=positive_float(60.0, "s"),
        default=0.5,
        metavar="S",
        help="simulated seconds per evaluation (default 0.5; (0, 60])",
    )
    parser.add_argument(
        "--rtol", type=positive_float(0.5), default=0.01, help="relative tolerance on zeta (default 0.01; (0, 0.5])"
    )
    parser.add_argument("--json", metavar="OUT", help="write the result as JSON")
    add_config_args(parser)
    add_executor_args(parser)
    add_force_arg(parser)
    parser.set_defaults(func=run)


def _measured_target(args) -> tuple[float, dict]:
    from ..io.recordings import RecordingError, check_recording
    from ..model.geometry import fault_frequencies, get_bearing
    from ..workflows.calibration import measured_damping

    rec = read_input_recording(args.measured, channel=args.channel, fs=args.fs, rpm=args.rpm)
    try:
        band = tuple(args.band) if args.band else None
        check_recording(rec, band_hz=band)
    except RecordingError as exc:
        raise UserError(str(exc)) from None
    import numpy as np

    if not np.all(np.isfinite(rec.signal)):
        raise UserError(f"{args.measured}: the signal contains NaN or inf")
    fault_hz = None
    preset = args.bearing_of_recording or rec.bearing_hint
    if preset and rec.rpm:
        try:
            fault_hz = fault_frequencies(get_bearing(preset), rec.rpm / 60.0).bpfo
        except (KeyError, ValueError) as exc:
            raise UserError(str(exc)) from None
    try:
        est, used_band = measured_damping(rec.signal, rec.sample_rate_hz, fault_hz, band, args.method)
    except ValueError as exc:
        raise UserError(f"{args.measured}: cannot estimate the damping ratio: {exc}") from None
    if not (math.isfinite(est.zeta) and 0 < est.zeta < 1):
        raise UserError(f"{args.measured}: no usable ring-down found (zeta = {est.zeta})")
    info = {
        "file": args.measured,
        "channel": rec.channel,
        "sample_rate_hz": rec.sample_rate_hz,
        "rpm": rec.rpm,
        "band_hz": list(used_band),
        "estimate": est.to_dict(),
    }
    return float(est.zeta), info


def run(args) -> int:
    from ..workflows.calibration import calibrate_damping, figure9_table

    config = config_from_args(args)
    if args.duration <= 0 or not math.isfinite(args.duration):
        raise UserError("--duration must be a positive number of seconds")
    if args.json:
        check_output_file(args.json, "--json", args.force, (".json",))
    if args.band and not args.band[0] < args.band[1]:
        raise UserError(f"--band {args.band[0]:g} {args.band[1]:g}: LO must be below HI")
    with executor_from_args(args) as executor:
        out = _run(args, config, executor, calibrate_damping, figure9_table)
    if args.json:
        try:
            os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
            with open(args.json, "w") as fh:
                json.dump(out, fh, indent=2, default=float)
        except OSError as exc:
            raise UserError(f"--json {args.json}: {exc.strerror}") from None
    return 0


def _run(args, config, executor, calibrate_damping, figure9_table) -> dict:
    """The table or the calibration, its simulations on ``executor``; returns what ``--json`` writes."""
    if args.table:
        table = figure9_table(config, method=args.method, executor=executor)
        print(f"{'grease':7s} {'load N':>7s} {'r/min':>6s} {'c_b N s/m':>10s} {'zeta':>7s}  estimator")
        for r in table["rows"]:
            print(
                f"{r['grease']:7s} {r['load_n']:7.1f} {r['speed_rpm']:6.0f} {r['damping_ns_per_m']:10.1f} "
                f"{r['zeta']:7.4f}  {r['estimator']}"
            )
        t = table["trends"]["damping_ns_per_m"]
        print(
            f"trends of c_b: rises with viscosity {t['rises_with_viscosity']}, falls with speed "
            f"{t['falls_with_speed']}, falls with load {t['falls_with_load']}"
        )
        print("source: " + table["source"])
        out = table
    else:
        measured = None
        if args.measured:
            target, measured = _measured_target(args)
            print(
                f"measured zeta = {target:.4f} (+- {measured['estimate']['zeta_std']:.2g}) at "
                f"{measured['estimate']['ringing_hz']:.0f} Hz in {args.measured}"
            )
        else:
            target = args.target_zeta
            if not (math.isfinite(target) and 0 < target < 1):
                raise UserError(f"--target-zeta {target:g}: expected a damping ratio in (0, 1)")
        try:
            res = calibrate_damping(
                target, config, method=args.method, duration_s=args.duration, rtol=args.rtol, executor=executor
            )
        except ValueError as exc:
            raise UserError(str(exc)) from None
        print(
            f"c_b = {res.damping_ns_per_m:.2f} N s/m gives zeta = {res.zeta_reached:.4f} "
            f"(target {res.target_zeta:.4f}, {100 * res.relative_error:+.2f} %) after {res.iterations} "
            f"simulations; ringing at {res.ringing_hz:.0f} Hz; {'converged' if res.converged else res.message}"
        )
        print(f"use it with: --set damping_ns_per_m={res.damping_ns_per_m:.2f}")
        out = res.to_dict()
        if measured:
            out["measured"] = measured
    return out
