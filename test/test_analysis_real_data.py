"""Fault decisions on the real CWRU and MFPT recordings (read from ../shared/data)."""

import os
from pathlib import Path

import pytest

from bearing_sim_ros.analysis.streaming import StreamingMonitor, analyze_window
from bearing_sim_ros.io.recordings import RecordingError, read_recording
from bearing_sim_ros.model.geometry import get_bearing


def data_dir() -> Path:
    env = os.environ.get("BEARING_DATA_DIR")
    cands = [Path(env)] if env else []
    cands.append(Path(__file__).resolve().parents[1].parent / "shared" / "data")
    for c in cands:
        if (c / "cwru").is_dir():
            return c
    pytest.skip(f"real data not found (set BEARING_DATA_DIR; looked in {', '.join(map(str, cands))})")


def run(rel, bearing=None):
    rec = read_recording(data_dir() / rel)
    geom = get_bearing(bearing or rec.bearing_hint)
    return rec, analyze_window(rec.signal, rec.sample_rate_hz, geom, rec.shaft_hz)


@pytest.mark.parametrize(
    "rel,expected_hz",
    [
        ("cwru/12k_Drive_End_OR007@6_0_130.mat", 107.3),
        ("cwru/12k_Drive_End_OR007@6_2_132.mat", 104.6),
    ],
)
def test_cwru_outer_race(rel, expected_hz):
    rec, res = run(rel, "6205")
    assert rec.sample_rate_hz == 12000.0
    assert res.decision == "outer_race"
    bpfo = res.fault_frequencies.bpfo
    assert bpfo == pytest.approx(expected_hz, abs=0.1)
    line = res.metrics["bpfo"].harmonics[0].frequency_hz
    assert abs(line / bpfo - 1) < 0.01
    assert res.confidence > 0.3


def test_cwru_inner_race():
    _, res = run("cwru/12k_Drive_End_IR007_0_105.mat", "6205")
    assert res.decision == "inner_race"
    assert abs(res.metrics["bpfi"].harmonics[0].frequency_hz / res.fault_frequencies.bpfi - 1) < 0.01


def test_mfpt_outer_race():
    rec, res = run("mfpt/OuterRaceFault_vload_1.mat")
    assert rec.bearing_hint == "mfpt" and rec.sample_rate_hz == 48828.0
    assert res.fault_frequencies.bpfo == pytest.approx(rec.metadata["BPFO"], rel=1e-3)  # file's own 81.125 Hz
    assert res.decision == "outer_race"
    assert abs(res.metrics["bpfo"].harmonics[0].frequency_hz / 81.125 - 1) < 0.02


def test_cwru_healthy_is_none_at_48k():
    rec, res = run("cwru/normal_0_97.mat", "6205")
    assert rec.sample_rate_hz == 48000.0
    assert res.decision == "none"


def test_units_and_channels():
    rec = read_recording(data_dir() / "cwru/12k_Drive_End_OR007@6_0_130.mat", channel="FE")
    assert rec.channel == "X130_FE_time" and rec.bearing_hint == "6203" and rec.rpm == 1796
    with pytest.raises(RecordingError, match="available"):
        read_recording(data_dir() / "cwru/12k_Drive_End_OR007@6_0_130.mat", channel="nope")
    with pytest.raises(RecordingError, match="no such file"):
        read_recording(data_dir() / "cwru/missing.mat")


def test_streaming_monitor_on_130():
    rec = read_recording(data_dir() / "cwru/12k_Drive_End_OR007@6_0_130.mat")
    mon = StreamingMonitor(rec.sample_rate_hz, get_bearing("6205"), window_s=2.0)
    mon.set_shaft_speed(rec.shaft_hz)
    x = rec.signal
    assert mon.push(x[:5000], 0) == 0
    assert mon.push(x[6000:20000], 6000) == 1000  # gap -> reset
    assert not mon.ready
    assert mon.push(x[20000:40000], 20000) == 0
    assert mon.ready
    res = mon.analyze()
    assert res.window_end_index == 39999
    assert res.decision == "outer_race"
    assert res.frequencies_hz[0] == 0 and res.frequencies_hz.shape == res.envelope_spectrum.shape
    assert set(res.metrics) >= {"bpfo", "bpfi", "bsf", "ftf"}
    assert mon.push(x[:100], 0) == 0 and not mon.ready  # restart
