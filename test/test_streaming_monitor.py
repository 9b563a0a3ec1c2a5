"""The streaming monitor (the ROS monitor's library) fed by the simulator, chunk by chunk."""

import numpy as np
import pytest

from bearing_sim_ros.analysis.streaming import StreamingMonitor
from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.model.geometry import get_bearing
from bearing_sim_ros.model.simulator import BearingSimulator

FS = 20000


def run_monitor(config, band="resonance", seconds=1.0, chunk=1000):
    sim = BearingSimulator(SimConfig({"noise_stddev": 0.2, **config}))
    monitor = StreamingMonitor(FS, get_bearing("6204"), window_s=seconds, band_hz=band)
    monitor.set_shaft_speed(sim.config["speed_rpm"] / 60.0)
    index = 0
    while not monitor.ready:
        assert monitor.push(sim.advance(chunk), index) == 0
        index += chunk
    return monitor.analyze(), sim


def test_monitor_sees_bpfo_and_grease_changes_damping_and_line():
    hp, sim = run_monitor({"grease": "LGHP2"})
    ev, _ = run_monitor({"grease": "LGEV2"})
    bpfo = sim.fault_frequencies().bpfo
    assert hp.decision == ev.decision == "outer_race"
    line_hp = hp.metrics["bpfo"].harmonics[0]
    line_ev = ev.metrics["bpfo"].harmonics[0]
    assert abs(line_hp.frequency_hz - bpfo) <= 1.0
    # Thicker grease: more damping of the ring-downs, a smaller fault line (the paper's figure 12 trend).
    assert ev.damping.zeta > 1.5 * hp.damping.zeta
    assert line_ev.amplitude < 0.8 * line_hp.amplitude
    # The estimate's interval is honest about its size.
    assert 0 < hp.damping.zeta_std < 0.2 * hp.damping.zeta


def test_monitor_counts_a_gap_and_resets_on_restart():
    sim = BearingSimulator()
    monitor = StreamingMonitor(FS, get_bearing("6204"), window_s=0.5)
    monitor.set_shaft_speed(30.0)
    assert monitor.push(sim.advance(6000), 0) == 0
    assert monitor.push(sim.advance(1000), 7000) == 1000  # 1000 samples lost
    assert not monitor.ready  # the window restarted after the gap
    assert monitor.push(sim.advance(10000), 8000) == 0
    assert monitor.ready
    monitor.push(sim.advance(1000), 0)  # sensor restarted: index went back
    assert not monitor.ready


def test_speed_change_moves_reported_fault_frequency():
    result, _ = run_monitor({"speed_rpm": 1200.0}, band=None)
    assert result.fault_frequencies.bpfo == pytest.approx(92.188 * 1200 / 1800, rel=1e-4)
    assert abs(result.metrics["bpfo"].harmonics[0].frequency_hz - result.fault_frequencies.bpfo) <= 1.0


def test_window_statistics_rms_kurtosis_crest():
    from scipy.stats import kurtosis

    from bearing_sim_ros.analysis.streaming import window_statistics

    rng = np.random.default_rng(3)
    x = 2.0 + rng.normal(0.0, 0.5, 20000)  # an offset does not count
    rms, kurt, crest = window_statistics(x)
    assert rms == pytest.approx(np.std(x), rel=1e-12)
    assert kurt == pytest.approx(kurtosis(x, fisher=False), rel=1e-12)
    assert crest == pytest.approx(np.max(np.abs(x - x.mean())) / np.std(x), rel=1e-12)
    assert 2.9 < kurt < 3.1  # Gaussian
    sine = np.sin(2 * np.pi * np.arange(10000) / 100)
    assert window_statistics(sine)[1] == pytest.approx(1.5, rel=1e-3)
    assert window_statistics(sine)[2] == pytest.approx(np.sqrt(2), rel=1e-3)
    assert window_statistics(np.ones(10))[0] == 0.0 and np.isnan(window_statistics(np.ones(10))[1])


def test_analysed_window_carries_its_statistics():
    result, _ = run_monitor({})
    assert result.rms > 0 and result.kurtosis > 3.0 and result.crest_factor > 3.0  # impulsive outer-race fault
