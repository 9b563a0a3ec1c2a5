"""Per-mode damping of the CWRU 12 kHz drive-end records (issue 14's held-out set, docs/damping.md).

For each record (whole record, at most 150 of the tallest impacts per band, as ``bearing-sim analyze``) and each
structural mode: the range of the joint fit and of the log decrement over the mode's bands, the reported
``zeta +- zeta_std`` (covering every accepted choice), and the fitted twin's transfer-path mode near that frequency
(config/profiles/cwru_12k_de.yaml). Also the old single-band figures: both estimators in the kurtogram's band
4.5-6 kHz (what ``bearing-sim analyze`` printed) and in the monitor's old ``ring_band``. Prints Markdown tables.

    python bench/bench_damping_records.py [--data ../shared/data/cwru] [FILE.npz ...  simulated, rpm in metadata]
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import yaml

from bearing_sim_ros.analysis.damping import damping_by_mode, estimate_damping, find_modes, ring_band
from bearing_sim_ros.io.recordings import read_recording
from bearing_sim_ros.model.geometry import fault_frequencies, get_bearing

RECORDS = {"130": "OR007@6_0_130", "132": "OR007@6_2_132", "197": "OR014@6_0_197", "144": "OR007@3_0_144"}
PROFILE = os.path.join(os.path.dirname(__file__), "..", "config", "profiles", "cwru_12k_de.yaml")


def twin_modes() -> list[tuple[float, float]]:
    """(Hz, zeta) of the fitted twin's transfer-path modes."""
    with open(PROFILE, encoding="utf-8") as fh:
        p = yaml.safe_load(fh)["/**"]["ros__parameters"]
    n = int(p["effects.transfer_path.n_modes"])
    return [(p[f"effects.transfer_path.mode{k}_hz"], p[f"effects.transfer_path.mode{k}_zeta"]) for k in range(1, n + 1)]


def rng(vals: list[float]) -> str:
    return f"{min(vals):.4f}-{max(vals):.4f}" if vals else "none"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default_data = Path(os.environ.get("BEARING_DATA_DIR") or Path(__file__).resolve().parents[2] / "shared" / "data")
    ap.add_argument("--data", default=str(default_data / "cwru"), help="the CWRU directory (default: %(default)s)")
    ap.add_argument("files", nargs="*", help="more recordings (e.g. simulated twin records)")
    a = ap.parse_args(argv)
    paths = {k: os.path.join(a.data, f"12k_Drive_End_{v}.mat") for k, v in RECORDS.items()}
    paths.update({os.path.basename(f): f for f in a.files})
    twin = twin_modes()
    g = get_bearing("6205")
    rows, old = [], []
    t0 = time.perf_counter()
    for name, path in paths.items():
        r = read_recording(path)
        fs, x = r.sample_rate_hz, r.signal
        period = 1.0 / fault_frequencies(g, r.rpm / 60.0).bpfo
        for label, band in (("kurtogram 4500-6000", (4500.0, 6000.0)), ("old ring_band", ring_band(x, fs))):
            e = [estimate_damping(x, fs, band, period, method=m) for m in ("fit", "log_decrement")]
            old.append(
                f"| {name} | {label} ({band[0]:.0f}-{band[1]:.0f} Hz) | {e[0].zeta:.4f} +- {e[0].zeta_std:.4f} at "
                f"{e[0].ringing_hz:.0f} Hz | {e[1].zeta:.4f} +- {e[1].zeta_std:.4f} at {e[1].ringing_hz:.0f} Hz |"
            )
        for md in damping_by_mode(x, fs, period, modes_hz=find_modes(x, fs), max_events=150):
            acc = [c for c in md.choices if c.accepted]
            fit = [c.zeta for c in acc if c.method == "fit"]
            lgd = [c.zeta for c in acc if c.method == "log_decrement"]
            tw = [f"{z:.4f} ({f:.0f} Hz)" for f, z in twin if abs(f - md.mode_hz) <= 0.05 * md.mode_hz]
            rows.append(
                f"| {name} | {md.mode_hz:.0f} (rings {md.ringing_hz:.0f}) | {rng(fit)} | {rng(lgd)} | "
                f"{md.zeta:.4f} +- {md.zeta_std:.4f} | {md.n_accepted}/{len(md.choices)} | "
                f"{md.decay_range_db:.1f} | {', '.join(tw) or '-'} |"
            )
    print(
        "| record | mode Hz | zeta fit (over bands) | zeta log decrement | reported zeta +- u | choices "
        "| decay range dB | twin |"
    )
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    print()
    print("| record | band | fit | log decrement |")
    print("|---|---|---|---|")
    print("\n".join(old))
    print(f"\nwall time {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
