"""bearing_monitor as a ROS user runs it: ``ros2 run`` in namespaces, ``ros2 topic echo`` of its indicators,
/diagnostics of two bearings, malformed and stale input injected over DDS, bad start-up parameters.

Real processes started through the real ``ros2`` CLI (``ros2_ws`` fixture, test/ros2_cli.py), an in-process probe
node (test/ros_harness.py) that listens to /diagnostics and publishes the hostile / stale messages. DDS stays on
this host, in a domain of this module. Tests run in file order and share the first bearing's sensor and monitor.
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

pytest.importorskip("rclpy")
sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import Probe, pick_domain_id  # noqa: E402

from bearing_sim_ros.model.geometry import fault_frequencies, get_bearing  # noqa: E402
from bearing_sim_ros.nodes import messages as M  # noqa: E402

DOMAIN = int(os.environ.get("MONITOR_TEST_DOMAIN_ID", (pick_domain_id() + 65) % 100 + 1))
NS1, NS2, NS_STALE = "/line1/b3", "/line2/b7", "/stale/b1"
BPFO_1800 = fault_frequencies(get_bearing("6204"), 30.0).bpfo


def _ros_run(ws, node: str, ns: str, params: dict | None = None):
    args = ["ros2", "run", "bearing_sim_ros", node, "--ros-args", "-r", f"__ns:={ns}"]
    for k, v in (params or {}).items():
        args += ["-p", f"{k}:={v}"]
    return ws.start(args, DOMAIN, name=f"{node}{ns.replace('/', '_')}")


class Bearings:
    """Processes and the probe shared by the tests of this module."""

    def __init__(self, ws):
        from diagnostic_msgs.msg import DiagnosticArray

        self.ws = ws
        self.procs = []
        self.probe = Probe(DOMAIN, "monitor_test_probe")
        self.diag = self.probe.subscribe(DiagnosticArray, M.TOPIC_DIAGNOSTICS)
        self.monitor1 = self.start("bearing_monitor", NS1, {"publish_rate_hz": 2.0})
        self.sensor1 = self.start("bearing_sensor", NS1, {"wait_for_subscribers": 1})

    def start(self, node, ns, params=None):
        p = _ros_run(self.ws, node, ns, params)
        self.procs.append(p)
        return p

    def logs(self) -> str:
        return "\n".join(f"--- {' '.join(p.args)}\n{p.log()[-2500:]}" for p in self.procs)

    def status(self, ns: str):
        """The latest /diagnostics status of the monitor in ``ns``: (level, message, hardware_id, values)."""
        name = f"{ns}/bearing_monitor: "
        with self.probe.lock:
            items = list(self.diag)
        for _, arr in reversed(items):
            for st in arr.status:
                if st.name.startswith(name):
                    return M.level_of(st), st.message, st.hardware_id, {kv.key: kv.value for kv in st.values}
        return None

    def wait_status(self, ns: str, predicate, timeout: float):
        """Wait for a status of ``ns`` for which ``predicate(level, message, values)`` holds; return it."""
        found = {}

        def check():
            s = self.status(ns)
            if s is not None and predicate(s[0], s[1], s[3]):
                found["s"] = s
                return True
            return False

        assert self.probe.wait_for(check, timeout=timeout), f"{ns}: last status {self.status(ns)}\n{self.logs()}"
        return found["s"]

    def close(self):
        try:
            for p in self.procs:
                p.stop()
        finally:
            self.probe.close()


@pytest.fixture(scope="module")
def bearings(ros2_ws):
    b = Bearings(ros2_ws)
    try:
        b.wait_status(NS1, lambda lv, msg, v: int(v.get("analyses", 0)) >= 1, timeout=120)
        yield b
    finally:
        b.close()


def _echo_indicators(ws, ns: str) -> tuple[dict, dict]:
    # with the type given, echo does not depend on the ros2 daemon having discovered the publisher yet
    topic = f"{ns}/{M.TOPIC_INDICATORS}"
    out = ws.run(["ros2", "topic", "echo", "--once", topic, "sensor_msgs/msg/JointState"], DOMAIN, timeout=60)
    assert out.returncode == 0, out.stderr
    doc = yaml.safe_load(out.stdout.split("\n---")[0])
    return doc, dict(zip(doc["name"], doc["position"], strict=False))


def test_indicators_echo_as_named_numbers(bearings, ros2_ws):
    doc, ind = _echo_indicators(ros2_ws, NS1)
    print("ros2 topic echo --once", f"{NS1}/{M.TOPIC_INDICATORS}:", ", ".join(f"{k}={v:.4g}" for k, v in ind.items()))
    assert doc["header"]["frame_id"] == "bearing_accel"
    assert doc["header"]["stamp"]["sec"] > 0
    assert len(doc["name"]) == len(doc["position"]) == len(M.indicator_names(3))
    assert list(ind) == M.indicator_names(3)
    assert all(isinstance(v, float) for v in ind.values())
    # the default stream is an outer-race defect at 1800 r/min: the BPFO line stands out by name
    assert ind["bpfo_hz"] == pytest.approx(BPFO_1800, rel=1e-9)
    assert abs(ind["bpfo_line_hz"] - BPFO_1800) < 0.01 * BPFO_1800  # the measured line
    assert ind["shaft_hz"] == pytest.approx(30.0)
    assert ind["decision_outer_race"] == 1.0
    assert ind["decision_inner_race"] == ind["decision_ball"] == ind["decision_cage"] == 0.0
    assert ind["bpfo_snr_db"] >= 12.0 and ind["bpfo_snr_db"] > ind["bpfi_snr_db"] + 10.0
    assert ind["bpfo_1x_amplitude"] > 10 * ind["bpfi_1x_amplitude"]
    assert ind["health_level"] == 2.0  # ERROR: SNR above error_snr_db
    assert ind["rms"] > 0 and ind["kurtosis"] > 3.0 and ind["crest_factor"] > 3.0  # impulsive
    assert 0 < ind["damping_ratio"] < 0.5 and 0 < ind["damping_ratio_std"] < ind["damping_ratio"]
    assert ind["damping_events"] >= 1 and ind["ringing_hz"] > 0
    assert ind["band_high_hz"] > ind["band_low_hz"] > 0
    assert math.isfinite(ind["data_age_s"])
    # /diagnostics names the decision (not a code) and carries the same numbers as text
    level, message, hw, values = bearings.status(NS1)
    assert values["decision"] == "outer_race" and level == 2, message
    assert "outer race fault indicated: BPFO" in message
    assert float(values["bpfo_snr_db"]) >= 12.0


def _bad_batches(sample_rate_hz: float = 20000.0, n: int = 1000):
    """The four malformed accel/batch variants of issue 11 (each a PointCloud2 a participant could send)."""
    from sensor_msgs.msg import PointField

    good = M.batch_msg(np.zeros(n), 10_000_000, sample_rate_hz, time.time_ns(), "bearing_accel")
    no_t = M.table_msg({"accel_z": np.zeros(n), "index": np.arange(n, dtype=float)}, time.time_ns())
    short = M.batch_msg(np.zeros(n), 10_000_000, sample_rate_hz, time.time_ns(), "bearing_accel")
    short.data = bytes(good.data)[: len(good.data) // 2]  # width still says n
    unknown = M.batch_msg(np.zeros(n), 10_000_000, sample_rate_hz, time.time_ns(), "bearing_accel")
    unknown.fields = [PointField(name=f.name, offset=f.offset, datatype=f.datatype, count=f.count) for f in good.fields]
    unknown.fields[0].datatype = 42
    rows = np.frombuffer(bytes(good.data), dtype=M.BATCH_DTYPE).copy()
    rows["t"] = 0.0
    equal_t = M.batch_msg(np.zeros(n), 10_000_000, sample_rate_hz, time.time_ns(), "bearing_accel")
    equal_t.data = rows.tobytes()
    return [
        ("no t field", no_t),
        ("data shorter than width", short),
        ("unknown datatype", unknown),
        ("all t equal", equal_t),
    ]


def _bad_speeds():
    from sensor_msgs.msg import JointState

    motor = JointState(name=["motor"], velocity=[100.0])
    inf = M.speed_msg(30.0, time.time_ns())
    inf.velocity = [math.inf]
    return [("no shaft entry", motor), ("infinite velocity", inf)]


def _wait_subscribed(probe, pub, timeout=30.0):
    assert probe.wait_for(lambda: pub.get_subscription_count() >= 1, timeout=timeout), "monitor not subscribed"


def test_malformed_messages_counted_reported_and_survived(bearings):
    from sensor_msgs.msg import JointState, PointCloud2

    node = bearings.probe.node
    pub_batch = node.create_publisher(PointCloud2, f"{NS1}/{M.TOPIC_BATCH}", 10)
    pub_speed = node.create_publisher(JointState, f"{NS1}/{M.TOPIC_SPEED}", 10)
    _wait_subscribed(bearings.probe, pub_batch)
    _wait_subscribed(bearings.probe, pub_speed)
    # thresholds above the line's SNR: the fault signature is OK, so the malformed messages alone give WARN
    (r,) = bearings.probe.set_parameters(
        f"{NS1.lstrip('/')}/bearing_monitor", {"warn_snr_db": 150.0, "error_snr_db": 150.0}
    )
    assert r.successful, r.reason
    level, message, _, before = bearings.wait_status(NS1, lambda lv, m, v: lv == 0, timeout=30)
    assert "below thresholds" in message
    assert int(before["bad_messages"]) == 0
    analyses0 = int(before["analyses"])
    sent = 0
    for (what, msg), (pub, kind) in [(v, (pub_batch, "accel/batch")) for v in _bad_batches()] + [
        (v, (pub_speed, "speed")) for v in _bad_speeds()
    ]:
        pub.publish(msg)
        sent += 1
        level, message, _, values = bearings.wait_status(
            NS1, lambda lv, m, v, k=sent: int(v.get("bad_messages", 0)) >= k, timeout=20
        )
        print(f"{what}: {values['last_bad_message']}")
        assert int(values["bad_messages"]) == sent, what
        assert values["last_bad_message"].startswith(kind), (what, values["last_bad_message"])
        assert level == 1 and "malformed messages received" in message, message  # WARN, not OK
        assert bearings.monitor1.alive(), bearings.logs()
    assert "no field 't'" in bearings.monitor1.log()  # logged (throttled)
    level, message, _, values = bearings.status(NS1)
    assert (int(values["bad_batch_messages"]), int(values["bad_speed_messages"])) == (4, 2)
    (r,) = bearings.probe.set_parameters(
        f"{NS1.lstrip('/')}/bearing_monitor", {"warn_snr_db": 6.0, "error_snr_db": 12.0}
    )
    assert r.successful, r.reason
    # still analysing the good stream, still seeing the outer-race fault, nothing lost from the real sensor
    level, message, _, values = bearings.wait_status(
        NS1, lambda lv, m, v: int(v.get("analyses", 0)) >= analyses0 + 4, timeout=60
    )
    assert values["decision"] == "outer_race", message
    assert int(values["lost_samples"]) == 0 and int(values["restarts"]) == 0
    assert int(values["bad_messages"]) == sent
    assert bearings.monitor1.alive() and bearings.sensor1.alive()
    node.destroy_publisher(pub_batch)
    node.destroy_publisher(pub_speed)


def test_two_bearings_distinct_diagnostics(bearings):
    bearings.start("bearing_monitor", NS2, {"publish_rate_hz": 1.0})
    bearings.start("bearing_sensor", NS2, {"sample_rate_hz": 10000.0, "samples_per_message": 500})
    bearings.wait_status(NS2, lambda lv, m, v: int(v.get("messages_received", 0)) >= 1, timeout=120)
    with bearings.probe.lock:
        items = list(bearings.diag)
    seen = {}
    for _, arr in items[-40:]:
        for st in arr.status:
            if "bearing_monitor" in st.name:
                seen[st.name] = st.hardware_id
    print("monitor statuses:", seen)
    assert seen.get(f"{NS1}/bearing_monitor: bearing 6204") == f"bearing_sim{NS1}"
    assert seen.get(f"{NS2}/bearing_monitor: bearing 6204") == f"bearing_sim{NS2}"
    assert len(set(seen.values())) == len(seen) >= 2
    # the sensors report once per diagnostics_period_s: wait until both have
    names = (f"{NS1}/bearing_sensor: accelerometer stream", f"{NS2}/bearing_sensor: accelerometer stream")

    def sensor_statuses() -> dict:
        return {st.name: st.hardware_id for _, arr in bearings.diag for st in arr.status if "bearing_sensor" in st.name}

    bearings.probe.wait_for(lambda: all(n in sensor_statuses() for n in names), timeout=60)
    with bearings.probe.lock:
        sensors = sensor_statuses()
    print("sensor statuses:", sensors)
    assert sensors.get(f"{NS1}/bearing_sensor: accelerometer stream") == f"bearing_sim{NS1}"
    assert sensors.get(f"{NS2}/bearing_sensor: accelerometer stream") == f"bearing_sim{NS2}"


def test_stale_data_is_reported_stale_not_error(bearings):
    """A monitor fed well-formed batches of the default outer-race stream whose stamps are 60 s old says STALE;
    the same samples stamped now give ERROR."""
    from sensor_msgs.msg import PointCloud2

    from bearing_sim_ros.model.config import SimConfig
    from bearing_sim_ros.model.simulator import BearingSimulator

    fs, n = 20000.0, 1000
    samples = BearingSimulator(SimConfig({"sample_rate_hz": fs})).advance(int(6 * fs))  # no loop seam in use
    bearings.start("bearing_monitor", NS_STALE, {"publish_rate_hz": 2.0, "max_data_age_s": 5.0})
    pub = bearings.probe.node.create_publisher(PointCloud2, f"{NS_STALE}/{M.TOPIC_BATCH}", 10)
    _wait_subscribed(bearings.probe, pub, timeout=60)
    state = {"offset_ns": -60_000_000_000, "stop": False}

    def stream():
        t0, k = time.monotonic(), 0
        while not state["stop"]:
            i = (k * n) % samples.size
            stamp = time.time_ns() + state["offset_ns"]
            pub.publish(M.batch_msg(samples[i : i + n], k * n, fs, stamp, "bearing_accel"))
            k += 1
            time.sleep(max(0.0, t0 + k * n / fs - time.monotonic()))

    th = threading.Thread(target=stream, daemon=True)
    th.start()
    try:
        level, message, _, values = bearings.wait_status(
            NS_STALE, lambda lv, m, v: int(v.get("analyses", 0)) >= 2, timeout=60
        )
        print("old stamps:", level, message)
        assert level == 3 and "stale data" in message, message
        assert float(values["data_age_s"]) > 50.0
        assert values["decision"] == "outer_race"  # what the data shows is still said
        assert float(values["seconds_since_data"]) < 2.0  # the stream itself is flowing: not "stream stopped"
        state["offset_ns"] = 0
        analyses = int(values["analyses"])
        level, message, _, values = bearings.wait_status(
            NS_STALE, lambda lv, m, v: int(v.get("analyses", 0)) >= analyses + 3, timeout=60
        )
        print("fresh stamps:", level, message)
        assert level == 2 and values["decision"] == "outer_race", message
        assert float(values["data_age_s"]) < 5.0
    finally:
        state["stop"] = True
        th.join(5)
        bearings.probe.node.destroy_publisher(pub)


@pytest.mark.parametrize(
    "param, names",
    [
        ("window_s:=0.0", ("window_s", "[0.05, 60]")),
        ("publish_rate_hz:=0.01", ("publish_rate_hz", "[0.05, 50]")),
        ("max_data_age_s:=-1.0", ("max_data_age_s", "[0, 86400]")),
        ("stale_timeout_s:=0.0", ("stale_timeout_s", "[0.1, 3600]")),
        ("n_harmonics:=0", ("n_harmonics", "[1, 20]")),
        ("bearing:=6999", ("bearing", "6204")),
        ("band_mode:=fixed", ("band_high_hz", "band_low_hz")),
        ("warn_snr_db:=30.0", ("error_snr_db", "warn_snr_db")),
    ],
)
def test_bad_start_parameter_one_line_and_exit_code(ros2_ws, param, names):
    out = ros2_ws.run(
        ["ros2", "run", "bearing_sim_ros", "bearing_monitor", "--ros-args", "-p", param], DOMAIN, timeout=60
    )
    text = out.stdout + out.stderr
    ours = [line for line in text.splitlines() if line.startswith("bearing_monitor:")]
    print(param, "->", ours)
    assert out.returncode != 0
    assert "Traceback" not in text
    assert len(ours) == 1 and ours[0].startswith("bearing_monitor: invalid parameter: ")
    assert all(name in ours[0] for name in names), ours
