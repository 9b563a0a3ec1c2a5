"""Readers of ``bearing_sim_ros.io.recordings``: round trips of what ``bearing-sim simulate`` writes
(.npz, .csv, .mcap), the CWRU and MFPT .mat layouts (synthetic files with the same structure, and
the real files when present), the CWRU 48 kHz rule for ``normal_*`` files and g -> m/s^2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.io import savemat

from bearing_sim_ros.io.recordings import G0, RecordingError, check_recording, read_recording

REPO = Path(__file__).resolve().parents[1]

DURATION = 0.5


def _simulate(out) -> None:
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "bearing_sim_ros.cli.main",
            "simulate",
            "--duration",
            str(DURATION),
            "--out",
            str(out),
            "--quiet",
        ],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    """The three formats written by ``bearing-sim simulate`` (one simulation run each)."""
    d = tmp_path_factory.mktemp("sim")
    paths = {ext: d / f"x.{ext}" for ext in ("npz", "csv", "mcap")}
    for p in paths.values():
        _simulate(p)
    return paths


def test_npz_round_trip(simulated):
    p = simulated["npz"]
    rec = read_recording(p)
    with np.load(p) as z:
        accel, t, fs, meta = z["accel"], z["t"], float(z["sample_rate_hz"]), json.loads(str(z["metadata"]))
    np.testing.assert_array_equal(rec.signal, accel)  # m/s^2 already: no unit conversion
    assert rec.signal.dtype == np.float64 and rec.signal.ndim == 1
    assert rec.sample_rate_hz == fs == 20000.0
    assert rec.signal.size == t.size == round(DURATION * fs)
    assert rec.rpm == meta["speed_rpm"] == 1800.0 and rec.shaft_hz == 30.0
    assert rec.channel == "accel" and rec.bearing_hint == "6204"
    assert rec.duration_s == pytest.approx(DURATION)


def test_csv_round_trip(simulated):
    p = simulated["csv"]
    with open(p, encoding="utf-8") as fh:
        first, second = fh.readline(), fh.readline()
    assert first.startswith("#") and "metadata=" in first and second.strip() == "t,accel"
    rec = read_recording(p)
    raw = np.loadtxt(p, delimiter=",", skiprows=2)
    np.testing.assert_array_equal(rec.signal, raw[:, 1])
    assert rec.signal.size == round(DURATION * 20000)
    # sample rate from the whole (rounded, %.9f) time column
    assert rec.sample_rate_hz == pytest.approx(20000.0, rel=1e-9)
    # rpm and bearing from the metadata comment
    assert rec.rpm == 1800.0 and rec.bearing_hint == "6204"
    assert rec.metadata["sample_rate_hz"] == 20000.0
    check_recording(rec, resolution_hz=2.0)  # 0.5 s holds 2 Hz resolution despite rounded times


def test_csv_same_signal_as_npz(tmp_path):
    """CSV and NPZ of the same samples (written here, so independent of simulator changes) agree."""
    fs = 1000.0
    x = np.sin(2 * np.pi * 37.0 * np.arange(2000) / fs) * 3.0
    t = np.arange(x.size) / fs
    meta = {"speed_rpm": 600.0, "bearing": "6205", "sample_rate_hz": fs}
    np.savez(tmp_path / "a.npz", t=t, accel=x, sample_rate_hz=fs, metadata=json.dumps(meta))
    with open(tmp_path / "a.csv", "w", encoding="utf-8") as fh:
        fh.write(f"# test; metadata={json.dumps(meta)}\nt,accel\n")
        for ti, xi in zip(t, x, strict=True):
            fh.write(f"{ti:.9f},{xi:.9g}\n")
    a, b = read_recording(tmp_path / "a.npz"), read_recording(tmp_path / "a.csv")
    np.testing.assert_allclose(b.signal, a.signal, rtol=0, atol=1e-8)
    assert a.rpm == b.rpm == 600.0 and a.bearing_hint == b.bearing_hint == "6205"
    assert b.sample_rate_hz == pytest.approx(fs, rel=1e-9)


def test_mcap_round_trip(simulated):
    pytest.importorskip("mcap")
    pytest.importorskip("mcap_ros2")
    from bearing_sim_ros.io.rosbag import read_acceleration_mcap

    rec = read_recording(simulated["mcap"])
    accel, fs, meta = read_acceleration_mcap(simulated["mcap"])
    np.testing.assert_array_equal(rec.signal, accel)
    assert rec.signal.size == round(DURATION * 20000)
    assert rec.sample_rate_hz == fs == 20000.0
    assert rec.rpm == 1800.0 and isinstance(rec.rpm, float)  # not the metadata dict
    assert rec.bearing_hint == "6204" and rec.metadata["speed_rpm"] == 1800.0


def _cwru_file(path, rec_no: int, n: int = 4000, rpm: float = 1797.0, fe: bool = True):
    rng = np.random.default_rng(rec_no)
    d = {f"X{rec_no:03d}_DE_time": rng.normal(size=(n, 1)), f"X{rec_no:03d}RPM": np.array([[rpm]])}
    if fe:
        d[f"X{rec_no:03d}_FE_time"] = rng.normal(size=(n, 1))
    savemat(path, d)
    return d


def test_cwru_layout_and_g_to_si(tmp_path):
    p = tmp_path / "12k_Drive_End_IR007_0_105.mat"
    d = _cwru_file(p, 105)
    rec = read_recording(p)
    assert rec.channel == "X105_DE_time" and rec.bearing_hint == "6205"
    assert rec.sample_rate_hz == 12000.0 and rec.rpm == 1797.0
    np.testing.assert_allclose(rec.signal, d["X105_DE_time"].ravel() * 9.80665, rtol=1e-15)
    assert G0 == 9.80665
    fe = read_recording(p, channel="FE")
    assert fe.channel == "X105_FE_time" and fe.bearing_hint == "6203"
    np.testing.assert_allclose(fe.signal, d["X105_FE_time"].ravel() * G0, rtol=1e-15)
    assert read_recording(p, channel="x105_de_time").channel == "X105_DE_time"  # case-insensitive
    assert read_recording(p, fs=24000.0, rpm=1500.0).sample_rate_hz == 24000.0  # overrides
    with pytest.raises(RecordingError, match="available: X105_DE_time, X105_FE_time"):
        read_recording(p, channel="BA")


@pytest.mark.parametrize(
    "name,fs",
    [
        ("normal_0_97.mat", 48000.0),
        ("Normal_3_100.mat", 48000.0),
        ("48k_Drive_End_B007_0_122.mat", 48000.0),
        ("12k_Drive_End_OR007@6_0_130.mat", 12000.0),
        ("12k_Fan_End_B007_0_282.mat", 12000.0),
    ],
)
def test_cwru_sample_rate_rule(tmp_path, name, fs):
    p = tmp_path / name
    _cwru_file(p, 97, fe=False)
    assert read_recording(p).sample_rate_hz == fs


def test_mfpt_struct_layout(tmp_path):
    rng = np.random.default_rng(1)
    gs = rng.normal(size=5000)
    p = tmp_path / "OuterRaceFault_test.mat"
    savemat(
        p,
        {
            "bearing": {"gs": gs[:, None], "sr": 48828.0, "rate": 25.0, "load": 270.0},
            "BPFO": 81.125,
            "BPFI": 118.875,
            "BSF": 63.91,
            "FTF": 14.8375,
        },
    )
    rec = read_recording(p)
    assert rec.channel == "gs" and rec.bearing_hint == "mfpt" and rec.channels == ["gs"]
    np.testing.assert_allclose(rec.signal, gs * G0, rtol=1e-15)  # g -> m/s^2
    assert rec.sample_rate_hz == 48828.0
    assert rec.rpm == 1500.0 and rec.shaft_hz == 25.0  # 'rate' is the shaft speed in Hz
    assert rec.metadata["BPFO"] == 81.125 and rec.metadata["FTF"] == 14.8375 and rec.metadata["load"] == 270.0


def test_real_mat_files(shared_data):
    normal = read_recording(shared_data / "cwru" / "normal_0_97.mat")
    assert normal.sample_rate_hz == 48000.0 and normal.rpm == 1796.0 and normal.channel == "X097_DE_time"
    assert normal.signal.size == 243938
    mfpt = read_recording(shared_data / "mfpt" / "OuterRaceFault_vload_1.mat")
    assert mfpt.sample_rate_hz == 48828.0 and mfpt.rpm == 1500.0 and mfpt.signal.size == 146484
    assert mfpt.metadata["BPFO"] == pytest.approx(81.125)
    # the file's 'gs' (g) times 9.80665
    from scipy.io import loadmat

    gs = np.asarray(
        loadmat(shared_data / "mfpt" / "OuterRaceFault_vload_1.mat", squeeze_me=True, struct_as_record=False)[
            "bearing"
        ].gs,
        dtype=float,
    )
    np.testing.assert_array_equal(mfpt.signal, gs * G0)


def test_bad_files(tmp_path):
    with pytest.raises(RecordingError, match="no such file"):
        read_recording(tmp_path / "missing.npz")
    with pytest.raises(RecordingError, match="is a directory"):
        read_recording(tmp_path)
    (tmp_path / "a.wav").write_bytes(b"RIFF")
    with pytest.raises(RecordingError, match="unknown file type"):
        read_recording(tmp_path / "a.wav")
    x = np.ones(3000)
    x[5] = np.nan
    np.savez(tmp_path / "nan.npz", accel=x, sample_rate_hz=1000.0)
    with pytest.raises(RecordingError, match="1 NaN/inf samples"):
        read_recording(tmp_path / "nan.npz")
    (tmp_path / "bad.mat").write_bytes(b"not a mat file")
    with pytest.raises(RecordingError, match="cannot read as MATLAB file"):
        read_recording(tmp_path / "bad.mat")
    with open(tmp_path / "bad.csv", "w", encoding="utf-8") as fh:
        fh.write("t,accel\n0,1,2\n")
    with pytest.raises(RecordingError):
        read_recording(tmp_path / "bad.csv")
