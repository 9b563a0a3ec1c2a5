"""bearing_monitor names the fault kind of the simulated stream (issue 13), over DDS with the real nodes.

A ``bearing_sensor`` on its realistic default with only the inner-race defect (``defect.enabled:=false
defect.inner.enabled:=true``), then
one with only the ball defect, each started through the real ``ros2`` CLI (``ros2_ws`` fixture) with a
``bearing_monitor`` in the same namespace; an in-process probe (test/ros_harness.py) reads /diagnostics and
``ros2 topic echo`` the indicators. One pair at a time (2 shared cores), stopped after its test. DDS stays on
this host, in a domain of this module.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
import yaml

pytest.importorskip("rclpy")
sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import Probe  # noqa: E402

from bearing_sim_ros.nodes import messages as M  # noqa: E402

DOMAIN = int(os.environ.get("FAULT_KINDS_TEST_DOMAIN_ID", 171))

pytestmark = pytest.mark.slow  # two sensor/monitor pairs, each until its first analyses (about 20-40 s)

CASES = {
    "inner_race": {"defect.enabled": "false", "defect.inner.enabled": "true"},
    "ball": {"defect.enabled": "false", "defect.ball.enabled": "true"},
}


def _start(ws, node: str, ns: str, params: dict):
    args = ["ros2", "run", "bearing_sim_ros", node, "--ros-args", "-r", f"__ns:={ns}"]
    for k, v in params.items():
        args += ["-p", f"{k}:={v}"]
    return ws.start(args, DOMAIN, name=f"{node}{ns.replace('/', '_')}")


def _status(probe: Probe, diag: list, ns: str):
    """The latest /diagnostics status of the monitor in ``ns``: (level, message, values) or None."""
    name = f"{ns}/bearing_monitor: "
    with probe.lock:
        items = list(diag)
    for _, arr in reversed(items):
        for st in arr.status:
            if st.name.startswith(name):
                return M.level_of(st), st.message, {kv.key: kv.value for kv in st.values}
    return None


@pytest.mark.parametrize("kind", sorted(CASES))
def test_monitor_names_the_simulated_fault_kind(ros2_ws, kind):
    from diagnostic_msgs.msg import DiagnosticArray

    ns = f"/kinds/{kind}"
    probe = Probe(DOMAIN, f"fault_kinds_probe_{kind}")
    procs = []
    try:
        diag = probe.subscribe(DiagnosticArray, M.TOPIC_DIAGNOSTICS)
        procs.append(_start(ros2_ws, "bearing_monitor", ns, {"publish_rate_hz": 2.0}))
        # on the sensor's realistic default (machine background, structural modes, noise, slip): the monitor
        # names the kind through what a real machine adds (offline: inner race 17-18 dB, ball 14-17 dB)
        sensor_params = {"wait_for_subscribers": 1, **CASES[kind]}
        procs.append(_start(ros2_ws, "bearing_sensor", ns, sensor_params))

        def logs() -> str:
            return "\n".join(f"--- {' '.join(p.args)}\n{p.log()[-2500:]}" for p in procs)

        # the decision settles once the window is full; wait for two analyses that name the kind
        def named() -> bool:
            s = _status(probe, diag, ns)
            return s is not None and s[2].get("decision") == kind and int(s[2].get("analyses", 0)) >= 2

        assert probe.wait_for(named, timeout=150), f"last status {_status(probe, diag, ns)}\n{logs()}"
        level, message, values = _status(probe, diag, ns)
        assert values["candidate"] == kind and "unclear_reasons" not in values
        display = {"inner_race": "inner race", "ball": "ball"}[kind]
        assert f"{display} fault indicated" in message or f"{display} signature" in message, message
        topic = f"{ns}/{M.TOPIC_INDICATORS}"
        out = ros2_ws.run(["ros2", "topic", "echo", "--once", topic, "sensor_msgs/msg/JointState"], DOMAIN, timeout=60)
        assert out.returncode == 0, out.stderr
        doc = yaml.safe_load(out.stdout.split("\n---")[0])
        ind = dict(zip(doc["name"], doc["position"], strict=True))
        assert ind[f"decision_{kind}"] == 1.0, ind
        others = [k for k in ("outer_race", "inner_race", "ball", "cage", "unclear") if k != kind]
        assert all(ind[f"decision_{k}"] == 0.0 for k in others), ind
        assert ind["band_kurtosis"] >= 0.5  # the impulsive-band check the decision passed
        line = {"inner_race": "bpfi", "ball": "2bsf"}[kind]
        assert abs(ind[f"{line}_line_hz"] / ind[f"{line}_hz"] - 1.0) < 0.01  # the kind's own line, measured
    finally:
        try:
            for p in procs:
                p.stop()
        finally:
            probe.close()


def test_unclear_kind_keeps_the_candidates_level_and_says_why(shared_data):
    # CWRU 118 (ball record, BPFO look-alike in a non-impulsive band): the monitor's health of an 'unclear' window
    from bearing_sim_ros.analysis.faults import UNCLEAR
    from bearing_sim_ros.analysis.health import HealthLevel, HealthThresholds, assess, decided_line
    from bearing_sim_ros.io.recordings import read_recording
    from bearing_sim_ros.nodes.monitor import NODE_PARAMS, unclear_assessment
    from bearing_sim_ros.workflows.fault_kinds import envelope_lines

    rec = read_recording(shared_data / "cwru" / "12k_Drive_End_B007_0_118.mat")
    res = envelope_lines(rec.signal[: int(rec.sample_rate_hz)], rec.sample_rate_hz, rec.rpm)
    assert res.decision == UNCLEAR and res.candidate == "outer_race", (res.scores, res.unclear_reasons)
    thresholds = HealthThresholds.from_mapping({s.name: s.default for s in NODE_PARAMS})
    a = unclear_assessment(res, thresholds, 0.1)
    plain = assess(res.candidate, decided_line(res.candidate, res.metrics), thresholds, 0.1)
    assert a.level == plain.level and a.level in (HealthLevel.WARN, HealthLevel.ERROR)  # strong lines still warn
    assert a.decision == UNCLEAR and a.message.startswith("fault kind unclear (band not impulsive"), a.message
    assert a.message.endswith(plain.message)
