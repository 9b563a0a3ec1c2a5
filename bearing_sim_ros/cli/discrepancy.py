"""``bearing-sim discrepancy``: where do simulation and measurement disagree, which effect is missing."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..discrepancy.candidates import CANDIDATES, MACHINE_CANDIDATES, PHYSICS_CANDIDATES
from ..io.recordings import RecordingError
from ..model.config import ConfigError
from ..model.effects import EFFECTS
from .common import add_force_arg, check_output_dir, float_range, int_range, positive_float, read_input_recording
from .errors import UserError
from .executor_args import add_executor_args, executor_from_args

#: Files ``write_outputs`` writes into ``--out`` (and the figures again with a ``holdout<i>_`` prefix per
#: held-out record).
FIGURES = ("spectra.png", "feature_gap.png")
OUTPUT_FILES = ("report.json", "report.md", "model.yaml") + FIGURES


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "discrepancy",
        help="compare a measured recording with the model, name and fit the missing effect",
        description="Simulate the baseline model at the measured record's conditions, compare features with "
        "uncertainties, fit candidate effects (simulation in the loop) and keep those with strong evidence.",
    )
    p.add_argument("--measured", required=True, metavar="FILE", help=".mat, .npz, .csv (t,accel) or .mcap")
    p.add_argument("--channel", help="channel in the file (CWRU: DE, FE, BA)")
    p.add_argument(
        "--conditions",
        metavar="YAML",
        help="operating conditions with the model's parameter names "
        "(speed_rpm, load_n, sample_rate_hz, bearing, defect.*, ...)",
    )
    p.add_argument("--rpm", type=positive_float(None, "r/min"), help="shaft speed (r/min); default: from the file")
    p.add_argument(
        "--load", type=float_range(0.0, 5000.0, "N"), help="radial load (N); unknown -> fitted as a nuisance"
    )
    p.add_argument("--fs", type=positive_float(None, "Hz"), help="sampling rate (Hz); default: from the file")
    p.add_argument("--bearing", help="bearing preset (6204, 6205, 6203, mfpt)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="extra condition, e.g. --set defect.angle_deg=90",
    )
    p.add_argument("--baseline-config", metavar="YAML", help="baseline model (default: the schema defaults)")
    p.add_argument(
        "--holdout",
        action="append",
        default=[],
        metavar="FILE",
        help="held-out record: effect parameters kept, conditions from the file (rpm) and nuisances refitted",
    )
    p.add_argument(
        "--holdout-conditions",
        action="append",
        default=[],
        metavar="YAML",
        help="the conditions of a held-out record (paired in order with --holdout: speed_rpm, defect.width_mm, "
        "defect.angle_deg, load_n, ...), over the fitted record's; without it only the file's rpm changes",
    )
    p.add_argument(
        "--duration",
        type=positive_float(3600.0, "s"),
        default=2.0,
        metavar="S",
        help="use the first S seconds of each record (default 2; (0, 3600])",
    )
    p.add_argument(
        "--max-effects",
        type=int_range(1, len(EFFECTS)),
        default=2,
        help=f"most effects added to the model (default 2; 1 to {len(EFFECTS)})",
    )
    p.add_argument(
        "--out",
        required=True,
        metavar="DIR",
        help="output directory: report.json, report.md, model.yaml, spectra.png, feature_gap.png; "
        "existing ones are kept unless --force",
    )
    p.add_argument(
        "--candidates",
        type=candidate_list,
        default=None,
        metavar="NAMES",
        help="the effects the search may add, comma-separated: names from `bearing-sim effects`, or "
        "'physics' (the bearing's own: "
        + ", ".join(PHYSICS_CANDIDATES)
        + "), 'machine' ("
        + ", ".join(MACHINE_CANDIDATES)
        + "); default: all",
    )
    add_executor_args(p)
    add_force_arg(p)
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=run)


def candidate_list(text: str) -> tuple[str, ...]:
    """``--candidates``: comma-separated effect names or the groups ``physics``, ``machine``, ``all``."""
    groups = {"physics": PHYSICS_CANDIDATES, "machine": MACHINE_CANDIDATES, "all": CANDIDATES}
    chosen: list[str] = []
    for word in (w.strip() for w in text.split(",")):
        names = groups.get(word, (word,) if word in CANDIDATES else None)
        if names is None:
            raise argparse.ArgumentTypeError(
                f"unknown candidate {word!r}; allowed: physics, machine, all, {', '.join(CANDIDATES)}"
            )
        chosen += [n for n in names if n not in chosen]
    return tuple(chosen)


def _conditions(args) -> dict:
    from ..discrepancy.conditions import read_conditions
    from ..model.config import parse_assignment

    cond = read_conditions(args.conditions)
    for key, val in (
        ("speed_rpm", args.rpm),
        ("load_n", args.load),
        ("sample_rate_hz", args.fs),
        ("bearing", args.bearing),
    ):
        if val is not None:
            cond[key] = val
    for text in args.overrides:
        k, v = parse_assignment(text)
        cond[k] = v
    return cond


def _read(path: str, channel, cond: dict, duration: float, holdout: bool = False):
    fs = cond.get("sample_rate_hz")
    rpm = None if holdout else cond.get("speed_rpm")
    rec = read_input_recording(path, channel=channel, fs=fs, rpm=rpm)
    if fs is not None and abs(rec.sample_rate_hz - float(fs)) > 1e-6 * float(fs):
        raise UserError(f"{path}: the file says {rec.sample_rate_hz:g} Hz but the conditions say {fs:g} Hz")
    n = int(round(duration * rec.sample_rate_hz))
    return rec, rec.signal[:n]


def run(args: argparse.Namespace) -> int:
    from ..discrepancy.conditions import InputError, baseline_config, load_range_of, read_conditions
    from ..discrepancy.report import evaluate_holdout, run_discrepancy, write_outputs

    log = (lambda s: None) if args.quiet else (lambda s: print(s, file=sys.stderr))
    names = list(OUTPUT_FILES) + [f"holdout{i + 1}_{f}" for i in range(len(args.holdout)) for f in FIGURES]
    check_output_dir(args.out, "--out", args.force, names)
    with executor_from_args(args) as executor:
        try:
            cond = _conditions(args)
            rec, x = _read(args.measured, args.channel, cond, args.duration)
            cond.setdefault("sample_rate_hz", rec.sample_rate_hz)
            if "speed_rpm" not in cond:
                if rec.rpm is None:
                    raise UserError("the shaft speed is unknown: give --rpm or speed_rpm in --conditions")
                cond["speed_rpm"] = rec.rpm
            if "bearing" not in cond and rec.bearing_hint:
                cond["bearing"] = rec.bearing_hint
            load_range = load_range_of(cond, "--conditions")  # load_n +- load_tolerance_n: a held nuisance
            fit_load = "load_n" not in cond or load_range is not None
            base = baseline_config(args.baseline_config, cond)
            # every held-out record is read and checked before the fit, not after it
            holdouts = []
            if len(args.holdout_conditions) > len(args.holdout):
                raise UserError(
                    f"--holdout-conditions given {len(args.holdout_conditions)} times for "
                    f"{len(args.holdout)} --holdout record(s): pair each with a --holdout FILE, in order"
                )
            for i, path in enumerate(args.holdout):
                own = read_conditions(args.holdout_conditions[i]) if i < len(args.holdout_conditions) else {}
                hcond = {**cond, **{k: v for k, v in own.items() if v is not None}}
                hrec, hx = _read(
                    path,
                    args.channel,
                    {k: v for k, v in hcond.items() if k != "speed_rpm" or k in own},
                    args.duration,
                    holdout="speed_rpm" not in own,
                )
                if hrec.rpm is not None and "speed_rpm" not in own:
                    hcond["speed_rpm"] = hrec.rpm
                holdouts.append((path, hx, baseline_config(args.baseline_config, hcond), load_range_of(hcond)))
            log(
                f"baseline: {base['bearing']} at {base['speed_rpm']:g} r/min, fs {base['sample_rate_hz']:g} Hz, "
                "load "
                + (
                    "fitted (nuisance)"
                    if load_range is None and fit_load
                    else f"fitted (nuisance) in {load_range[0]:g}-{load_range[1]:g} N"
                    if load_range
                    else f"{base['load_n']:g} N"
                )
            )
            log(f"simulations: {executor.kind}, {executor.n_workers} worker(s)")
            result = run_discrepancy(
                x,
                base,
                fit_load_nuisance=fit_load,
                max_effects=args.max_effects,
                progress=not args.quiet,
                log=log,
                executor=executor,
                load_range=load_range,
                candidates=args.candidates,
            )
            for path, hx, hbase, h_range in holdouts:
                h = evaluate_holdout(
                    result,
                    hx,
                    hbase,
                    Path(path).name,
                    fit_load_nuisance=fit_load,
                    executor=executor,
                    load_range=h_range,
                )
                log(f"holdout {Path(path).name}: gap {h['before'].gap:.2f} -> {h['after'].gap:.2f}")
                result.holdouts.append(h)
            rep = write_outputs(result, args.out, source=str(args.measured))
        except (InputError, RecordingError, ConfigError) as exc:
            raise UserError(str(exc)) from None
    print(
        f"conclusion: {rep['conclusion'] if rep['conclusion'] == 'none' else ', '.join(rep['conclusion'])}; "
        f"gap {rep['gap_before']:.2f} -> {rep['gap_after']:.2f}; report in {args.out}/report.md"
    )
    return 0
