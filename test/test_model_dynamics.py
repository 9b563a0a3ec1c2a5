"""The simulated signal against independent facts: kinematic fault frequencies, step-size convergence,
run-time changes, streaming, noise, and clear errors for bad input."""

import math

import numpy as np
import pytest

from bearing_sim_ros.analysis.envelope import squared_envelope_spectrum
from bearing_sim_ros.model.config import ConfigError, SimConfig, load_config
from bearing_sim_ros.model.geometry import fault_frequencies, get_bearing
from bearing_sim_ros.model.simulator import BearingSimulator, SimulationDiverged, step_parameter

BAND = (1000.0, 8000.0)


def envelope_peak(accel, fs, lo, hi):
    """Frequency and height of the tallest squared-envelope line between lo and hi (Hz)."""
    f, ses = squared_envelope_spectrum(accel, fs, BAND, window=None)
    m = (f >= lo) & (f <= hi)
    k = np.argmax(ses[m])
    return f[m][k], ses[m][k], f[1] - f[0]


def test_default_fault_line_is_the_papers_92_19_hz():
    # Z = 8, d = 7.938 mm, D_p = 34.25 mm, contact angle 0: BPFO = 4 * 30 Hz * (1 - 7.938/34.25).
    ff = fault_frequencies(get_bearing("6204"), 30.0)
    assert ff.bpfo == pytest.approx(4 * 30 * (1 - 7.938 / 34.25), rel=1e-12)
    assert round(ff.bpfo, 2) == 92.19
    sim = BearingSimulator()
    accel = sim.advance(int(2 * sim.sample_rate_hz))
    peak, _, df = envelope_peak(accel, sim.sample_rate_hz, 60, 120)
    assert abs(peak - 92.19) <= df


@pytest.mark.parametrize("rpm", [1200.0, 2700.0])
def test_fault_line_at_kinematic_bpfo(rpm):
    sim = BearingSimulator(SimConfig({"speed_rpm": rpm}))
    ff = sim.fault_frequencies()
    accel = sim.advance(int(1.0 * sim.sample_rate_hz))
    peak, height, df = envelope_peak(accel, sim.sample_rate_hz, 0.5 * ff.bpfo, 1.5 * ff.bpfo)
    assert abs(peak - ff.bpfo) <= df
    # It is the tallest line below 1.5 x BPFO: not the shaft rate, not the cage.
    f, ses = squared_envelope_spectrum(accel, sim.sample_rate_hz, BAND, window=None)
    low = (f > 2) & (f < 1.5 * ff.bpfo)
    assert height == pytest.approx(ses[low].max())


@pytest.mark.parametrize("scheme", ["rk4", "krogstad_rk4"])
def test_step_size_convergence(scheme: str):
    """Halving the default step of the RK4 reference (the default) and of krogstad_rk4 changes RMS and the
    BPFO line amplitude by under 2 %."""
    base = SimConfig({"solver.scheme": scheme})
    key = step_parameter(base)
    results = []
    for step in (base[key], base[key] / 2):
        sim = BearingSimulator(base.replace({key: step}))
        accel = sim.advance(int(sim.sample_rate_hz))
        ff = sim.fault_frequencies()
        _, line, _ = envelope_peak(accel, sim.sample_rate_hz, ff.bpfo - 2, ff.bpfo + 2)
        results.append((np.sqrt(np.mean(accel**2)), line))
    (rms1, line1), (rms2, line2) = results
    assert rms2 == pytest.approx(rms1, rel=0.02)
    assert line2 == pytest.approx(line1, rel=0.02)


def test_speed_change_moves_fault_line_without_jump():
    sim = BearingSimulator()
    fs = sim.sample_rate_hz
    before = sim.advance(int(fs))
    phase_before = sim._phase.copy()
    state_before = sim.state
    sim.update({"speed_rpm": 1200.0})
    # The change touches no state: positions, velocities and ball angles carry on.
    np.testing.assert_array_equal(sim.state, state_before)
    np.testing.assert_array_equal(sim._phase, phase_before)
    after = sim.advance(int(fs))
    ff = sim.fault_frequencies()
    assert ff.bpfo == pytest.approx(92.188 * 1200 / 1800, rel=1e-4)
    peak, _, df = envelope_peak(after[int(0.2 * fs) :], fs, 40, 80)
    assert abs(peak - ff.bpfo) <= 1.5 * df
    # No jump at the seam: the step across it is no larger than the largest step inside either half.
    seam = abs(after[0] - before[-1])
    assert seam <= max(np.abs(np.diff(before)).max(), np.abs(np.diff(after)).max())


def test_streaming_in_chunks_equals_one_call():
    a = BearingSimulator(SimConfig({"noise_stddev": 0.5, "seed": 3}))
    b = BearingSimulator(SimConfig({"noise_stddev": 0.5, "seed": 3}))
    whole = a.advance(3000)
    parts = np.concatenate([b.advance(n) for n in (1, 999, 1500, 500)])
    np.testing.assert_array_equal(whole, parts)


def test_noise_is_seeded_and_has_the_asked_deviation():
    clean = BearingSimulator().advance(8000)
    noisy1 = BearingSimulator(SimConfig({"noise_stddev": 2.0, "seed": 7})).advance(8000)
    noisy2 = BearingSimulator(SimConfig({"noise_stddev": 2.0, "seed": 7})).advance(8000)
    other = BearingSimulator(SimConfig({"noise_stddev": 2.0, "seed": 8})).advance(8000)
    np.testing.assert_array_equal(noisy1, noisy2)
    assert not np.array_equal(noisy1, other)
    assert np.std(noisy1 - clean) == pytest.approx(2.0, rel=0.05)


def test_runtime_update_rejects_bad_values_and_changes_nothing():
    sim = BearingSimulator()
    config = sim.config
    p = sim.parameter_vector()
    with pytest.raises(ConfigError, match="load_n"):
        sim.update({"speed_rpm": 1500.0, "load_n": -1.0})
    with pytest.raises(ConfigError, match="restart"):
        sim.update({"sample_rate_hz": 10000.0})
    assert sim.config is config
    np.testing.assert_array_equal(sim.parameter_vector(), p)
    sim.update({"grease": "LGEV2"})
    assert sim.ball_raceway_damping > p[10]


@pytest.mark.parametrize(
    "values, field",
    [
        ({"load_n": -5}, "load_n"),
        ({"speed_rpm": 0}, "speed_rpm"),
        ({"grease": "WD40"}, "grease"),
        ({"load_n": float("nan")}, "load_n"),
        ({"defect.width_mm": 8.5}, "defect.width_mm"),
        ({"defect.length_mm": 30}, "defect.length_mm"),
        ({"bearing": "6310"}, "bearing"),
        ({"lode_n": 3}, "lode_n"),
    ],
)
def test_invalid_configuration_names_the_field(values, field):
    with pytest.raises(ConfigError) as info:
        SimConfig(values)
    message = str(info.value)
    assert message.startswith(field + ":")
    assert "allowed" in message or "unknown" in message


def test_step_too_large_for_stability_is_refused():
    with pytest.raises(ConfigError, match="solver.step_s.*stability"):
        BearingSimulator(SimConfig({"solver.scheme": "rk4", "solver.step_s": 4e-5, "sample_rate_hz": 20000}))
    with pytest.raises(ConfigError, match="solver.exp_step_s.*stability"):
        BearingSimulator(
            SimConfig({"solver.scheme": "krogstad_rk4", "solver.exp_step_s": 5e-5, "sample_rate_hz": 20000})
        )


def test_divergence_raises_instead_of_returning_nan():
    sim = BearingSimulator()
    sim._y[5] = math.nan
    with pytest.raises(SimulationDiverged, match="diverged"):
        sim.advance(100)


def test_config_file_and_set_use_the_same_names(tmp_path):
    path = tmp_path / "model.yaml"
    path.write_text("load_n: 23.0\ndefect:\n  width_mm: 0.3\neffects:\n  slip:\n    enabled: true\n")
    config = load_config(path, ["speed_rpm=1200", "effects.slip.jitter_percent=2"])
    assert config["load_n"] == 23.0 and config["defect.width_mm"] == 0.3
    assert config["speed_rpm"] == 1200.0 and config["effects.slip.enabled"] is True
    assert config["effects.slip.jitter_percent"] == 2.0
    with pytest.raises(ConfigError, match="speed_rpm"):
        load_config(path, ["speed_rpm=fast"])
