"""bearing_sensor following a scenario file in real time, end to end over DDS (issue 13): a growing outer-race
defect, the real sensor and monitor started with ``ros2 run`` (``ros2_ws`` fixture), the monitor's /diagnostics
levels observed in order OK -> WARN -> ERROR; the sensor's /diagnostics report the scenario's current values,
its parameters keep their base values, and the parameters the scenario drives refuse ``ros2 param set``."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")
sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import Probe, pick_domain_id  # noqa: E402

from bearing_sim_ros.nodes import messages as M  # noqa: E402

DOMAIN = int(os.environ.get("SCENARIO_TEST_DOMAIN_ID", 120 + pick_domain_id() % 10))
NS = "/scen/b1"
#: 0.01 mm for 3 s, then linear growth to 0.4 mm at 9 s (compressed time); test_scenario.py checks the same
#: thresholds offline on the same kind of growth.
SCENARIO = """\
description: outer-race spall, 0.01 mm for 3 s then growing to 0.4 mm at 9 s
duration_s: 10
defect_growth: {location: outer, law: linear, w0_mm: 0.01, w_max_mm: 0.4, tau_s: 6, start_s: 3}
"""
MONITOR = {
    "band_mode": "fixed",
    "band_low_hz": 2000.0,
    "band_high_hz": 8000.0,
    "warn_snr_db": 200.0,  # the line's height decides (without noise the SNR is high at any width)
    "error_snr_db": 200.0,
    "warn_amplitude": 2.0,
    "error_amplitude": 80.0,
    "publish_rate_hz": 2.0,
}


def _run(ws, node: str, params: dict):
    args = ["ros2", "run", "bearing_sim_ros", node, "--ros-args", "-r", f"__ns:={NS}"]
    for k, v in params.items():
        args += ["-p", f"{k}:={v}"]
    return ws.start(args, DOMAIN, name=node)


def _param(ws, *args: str):
    """``ros2 param ARGS`` for the sensor, asked again (up to 10 times, a second apart) while the CLI answers
    "Node not found" (its view of the graph can lag behind a node that is up, as a user would retry)."""
    for _ in range(10):
        got = ws.run(["ros2", "param", args[0], f"{NS}/bearing_sensor", *args[1:]], DOMAIN)
        if "Node not found" not in got.stdout + got.stderr:
            break
        time.sleep(1.0)
    return got


def _statuses(store, lock, prefix: str) -> list[tuple[int, str, dict]]:
    with lock:
        items = list(store)
    return [
        (M.level_of(st), st.message, {kv.key: kv.value for kv in st.values})
        for _, arr in items
        for st in arr.status
        if st.name.startswith(prefix)
    ]


@pytest.mark.slow  # about 40 s: 10 s of scenario in real time, node start-up and three ros2 param calls
def test_sensor_follows_a_growing_defect_and_the_monitor_goes_ok_warn_error(ros2_ws, tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray

    scenario = tmp_path / "growth.yaml"
    scenario.write_text(SCENARIO)
    probe = Probe(DOMAIN, "scenario_test_probe")
    diag = probe.subscribe(DiagnosticArray, M.TOPIC_DIAGNOSTICS)
    procs = []
    try:
        procs.append(_run(ros2_ws, "bearing_monitor", MONITOR))
        # the clean model, for which the scenario's growth and the monitor's thresholds were set (on the
        # realistic default's background the WARN stage was skipped: OK, then ERROR)
        sensor_params = {"scenario_file": str(scenario), "wait_for_subscribers": 1, "realism": "clean"}
        procs.append(_run(ros2_ws, "bearing_sensor", sensor_params))
        deadline = time.monotonic() + 120
        monitor_prefix, sensor_prefix = f"{NS}/bearing_monitor: ", f"{NS}/bearing_sensor: "
        while time.monotonic() < deadline:
            if any(s[0] == 2 for s in _statuses(diag, probe.lock, monitor_prefix)):
                break
            assert all(p.alive() for p in procs), "\n".join(p.log()[-2000:] for p in procs)
            time.sleep(0.5)
        logs = "\n".join(p.log()[-2000:] for p in procs)
        monitor = _statuses(diag, probe.lock, monitor_prefix)
        levels = [lv for lv, _, _ in monitor if lv != 3]  # STALE (no data yet, or a late window) is not health
        collapsed = [lv for i, lv in enumerate(levels) if i == 0 or lv != levels[i - 1]]
        assert collapsed == [0, 1, 2], (collapsed, [m for _, m, _ in monitor], logs)
        print(f"monitor levels in order: {levels}")
        # the OK phase held a real verdict on the small defect, not only "waiting for a full window"
        assert any(lv == 0 and "waiting" not in msg for lv, msg, _ in monitor), [m for _, m, _ in monitor]

        sensor = [v for _, _, v in _statuses(diag, probe.lock, sensor_prefix) if "scenario.time_s" in v]
        assert sensor, logs
        widths = [float(v["scenario.defect.width_mm"]) for v in sensor]
        times = [float(v["scenario.time_s"]) for v in sensor]
        assert widths == sorted(widths) and widths[-1] > widths[0] and times == sorted(times)
        for v in sensor:  # the width reported is the law's at the scenario time (one chunk or batch behind)
            t = float(v["scenario.time_s"])
            w = float(v["scenario.defect.width_mm"])
            assert 0.01 + 0.065 * max(0.0, t - 3.2) - 1e-6 <= w <= 0.01 + 0.065 * max(0.0, t - 3.0) + 1e-6, v

        # parameters: base values; the scenario's own parameter refuses a set, with the reason
        got = _param(ros2_ws, "get", "defect.width_mm")
        assert "0.2" in got.stdout, got.stdout + got.stderr
        refused = _param(ros2_ws, "set", "defect.width_mm", "0.3")
        assert "controlled by the scenario file" in refused.stdout + refused.stderr, refused.stdout + refused.stderr
        accepted = _param(ros2_ws, "set", "noise_stddev", "0.01")
        assert "Set parameter successful" in accepted.stdout, accepted.stdout + accepted.stderr
    finally:
        for p in procs:
            p.stop()
        probe.close()


def test_a_bad_scenario_file_stops_the_sensor_with_one_line(ros2_ws, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("duration_s: 10\nkeyframes:\n  - {t_s: 1, load_n: -4}\n")
    result = ros2_ws.run(
        ["ros2", "run", "bearing_sim_ros", "bearing_sensor", "--ros-args", "-p", f"scenario_file:={bad}"],
        DOMAIN,
        timeout=120,
    )
    assert result.returncode == 2, result.stdout + result.stderr
    line = [ln for ln in result.stderr.splitlines() if "bad.yaml" in ln]
    assert len(line) == 1 and f"{bad}:3: load_n: -4 is out of range" in line[0], result.stderr
    assert "Traceback" not in result.stderr
