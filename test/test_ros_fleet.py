"""The fleet node (``bearing_fleet``) with a monitor per bearing, started by the real ``ros2 launch
bearing_sim_ros bearing_fleet.launch.py`` (issue 15 item 3), the shipped config/fleet.yaml: de at 42.6 N, fe at
300 N.

* per bearing: topics ``/<name>/accel/batch`` and ``/<name>/speed``, a /diagnostics status of the fleet named
  after the bearing with its own hardware_id, and that bearing's monitor status with the same hardware_id;
* the two bearings really are simulated apart: different loads give different RMS;
* ``ros2 param set /bearing_fleet de.load_n 900`` changes de only (in ROS and in the simulator);
* a bad per-bearing value is refused with the reason, and a request touching both bearings is refused as a
  whole (nothing of it applied); a bad value at start-up is one line and exit code 2.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import Probe, pick_domain_id  # noqa: E402

pytestmark = [pytest.mark.ros]
DOM = int(os.environ.get("FLEET_TEST_DOMAIN", pick_domain_id() + 120))
NODE = "/bearing_fleet"


@pytest.fixture(scope="module")
def fleet(ros2_ws):
    """``ros2 launch ... bearing_fleet.launch.py bearings:=de,fe`` and an in-process probe recording both
    bearings' batches and /diagnostics."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import PointCloud2

    launch = ros2_ws.start(
        ["ros2", "launch", "bearing_sim_ros", "bearing_fleet.launch.py", "bearings:=de,fe"], DOM, name="fleet_launch"
    )
    probe = Probe(DOM, "fleet_probe")
    try:
        batches = {n: probe.subscribe(PointCloud2, f"/{n}/accel/batch") for n in ("de", "fe")}
        diags = probe.subscribe(DiagnosticArray, "/diagnostics")
        assert launch.wait_for(r"fleet of 2 bearings ready", timeout=180), launch.log()[-3000:]
        yield launch, probe, batches, diags
    finally:
        probe.close()
        code = launch.stop(timeout=30.0)
        assert code == 0, launch.log()[-3000:]
        assert "Traceback" not in launch.log()


def _statuses(probe: Probe, diags: list) -> dict[str, tuple[str, dict[str, str]]]:
    """The latest /diagnostics status by name: (hardware_id, key-values)."""
    with probe.lock:
        arrays = [m for _, m in diags]
    out = {}
    for arr in arrays:
        for st in arr.status:
            out[st.name] = (st.hardware_id, {kv.key: kv.value for kv in st.values})
    return out


def _set(ws, name: str, value: str, tries: int = 3) -> str:
    """``ros2 param set /bearing_fleet NAME VALUE``: its output (stdout and stderr). Asked again when the CLI
    did not reach the node (timed out or "Node not found": a starved machine's discovery), at most ``tries``
    times; a set is idempotent (the same value again is a no-op, a refused one is refused again)."""
    out = ""
    for _ in range(tries):
        try:
            got = ws.run(["ros2", "param", "set", NODE, name, value], DOM, timeout=90)
        except subprocess.TimeoutExpired:
            out = "timed out"
            continue
        out = got.stdout + got.stderr  # the CLI prints a refusal on stderr
        if "Node not found" not in out:
            return out
        time.sleep(1.0)
    return out


def _param(ws, name: str, tries: int = 10) -> str:
    """``ros2 param get /bearing_fleet NAME``, asked again until the node answers (at most ``tries`` times)."""
    for _ in range(tries):
        try:
            got = ws.run(["ros2", "param", "get", NODE, name], DOM, timeout=90)
        except subprocess.TimeoutExpired:
            continue
        if got.returncode == 0 and got.stdout.strip():
            return got.stdout.strip()
        time.sleep(1.0)
    return "no answer"


def test_topics_and_diagnostics_per_bearing(fleet):
    launch, probe, batches, diags = fleet
    want = {
        "/bearing_fleet/de: accelerometer stream": "bearing_sim/de",
        "/bearing_fleet/fe: accelerometer stream": "bearing_sim/fe",
        "/de/bearing_monitor: bearing 6204": "bearing_sim/de",
        "/fe/bearing_monitor: bearing 6204": "bearing_sim/fe",
    }
    assert probe.wait_for(lambda: set(want) <= set(_statuses(probe, diags)), timeout=120), (
        sorted(_statuses(probe, diags)),
        launch.log()[-3000:],
    )
    st = _statuses(probe, diags)
    for name, hw in want.items():
        assert st[name][0] == hw, (name, st[name][0])
    assert float(st["/bearing_fleet/de: accelerometer stream"][1]["model.load_n"]) == 42.6
    assert float(st["/bearing_fleet/fe: accelerometer stream"][1]["model.load_n"]) == 300.0
    assert st["/bearing_fleet/fe: accelerometer stream"][1]["model.grease"] == "LGMT2"
    # each monitor receives its own bearing's stream
    assert probe.wait_for(
        lambda: all(int(_statuses(probe, diags)[f"/{n}/bearing_monitor: bearing 6204"][1]["samples_received"]) > 0
                    for n in ("de", "fe")),
        timeout=60,
    )  # fmt: skip


def test_different_loads_give_different_rms(fleet):
    from bearing_sim_ros.io import wire as M

    launch, probe, batches, diags = fleet
    assert probe.wait_for(lambda: all(len(b) >= 5 for b in batches.values()), timeout=120), launch.log()[-3000:]
    with probe.lock:
        got = {n: [M.batch_from_msg(m) for _, m in b[-5:]] for n, b in batches.items()}
    rms = {n: float(np.sqrt(np.mean(np.concatenate([x.accel for x in bs]) ** 2))) for n, bs in got.items()}
    print(f"RMS de {rms['de']:.3f} m/s^2, fe {rms['fe']:.3f} m/s^2")
    assert rms["fe"] > 1.5 * rms["de"], rms  # 300 N against 42.6 N
    assert {b.frame_id for b in got["de"]} == {"de_accel"} and {b.frame_id for b in got["fe"]} == {"fe_accel"}


def test_param_set_changes_only_that_bearing(ros2_ws, fleet):
    launch, probe, batches, diags = fleet
    out = _set(ros2_ws, "de.load_n", "900")
    assert "Set parameter successful" in out, out
    assert _param(ros2_ws, "de.load_n") == "Double value is: 900.0"
    assert _param(ros2_ws, "fe.load_n") == "Double value is: 300.0"

    def applied() -> bool:
        st = _statuses(probe, diags)
        return float(st["/bearing_fleet/de: accelerometer stream"][1]["model.load_n"]) == 900.0

    assert probe.wait_for(applied, timeout=120), launch.log()[-3000:]
    st = _statuses(probe, diags)
    assert float(st["/bearing_fleet/fe: accelerometer stream"][1]["model.load_n"]) == 300.0


def test_bad_per_bearing_value_refused_with_reason(ros2_ws, fleet):
    launch, probe, batches, diags = fleet
    out = _set(ros2_ws, "fe.damping_ns_per_m", "5000")
    assert "Setting parameter failed: fe.solver.step_s:" in out and "lower damping_ns_per_m" in out, out
    out = _set(ros2_ws, "fe.bearing", "6205")
    assert "Setting parameter failed: fe.bearing: cannot change while running" in out, out
    # one request over both bearings: the good half (de) is not applied either
    (res,) = probe.set_parameters(
        "bearing_fleet", {"de.speed_rpm": 1200.0, "fe.damping_ns_per_m": 5000.0}, timeout=60.0
    )
    assert not res.successful and "fe.solver.step_s" in res.reason, res.reason
    got = probe.get_parameters("bearing_fleet", ["de.speed_rpm", "fe.damping_ns_per_m"], timeout=60.0)
    assert got == [1800.0, 0.0], got
    assert launch.alive(), launch.log()[-3000:]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["-p", "bearings:=de,de"], "bearing_fleet: invalid parameter: bearings: 'de' is given twice"),
        (["-p", "bearings:=de", "-p", "de.load_n:=-1"], "bearing_fleet: invalid parameter: de.load_n: "),
    ],
)
def test_bad_start_up_value_is_one_line(ros2_ws, args, message):
    got = ros2_ws.run(["ros2", "run", "bearing_sim_ros", "bearing_fleet", "--ros-args", *args], DOM + 1, timeout=120)
    lines = [ln for ln in got.stderr.splitlines() + got.stdout.splitlines() if ln.strip() and "[ros2run]" not in ln]
    assert got.returncode != 0
    assert len(lines) == 1 and lines[0].startswith(message), lines


def test_help_lists_shared_and_per_bearing_parameters(ros2_ws):
    got = ros2_ws.run(["ros2", "run", "bearing_sim_ros", "bearing_fleet", "--help"], DOM + 1, timeout=120)
    assert got.returncode == 0, got.stderr
    names = {line.split()[0] for line in got.stdout.splitlines() if line.startswith("  ") and line.split()}
    assert {"bearings", "sample_rate_hz", "parallel", "<name>.load_n", "<name>.hardware_id"} <= names, got.stdout
    assert "<name>.sample_rate_hz" not in names
