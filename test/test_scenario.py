"""Scenario files (issue 13): keyframe semantics against hand-computed values, a growing defect whose BPFO
envelope line rises with its width and whose health goes OK -> WARN -> ERROR in the streaming monitor, the
``bearing-sim simulate --scenario`` outputs, and bad scenario files refused through the CLI with one line."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml

from bearing_sim_ros.analysis.envelope import squared_envelope_spectrum
from bearing_sim_ros.analysis.faults import fault_band_metrics
from bearing_sim_ros.analysis.health import HealthLevel, HealthThresholds, assess_result
from bearing_sim_ros.analysis.streaming import StreamingMonitor
from bearing_sim_ros.cli.main import main as bearing_sim
from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.model.geometry import fault_frequencies
from bearing_sim_ros.model.scenario import ScenarioError, parse_scenario
from bearing_sim_ros.model.simulator import BearingSimulator
from bearing_sim_ros.workflows.scenario import run_scenario

REPO = Path(__file__).resolve().parents[1]
FS = 20000

#: A growing outer-race defect in compressed time: 0.01 mm held for 1 s, then linear growth to 0.4 mm at 6 s.
GROWTH = """
duration_s: 6
defect_growth: {location: outer, law: linear, w0_mm: 0.01, w_max_mm: 0.4, tau_s: 5, start_s: 1}
"""
#: Demodulation band and amplitude thresholds ((m/s^2)^2) of the health check along GROWTH (the SNR tests are
#: switched off: without noise the line's SNR is high at any width, so the line's height decides).
BAND = (2000.0, 8000.0)
THRESHOLDS = HealthThresholds(warn_snr_db=200.0, error_snr_db=200.0, warn_amplitude=2.0, error_amplitude=80.0)


def scenario_of(text: str, base: SimConfig | None = None):
    text = textwrap.dedent(text)
    return parse_scenario(yaml.safe_load(text), yaml.compose(text), base or SimConfig(), "s.yaml")


def test_steps_and_linear_ramps_give_the_hand_computed_values():
    s = scenario_of(
        """
        duration_s: 10
        keyframes:
          - {t_s: 1, load_n: 100, grease: LGEV2}
          - {t_s: 2, load_n: 300}
          - {t_s: 4, speed_rpm: 1200, ramp: linear}
          - {t_s: 6, load_n: 500, ramp: linear}
          - {t_s: 8, grease: LGHP2}
        """
    )
    assert s.controlled == ("load_n", "speed_rpm", "grease")
    # before its first keyframe a parameter has its base value (42.6 N, 1800 r/min, LGHP2); speed ramps from
    # its base value at t = 0 (no earlier keyframe names it) to 1200 at 4 s; load from 300 (2 s) to 500 (6 s)
    expected = {
        0.5: (42.6, 1800 - 600 * 0.5 / 4, "LGHP2"),
        1.0: (100.0, 1800 - 600 * 1 / 4, "LGEV2"),
        1.999: (100.0, 1800 - 600 * 1.999 / 4, "LGEV2"),
        2.0: (300.0, 1500.0, "LGEV2"),
        3.0: (350.0, 1350.0, "LGEV2"),
        5.0: (450.0, 1200.0, "LGEV2"),
        8.0: (500.0, 1200.0, "LGHP2"),
        12.0: (500.0, 1200.0, "LGHP2"),
    }
    for t, (load, speed, grease) in expected.items():
        v = s.values_at(t)
        assert v["load_n"] == pytest.approx(load, abs=1e-9), t
        assert v["speed_rpm"] == pytest.approx(speed, abs=1e-9), t
        assert v["grease"] == grease, t


def test_schedule_applies_steps_at_their_sample_and_ramps_per_chunk():
    s = scenario_of(
        """
        duration_s: 1
        chunk_s: 0.25
        keyframes:
          - {t_s: 0.1, load_n: 100}
          - {t_s: 0.9, load_n: 500, ramp: linear}
        """
    )
    fs = 1000.0
    events = dict(s.schedule(fs, 1000))
    # chunk starts 0, 250, 500, 750 and the keyframes' samples 100 and 900; values at each boundary's time
    assert sorted(events) == [0, 100, 250, 500, 750, 900]
    assert events[0] == {}
    assert events[100] == {"load_n": 100.0}
    for i in (250, 500, 750):
        assert events[i]["load_n"] == pytest.approx(100 + 400 * (i - 100) / 800)
    assert events[900] == {"load_n": 500.0}
    grow = scenario_of("duration_s: 1\ndefect_growth: {law: linear, w0_mm: 0.1, w_max_mm: 0.5, tau_s: 4}")
    late = dict(grow.schedule(fs, 3000))  # run past duration_s: the width holds at its value at 1 s
    assert max(late) < 1100 and late[1000]["defect.width_mm"] == pytest.approx(0.2)


def test_growth_over_over_rolling_cycles_follows_the_speed():
    per_rev = fault_frequencies(BearingSimulator(SimConfig()).derived.geometry, 1.0).bpfo  # over-rollings/rev
    s = scenario_of(
        f"""
        duration_s: 8
        keyframes:
          - {{t_s: 4, speed_rpm: 1200, ramp: linear}}
          - {{t_s: 7, speed_rpm: 600}}
        defect_growth: {{clock: cycles, law: linear, w0_mm: 0.1, w_max_mm: 0.5, tau_cycles: {200 * per_rev!r}}}
        """
    )
    # revolutions: 1800 -> 1200 r/min over 4 s = 4 * 1500/60 = 100; then 1200 r/min for 3 s = 60; 600 r/min: 10/s
    for t, revs in ((2.0, 2 * 1650 / 60), (4.0, 100.0), (6.0, 140.0), (7.0, 160.0), (8.0, 170.0)):
        assert s.over_rolling_cycles(t) == pytest.approx(revs * per_rev, rel=1e-12), t
        width = 0.1 + 0.4 * min(revs / 200, 1.0)
        assert s.values_at(t)["defect.width_mm"] == pytest.approx(width, rel=1e-12), t
        assert s.values_at_sample(int(t * 1000), 1000.0)["defect.width_mm"] == pytest.approx(width, rel=1e-12), t


def test_a_scenario_that_changes_nothing_reproduces_simulate_bit_for_bit():
    from bearing_sim_ros.cli.simulate import simulate

    base = SimConfig({"load_n": 42.6})
    s = scenario_of("duration_s: 0.3\nkeyframes: [{t_s: 0.1, load_n: 42.6}]", base)
    run = run_scenario(s)
    assert run.conditions[0]["load_n"] == 42.6 and len(run.conditions) == 1  # no change ever applied
    np.testing.assert_array_equal(run.accel, simulate(base, 0.3, progress=False))
    assert np.array_equal(run.index, np.arange(int(0.3 * FS)))


@pytest.fixture(scope="module")
def grown():
    """GROWTH run offline: (acceleration, the width in force at each sample)."""
    s = scenario_of(GROWTH)
    run = run_scenario(s)
    starts = np.array([c["index"] for c in run.conditions])
    widths = np.array([c["defect.width_mm"] for c in run.conditions])
    return run.accel, widths[np.searchsorted(starts, run.index, side="right") - 1]


def test_the_growth_law_drives_the_width_over_time(grown):
    _, width = grown
    assert width[0] == pytest.approx(0.01) and width[FS - 1] == pytest.approx(0.01)  # held before start_s
    t_chunk = 0.1 * np.floor(np.arange(width.size) / (0.1 * FS) + 1e-9)  # chunk start time of each sample
    np.testing.assert_allclose(width, np.clip(0.01 + 0.39 * (t_chunk - 1) / 5, 0.01, 0.4), rtol=1e-12)


def test_the_bpfo_line_rises_with_the_width_and_health_goes_ok_warn_error(grown):
    accel, width = grown
    ff = fault_frequencies(BearingSimulator(SimConfig()).derived.geometry, 30.0)
    monitor = StreamingMonitor(FS, BearingSimulator(SimConfig()).derived.geometry, 1.0, band_hz=BAND)
    monitor.set_shaft_speed(30.0)
    lines, widths, levels = [], [], []
    for k in range(accel.size // FS):  # one 1-s window after the other
        window = accel[k * FS : (k + 1) * FS]
        f, ses = squared_envelope_spectrum(window, FS, BAND)
        lines.append(fault_band_metrics(f, ses, ff)["bpfo"].first.amplitude)
        widths.append(width[k * FS : (k + 1) * FS].mean())
        monitor.push(window, k * FS)
        result = monitor.analyze()
        assert result.decision == "outer_race"
        levels.append(assess_result(result, THRESHOLDS).level)
    assert np.all(np.diff(widths) > 0)
    assert np.all(np.diff(lines) > 0), lines  # the fault line rises monotonically with the width
    assert lines[-1] > 100 * lines[0]
    assert levels == sorted(levels)  # never back down
    assert [lv for i, lv in enumerate(levels) if i == 0 or lv != levels[i - 1]] == [
        HealthLevel.OK,
        HealthLevel.WARN,
        HealthLevel.ERROR,
    ], levels


def test_simulate_scenario_writes_the_conditions_over_time(tmp_path):
    scen = tmp_path / "s.yaml"
    scen.write_text("duration_s: 0.5\nkeyframes:\n  - {t_s: 0.2, load_n: 100}\n  - {t_s: 0.4, grease: LGEV2}\n")
    npz, csv_path, mcap = tmp_path / "a.npz", tmp_path / "a.csv", tmp_path / "a.mcap"
    for out in (npz, csv_path, mcap):
        assert bearing_sim(["simulate", "--scenario", str(scen), "--out", str(out), "--quiet"]) == 0
    data = np.load(npz)
    assert data["accel"].size == 0.5 * FS and json.loads(str(data["metadata"]))["scenario"]["duration_s"] == 0.5
    t, load, grease = data["conditions.t_s"], data["conditions.load_n"], data["conditions.grease"]
    assert load[t < 0.2].tolist() == [42.6] and load[t >= 0.2].tolist() == [100.0] * int(np.sum(t >= 0.2))
    assert set(grease[t < 0.4]) == {"LGHP2"} and set(grease[t >= 0.4]) == {"LGEV2"}
    lines = csv_path.read_text().splitlines()
    assert lines[0].startswith("# ") and lines[1] == "t,accel,load_n,grease"
    rows = list(csv.reader(lines[2:]))
    step = int(0.2 * FS)
    assert rows[step - 1][2:] == ["42.6", "LGHP2"] and rows[step][2:] == ["100", "LGHP2"]  # the step at its sample
    assert rows[int(0.4 * FS)][3] == "LGEV2" and rows[int(0.4 * FS) - 1][3] == "LGHP2"
    np.testing.assert_allclose([float(r[1]) for r in rows], data["accel"], rtol=1e-8, atol=1e-9)
    sidecar = (tmp_path / "a.mcap.conditions.csv").read_text().splitlines()
    assert sidecar[0] == "t_s,index,load_n,grease" and any(",4000,100.0,LGHP2" in r for r in sidecar)


def test_record_every_keeps_snapshots_of_a_longer_run(tmp_path):
    scen = tmp_path / "s.yaml"
    scen.write_text("duration_s: 2\nkeyframes: [{t_s: 1, load_n: 100}]\n")
    out = tmp_path / "a.npz"
    argv = ["simulate", "--scenario", str(scen), "--out", str(out), "--quiet"]
    assert bearing_sim([*argv, "--record-every", "0.5", "--record-length", "0.1"]) == 0
    index = np.load(out)["index"]
    assert index.size == 4 * int(0.1 * FS)
    assert index[0] == 0 and set(np.unique(index // int(0.5 * FS))) == {0, 1, 2, 3}
    assert np.all(index % int(0.5 * FS) < int(0.1 * FS))


BAD = [
    ("duration_s: 2\nkeyframes:\n  - {t_s: 0, load_n: 100}\n  - t_s: 1\n    load_n: -4\n", "s.yaml:5: load_n: -4"),
    ("duration_s: 2\nkeyframes:\n  - {t_s: 0, bearing: '6205'}\n", "s.yaml:3: bearing: cannot change while running"),
    ("duration_s: 2\nkeyframes:\n  - {t_s: 0, lod_n: 1}\n", "s.yaml:3: lod_n: unknown parameter"),
    (
        "duration_s: 2\nkeyframes:\n  - {t_s: 1, load_n: 1}\n  - {t_s: 1, load_n: 2}\n",
        "s.yaml:4: t_s: 1 s is not after",
    ),
    ("duration_s: 2\nkeyframes:\n  - {t_s: 3, load_n: 1}\n", "s.yaml:3: t_s: 3 is out of range"),
    ("duration_s: 2\nkeyframes:\n  - {t_s: 1, grease: LGEV2, ramp: linear}\n", "s.yaml:3: grease: 'LGEV2' cannot ramp"),
    ("keyframes: []\n", "s.yaml:1: duration_s: missing"),
    ("duration_s: 2\nkeyframe: []\n", "s.yaml:2: keyframe: unknown key"),
    ("duration_s: 2\ndefect_growth: {location: inner, law: linear}\n", "defect.inner.enabled is false"),
    ("duration_s: 2\ndefect_growth: {law: linear, w0_mm: 0.3, w_max_mm: 0.1}\n", "s.yaml:2: defect_growth: w_max_mm"),
    (
        "duration_s: 2\ndefect_growth: {law: linear, w_max_mm: 9}\n",
        "defect.width_mm: 9 mm is not narrower than the ball",
    ),
    (
        "duration_s: 2\ndefect_growth: {law: linear}\nkeyframes: [{t_s: 1, defect.width_mm: 0.3}]\n",
        "s.yaml:3: defect.width_mm: set by defect_growth",
    ),
    (
        "duration_s: 2\nkeyframes: [{t_s: 1, temperature_c: -30, grease: LGEV2}]\n",
        "s.yaml:2: at t = 1 s: solver.step_s",
    ),
    ("- 1\n- 2\n", "s.yaml:1: expected a mapping"),
    ("duration_s: 2\ndefect_growth: {clock: cycles, tau_s: 3}\n", "s.yaml:2: defect_growth.tau_s: with clock: cycles"),
    ("duration_s: 2\ndefect_growth: {clock: cycles, tau_cycles: -3}\n", "defect_growth: tau_cycles must be > 0"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[m.split(": ", 1)[-1][:30] for _, m in BAD])
def test_a_bad_scenario_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch, text, message):
    monkeypatch.chdir(tmp_path)
    Path("s.yaml").write_text(text)
    assert bearing_sim(["simulate", "--scenario", "s.yaml", "--out", "x.npz", "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("bearing-sim simulate: error: "), err
    assert message in err[0], err[0]
    assert not Path("x.npz").exists()


def test_a_bad_scenario_through_the_installed_command(tmp_path):
    scen = tmp_path / "s.yaml"
    scen.write_text(BAD[0][0])
    result = subprocess.run(
        [sys.executable, "-m", "bearing_sim_ros.cli.main", "simulate", "--scenario", str(scen), "--out", "x.npz"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        f"bearing-sim simulate: error: {scen}:5: load_n: -4 is out of range; allowed [0, 5000] N"
    ]


def test_the_example_scenarios_are_valid():
    from bearing_sim_ros.model.scenario import load_scenario

    for path in sorted((REPO / "config" / "scenarios").glob("*.yaml")):
        s = load_scenario(path, SimConfig())
        assert s.duration_s > 0 and s.controlled, path
    with pytest.raises(ScenarioError, match="defect.inner.enabled"):
        scenario_of("duration_s: 1\ndefect_growth: {location: inner}")
    with pytest.raises(ScenarioError, match="s.yaml:2: defect_growth.location: outer: effects.defect_size.enabled"):
        scenario_of("duration_s: 1\ndefect_growth: {location: outer}", SimConfig({"effects.defect_size.enabled": True}))
    inner = scenario_of(
        "duration_s: 1\ndefect_growth: {location: inner, w0_mm: 0.1}", SimConfig({"defect.inner.enabled": True})
    )
    assert inner.controlled == ("defect.inner.width_mm",) and inner.values_at(0)[
        "defect.inner.width_mm"
    ] == pytest.approx(0.1)


def test_the_sensor_driver_reports_the_scenario_start_before_the_first_batch():
    """bearing_sensor's scenario hook (nodes/scenario_driver.py, ROS-free): its /diagnostics values before the
    first batch -- published while the sensor waits for a subscriber -- are the scenario's at t = 0 (0.01 mm),
    not the base configuration's 0.2 mm, so the reported width never runs backwards; the first batch applies
    them to the simulator, and the reported values follow the growth."""
    from bearing_sim_ros.nodes.scenario_driver import ScenarioDriver

    base = SimConfig()
    assert base["defect.width_mm"] == pytest.approx(0.2)
    driver = ScenarioDriver(scenario_of(GROWTH, base), FS)
    before = driver.diagnostics()
    assert before["scenario.time_s"] == 0.0 and before["scenario.defect.width_mm"] == pytest.approx(0.01)
    sim = BearingSimulator(base)
    widths = [before["scenario.defect.width_mm"]]
    for first in range(0, 4 * FS, FS // 2):  # 0 .. 3.5 s of stream in 0.5 s batches
        driver.apply(sim, first)
        assert sim.config["defect.width_mm"] == pytest.approx(driver.diagnostics()["scenario.defect.width_mm"])
        widths.append(driver.diagnostics()["scenario.defect.width_mm"])
        sim.advance(10)  # the driver needs no more of the stream than its start index
    assert widths == sorted(widths) and widths[1] == pytest.approx(0.01) and widths[-1] > 0.2
