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


def test_sensor_defaults_are_the_model_defaults():
    params = yaml.safe_load((REPO / "config" / "sensor.yaml").read_text())["/**"]["ros__parameters"]
    flat = flatten(params)
    model = SimConfig().to_dict()
    assert {k: flat[k] for k in model} == model


def test_reference_tables_match_the_code():
    from bearing_sim_ros.cli.params import bearings_yaml, defaults_yaml, greases_yaml

    for name, text in (
        ("model.yaml", defaults_yaml()),
        ("bearings.yaml", bearings_yaml()),
        ("greases.yaml", greases_yaml()),
    ):
        assert (REPO / "config" / name).read_text() == text, f"config/{name} is stale: bearing-sim params"
