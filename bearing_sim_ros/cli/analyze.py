"""``bearing-sim analyze FILE``: envelope analysis, fault decision and damping of a recording.

The main CLI registers it with ``add_parser(subparsers)``; ``run(args)`` returns the exit code
(0 ok, 2 bad input: one error line on stderr, no traceback).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from bearing_sim_ros.io.jsonable import to_jsonable

_FAULT_OF = {"outer_race": "bpfo", "inner_race": "bpfi", "ball": "2bsf", "cage": "ftf"}


def _configure(p: argparse.ArgumentParser) -> argparse.ArgumentParser:
    p.add_argument("file", help="recording: .mat (CWRU/MFPT), .npz, .csv, .mcap")
    p.add_argument("--channel", default=None, help="channel name (CWRU: DE, FE, BA or X???_DE_time)")
    p.add_argument("--fs", type=float, default=None, help="sampling rate override (Hz)")
    p.add_argument("--rpm", type=float, default=None, help="shaft speed override (r/min)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--bearing", default=None, help="geometry preset (6204, 6205, 6203, mfpt)")
    g.add_argument("--geometry", default=None, help="YAML file with a custom geometry")
    p.add_argument("--band", type=float, nargs=2, metavar=("LOW", "HIGH"), default=None,
                   help="demodulation band in Hz (default: fast kurtogram)")
    p.add_argument("--harmonics", type=int, default=3, help="harmonics per fault (default 3)")
    p.add_argument("--prewhiten", action="store_true", help="cepstrum pre-whitening first")
    p.add_argument("--json", dest="json_out", default=None, help="write the full result as JSON")
    p.add_argument("--plot", default=None, help="write a PNG with signal, kurtogram, envelope spectrum")
    return p


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register the ``analyze`` subcommand on an ``argparse`` subparsers object."""
    p = subparsers.add_parser("analyze", help="envelope analysis and fault decision of a recording",
                              description=__doc__.splitlines()[0])
    _configure(p)
    p.set_defaults(func=run)
    return p


def _geometry(args, rec):
    from bearing_sim_ros.model.geometry import bearing_from_dict, get_bearing

    if args.geometry:
        import yaml

        try:
            with open(args.geometry, encoding="utf-8") as fh:
                data = yaml.safe_load(fh)
        except OSError as exc:
            raise ValueError(f"geometry: cannot read {args.geometry}: {exc.strerror}") from None
        except yaml.YAMLError:
            raise ValueError(f"geometry: {args.geometry} is not valid YAML") from None
        if not isinstance(data, dict):
            raise ValueError(f"geometry: {args.geometry} must hold a mapping")
        data = data.get("bearing", data) if isinstance(data.get("bearing"), dict) else data
        return bearing_from_dict(data)
    name = args.bearing or rec.bearing_hint
    if name is None:
        raise ValueError("bearing: unknown for this file; give --bearing or --geometry")
    return get_bearing(name)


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
        ax[1].imshow(kmap, aspect="auto", origin="upper", interpolation="nearest",
                     extent=[edges[0], edges[-1], len(kg.levels) - 0.5, -0.5])
        ax[1].set_yticks(range(len(kg.levels)), [f"{lv:.1f}" for lv in kg.levels])
        ax[1].set(xlabel="frequency (Hz)", ylabel="level", title=f"fast kurtogram, band {res.band_hz[0]:.0f}-{res.band_hz[1]:.0f} Hz")
    else:
        ax[1].text(0.5, 0.5, f"band given: {res.band_hz[0]:.0f}-{res.band_hz[1]:.0f} Hz", ha="center")
    ax[2].plot(res.frequencies_hz, res.envelope_spectrum, lw=0.7, color="k")
    colors = {"bpfo": "tab:red", "bpfi": "tab:blue", "2bsf": "tab:green", "ftf": "tab:purple"}
    for name, col in colors.items():
        for h in res.metrics[name]["harmonics"]:
            ax[2].axvline(h["expected_hz"], color=col, ls="--", lw=0.8, label=name if h["order"] == 1 else None)
    ax[2].legend()
    ax[2].set(xlabel="frequency (Hz)", ylabel="SES ((m/s$^2$)$^2$)",
              title=f"squared envelope spectrum: {res.decision} (confidence {res.confidence:.2f})")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def run(args) -> int:
    """Run the analysis for parsed ``args``; returns 0, or 2 on bad input."""
    from bearing_sim_ros.analysis.damping import estimate_damping
    from bearing_sim_ros.analysis.streaming import analyze_window
    from bearing_sim_ros.io.recordings import check_recording, read_recording

    try:
        rec = read_recording(args.file, args.channel, args.fs, args.rpm)
        if rec.rpm is None:
            raise ValueError(f"{args.file}: shaft speed unknown; give --rpm")
        geom = _geometry(args, rec)
        band = tuple(args.band) if args.band else None
        check_recording(rec, band_hz=band, resolution_hz=1.0)
        if args.harmonics < 1:
            raise ValueError("--harmonics must be >= 1")
        res = analyze_window(rec.signal, rec.sample_rate_hz, geom, rec.shaft_hz, band, args.harmonics,
                             prewhiten=args.prewhiten)
    except (ValueError, OSError) as exc:
        print(f"bearing-sim analyze: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        return 2
    damping = {}
    if res.decision != "none":
        f1 = res.metrics[_FAULT_OF[res.decision]]["harmonics"][0]["frequency_hz"]
        for method in ("fit", "log_decrement"):
            try:
                damping[method] = estimate_damping(rec.signal, rec.sample_rate_hz, res.band_hz, 1.0 / f1,
                                                   method=method).to_dict()
            except (ValueError, np.linalg.LinAlgError) as exc:
                damping[method] = {"error": str(exc)}
    ff = res.fault_frequencies
    print(f"{rec.source} [{rec.channel}]  fs {rec.sample_rate_hz:g} Hz  {rec.rpm:g} r/min  bearing {geom.name}")
    print(f"  fault frequencies: BPFO {ff.bpfo:.2f}  BPFI {ff.bpfi:.2f}  BSF {ff.bsf:.2f}  FTF {ff.ftf:.2f} Hz")
    print(f"  band {res.band_hz[0]:.0f}-{res.band_hz[1]:.0f} Hz" + (" (kurtogram)" if band is None else ""))
    for name in ("bpfo", "bpfi", "2bsf", "ftf"):
        h = res.metrics[name]["harmonics"]
        if h:
            print(f"  {name:5s} line {h[0]['frequency_hz']:8.2f} Hz  SNR {h[0]['snr_db']:5.1f} dB  score {res.scores.get(name, 0):6.1f}")
    print(f"  decision: {res.decision}  (confidence {res.confidence:.2f})")
    for m, d in damping.items():
        if "zeta" in d:
            print(f"  damping ({m}): zeta {d['zeta']:.4f} +- {d['zeta_std']:.4f} at {d['ringing_hz']:.0f} Hz, {d['n_events']} events")
    try:
        if args.json_out:
            out = {
                "file": rec.source, "channel": rec.channel, "sample_rate_hz": rec.sample_rate_hz, "rpm": rec.rpm,
                "bearing": geom.to_dict(), "fault_frequencies": ff.to_dict(), "band_hz": list(res.band_hz),
                "band_from_kurtogram": band is None, "metrics": res.metrics, "scores": res.scores,
                "decision": res.decision, "confidence": res.confidence, "damping": damping,
            }
            with open(args.json_out, "w", encoding="utf-8") as fh:
                json.dump(to_jsonable(out), fh, indent=1)
        if args.plot:
            _plot(args.plot, rec, res, res.kurtogram)
    except OSError as exc:
        print(f"bearing-sim analyze: error: cannot write output: {exc.strerror}: {exc.filename}", file=sys.stderr)
        return 2
    return 0


def main(argv=None) -> int:
    p = _configure(argparse.ArgumentParser(prog="bearing-sim analyze"))
    return run(p.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
