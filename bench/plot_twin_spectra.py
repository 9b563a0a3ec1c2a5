"""Measured vs baseline vs twin spectra of the virtual CWRU rig (issue 14's held-out figure).

    .venv/bin/python bench/plot_twin_spectra.py [--profile config/profiles/cwru_12k_de.yaml] [--duration 2] \
        [--data ../shared/data] [--out docs/figures/twin_heldout_spectra.png]

One panel per record: CWRU 130 (the twin's fitted record) and the held-out 132 (2 hp, 1750 r/min), 197
(0.014 in defect) and 144 (defect at 3 o'clock), each at its own conditions only (``bench_twin.load_record``,
``bench_twin.twin_config``). Drawn: the measured Welch PSD (dB re 1 (m/s^2)^2/Hz, ``twin.welch_psd``) with the
+-6 dB band around it shaded, the baseline model's (the bearing model with the load and broadband noise fitted as
nuisances, scaled by its least-squares gain, as ``bench_twin.evaluations`` / ``bearing-sim discrepancy`` do) and
the twin profile's (its own chain, background and noise), over the cross-validation band 100 Hz - 0.45 fs
(``twin.psd_band``). Each title gives the fraction of bins within 6 dB (``twin.psd_within_db``, the benchmark's
rule) for the twin and the baseline, and the discrepancy workflow's gap before / after. Prints the same figures
and the CPU and wall time.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import bench_twin  # noqa: E402

from bearing_sim_ros.discrepancy.twin import psd_band, psd_within_db, welch_psd  # noqa: E402
from bearing_sim_ros.model.simulator import BearingSimulator  # noqa: E402

PANELS = ("130", "132", "197", "144")
TITLES = {
    "130": "CWRU 130 (0.007 in, 0 hp): fitted",
    "132": "CWRU 132 (2 hp, 1750 r/min): held out",
    "197": "CWRU 197 (0.014 in): held out",
    "144": "CWRU 144 (3 o'clock): held out",
}


def spectra(label: str, profile: dict, duration_s: float) -> dict:
    """The record's, the baseline's and the twin's PSD in the band, the fractions within 6 dB and the gaps."""
    x, base = bench_twin.load_record(label, duration_s)
    fs = float(base["sample_rate_hz"])
    twin = bench_twin.twin_config(profile, base)
    _, before, after = bench_twin.evaluations(x, base, twin, keep_signal=True)
    y_base = before.signal * before.gain
    y_twin = BearingSimulator(twin).advance(x.size)
    f, pm = welch_psd(x, fs)
    sel = psd_band(f, fs)
    return {
        "f": f[sel],
        "measured": pm[sel],
        "baseline": welch_psd(y_base, fs)[1][sel],
        "twin": welch_psd(y_twin, fs)[1][sel],
        "within_twin": psd_within_db(y_twin, x, fs),
        "within_base": psd_within_db(y_base, x, fs),
        "gap_before": float(before.gap),
        "gap_after": float(after.gap),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--profile", default=str(ROOT / "config" / "profiles" / "cwru_12k_de.yaml"))
    ap.add_argument("--duration", type=float, default=2.0, help="seconds of each record (default 2)")
    ap.add_argument("--data", help="the shared data directory (default: $BEARING_DATA_DIR or ../shared/data)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "figures" / "twin_heldout_spectra.png"))
    args = ap.parse_args(argv)
    if args.duration <= 0:
        print(f"{Path(sys.argv[0]).name}: --duration must be > 0 s, got {args.duration:g}", file=sys.stderr)
        return 2
    if args.data:
        bench_twin.DATA = Path(args.data)
    if not (bench_twin.DATA / "cwru").is_dir():
        print(f"{Path(sys.argv[0]).name}: no cwru/ directory in {bench_twin.DATA}", file=sys.stderr)
        return 2
    try:
        profile = bench_twin.read_profile(args.profile)
    except (OSError, KeyError, TypeError) as exc:
        print(f"{Path(sys.argv[0]).name}: cannot read the profile {args.profile}: {exc}", file=sys.stderr)
        return 2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t0, c0 = time.perf_counter(), time.process_time()
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), sharey=True)
    for ax, label in zip(axes.ravel(), PANELS, strict=True):
        s = spectra(label, profile, args.duration)
        fk = s["f"] / 1e3
        db = {k: 10 * np.log10(np.maximum(s[k], 1e-30)) for k in ("measured", "baseline", "twin")}
        ax.fill_between(fk, db["measured"] - 6, db["measured"] + 6, color="0.85", lw=0, label="measured +-6 dB")
        ax.plot(fk, db["measured"], color="k", lw=0.9, label="measured")
        ax.plot(fk, db["baseline"], color="tab:blue", lw=0.7, alpha=0.8, label="baseline model")
        ax.plot(fk, db["twin"], color="tab:red", lw=0.9, label="twin profile")
        ax.set_title(
            f"{TITLES[label]}\nwithin 6 dB: twin {100 * s['within_twin']:.0f} %, baseline "
            f"{100 * s['within_base']:.0f} %; gap {s['gap_before']:.2f} -> {s['gap_after']:.2f}",
            fontsize=9,
        )
        ax.set_xlim(fk[0], fk[-1])
        ax.grid(alpha=0.3)
        print(
            f"{label}: within 6 dB twin {100 * s['within_twin']:.0f} %, baseline {100 * s['within_base']:.0f} %; "
            f"gap before {s['gap_before']:.2f}, after {s['gap_after']:.2f}"
        )
    for ax in axes[1]:
        ax.set_xlabel("frequency (kHz)")
    for ax in axes[:, 0]:
        ax.set_ylabel("PSD (dB re 1 (m/s$^2$)$^2$/Hz)")
    axes[0, 0].legend(fontsize=8, loc="lower center")
    fig.suptitle(
        f"Virtual CWRU rig ({Path(args.profile).name}) fitted on 130, held out at each record's own conditions "
        f"({args.duration:g} s, Welch 1024, 100 Hz - 0.45 fs)",
        fontsize=10,
    )
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    print(f"wrote {args.out}; {time.process_time() - c0:.0f} s CPU, {time.perf_counter() - t0:.0f} s wall")
    return 0


if __name__ == "__main__":
    sys.exit(main())
