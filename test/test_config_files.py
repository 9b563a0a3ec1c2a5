"""The shipped parameter files stay in step with the schema they are generated from."""

from pathlib import Path

import yaml

from bearing_sim_ros.model.config import SimConfig, flatten
from bearing_sim_ros.nodes.config_files import write_config_files

REPO = Path(__file__).resolve().parents[1]


def test_ros_parameter_files_match_the_schema(tmp_path):
    write_config_files(str(tmp_path))
    for name in ("sensor.yaml", "monitor.yaml"):
        assert (tmp_path / name).read_text() == (REPO / "config" / name).read_text(), (
            f"config/{name} is stale: regenerate with python -m bearing_sim_ros.nodes.config_files"
        )


def test_sensor_defaults_are_the_realistic_model():
    """config/sensor.yaml holds the sensor's defaults: the model with realism realistic; the library's default
    is the clean model, which differs from it exactly in what model/realism.py sets."""
    from bearing_sim_ros.model.realism import realism_defaults

    params = yaml.safe_load((REPO / "config" / "sensor.yaml").read_text())["/**"]["ros__parameters"]
    flat = flatten(params)
    realistic = SimConfig({"realism": "realistic"}).to_dict()
    assert {k: flat[k] for k in realistic} == realistic
    clean = SimConfig().to_dict()
    differ = {k for k in clean if clean[k] != realistic[k]}
    layer = realism_defaults("realistic", clean["sample_rate_hz"])
    assert differ == {"realism"} | {k for k in layer if layer[k] != clean[k]}
    assert clean["realism"] == "clean" and clean["noise_stddev"] == 0.0


def test_reference_tables_match_the_code():
    from bearing_sim_ros.cli.params import bearings_yaml, defaults_yaml, greases_yaml

    for name, text in (
        ("model.yaml", defaults_yaml()),
        ("bearings.yaml", bearings_yaml()),
        ("greases.yaml", greases_yaml()),
    ):
        assert (REPO / "config" / name).read_text() == text, f"config/{name} is stale: bearing-sim params"
