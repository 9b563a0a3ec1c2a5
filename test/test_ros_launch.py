"""``launch/bearing_sim.launch.py`` with the real ``ros2 launch`` (issue 10 items 2, 4 and 8).

* edited copies of the shipped parameter files apply under ``namespace:=`` (they are keyed ``/**:``);
* ``imu`` is advertised only while ``publish_imu`` is true (the publisher is created / destroyed at run time);
* ``record:=true``: the sensor waits for monitor and recorder, so the bag starts at sample index 0;
* the launch file's ImportError names launch / launch_ros only when one of those is what is missing.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import pick_domain_id  # noqa: E402

pytestmark = [pytest.mark.ros]
REPO = Path(__file__).resolve().parents[1]
DOM = int(os.environ.get("BEARING_TEST_DOMAIN", pick_domain_id())) + 3


def _edited(src: Path, dst: Path, edits: dict[str, str]) -> Path:
    text = src.read_text()
    for key, value in edits.items():
        text, n = re.subn(rf"^(\s+){re.escape(key)}: .*$", rf"\g<1>{key}: {value}", text, flags=re.M)
        assert n == 1, key
    dst.write_text(text)
    return dst


def _topics(ws, dom: int) -> list[str]:
    got = ws.run(["ros2", "topic", "list", "--no-daemon"], dom, timeout=60)
    assert got.returncode == 0, got.stderr
    return got.stdout.split()


def _wait_topics(ws, dom: int, predicate, timeout: float = 60.0) -> list[str]:
    """Poll ``ros2 topic list`` until ``predicate(topics)`` (graph changes take a discovery round)."""
    deadline = time.monotonic() + timeout
    topics = _topics(ws, dom)
    while not predicate(topics) and time.monotonic() < deadline:
        time.sleep(1.0)
        topics = _topics(ws, dom)
    return topics


def _param(ws, dom: int, node: str, name: str, tries: int = 30) -> str:
    """``ros2 param get`` once the node is in the graph (right after start-up the CLI may not see it yet:
    "Node not found"); polled, at most ``tries`` times a second apart."""
    for _ in range(tries):
        got = ws.run(["ros2", "param", "get", node, name], dom, timeout=60)
        if got.returncode == 0 and got.stdout.strip():
            return got.stdout.strip()
        time.sleep(1.0)
    return got.stdout.strip() + got.stderr.strip()


def test_launch_namespace_parameter_files_and_imu_only_when_enabled(ros2_ws, tmp_path):
    share = ros2_ws.share_dir() / "config"
    sensor_yaml = _edited(
        share / "sensor.yaml",
        tmp_path / "sensor.yaml",
        {"load_n": "27.5", "speed_rpm": "1500", "samples_per_message": "500"},
    )
    monitor_yaml = _edited(share / "monitor.yaml", tmp_path / "monitor.yaml", {"window_s": "2.0"})
    launch = ros2_ws.start(
        [
            "ros2",
            "launch",
            "bearing_sim_ros",
            "bearing_sim.launch.py",
            "namespace:=line1/b3",
            f"sensor_params:={sensor_yaml}",
            f"monitor_params:={monitor_yaml}",
        ],
        DOM,
        name="launch_ns",
    )
    try:
        assert launch.wait_for(r"simulator ready", timeout=120), launch.log()[-3000:]
        ns = "/line1/b3"
        assert _param(ros2_ws, DOM, f"{ns}/bearing_sensor", "load_n") == "Double value is: 27.5"
        assert _param(ros2_ws, DOM, f"{ns}/bearing_sensor", "speed_rpm") == "Double value is: 1500.0"
        assert _param(ros2_ws, DOM, f"{ns}/bearing_sensor", "samples_per_message") == "Integer value is: 500"
        assert _param(ros2_ws, DOM, f"{ns}/bearing_monitor", "window_s") == "Double value is: 2.0"
        # publish_imu is false: no imu topic, only the batches
        topics = _wait_topics(ros2_ws, DOM, lambda t: f"{ns}/accel/batch" in t)
        assert f"{ns}/accel/batch" in topics and f"{ns}/imu" not in topics, topics
        got = ros2_ws.run(["ros2", "param", "set", f"{ns}/bearing_sensor", "publish_imu", "true"], DOM)
        assert "Set parameter successful" in got.stdout, (got.stdout, got.stderr)
        topics = _wait_topics(ros2_ws, DOM, lambda t: f"{ns}/imu" in t)
        assert f"{ns}/imu" in topics, topics
        got = ros2_ws.run(["ros2", "param", "set", f"{ns}/bearing_sensor", "publish_imu", "false"], DOM)
        assert "Set parameter successful" in got.stdout, (got.stdout, got.stderr)
        topics = _wait_topics(ros2_ws, DOM, lambda t: f"{ns}/imu" not in t)
        assert f"{ns}/imu" not in topics, topics
        assert launch.alive(), launch.log()[-3000:]
    finally:
        code = launch.stop(timeout=20.0)
    assert code == 0, launch.log()[-3000:]
    assert "Traceback" not in launch.log()


def test_launch_record_bag_starts_at_sample_zero(ros2_ws, tmp_path):
    from rosbags.highlevel import AnyReader

    from bearing_sim_ros.io.rosbag import read_acceleration_mcap
    from bearing_sim_ros.nodes import messages as M

    bag = tmp_path / "bag"
    launch = ros2_ws.start(
        ["ros2", "launch", "bearing_sim_ros", "bearing_sim.launch.py", "namespace:=rec", "record:=true", f"bag:={bag}"],
        DOM + 1,
        name="launch_record",
    )
    try:
        assert launch.wait_for(r"subscribers; streaming", timeout=120), launch.log()[-3000:]
        assert re.search(r"\b2 subscribers; streaming", launch.log()), launch.log()[-3000:]
        assert launch.wait_for(r"recording /rec/accel/batch", timeout=60), launch.log()[-3000:]
        time.sleep(3.0)  # let a few seconds of stream be recorded (the count is checked below, not the time)
    finally:
        code = launch.stop(timeout=30.0)
    log = launch.log()
    assert code == 0, log[-3000:]
    # allow_gaps: a skip ahead on a starved machine (max_lag_s) would be a marked gap; the start is the point
    accel, fs, meta = read_acceleration_mcap(bag, allow_gaps=True)
    print(
        f"bag: {accel.size} samples at {fs:g} Hz, first index {meta['first_index']}, missing {meta['missing_samples']}"
    )
    assert meta["first_index"] == 0
    assert accel.size >= 10 * 1000  # at least ten batches
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/rec/accel/batch"]
        first = [
            M.batch_from_msg(reader.deserialize(raw, c.msgtype)).first_index
            for c, _t, raw in reader.messages(connections=conns)
        ]
    assert first[0] == 0 and first == sorted(first)


_BLOCKER = r"""
import importlib.util, sys
BLOCK, PATH = sys.argv[1], sys.argv[2]
class Block:  # as if BLOCK were not installed
    def find_spec(self, name, path=None, target=None):
        if BLOCK and (name == BLOCK or name.startswith(BLOCK + ".")):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return None
sys.meta_path.insert(0, Block())
spec = importlib.util.spec_from_file_location("bearing_sim_launch", PATH)
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)
print("loaded", len(mod.generate_launch_description().entities))
"""


@pytest.mark.parametrize(
    "missing, says",
    [
        ("launch_ros", "needs ROS 2 'launch' and 'launch_ros'"),
        ("launch", "needs ROS 2 'launch' and 'launch_ros'"),
        ("lark", "No module named 'lark'"),  # a dependency of launch: its own name, not "launch is missing"
        ("ament_index_python", "No module named 'ament_index_python'"),
    ],
)
def test_launch_file_import_error_names_what_is_missing(ros2_ws, missing, says):
    """The ImportError path cannot run under ``ros2 launch`` (that needs launch itself); it is what a user
    importing the file elsewhere sees. The installed file is loaded with one module hidden."""
    path = ros2_ws.share_dir() / "launch" / "bearing_sim.launch.py"
    got = subprocess.run(
        [sys.executable, "-c", _BLOCKER, missing, str(path)],
        env=ros2_ws.env(DOM),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert got.returncode != 0
    last = got.stderr.strip().splitlines()[-1]
    assert says in last, got.stderr[-2000:]
    if missing not in ("launch", "launch_ros"):
        assert "needs ROS 2" not in got.stderr


def test_launch_file_loads_under_ros2_launch(ros2_ws):
    got = ros2_ws.run(["ros2", "launch", "bearing_sim_ros", "bearing_sim.launch.py", "--show-args"], DOM)
    assert got.returncode == 0, got.stderr
    for arg in ("namespace", "sensor_params", "monitor_params", "record", "bag"):
        assert f"'{arg}'" in got.stdout, got.stdout
