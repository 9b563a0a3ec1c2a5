"""Per-mode damping with an uncertainty that covers the band and estimator choice (issue 14, docs/damping.md).

Real data: 2 s of CWRU 12 kHz drive-end records 132 and 144 (the ``shared_data`` fixture); simulated:
a ring-down train at 12 kHz whose two modes have a known damping ratio.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from bearing_sim_ros.analysis.damping import (
    ModeDamping,
    damping_by_mode,
    damping_of_mode,
    estimate_damping,
    find_modes,
    mode_bands,
    mode_in_band,
)
from bearing_sim_ros.analysis.streaming import analyze_window
from bearing_sim_ros.model.geometry import fault_frequencies, get_bearing

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import bench_damping_modes  # noqa: E402  (the benchmark's ring-down train)

FS = 12000.0
BPFO_1796 = 107.3  # 6205 at 1796 r/min (Hz)
TWIN_MODES = [(3394.3, 0.0373, 1.0), (5176.2, 0.0158, 0.5)]  # the fitted twin's two upper modes: Hz, zeta, gain


def ringdown_train(modes, duration_s, snr_db, seed):
    """bench/bench_damping_modes.py's impact train (BPFO 107.3 Hz, 12 kHz), seeded: impacts +-1 % jitter,
    amplitude 0.7-1.3, each ringing every mode (Hz, zeta, gain); white noise at ``snr_db``."""
    return bench_damping_modes.ringdown_train(modes, duration_s, snr_db, np.random.default_rng(seed))


def test_mode_bands_stop_halfway_to_the_neighbours_and_below_045_fs():
    bands = mode_bands(3400.0, FS, [2800.0, 5200.0])
    assert len(bands) >= 2
    for lo, hi in bands:
        assert 3100.0 <= lo < 3400.0 < hi <= 4300.0
    (lo, hi), *_ = mode_bands(5200.0, FS, [3400.0])
    assert hi == pytest.approx(0.45 * FS) and lo >= 4300.0


def test_interval_covers_every_accepted_choice_and_rejects_other_modes():
    x = ringdown_train(TWIN_MODES, 1.0, 10.0, seed=11)
    md = damping_of_mode(x, FS, 3394.3, 1.0 / BPFO_1796, [5176.2], max_events=25)
    assert isinstance(md, ModeDamping) and md.n_accepted >= 4
    methods = {c.method for c in md.choices if c.accepted}
    assert methods == {"fit", "log_decrement"}
    for c in md.choices:
        if c.accepted:
            assert md.zeta - md.zeta_std <= c.zeta <= md.zeta + md.zeta_std
            assert abs(c.ringing_hz - 3394.3) <= 0.05 * 3394.3
            assert md.band_hz[0] <= c.band_hz[0] < c.band_hz[1] <= md.band_hz[1]
    assert md.zeta_std >= md.zeta_stat_std > 0
    d = md.to_dict()
    assert d["mode_hz"] == pytest.approx(3394.3) and len(d["choices"]) == len(md.choices)
    # the decay range falls with the SNR: 10 dB more noise, several dB less decay to measure
    noisy = damping_of_mode(ringdown_train(TWIN_MODES, 1.0, 0.0, seed=11), FS, 3394.3, 1.0 / BPFO_1796, [5176.2], 25)
    assert md.decay_range_db > noisy.decay_range_db + 3.0 > 3.0


def test_monitor_diagnostics_name_the_mode_band_and_range():
    pytest.importorskip("rclpy")
    from bearing_sim_ros.nodes.monitor import damping_values

    md = damping_of_mode(ringdown_train(TWIN_MODES, 1.0, 10.0, seed=3), FS, 3394.3, 1.0 / BPFO_1796, [5176.2], 25)
    v = damping_values(md)
    assert v["damping_method"] == "band_method_spread" and v["damping_mode_hz"] == pytest.approx(3394.3)
    lo, hi = (float(p) for p in v["damping_band_hz"].split("-"))
    assert (lo, hi) == pytest.approx(md.band_hz, abs=0.5)
    zlo, zhi = (float(p) for p in v["damping_ratio_range"].split("-"))
    assert md.zeta - md.zeta_std <= zlo <= zhi <= md.zeta + md.zeta_std
    assert v["damping_choices"] == f"{md.n_accepted} of {len(md.choices)}"
    assert v["damping_decay_range_db"] == pytest.approx(md.decay_range_db)


@pytest.mark.parametrize("seed,snr_db", [(1, 10.0), (2, 3.0)])
def test_simulated_two_modes_found_and_true_zeta_within_reported_uncertainty(seed, snr_db):
    """Known modes (the twin's 3394 Hz, zeta 0.0373 and 5176 Hz, zeta 0.0158), 1 s at 12 kHz: the modes are found
    from the PSD, each reported ringing frequency is right to 1 % and the true zeta lies in zeta +- zeta_std."""
    x = ringdown_train(TWIN_MODES, 1.0, snr_db, seed)
    found = find_modes(x, FS)
    res = damping_by_mode(x, FS, 1.0 / BPFO_1796, max_events=25)
    assert len(res) == 2, found
    for (f, z, _), md in zip(TWIN_MODES, res, strict=True):
        assert abs(md.mode_hz - f) <= 0.03 * f
        assert abs(md.ringing_hz - f) <= 0.01 * f
        assert abs(md.zeta - z) <= md.zeta_std, (f, md.zeta, md.zeta_std, z)
        assert md.zeta_std < (0.5 if snr_db >= 10 else 1.0) * md.zeta  # informative: excludes 0 (half at 10 dB)


def test_monitor_window_reports_the_dominant_mode_with_its_band():
    """analyze_window (what the monitor runs on each 1 s window) names the dominant mode, its band and an
    uncertainty that covers the truth; the indicators carry the mode and band."""
    from bearing_sim_ros.nodes import messages as M

    x = ringdown_train(TWIN_MODES, 1.0, 10.0, seed=5)
    res = analyze_window(x, FS, get_bearing("6205"), 1796.0 / 60.0, damping_max_events=25)
    assert res.decision == "outer_race"
    d = res.damping
    assert isinstance(d, ModeDamping)
    assert abs(d.mode_hz - 3394.3) <= 0.03 * 3394.3  # the taller of the two modes
    assert d.band_hz[0] < d.ringing_hz < d.band_hz[1] and d.band_hz[1] < 0.5 * (3394.3 + 5176.2) + 50.0
    assert abs(d.zeta - 0.0373) <= d.zeta_std
    ind = M.indicators_from_result(res, 1796.0 / 60.0)
    assert ind["damping_mode_hz"] == pytest.approx(d.mode_hz)
    assert (ind["damping_band_low_hz"], ind["damping_band_high_hz"]) == pytest.approx(d.band_hz)
    assert ind["damping_ratio"] == pytest.approx(d.zeta) and ind["damping_ratio_std"] == pytest.approx(d.zeta_std)


def _record(shared_data, number: str):
    from bearing_sim_ros.io.recordings import read_recording

    (path,) = sorted((shared_data / "cwru").glob(f"*_{number}.mat"))
    return read_recording(path)


@pytest.mark.parametrize("number", ["132", "144"])
def test_cwru_interval_covers_both_estimators_in_the_analysis_band(shared_data, number):
    """What `bearing-sim analyze` printed before (fit and log decrement in the kurtogram's 4.5-6 kHz band, each with
    a statistical error of a few per cent) falls inside the reported interval of the mode it rings at: that band
    is not one of the mode's own bands, so this is a check, not the construction."""
    rec = _record(shared_data, number)
    x = rec.signal[: int(2.0 * rec.sample_rate_hz)]
    fs = rec.sample_rate_hz
    period = 1.0 / fault_frequencies(get_bearing("6205"), rec.rpm / 60.0).bpfo
    band = (4500.0, 6000.0)
    old = {m: estimate_damping(x, fs, band, period, method=m) for m in ("fit", "log_decrement")}
    f0 = mode_in_band(x, fs, band)
    md = damping_of_mode(x, fs, f0, period, [f for f in find_modes(x, fs) if abs(f - f0) > 0.05 * f0], 150)
    assert {c.method for c in md.choices if c.accepted} == {"fit", "log_decrement"}
    assert md.zeta_std < md.zeta
    for m, d in old.items():
        assert abs(d.ringing_hz - md.ringing_hz) <= 0.05 * md.ringing_hz, m  # the same mode
        assert md.zeta - md.zeta_std <= d.zeta <= md.zeta + md.zeta_std, (m, d.zeta, md.zeta, md.zeta_std)
    # the statistical errors alone do not cover the method choice: neither estimate lies in the other's 1 sigma
    f, lg = old["fit"], old["log_decrement"]
    assert abs(f.zeta - lg.zeta) > max(f.zeta_std, lg.zeta_std)


def test_cli_analyze_names_each_mode_and_covers_its_analysis_band_estimates(shared_data, tmp_path):
    """`bearing-sim analyze --json` on CWRU 132 (the whole record): every mode's zeta +- zeta_std with its band and
    per-choice values; the two estimates in the analysis band fall inside the interval of the mode they ring at."""
    import json
    import subprocess

    rec = _record(shared_data, "132")
    out = tmp_path / "a.json"
    proc = subprocess.run(
        [sys.executable, "-m", "bearing_sim_ros.cli.main", "analyze", rec.source, "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(out.read_text())
    modes = doc["damping_modes"]
    assert len(modes) >= 2 and all(m["n_accepted"] >= 1 and m["choices"] for m in modes)
    for m in modes:
        assert m["band_hz"][0] < m["mode_hz"] < m["band_hz"][1]
        assert f"mode {m['mode_hz']:.0f} Hz" in proc.stdout and f"+- {m['zeta_std']:.4f}" in proc.stdout
    for method in ("fit", "log_decrement"):
        d = doc["damping"][method]
        mine = [m for m in modes if abs(m["ringing_hz"] - d["ringing_hz"]) <= 0.05 * d["ringing_hz"]]
        assert mine, (method, d["ringing_hz"])
        assert abs(d["zeta"] - mine[0]["zeta"]) <= mine[0]["zeta_std"], (method, d, mine[0]["zeta"])
