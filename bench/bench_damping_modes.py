"""Does the per-mode damping interval cover the true damping ratio? (issue 14, docs/damping.md)

Simulated ring-down trains at CWRU's 12 kHz: impacts at BPFO (107.3 Hz, +-1 % jitter, amplitude 0.7-1.3), each
ringing two or three modes of known frequency and damping ratio, white noise at a given SNR. For every case the
per-mode estimate (:func:`bearing_sim_ros.analysis.damping.damping_by_mode`) is compared with the truth: the
fraction of modes whose ``zeta +- zeta_std`` holds the true value, and the same for each single (band, method)
choice's own ``zeta +- 2 zeta_std`` (the statistical error alone). Prints a table; no assertion.

    python bench/bench_damping_modes.py [--trials 4] [--duration 1.0] [--half-widths 0.2 0.3 0.4]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bearing_sim_ros.analysis.damping import BAND_HALF_WIDTHS, damping_by_mode

FS = 12000.0
BPFO = 107.3
CASES = {  # name: [(frequency Hz, zeta, gain)]
    "twin 2 modes": [(3394.3, 0.0373, 1.0), (5176.2, 0.0158, 0.5)],
    "3 modes (2.85/3.39/5.18 kHz)": [(2850.0, 0.035, 0.8), (3394.3, 0.030, 1.0), (5176.2, 0.0158, 0.5)],
    "light 2 modes": [(3000.0, 0.010, 1.0), (5000.0, 0.020, 0.6)],
}


def ringdown_train(
    modes: list[tuple[float, float, float]], duration_s: float, snr_db: float, rng: np.random.Generator
) -> np.ndarray:
    """Impact train (m/s^2, arbitrary scale) at ``FS`` Hz: every impact rings every mode (f Hz, zeta, gain)."""
    n = int(duration_s * FS)
    t = np.arange(n) / FS
    x = np.zeros(n)
    period = 1.0 / BPFO
    onsets = np.arange(0.002, duration_s - period, period)
    onsets = onsets + rng.uniform(-0.01, 0.01, onsets.size) * period
    m = int(0.03 * FS)
    for t0 in onsets:
        i0 = int(np.ceil(t0 * FS))
        tt = t[i0 : i0 + m] - t0
        a = rng.uniform(0.7, 1.3)
        for f, z, g in modes:
            wn = 2 * np.pi * f
            x[i0 : i0 + m] += a * g * np.exp(-z * wn * tt) * np.sin(wn * np.sqrt(1 - z * z) * tt)
    return x + rng.normal(0.0, np.sqrt(np.mean(x**2) / 10 ** (snr_db / 10)), n)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=4)
    p.add_argument("--duration", type=float, default=1.0, help="seconds per record (the monitor's window: 1 s)")
    p.add_argument("--half-widths", type=float, nargs="+", default=list(BAND_HALF_WIDTHS))
    p.add_argument("--snr", type=float, nargs="+", default=[10.0, 3.0])
    a = p.parse_args(argv)
    rng = np.random.default_rng(2026)
    t0 = time.perf_counter()
    print(f"half-widths {a.half_widths}, {a.trials} trials of {a.duration:g} s per case and SNR")
    print("| case | SNR dB | mode Hz | true zeta | mean reported zeta +- u | covered | choices' own 2 sigma covers |")
    print("|---|---|---|---|---|---|---|")
    tot = cov = ctot = ccov = 0
    for name, modes in CASES.items():
        for snr in a.snr:
            for f, z, _ in modes:
                rep, us, hit, chit, cn = [], [], 0, 0, 0
                for _ in range(a.trials):
                    x = ringdown_train(modes, a.duration, snr, rng)
                    res = damping_by_mode(
                        x,
                        FS,
                        1.0 / BPFO,
                        modes_hz=[m[0] for m in modes],
                        max_events=25 * int(np.ceil(a.duration)),
                        half_widths=tuple(a.half_widths),
                    )
                    md = [r for r in res if abs(r.mode_hz - f) < 1.0]
                    tot += 1
                    if not md:
                        continue
                    r = md[0]
                    rep.append(r.zeta)
                    us.append(r.zeta_std)
                    hit += abs(r.zeta - z) <= r.zeta_std
                    for c in r.choices:
                        if c.accepted:
                            cn += 1
                            chit += abs(c.zeta - z) <= 2 * c.zeta_std
                cov += hit
                ctot += cn
                ccov += chit
                mz = f"{np.mean(rep):.4f} +- {np.mean(us):.4f}" if rep else "none"
                print(f"| {name} | {snr:g} | {f:.0f} | {z:.4f} | {mz} | {hit}/{a.trials} | {chit}/{cn} |")
    print(f"covered by zeta +- u: {cov}/{tot} modes; by a single choice's 2 sigma: {ccov}/{ctot} choices")
    print(f"wall time {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
