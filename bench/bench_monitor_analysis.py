"""Benchmark of ``StreamingMonitor.analyze()`` (the monitor node's per-window work).

Prints the median and 95th-percentile wall time of ``analyze()`` on a 1 s window

- of the simulator at its defaults (20 kHz, 6204, 1800 r/min; ``BearingSimulator().advance(20000)``;
  here the damping fit finds no ring-down in the kurtogram band and is skipped),
- of the simulator with its housing resonance and sensor noise on (the damping fit runs),
- of CWRU record 130 (12 kHz, drive end, 1796 r/min), if the real data are found
  ($BEARING_DATA_DIR or ../shared/data),

with the monitor as the node uses it: automatic band (kurtogram cached and recomputed every
``kurtogram_every`` analyses, so its cost is included in the proportion it occurs), damping on.
The time of the damping part alone (``analyze_window`` with ``damping=True`` minus ``False``) is
printed too. Between analyses a new 0.1 s chunk is pushed, as the node does.

Wall time is what the node sees; on a shared machine it includes the time the process waits for a core, so the
CPU time of the process (``time.process_time``) is printed too: the analysis' own cost, the figure to compare
between runs at different loads (print ``uptime`` with it).

Run: ``python bench/bench_monitor_analysis.py [--repeats 40]``. Target: 95th percentile < 100 ms.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

from bearing_sim_ros.analysis.streaming import StreamingMonitor
from bearing_sim_ros.model.geometry import get_bearing

REPO = Path(__file__).resolve().parents[1]


def _data_dir() -> Path:
    env = os.environ.get("BEARING_DATA_DIR")
    return Path(env) if env else REPO.parent / "shared" / "data"


def bench(name: str, x: np.ndarray, fs: float, bearing: str, shaft_hz: float, repeats: int) -> dict:
    """Time ``analyze()`` on 1 s sliding windows of ``x`` advanced by 0.1 s chunks (wrapping around)."""
    mon = StreamingMonitor(fs, get_bearing(bearing), window_s=1.0)
    mon.set_shaft_speed(shaft_hz)
    n_win, step = int(fs), int(0.1 * fs)
    xx = np.concatenate([x, x])  # so that windows can wrap around a short record
    mon.push(xx[:n_win], 0)
    pos = n_win
    mon.analyze()  # warm-up (imports, FFT plans)
    times, cpu, decisions, zetas, fitted = [], [], [], [], 0
    for _ in range(repeats):
        if pos + step > xx.size:
            pos = n_win
            mon = StreamingMonitor(fs, get_bearing(bearing), window_s=1.0)
            mon.set_shaft_speed(shaft_hz)
            mon.push(xx[:n_win], 0)
        # keep absolute indices contiguous
        first = mon._next_index  # noqa: SLF001 - benchmark only
        mon.push(xx[pos : pos + step], first)
        pos += step
        t0, c0 = time.perf_counter(), time.process_time()
        r = mon.analyze()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        decisions.append(r.decision)
        if r.damping is not None:
            zetas.append(r.damping.zeta)
            fitted += 1
    t = np.asarray(times) * 1e3
    out = {
        "median_ms": float(np.median(t)),
        "p95_ms": float(np.percentile(t, 95)),
        "max_ms": float(t.max()),
        "cpu_median_ms": float(np.median(cpu) * 1e3),
        "decision": max(set(decisions), key=decisions.count),
        "zeta_median": float(np.median(zetas)) if zetas else float("nan"),
        "fresh_fits": fitted,
        "n": repeats,
    }
    print(
        f"{name:28s} analyze(): median {out['median_ms']:6.1f} ms  p95 {out['p95_ms']:6.1f} ms  "
        f"max {out['max_ms']:6.1f} ms  CPU median {out['cpu_median_ms']:5.1f} ms  ({repeats} windows; "
        f"decision {out['decision']}, "
        f"zeta {out['zeta_median']:.4f}, {fitted} windows with a damping estimate)"
    )
    return out


def damping_part(name: str, x: np.ndarray, fs: float, bearing: str, shaft_hz: float, repeats: int = 10) -> None:
    """Median time of analyze_window with and without the damping fit on one fixed window."""
    from bearing_sim_ros.analysis.streaming import analyze_window, select_band
    from bearing_sim_ros.model.geometry import fault_frequencies

    g = get_bearing(bearing)
    w = x[: int(fs)]
    kg = select_band(w, fs, fault_frequencies(g, shaft_hz))
    ts = {True: [], False: []}
    for _ in range(repeats):
        for d in (True, False):
            t0 = time.perf_counter()
            analyze_window(w, fs, g, shaft_hz, kurtogram=kg, damping=d, damping_max_events=25)
            ts[d].append(time.perf_counter() - t0)
    a, b = 1e3 * np.median(ts[True]), 1e3 * np.median(ts[False])
    print(
        f"{name:28s} analyze_window (cached kurtogram): {a:6.1f} ms with damping, {b:6.1f} ms without "
        f"-> damping {a - b:5.1f} ms"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=40, help="windows analysed per signal (default 40)")
    args = ap.parse_args(argv)

    from bearing_sim_ros.model.simulator import BearingSimulator

    sim = BearingSimulator()
    fs = sim.sample_rate_hz
    x = sim.advance(int(fs))  # 1 s
    x = np.concatenate([x, sim.advance(int(fs))])  # and one more so windows slide over new data
    cfg = sim.config
    bench("simulator 1 s @ 20 kHz", x, fs, str(cfg["bearing"]), float(cfg["speed_rpm"]) / 60.0, args.repeats)
    damping_part("simulator 1 s @ 20 kHz", x, fs, str(cfg["bearing"]), float(cfg["speed_rpm"]) / 60.0)

    # At the defaults the kurtogram picks 5-10 kHz where each impact is a filter-length pulse, so the
    # damping fit finds no ring-down and is skipped; with the housing resonance (3 kHz, zeta 0.03) and
    # sensor noise the fit runs on every window, which is the case that matters for the node.
    cfg2 = {
        "effects.housing_resonance.enabled": True,
        "effects.transmission.enabled": True,
        "effects.transmission.noise_stddev": 0.5,
    }
    sim2 = BearingSimulator(cfg2)
    x2 = sim2.advance(2 * int(fs))
    bench("sim + resonance + noise", x2, fs, str(cfg["bearing"]), float(cfg["speed_rpm"]) / 60.0, args.repeats)
    damping_part("sim + resonance + noise", x2, fs, str(cfg["bearing"]), float(cfg["speed_rpm"]) / 60.0)

    path = _data_dir() / "cwru" / "12k_Drive_End_OR007@6_0_130.mat"
    if path.exists():
        from bearing_sim_ros.io.recordings import read_recording

        rec = read_recording(path)
        bench("CWRU 130 1 s @ 12 kHz", rec.signal, rec.sample_rate_hz, "6205", rec.shaft_hz, args.repeats)
        damping_part("CWRU 130 1 s @ 12 kHz", rec.signal, rec.sample_rate_hz, "6205", rec.shaft_hz)
    else:
        print(f"CWRU 130 not found at {path}; skipped")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
