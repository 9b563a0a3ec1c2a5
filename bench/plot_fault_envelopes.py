"""Measured vs simulated squared envelope spectra of CWRU's inner-race (105) and ball (118) records (issue 13).

    .venv/bin/python bench/plot_fault_envelopes.py [--data ../shared/data] [--seconds 10] \
        [--out docs/figures/cwru_inner_ball_envelopes.png]

Each record is analysed as ``bearing-sim analyze`` does (fast-kurtogram band, :func:`analyze_window`); the
simulation is the 6205 at the record's speed and 12 kHz with one 0.178 mm defect of the same kind, the model's
defaults otherwise (:mod:`bearing_sim_ros.workflows.fault_kinds`). Panels: rows inner race / ball, columns measured /
simulated, each spectrum over its own median floor (dB), the kinematic lines marked. Prints, per record and
simulation, the decision and the first sidebands of the kind's line re its carrier (dB), and the CPU and wall
time of each simulation.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bearing_sim_ros.io.recordings import read_recording  # noqa: E402
from bearing_sim_ros.workflows.fault_kinds import (  # noqa: E402
    CWRU_MOTOR_PRELOAD_N,
    envelope_lines,
    first_sidebands_db,
    simulate_like,
)

CASES = (
    ("inner race, CWRU 105 (IR007, 0 hp)", "12k_Drive_End_IR007_0_105.mat", "inner", "bpfi"),
    ("ball, CWRU 118 (B007, 0 hp)", "12k_Drive_End_B007_0_118.mat", "ball", "2bsf"),
)


def _describe(tag: str, res, key: str) -> str:
    sb = first_sidebands_db(res, key)
    s1 = (
        f"1st sidebands {sb[0].lower_db:+.1f} / {sb[0].upper_db:+.1f} dB re carrier at {sb[0].carrier_hz:.1f} Hz "
        f"(evidence {sb[0].lower_evidence:.0f} / {sb[0].upper_evidence:.0f})"
        if sb
        else "no sidebands measured"
    )
    why = f" [{'; '.join(res.unclear_reasons)}]" if res.unclear_reasons else ""
    return (
        f"{tag:28s} band {res.band_hz[0]:.0f}-{res.band_hz[1]:.0f} Hz, kurtosis {res.band_kurtosis:.2f}, "
        f"decision {res.decision} (candidate {res.candidate}){why}; {key}: {s1}"
    )


def _panel(ax, res, title: str, kind: str) -> None:
    f, s = res.frequencies_hz, res.envelope_spectrum
    sel = (f > 0.0) & (f <= 600.0)
    floor = float(np.median(s[sel])) or 1.0
    db = 20 * np.log10(np.maximum(s[sel], 1e-30) / floor)
    ax.plot(f[sel], db, lw=0.6, color="k", zorder=3)
    ax.set_ylim(-10.0, float(np.max(db)) + 8.0)
    ff = res.fault_frequencies
    if kind == "inner":
        marks = [(k * ff.bpfi, "tab:red", "BPFI" if k == 1 else None) for k in (1, 2, 3)]
        marks += [
            (k * ff.bpfi + j * ff.shaft_hz, "tab:orange", "BPFI +- shaft" if (k, j) == (1, -1) else None)
            for k in (1, 2, 3)
            for j in (-1, 1)
        ]
    else:
        marks = [(2 * k * ff.bsf, "tab:green", "2xBSF" if k == 1 else None) for k in (1, 2, 3)]
        marks += [
            (2 * k * ff.bsf + j * ff.ftf, "tab:olive", "2xBSF +- FTF" if (k, j) == (1, -1) else None)
            for k in (1, 2, 3)
            for j in (-1, 1)
        ]
        marks += [(ff.bsf, "tab:cyan", "BSF")]
        marks += [(k * ff.bpfo, "tab:blue", "BPFO (outer-race look-alike)" if k == 1 else None) for k in (1, 2, 3, 4)]
    for x0, col, label in marks:
        ax.axvline(x0, color=col, ls="--", lw=0.8, alpha=0.8, label=label)
    ax.set(xlim=(0, 600), xlabel="frequency (Hz)", ylabel="SES over median floor (dB)")
    ax.set_title(f"{title}\n{res.decision}, band {res.band_hz[0]:.0f}-{res.band_hz[1]:.0f} Hz", fontsize=9)
    ax.legend(fontsize=7, loc="upper right", framealpha=0.9)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="plot_fault_envelopes.py", description=__doc__.splitlines()[0])
    p.add_argument("--data", default=str(ROOT.parent / "shared" / "data"), help="directory holding cwru/")
    p.add_argument("--seconds", type=float, default=10.0, help="seconds of each record and simulation")
    p.add_argument("--out", default=str(ROOT / "docs" / "figures" / "cwru_inner_ball_envelopes.png"))
    args = p.parse_args(argv)
    if not (Path(args.data) / "cwru").is_dir():
        print(f"plot_fault_envelopes.py: error: no cwru/ under {args.data} (give --data)", file=sys.stderr)
        return 2
    if not args.seconds > 0:
        print("plot_fault_envelopes.py: error: --seconds must be > 0", file=sys.stderr)
        return 2
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(14, 8.5))
    for row, (title, name, kind, key) in enumerate(CASES):
        rec = read_recording(Path(args.data) / "cwru" / name)
        x = rec.signal[: int(args.seconds * rec.sample_rate_hz)]
        meas = envelope_lines(x, rec.sample_rate_hz, rec.rpm)
        t_cpu, t_wall = time.process_time(), time.perf_counter()
        xs = simulate_like(
            kind, rec.rpm, x.size / rec.sample_rate_hz, rec.sample_rate_hz, axial_preload_n=CWRU_MOTOR_PRELOAD_N
        )
        cpu, wall = time.process_time() - t_cpu, time.perf_counter() - t_wall
        sim = envelope_lines(xs, rec.sample_rate_hz, rec.rpm)
        print(_describe(f"measured {name[14:-4]}", meas, key))
        print(_describe(f"simulated {kind} 0.178 mm", sim, key))
        print(f"{'':28s} simulation of {xs.size / rec.sample_rate_hz:g} s: CPU {cpu:.1f} s, wall {wall:.1f} s")
        _panel(axes[row, 0], meas, f"measured: {title}, {rec.rpm:g} r/min", kind)
        _panel(
            axes[row, 1],
            sim,
            f"simulated: 6205, {kind} defect 0.178 mm, {rec.rpm:g} r/min, preload {CWRU_MOTOR_PRELOAD_N:g} N",
            kind,
        )
    fig.suptitle("CWRU drive end, squared envelope spectra: measured (left) vs simulated (right)")
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)
    plt.close(fig)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
