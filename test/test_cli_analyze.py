"""``bearing-sim analyze`` run as a subprocess: JSON and PNG output on CWRU record 130, and bad input
reported as one line on stderr with exit code 2 (no traceback)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
REC_130 = Path("cwru") / "12k_Drive_End_OR007@6_0_130.mat"


def analyze(*args, timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "bearing_sim_ros.cli.main", "analyze", *map(str, args)],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def assert_one_line_error(proc: subprocess.CompletedProcess, *fragments: str) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    err = proc.stderr.strip()
    assert "Traceback" not in proc.stderr
    assert len(err.splitlines()) == 1, err
    assert err.startswith("bearing-sim analyze: error: "), err
    for frag in fragments:
        assert frag in err, (frag, err)
    return err


@pytest.fixture(scope="module")
def run_130(shared_data, tmp_path_factory):
    out = tmp_path_factory.mktemp("analyze")
    js, png = out / "r130.json", out / "r130.png"
    proc = analyze(shared_data / REC_130, "--json", js, "--plot", png)
    assert proc.returncode == 0, proc.stderr
    return proc, json.loads(js.read_text()), png


def test_json_on_130(run_130):
    proc, d, _ = run_130
    assert d["channel"] == "X130_DE_time" and d["sample_rate_hz"] == 12000.0 and d["rpm"] == 1796.0
    # fault frequencies of the 6205 at the stored 1796 r/min (BPFO = 3.5848 x shaft)
    ff = d["fault_frequencies"]
    assert set(ff) >= {"shaft_hz", "bpfo", "bpfi", "bsf", "ftf"}
    assert ff["shaft_hz"] == pytest.approx(1796 / 60)
    assert ff["bpfo"] == pytest.approx(3.5848 * 1796 / 60, rel=2e-3)
    assert ff["bpfi"] == pytest.approx(5.4152 * 1796 / 60, rel=2e-3)
    # the chosen band: from the kurtogram, inside (0, Nyquist)
    lo, hi = d["band_hz"]
    assert d["band_from_kurtogram"] is True and 0 <= lo < hi <= 6000.0
    # fault-band metrics for every fault, with harmonics (frequency, amplitude) and band power / SNR
    assert set(d["metrics"]) >= {"bpfo", "bpfi", "bsf", "2bsf", "ftf"}
    bpfo = d["metrics"]["bpfo"]
    assert len(bpfo["harmonics"]) == 3
    h1 = bpfo["harmonics"][0]
    assert h1["order"] == 1 and abs(h1["frequency_hz"] / ff["bpfo"] - 1) < 0.01
    assert h1["amplitude"] > 0 and h1["snr_db"] > 20 and h1["expected_hz"] == pytest.approx(ff["bpfo"])
    # shaft-rate sidebands of each harmonic
    offsets = sorted(sb["offset_hz"] for sb in h1["sidebands"])
    assert offsets == pytest.approx([-ff["shaft_hz"], ff["shaft_hz"]])
    assert bpfo["band_power"] > 0 and np.isfinite(bpfo["snr_db"])
    # decision
    assert d["decision"] == "outer_race" and 0 < d["confidence"] <= 1
    assert d["scores"]["bpfo"] == max(d["scores"].values())
    # damping, both methods, with an uncertainty; CWRU 130 rings near 5.2 kHz in this band, zeta ~0.01-0.02
    for method in ("fit", "log_decrement"):
        dm = d["damping"][method]
        assert 0.005 < dm["zeta"] < 0.05, dm
        assert 0 < dm["zeta_std"] < 0.5 * dm["zeta"], dm
        assert lo <= dm["ringing_hz"] <= hi and dm["n_events"] > 100
    # the human summary on stdout says the same
    assert "decision: outer_race" in proc.stdout and proc.stderr == ""


def test_plot_png(run_130):
    _, _, png = run_130
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


def test_missing_file(tmp_path):
    assert_one_line_error(analyze(tmp_path / "nope.mat"), "no such file")


def test_unknown_channel_lists_available(shared_data):
    err = assert_one_line_error(analyze(shared_data / REC_130, "--channel", "XX"), "unknown channel 'XX'")
    assert "available: X130_DE_time, X130_FE_time, X130_BA_time" in err


def test_band_above_nyquist(shared_data):
    assert_one_line_error(analyze(shared_data / REC_130, "--band", "4000", "7000"), "7000 Hz", "12000 Hz")


def _npz(path: Path, x: np.ndarray, fs: float = 20000.0) -> Path:
    np.savez(
        path,
        t=np.arange(x.size) / fs,
        accel=x,
        sample_rate_hz=fs,
        metadata=json.dumps({"speed_rpm": 1800.0, "bearing": "6204"}),
    )
    return path


def test_nan_in_data(tmp_path):
    x = np.random.default_rng(0).normal(size=24000)
    x[1234] = np.nan
    assert_one_line_error(analyze(_npz(tmp_path / "nan.npz", x)), "NaN", "index 1234")


@pytest.mark.parametrize("n,frag", [(2000, "too short"), (500, "only 500 samples")])
def test_too_short(tmp_path, n, frag):
    x = np.random.default_rng(1).normal(size=n)
    assert_one_line_error(analyze(_npz(tmp_path / "short.npz", x)), frag)
