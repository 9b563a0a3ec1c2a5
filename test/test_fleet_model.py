"""The fleet simulator (model/fleet.py): one kernel call advances every bearing, and each bearing's output is
bit-identical to that bearing simulated alone (the same compiled integrator on the same arrays), also across
run-time changes; a refused change leaves its bearing untouched."""

from __future__ import annotations

import numpy as np
import pytest

from bearing_sim_ros.model.config import ConfigError, SimConfig
from bearing_sim_ros.model.fleet import FleetSimulator
from bearing_sim_ros.model.simulator import BearingSimulator

# bearings that differ in everything the kernel sees (load, preset: number of balls, scheme) and after it
CONFIGS = {
    "de": {"noise_stddev": 0.02, "seed": 3},
    "fe": {"load_n": 900.0, "bearing": "6205"},
    "ex": {"solver.scheme": "krogstad_rk4", "speed_rpm": 1200.0},
    # the steps after the kernel: transmission gain, measurement chain (background, acquisition), noise
    "ch": {
        "effects.transmission.enabled": True,
        "effects.background.enabled": True,
        "effects.acquisition.enabled": True,
        "noise_stddev": 0.01,
    },
}
N = 400  # samples per chunk (20 ms at 20 kHz)


def test_each_bearing_equals_it_alone_bit_for_bit() -> None:
    fleet = FleetSimulator({k: SimConfig(v) for k, v in CONFIGS.items()})
    first = fleet.advance(N)
    fleet.update("fe", {"speed_rpm": 1500.0, "load_n": 300.0})
    fleet.update("ex", {"grease": "LGEV2", "temperature_c": 60.0})
    second = fleet.advance(N // 2)  # another chunk size: the kernel's lists are rebuilt
    for name, cfg in CONFIGS.items():
        sim = BearingSimulator(SimConfig(cfg))
        a = sim.advance(N)
        if name == "fe":
            sim.update({"speed_rpm": 1500.0, "load_n": 300.0})
        if name == "ex":
            sim.update({"grease": "LGEV2", "temperature_c": 60.0})
        b = sim.advance(N // 2)
        assert np.array_equal(first[name], a), name
        assert np.array_equal(second[name], b), name
        assert fleet.sims[name].samples_emitted == sim.samples_emitted
    # the bearings really differ (a fleet of copies would pass the comparison above trivially)
    assert not np.allclose(first["de"], first["fe"])
    assert np.std(first["fe"]) > 2 * np.std(first["de"])  # 900 N against the default 42.6 N


def test_refused_change_leaves_the_bearing_untouched() -> None:
    fleet = FleetSimulator({"de": SimConfig(), "fe": SimConfig()})
    before = fleet.sims["de"].parameter_vector()
    with pytest.raises(ConfigError, match="load_n"):
        fleet.update("de", {"speed_rpm": 1200.0, "load_n": -5.0})
    with pytest.raises(ConfigError, match="bearing: cannot change while running"):
        fleet.update("de", {"bearing": "6205"})
    assert np.array_equal(fleet.sims["de"].parameter_vector(), before)
    assert fleet.sims["de"].config["speed_rpm"] == SimConfig()["speed_rpm"]
    out = fleet.advance(N)
    assert np.array_equal(out["de"], out["fe"])  # same configuration, same seed, still identical


def test_start_up_errors_name_the_bearing() -> None:
    with pytest.raises(ConfigError, match="^fe: load_n"):
        FleetSimulator({"de": {}, "fe": {"load_n": -1.0}})
    with pytest.raises(ConfigError, match="same sample_rate_hz"):
        FleetSimulator({"de": {}, "fe": {"sample_rate_hz": 10000.0}})
    with pytest.raises(ConfigError, match="no bearings"):
        FleetSimulator({})


def test_parallel_fleet_equals_serial_fleet() -> None:
    configs = {k: SimConfig(v) for k, v in CONFIGS.items()}
    serial, parallel = FleetSimulator(configs), FleetSimulator(configs, parallel=True)
    for _ in range(2):
        a, b = serial.advance(N), parallel.advance(N)
        assert all(np.array_equal(a[k], b[k]) for k in CONFIGS)
    assert not np.array_equal(a["de"], b["fe"])


def test_slip_jitter_reproducible_once_the_thread_is_seeded() -> None:
    slip = {"effects.slip.enabled": True, "effects.slip.jitter_percent": 5.0}
    configs = {"de": SimConfig(slip), "fe": SimConfig({**slip, "load_n": 300.0})}
    first, second = FleetSimulator(configs), FleetSimulator(configs)
    first.seed_thread()
    a = first.advance(N)
    second.seed_thread()
    b = second.advance(N)
    assert all(np.array_equal(a[k], b[k]) for k in configs)
    plain = FleetSimulator({"de": SimConfig()}).advance(N)
    assert not np.allclose(a["de"], plain["de"])  # the jitter is really on
