"""How real does the virtual sensor sound? Issue 14's realism figures, computed independently of the package.

The figures (numpy + scipy only; the package is imported only to *simulate* the virtual records):

- ``env_snr_db``: squared-envelope spectrum of the best band (bands of width fs/16 and fs/8, centres every half
  width from 0.08 fs to 0.45 fs): the BPFO line (largest bin within +-1.5 % of the nominal BPFO) over the
  median of the envelope spectrum between 0.3 and 2.7 x BPFO away from (within 4 % of) its harmonics, in dB;
- ``amp_cv`` / ``interval_cv``: impacts found in that band's envelope: one window of one nominal period per
  impact, centred on the synchronous-average peak phase; the window's peak value and its time; CV (std / mean)
  of the peak values and of the intervals between peak times (only between consecutive windows whose peak
  exceeds 4 x the envelope's median, when at least 5 such pairs exist; robust: 1.4826 MAD / median), in %;
- ``comb_db``: Welch PSD (1 Hz bins) in 2-4 kHz: mean of the largest bin within +-0.6 % of each BPFO harmonic over
  the mean of the smallest bin within +-10 % of the half-way points, in dB;
- ``flatness``: spectral flatness (geometric / arithmetic mean) of the Welch PSD (nperseg 1024) in
  20 Hz - 0.4 fs;
- ``kurtosis`` (non-excess) and ``crest`` (peak / RMS) of the mean-removed record.

Records: the first 2 s of each recording (CWRU 12 kHz drive end: 130, 132, 197, 144; MFPT outer race
vload_1, 25 lbf) and 2 s of the virtual sensor: its default (``realism`` realistic), the paper's clean model
(``realism=clean``) and ``--config`` profiles. ``python bench/bench_realism.py [--config PROFILE ...] [--json OUT]``
prints the table; ``--range`` prints the span of the real records' figures.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
from scipy.io import loadmat
from scipy.signal import butter, hilbert, sosfiltfilt, welch
from scipy.stats import kurtosis

REPO = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("BEARING_DATA_DIR") or REPO.parent / "shared" / "data")

CWRU_BPFO_PER_HZ = 3.5848
#: (label, file, channel key, rpm key or rpm)
CWRU = {
    "CWRU 130": ("cwru/12k_Drive_End_OR007@6_0_130.mat", "X130_DE_time", "X130RPM"),
    "CWRU 132": ("cwru/12k_Drive_End_OR007@6_2_132.mat", "X132_DE_time", 1750.0),
    "CWRU 197": ("cwru/12k_Drive_End_OR014@6_0_197.mat", "X197_DE_time", "X197RPM"),
    "CWRU 144": ("cwru/12k_Drive_End_OR007@3_0_144.mat", "X144_DE_time", "X144RPM"),
}
FIGURES = ("env_snr_db", "amp_cv", "interval_cv", "comb_db", "flatness", "kurtosis", "crest")


def load_cwru(label: str, duration_s: float = 2.0) -> tuple[np.ndarray, float, float]:
    """(signal, fs in Hz, BPFO in Hz) of a CWRU record."""
    path, key, rpm = CWRU[label]
    m = loadmat(DATA / path, squeeze_me=True)
    rpm_value = float(m[rpm]) if isinstance(rpm, str) else rpm
    fs = 12000.0
    return np.asarray(m[key], float)[: int(duration_s * fs)], fs, CWRU_BPFO_PER_HZ * rpm_value / 60.0


def load_mfpt(duration_s: float = 2.0) -> tuple[np.ndarray, float, float]:
    m = loadmat(DATA / "mfpt/OuterRaceFault_vload_1.mat", squeeze_me=True, struct_as_record=False)
    fs = float(m["bearing"].sr)
    return np.asarray(m["bearing"].gs, float)[: int(duration_s * fs)], fs, float(m["BPFO"])


def _bands(fs: float) -> list[tuple[float, float]]:
    out = []
    for width in (fs / 16.0, fs / 8.0):
        centre = 0.08 * fs
        while centre + 0.5 * width <= 0.45 * fs:
            out.append((max(centre - 0.5 * width, 20.0), centre + 0.5 * width))
            centre += 0.5 * width
    return out


def _envelope(x: np.ndarray, fs: float, band: tuple[float, float]) -> np.ndarray:
    sos = butter(4, band, "bandpass", fs=fs, output="sos")
    return np.abs(hilbert(sosfiltfilt(sos, x)))


def _env_snr(env: np.ndarray, fs: float, bpfo: float) -> float:
    e2 = env**2
    e2 = e2 - e2.mean()
    spec = np.abs(np.fft.rfft(e2 * np.hanning(e2.size))) ** 2
    f = np.fft.rfftfreq(e2.size, 1.0 / fs)
    line = spec[np.abs(f - bpfo) <= 0.015 * bpfo].max()
    region = (f > 0.3 * bpfo) & (f < 2.7 * bpfo)
    for k in (1, 2):
        region &= np.abs(f - k * bpfo) > 0.04 * bpfo
    return float(10.0 * np.log10(line / np.median(spec[region])))


def _impacts(env: np.ndarray, fs: float, bpfo: float) -> tuple[float, float]:
    period = fs / bpfo  # samples
    n_per = int(env.size // period) - 1
    phase = (np.arange(env.size) % period).astype(int)
    avg = np.bincount(phase, weights=env, minlength=int(period) + 1)[: int(period)]
    avg = avg / np.maximum(np.bincount(phase, minlength=int(period) + 1)[: int(period)], 1)
    p0 = float(np.argmax(avg))
    peaks, times = [], []
    for k in range(n_per):
        lo = int(round(p0 + (k - 0.5) * period))
        hi = int(round(p0 + (k + 0.5) * period))
        if lo < 0 or hi > env.size:
            continue
        i = lo + int(np.argmax(env[lo:hi]))
        peaks.append(env[i])
        times.append(i)
    peaks_a, times_a = np.asarray(peaks), np.asarray(times, float)
    # intervals only between consecutive windows whose peak stands out of the envelope's own floor
    # (4 x its median): a window without a visible impact has a random peak time
    ok = peaks_a > 4.0 * np.median(env)
    both = ok[1:] & ok[:-1]
    dt = np.diff(times_a)[both] if both.sum() >= 5 else np.diff(times_a)
    robust = 1.4826 * np.median(np.abs(dt - np.median(dt))) / np.median(dt)  # MAD: a missed impact is an outlier
    return float(100 * peaks_a.std() / peaks_a.mean()), float(100 * robust)


def _comb(x: np.ndarray, fs: float, bpfo: float, lo: float = 2000.0, hi: float = 4000.0) -> float:
    f, p = welch(x, fs, nperseg=int(fs))
    tops, troughs = [], []
    for k in range(int(np.ceil(lo / bpfo)), int(hi / bpfo) + 1):
        tops.append(p[np.abs(f - k * bpfo) <= max(0.006 * k * bpfo, 1.0)].max())
        mid = (k + 0.5) * bpfo
        troughs.append(p[np.abs(f - mid) <= 0.1 * bpfo].min())
    return float(10 * np.log10(np.mean(tops) / np.mean(troughs)))


def figures(x: np.ndarray, fs: float, bpfo: float) -> dict[str, float]:
    """Issue 14's realism figures of one record ``x`` (any unit) at ``fs`` (Hz) with fault line ``bpfo`` (Hz)."""
    x = np.asarray(x, float) - np.mean(x)
    best = max(_bands(fs), key=lambda b: _env_snr(_envelope(x, fs, b), fs, bpfo))
    env = _envelope(x, fs, best)
    amp_cv, int_cv = _impacts(env, fs, bpfo)
    f, p = welch(x, fs, nperseg=1024)
    sel = (f >= 20.0) & (f <= 0.4 * fs)
    flat = float(np.exp(np.mean(np.log(p[sel]))) / np.mean(p[sel]))
    return {
        "env_snr_db": _env_snr(env, fs, bpfo),
        "band_hz": [round(best[0]), round(best[1])],
        "amp_cv": amp_cv,
        "interval_cv": int_cv,
        "comb_db": _comb(x, fs, bpfo),
        "flatness": flat,
        "kurtosis": float(kurtosis(x, fisher=False)),
        "crest": float(np.max(np.abs(x)) / np.std(x)),
    }


def real_records() -> dict[str, tuple[np.ndarray, float, float]]:
    out = {label: load_cwru(label) for label in CWRU}
    out["MFPT OR 25 lbf"] = load_mfpt()
    return out


def simulated(
    config: str | None = None, duration_s: float = 2.0, overrides: tuple[str, ...] = ()
) -> tuple[np.ndarray, float, float]:
    """A virtual-sensor record (m/s^2), with fs and BPFO: the configuration ``bearing-sim simulate --config
    CONFIG --set OVERRIDE ...`` simulates (the sensor's: ``realism`` realistic unless the file or an override
    gives it; ``realism=clean`` is the paper's model)."""
    from bearing_sim_ros.model.config import load_config
    from bearing_sim_ros.model.simulator import BearingSimulator

    cfg = load_config(config, overrides, realism="realistic")
    sim = BearingSimulator(cfg)
    x = sim.advance(int(duration_s * sim.sample_rate_hz))
    return x, sim.sample_rate_hz, sim.fault_frequencies().bpfo


def real_range(rows: dict[str, dict[str, float]]) -> dict[str, tuple[float, float]]:
    """Lowest and highest value of each figure over the real records."""
    return {k: (min(r[k] for r in rows.values()), max(r[k] for r in rows.values())) for k in FIGURES}


def _fmt(row: dict[str, Any]) -> str:
    return (
        f"{row['env_snr_db']:6.1f} {row['amp_cv']:6.1f} {row['interval_cv']:6.2f} {row['comb_db']:6.1f} "
        f"{row['flatness']:7.3f} {row['kurtosis']:6.2f} {row['crest']:6.2f}  {row['band_hz'][0]}-{row['band_hz'][1]}"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", action="append", default=[], help="a profile to simulate (repeatable)")
    ap.add_argument("--no-default", action="store_true", help="skip the default sensor and its clean variant")
    ap.add_argument("--json", help="write the figures here")
    args = ap.parse_args(argv)
    rows: dict[str, dict[str, Any]] = {}
    if not args.no_default:
        rows["virtual sensor (default)"] = figures(*simulated(None))
        rows["virtual sensor (realism=clean)"] = figures(*simulated(None, overrides=("realism=clean",)))
    for path in args.config:
        rows[f"virtual sensor ({Path(path).name})"] = figures(*simulated(path))
    real = {label: figures(*rec) for label, rec in real_records().items()}
    rows.update(real)
    print(
        f"{'record':32s} {'SNR dB':>6s} {'ampCV%':>6s} {'intCV%':>6s} {'comb':>6s} {'flat':>7s} {'kurt':>6s} "
        f"{'crest':>6s}  best band Hz"
    )
    for label, row in rows.items():
        print(f"{label:32s} {_fmt(row)}")
    rng = real_range(real)
    print("real range: " + ", ".join(f"{k} {lo:.3g}-{hi:.3g}" for k, (lo, hi) in rng.items()))
    if args.json:
        Path(args.json).write_text(json.dumps({"rows": rows, "real_range": rng}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
