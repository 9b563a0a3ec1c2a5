"""``bearing-sim simulate``, ``frequencies`` and ``params`` as a user runs them (real subprocesses)."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from bearing_sim_ros.model.config import SimConfig, flatten

REPO = Path(__file__).resolve().parents[1]


def cli(*args, check=True):
    result = subprocess.run(
        [sys.executable, "-m", "bearing_sim_ros.cli.main", *args], capture_output=True, text=True, cwd=REPO, timeout=300
    )
    if check and result.returncode != 0:
        raise AssertionError(f"bearing-sim {' '.join(args)} failed:\n{result.stderr}")
    return result


def test_frequencies_json_matches_the_papers_line():
    out = json.loads(cli("frequencies").stdout)
    assert round(out["bpfo"], 2) == 92.19
    assert set(out) >= {"bpfo", "bpfi", "bsf", "ftf"}
    cwru = json.loads(cli("frequencies", "--set", "bearing=6205", "--set", "speed_rpm=1796").stdout)
    # CWRU's published multiples of shaft speed for the 6205 drive-end bearing.
    assert cwru["bpfo"] / (1796 / 60) == pytest.approx(3.5848, rel=1e-3)
    assert cwru["bpfi"] / (1796 / 60) == pytest.approx(5.4152, rel=1e-3)
    assert cwru["ftf"] / (1796 / 60) == pytest.approx(0.39828, rel=1e-3)
    assert cwru["bsf"] / (1796 / 60) == pytest.approx(2.3567, rel=1e-3)


def test_simulate_writes_npz_csv_and_mcap_that_read_back(tmp_path):
    npz, csv, mcap = tmp_path / "a.npz", tmp_path / "a.csv", tmp_path / "a.mcap"
    for path in (npz, csv, mcap):
        cli("simulate", "--duration", "0.2", "--out", str(path), "--set", "load_n=23", "--set", "seed=4", "--quiet")
    data = np.load(npz)
    meta = json.loads(str(data["metadata"]))
    assert float(data["sample_rate_hz"]) == 20000.0
    assert data["accel"].shape == data["t"].shape == (4000,)
    np.testing.assert_allclose(np.diff(data["t"]), 1 / 20000.0)
    assert meta["load_n"] == 23.0 and meta["seed"] == 4 and len(meta) == len(SimConfig())
    table = np.loadtxt(csv, delimiter=",", skiprows=2)
    np.testing.assert_allclose(table[:, 1], data["accel"], rtol=1e-8, atol=1e-9)

    # MCAP, read back independently with rosbags (no ROS).
    from rosbags.highlevel import AnyReader

    with AnyReader([mcap]) as reader:
        connections = [c for c in reader.connections if c.msgtype == "sensor_msgs/msg/PointCloud2"]
        assert connections, [c.msgtype for c in reader.connections]
        messages = list(reader.messages(connections=connections))
        assert len(messages) == 4  # 4000 samples, 1000 per message
        first = reader.deserialize(messages[0][2], connections[0].msgtype)
        assert first.width == 1000
    from bearing_sim_ros.io.rosbag import read_acceleration_mcap

    accel, fs, meta_mcap = read_acceleration_mcap(mcap)[:3]
    assert fs == 20000.0
    np.testing.assert_allclose(accel, data["accel"], rtol=0, atol=1e-6 * np.abs(data["accel"]).max())


def test_simulate_plot(tmp_path):
    png = tmp_path / "sim.png"
    cli("simulate", "--duration", "0.2", "--out", str(tmp_path / "x.npz"), "--plot", str(png), "--quiet")
    assert png.stat().st_size > 10000


@pytest.mark.parametrize(
    "args, text",
    [
        (("--set", "load_n=-1"), "load_n"),
        (("--set", "grease=castor"), "grease"),
        (("--set", "nonsense=1"), "nonsense"),
        (("--config", "/no/such.yaml"), "no such file"),
    ],
)
def test_simulate_bad_input_is_one_clear_line(tmp_path, args, text):
    result = cli("simulate", "--duration", "0.1", "--out", str(tmp_path / "x.npz"), *args, check=False)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert text in result.stderr.strip().splitlines()[-1]


def test_config_model_yaml_holds_the_schema_defaults():
    data = yaml.safe_load((REPO / "config" / "model.yaml").read_text())
    assert flatten(data) == SimConfig().to_dict()
