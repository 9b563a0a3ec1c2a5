"""``realism``: the defaults the other parameters take (model/realism.py), and the rules around them."""

from __future__ import annotations

import numpy as np
import pytest

from bearing_sim_ros.model.config import ConfigError, SimConfig, load_config
from bearing_sim_ros.model.measurement_chain import MAX_MODE_FRACTION
from bearing_sim_ros.model.realism import REALISTIC, REALISTIC_MODES, realism_defaults
from bearing_sim_ros.model.simulator import BearingSimulator


def test_the_library_default_is_the_clean_model() -> None:
    clean = SimConfig()
    assert clean["realism"] == "clean" and clean["noise_stddev"] == 0.0
    assert not any(clean[f"effects.{e}.enabled"] for e in ("slip", "background", "transfer_path", "acquisition"))
    assert SimConfig({"realism": "clean"}).to_dict() == clean.to_dict()


def test_realistic_sets_its_values_and_explicit_values_win() -> None:
    cfg = SimConfig({"realism": "realistic"})
    assert all(cfg[k] == v for k, v in REALISTIC.items())
    assert cfg["effects.transfer_path.n_modes"] == len(REALISTIC_MODES)
    quiet = SimConfig({"realism": "realistic", "noise_stddev": 0.0, "effects.background.enabled": False})
    assert quiet["noise_stddev"] == 0.0 and not quiet["effects.background.enabled"]
    assert quiet["effects.transfer_path.enabled"]  # the rest of the realistic layer stays


@pytest.mark.parametrize("fs", [1000.0, 5000.0, 12000.0, 20000.0, 48000.0])
def test_realistic_modes_above_the_band_are_left_out_and_the_sensor_runs(fs: float) -> None:
    """A structural mode at or above MAX_MODE_FRACTION * fs is not in the defaults (a real anti-alias filter
    removes it from a real record too); every rate of the schema's range starts and gives a finite signal."""
    cfg = SimConfig({"realism": "realistic", "sample_rate_hz": fs})
    kept = [m for m in REALISTIC_MODES if m[0] < MAX_MODE_FRACTION * fs]
    assert cfg["effects.transfer_path.enabled"] == bool(kept)
    if kept:
        assert cfg["effects.transfer_path.n_modes"] == len(kept)
        assert cfg["effects.transfer_path.mode1_hz"] == kept[0][0]
    assert cfg["effects.background.high_hz"] < MAX_MODE_FRACTION * fs
    x = BearingSimulator(cfg).advance(int(0.05 * fs))
    assert np.all(np.isfinite(x)) and np.std(x) > 0.0


def test_a_sampling_rate_change_takes_the_new_rates_defaults_but_keeps_explicit_values() -> None:
    at_20k = SimConfig({"realism": "realistic"})
    at_12k = at_20k.replace(sample_rate_hz=12000.0)
    assert at_12k.to_dict() == SimConfig({"realism": "realistic", "sample_rate_hz": 12000.0}).to_dict()
    mine = SimConfig({"realism": "realistic", "effects.transfer_path.mode1_hz": 2000.0})
    assert mine.replace(sample_rate_hz=12000.0)["effects.transfer_path.mode1_hz"] == 2000.0


def test_changing_realism_replaces_only_what_realism_set() -> None:
    realistic = SimConfig({"realism": "realistic", "load_n": 300.0})
    clean = realistic.replace(realism="clean")
    assert clean.to_dict() == SimConfig({"load_n": 300.0}).to_dict()
    assert clean.replace(realism="realistic").to_dict() == realistic.to_dict()
    # the same on the path that takes values checked already (the ROS parameter service's)
    assert realistic.replace({"realism": "clean"}, values_checked=True).to_dict() == clean.to_dict()


def test_load_config_takes_the_callers_realism_only_where_nothing_gives_one(tmp_path) -> None:
    assert load_config(realism="realistic")["realism"] == "realistic"
    assert load_config(overrides=["realism=clean"], realism="realistic").to_dict() == SimConfig().to_dict()
    profile = tmp_path / "p.yaml"
    profile.write_text("realism: clean\nload_n: 100\n")
    assert load_config(profile, realism="realistic")["noise_stddev"] == 0.0
    assert load_config(profile)["load_n"] == 100.0


def test_a_bad_realism_is_refused_with_the_choices() -> None:
    with pytest.raises(ConfigError, match=r"realism.*clean, realistic"):
        SimConfig({"realism": "noisy"})
    with pytest.raises(ValueError, match="realism"):
        realism_defaults("noisy", 20000.0)
