"""``bearing-sim analyze FILE``: envelope analysis, fault decision and damping of a recording.

The decision is a fault kind (outer_race, inner_race, ball, cage), ``none`` or ``unclear`` (fault lines that do
not single out one kind: the best-scoring candidate and the reasons are printed); the rule is
:func:`bearing_sim_ros.analysis.faults.diagnose`'s (module docstring of :mod:`bearing_sim_ros.analysis.faults`).

The main CLI registers it with ``add_parser(subparsers)``; ``run(args)`` returns the exit code
(0 ok, 2 bad input: one error line on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from typing import TYPE_CHECKING

import numpy as np

from bearing_sim_ros.analysis.faults import FAULT_KINDS, fault_kind
from bearing_sim_ros.io.jsonable import to_jsonable

from .common import (
    OneLineParser,
    add_force_arg,
    check_output_file,
    float_range,
    int_range,
    plot_suffixes,
    positive_float,
    read_input_recording,
)
from .errors import UserError

if TYPE_CHECKING:
    from bearing_sim_ros.analysis.damping import ModeDamping


def _configure(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("file", help="recording: .mat (CWRU/MFPT), .npz, .csv, .mcap")
    p.add_argument("--channel", default=None, help="channel name (CWRU: DE, FE, BA or X???_DE_time)")
    p.add_argument("--fs", type=positive_float(1e7, "Hz"), default=None, help="sampling rate override (Hz)")
    p.add_argument("--rpm", type=positive_float(None, "r/min"), default=None, help="shaft speed override (r/min)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--bearing", default=None, help="geometry preset (6204, 6205, 6203, mfpt)")
    g.add_argument("--geometry", default=None, help="YAML file with a custom geometry")
    p.add_argument(
        "--band",
        type=float_range(0.0, 1e7, "Hz"),
        nargs=2,
        metavar=("LOW", "HIGH"),
        default=None,
        help="demodulation band in Hz (default: fast kurtogram)",
    )
    p.add_argument("--harmonics", type=int_range(1, 20), default=3, help="harmonics per fault (default 3; 1 to 20)")
    p.add_argument("--prewhiten", action="store_true", help="cepstrum pre-whitening first")
    p.add_argument("--json", dest="json_out", default=None, help="write the full result as JSON")
    p.add_argument("--plot", default=None, help="write a PNG with signal, kurtogram, envelope spectrum")
    add_force_arg(p)
    return p


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``analyze`` subcommand on an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "analyze", help="envelope analysis and fault decision of a recording", description=__doc__.splitlines()[0]
    )
    _configure(p)
    p.set_defaults(func=run)
    return p


_GEOMETRY_KEYS = (
    "name",
    "n_balls",
    "ball_diameter_m",
    "ball_diameter_mm",
    "pitch_diameter_m",
    "pitch_diameter_mm",
    "contact_angle_rad",
    "contact_angle_deg",
    "groove_ratio_inner",
    "groove_ratio_outer",
    "width_m",
    "width_mm",
)


def _read_geometry_file(path: str):
    """A custom geometry from ``--geometry FILE`` (a mapping, optionally under ``bearing:``); ValueError with
    one line ``FILE: ...`` for any problem."""
    from bearing_sim_ros.model.config import ConfigError, clip, read_yaml_file
    from bearing_sim_ros.model.geometry import bearing_from_dict

    name = clip(path, 120)
    try:
        data = read_yaml_file(path, "--geometry")
    except ConfigError as exc:
        raise ValueError(str(exc)) from None
    if not isinstance(data, dict):
        raise ValueError(
            f"{name}: expected a mapping (n_balls, ball_diameter_mm, pitch_diameter_mm, ...), "
            f"found {type(data).__name__}"
        )
    data = data["bearing"] if isinstance(data.get("bearing"), dict) else data
    unknown = [str(k) for k in data if k not in _GEOMETRY_KEYS]
    if unknown:
        raise ValueError(f"{name}: unknown geometry key {clip(unknown[0], 60)!r}; allowed: {', '.join(_GEOMETRY_KEYS)}")
    values: dict = {}
    for key, value in data.items():
        if key == "name":
            values[key] = str(value)
            continue
        try:
            number = float(value) if not isinstance(value, bool) else math.nan
        except (TypeError, ValueError):
            number = math.nan
        if not math.isfinite(number):
            raise ValueError(f"{name}: {key}: expected a finite number, got {clip(repr(value), 60)}")
        if key == "n_balls" and number != int(number):
            raise ValueError(f"{name}: n_balls: expected an integer, got {clip(repr(value), 60)}")
        values[key] = int(number) if key == "n_balls" else number
    data = values
    try:
        return bearing_from_dict(data)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: {exc}") from None


def _geometry(args, rec):
    from bearing_sim_ros.model.geometry import get_bearing

    if args.geometry:
        return _read_geometry_file(args.geometry)
    name = args.bearing or rec.bearing_hint
    if name is None:
        raise ValueError("bearing: unknown for this file; give --bearing or --geometry")
    return get_bearing(name)


def check_fault_frequencies(ff, fs: float, rpm: float) -> None:
    """Refuse fault lines the recording cannot show: each fundamental (BPFO, BPFI, 2xBSF, FTF) must lie
    below the Nyquist frequency ``fs / 2`` (Hz); ``rpm`` (r/min) is named in the message."""
    nyquist = 0.5 * fs
    for label, f in (("BPFO", ff.bpfo), ("BPFI", ff.bpfi), ("2xBSF", 2.0 * ff.bsf), ("FTF", ff.ftf)):
        if not f < nyquist:
            raise ValueError(
                f"{label} {f:.6g} Hz at {rpm:g} r/min is above the Nyquist frequency {nyquist:g} Hz "
                f"(fs {fs:g} Hz): this recording cannot show it; check --rpm and --fs"
            )


def _plot(path, rec, res, kg):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(3, 1, figsize=(10, 10))
    n = min(rec.signal.size, int(0.2 * rec.sample_rate_hz))
    ax[0].plot(np.arange(n) / rec.sample_rate_hz, rec.signal[:n], lw=0.5)
    ax[0].set(xlabel="time (s)", ylabel="acceleration (m/s$^2$)", title=f"{rec.source} [{rec.channel}]")
    if kg is not None:
        kmap, edges = kg.image()
        ax[1].imshow(
            kmap,
            aspect="auto",
            origin="upper",
            interpolation="nearest",
            extent=[edges[0], edges[-1], len(kg.levels) - 0.5, -0.5],
        )
        ax[1].set_yticks(range(len(kg.levels)), [f"{lv:.1f}" for lv in kg.levels])
        ax[1].set(
            xlabel="frequency (Hz)",
            ylabel="level",
            title=f"fast kurtogram, band {res.band_hz[0]:.0f}-{res.band_hz[1]:.0f} Hz",
        )
    else:
        ax[1].text(0.5, 0.5, f"band given: {res.band_hz[0]:.0f}-{res.band_hz[1]:.0f} Hz", ha="center")
    ax[2].plot(res.frequencies_hz, res.envelope_spectrum, lw=0.7, color="k")
    colors = ("tab:red", "tab:blue", "tab:green", "tab:purple")
    for kind, col in zip(FAULT_KINDS, colors, strict=True):
        for h in res.metrics[kind.key].harmonics:
            ax[2].axvline(h.expected_hz, color=col, ls="--", lw=0.8, label=kind.key if h.order == 1 else None)
    ax[2].legend()
    ax[2].set(
        xlabel="frequency (Hz)",
        ylabel="SES ((m/s$^2$)$^2$)",
        title=f"squared envelope spectrum: {res.decision} (confidence {res.confidence:.2f})",
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


#: at most this many (the tallest) impacts per band for the per-mode damping table (keeps a 10 s record ~ seconds)
DAMPING_MAX_EVENTS = 150


def describe_mode_damping(md: ModeDamping) -> str:
    """One line for a mode's damping: frequency, band, zeta +- the choice-covering uncertainty, the range."""
    return (
        f"damping, mode {md.mode_hz:.0f} Hz (rings at {md.ringing_hz:.0f} Hz, bands within {md.band_hz[0]:.0f}-"
        f"{md.band_hz[1]:.0f} Hz): zeta {md.zeta:.4f} +- {md.zeta_std:.4f} (covers {md.n_accepted} of "
        f"{len(md.choices)} band x method choices: {md.zeta_low:.4f}-{md.zeta_high:.4f}; ring-downs "
        f"{md.decay_range_db:.0f} dB above the floor)"
    )


def check_outputs(args) -> None:
    """Check ``--json`` and ``--plot`` before reading and analysing the recording (UserError)."""
    if args.json_out:
        check_output_file(args.json_out, "--json", args.force, (".json",))
    if args.plot:
        check_output_file(args.plot, "--plot", args.force, plot_suffixes())
        if args.json_out and os.path.abspath(args.plot) == os.path.abspath(args.json_out):
            raise UserError(f"--plot {args.plot}: the same file as --json")


def run(args) -> int:
    """Run the analysis for parsed ``args``; returns 0, or 2 on bad input."""
    from bearing_sim_ros.analysis.damping import (
        RINGING_TOLERANCE,
        DampingEstimate,
        damping_by_mode,
        estimate_damping,
        find_modes,
        mode_in_band,
    )
    from bearing_sim_ros.analysis.streaming import analyze_window
    from bearing_sim_ros.io.recordings import check_recording

    try:
        check_outputs(args)
    except UserError as exc:
        print(f"bearing-sim analyze: error: {exc}", file=sys.stderr)
        return 2
    try:
        if args.band and not args.band[0] < args.band[1]:
            raise ValueError(f"--band {args.band[0]:g} {args.band[1]:g}: LOW must be below HIGH")
        rec = read_input_recording(args.file, args.channel, args.fs, args.rpm)
        if rec.rpm is None:
            raise ValueError(f"{args.file}: shaft speed unknown; give --rpm")
        geom = _geometry(args, rec)
        band = tuple(args.band) if args.band else None
        check_recording(rec, band_hz=band, resolution_hz=1.0)
        if args.harmonics < 1:
            raise ValueError("--harmonics must be >= 1")
        from bearing_sim_ros.model.geometry import fault_frequencies

        check_fault_frequencies(fault_frequencies(geom, rec.shaft_hz), rec.sample_rate_hz, rec.rpm)
        res = analyze_window(
            rec.signal, rec.sample_rate_hz, geom, rec.shaft_hz, band, args.harmonics, prewhiten=args.prewhiten
        )
    except (ValueError, OSError, UserError) as exc:
        print(f"bearing-sim analyze: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    damping: dict[str, DampingEstimate | str] = {}  # per method: the estimate, or why there is none
    kind = fault_kind(res.decision)
    if kind is not None:
        f1 = res.metrics[kind.key].harmonics[0].frequency_hz
        for method in ("fit", "log_decrement"):
            try:
                damping[method] = estimate_damping(rec.signal, rec.sample_rate_hz, res.band_hz, 1.0 / f1, method=method)
            except (ValueError, np.linalg.LinAlgError) as exc:
                damping[method] = str(exc)
        # per structural mode: both estimators over a few bands, an uncertainty that covers the choice
        # (and the mode the estimates in the analysis band rang at, so that they have one too)
        fs, modes_hz = rec.sample_rate_hz, list(find_modes(rec.signal, rec.sample_rate_hz))
        rings = [d.ringing_hz for d in damping.values() if isinstance(d, DampingEstimate) and d.ringing_hz > 0]
        if rings and not any(abs(f - rings[0]) <= RINGING_TOLERANCE * f for f in modes_hz):
            modes_hz.append(mode_in_band(rec.signal, fs, res.band_hz))
        modes = damping_by_mode(rec.signal, fs, 1.0 / f1, modes_hz=modes_hz, max_events=DAMPING_MAX_EVENTS)
    else:
        modes = []
    ff = res.fault_frequencies
    print(f"{rec.source} [{rec.channel}]  fs {rec.sample_rate_hz:g} Hz  {rec.rpm:g} r/min  bearing {geom.name}")
    print(f"  fault frequencies: BPFO {ff.bpfo:.2f}  BPFI {ff.bpfi:.2f}  BSF {ff.bsf:.2f}  FTF {ff.ftf:.2f} Hz")
    print(f"  band {res.band_hz[0]:.0f}-{res.band_hz[1]:.0f} Hz" + (" (kurtogram)" if band is None else ""))
    scores = res.scores or {}
    for k in FAULT_KINDS:
        h1 = res.metrics[k.key].first
        if h1 is not None:
            print(
                f"  {k.key:5s} line {h1.frequency_hz:8.2f} Hz  SNR {h1.snr_db:5.1f} dB  "
                f"score {scores.get(k.key, 0):6.1f}"
            )
    print(f"  band spectral kurtosis {res.band_kurtosis:.2f}")
    print(f"  decision: {res.decision}  (confidence {res.confidence:.2f})")
    if res.unclear_reasons:
        print(f"  candidate {res.candidate} not named: {'; '.join(res.unclear_reasons)}")
    for m, d in damping.items():
        if isinstance(d, DampingEstimate):
            print(
                f"  damping ({m}, band {res.band_hz[0]:.0f}-{res.band_hz[1]:.0f} Hz): zeta {d.zeta:.4f} +- "
                f"{d.zeta_std:.4f} (statistical) at {d.ringing_hz:.0f} Hz, {d.n_events} events"
            )
    for md in modes:
        print("  " + describe_mode_damping(md))
    try:
        if args.json_out:
            out = {
                "file": rec.source,
                "channel": rec.channel,
                "sample_rate_hz": rec.sample_rate_hz,
                "rpm": rec.rpm,
                "bearing": geom.to_dict(),
                "fault_frequencies": ff.to_dict(),
                "band_hz": list(res.band_hz),
                "band_from_kurtogram": band is None,
                "metrics": {key: m.to_jsonable() for key, m in res.metrics.items()},
                "scores": res.scores,
                "decision": res.decision,
                "confidence": res.confidence,
                "candidate": res.candidate,
                "unclear_reasons": list(res.unclear_reasons),
                "band_kurtosis": res.band_kurtosis,
                "damping": {
                    method: (
                        {**d.to_dict(), "band_hz": list(res.band_hz)}
                        if isinstance(d, DampingEstimate)
                        else {"error": d}
                    )
                    for method, d in damping.items()
                },
                "damping_modes": [md.to_dict() for md in modes],
            }
            os.makedirs(os.path.dirname(os.path.abspath(args.json_out)), exist_ok=True)
            with open(args.json_out, "w", encoding="utf-8") as fh:
                json.dump(to_jsonable(out), fh, indent=1)
        if args.plot:
            os.makedirs(os.path.dirname(os.path.abspath(args.plot)), exist_ok=True)
            _plot(args.plot, rec, res, res.kurtogram)
    except OSError as exc:
        print(f"bearing-sim analyze: error: cannot write output: {exc.strerror}: {exc.filename}", file=sys.stderr)
        return 2
    return 0


def main(argv=None) -> int:
    p = _configure(OneLineParser(prog="bearing-sim analyze"))
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
