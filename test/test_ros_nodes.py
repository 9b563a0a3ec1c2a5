"""The three nodes as real processes over DDS (localhost only, a domain id of this test run).

One pipeline (recorder, monitor, sensor at 20 kHz, and an in-process probe) runs one sequence in a module
fixture (:func:`run`): stream integrity over >= 10 s, the BPFO line, a grease change through the parameter
service, a speed change, refused values, then stopping: SIGINT to sensor and recorder, STALE, the bag. Each
step records what it saw (or the exception that stopped it); each test checks one step's record, so the tests
pass or fail the same in any order or alone (``-k``).
"""

from __future__ import annotations

import re
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import NodeProcess, Probe, pick_domain_id  # noqa: E402

from bearing_sim_ros.model.geometry import fault_frequencies, get_bearing  # noqa: E402
from bearing_sim_ros.nodes import messages as M  # noqa: E402

FS = 20000.0
N_PER = 1000
STREAM_S = 10.5
BPFO_1800 = fault_frequencies(get_bearing("6204"), 30.0).bpfo
BPFO_1200 = fault_frequencies(get_bearing("6204"), 20.0).bpfo
SENSOR_PARAMS = {
    # the paper's clean model: the grease step measures the bearing's own ring-down, which the grease sets; on
    # the realistic default the monitor's ring-down is a structural mode of the path (damping no grease changes)
    "realism": "clean",
    "sample_rate_hz": FS,
    "samples_per_message": N_PER,
    "wait_for_subscribers": 3,
}


class Pipeline:
    def __init__(self, tmp: Path):
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState, PointCloud2

        self.domain = pick_domain_id()
        self.tmp = tmp
        self.bag = tmp / "bag"
        self.procs: list[NodeProcess] = []
        self.probe = Probe(self.domain)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=200, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.batches = self.probe.subscribe(PointCloud2, M.TOPIC_BATCH, qos=qos)
        self.speed = self.probe.subscribe(JointState, M.TOPIC_SPEED)
        self.spectra = self.probe.subscribe(PointCloud2, M.TOPIC_SPECTRUM)
        self.indicators = self.probe.subscribe(JointState, M.TOPIC_INDICATORS)
        self.diag = self.probe.subscribe(DiagnosticArray, M.TOPIC_DIAGNOSTICS)
        self.recorder = self._start(
            "bearing_sim_ros.nodes.recorder", {"output": str(self.bag), "discovery_period_s": 0.05}
        )
        # demodulation band around the housing resonance (~1.8 kHz), chosen by the monitor: there the
        # lubricant's damping shapes the envelope (the kurtogram's 5-10 kHz band sees the impacts' forcing,
        # which the grease hardly changes)
        self.monitor = self._start(
            "bearing_sim_ros.nodes.monitor", {"window_s": 1.0, "publish_rate_hz": 4.0, "band_mode": "resonance"}
        )
        self.sensor = self._start("bearing_sim_ros.nodes.sensor", SENSOR_PARAMS)

    def _start(self, module, params):
        p = NodeProcess(module, params, self.domain, self.tmp)
        self.procs.append(p)
        return p

    def logs(self) -> str:
        return "\n".join(f"--- {p.name}\n{p.log()[-3000:]}" for p in self.procs)

    def close(self):
        try:
            for p in self.procs:
                p.stop()
        finally:
            self.probe.close()

    # decoded views
    def decoded_batches(self):
        with self.probe.lock:
            items = list(self.batches)
        return [(t, M.batch_from_msg(m)) for t, m in items]

    def results_after(self, stamp_ns: int) -> list[dict]:
        """Monitor results whose analysed window ended after ``stamp_ns``."""
        with self.probe.lock:
            indicators = list(self.indicators)
        out = []
        for _, msg in indicators:
            stamp, v = M.stamp_ns(msg.header.stamp), M.indicators_from_msg(msg)
            if stamp <= stamp_ns:
                continue
            out.append(
                {
                    "stamp": stamp,
                    "bpfo_hz": v["bpfo_line_hz"],
                    "amplitude": v["bpfo_1x_amplitude"],
                    "zeta": v["damping_ratio"],
                    "zeta_std": v["damping_ratio_std"],
                }
            )
        return out

    def monitor_status(self):
        with self.probe.lock:
            items = list(self.diag)
        for _, arr in reversed(items):
            for st in arr.status:
                if "bearing_monitor" in st.name:
                    return M.level_of(st), st.message, {kv.key: kv.value for kv in st.values}
        return None


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> dict:
    """The whole sequence, once: {step: record dict, or the exception the step raised}."""
    p = Pipeline(tmp_path_factory.mktemp("ros_pipeline"))
    rec: dict = {}
    try:
        if not p.probe.wait_for(lambda: len(p.batches) >= 1, timeout=90):
            pytest.fail("no accel/batch within 90 s\n" + p.logs())
        for name, step in STEPS:
            try:
                rec[name] = step(p)
            except Exception as exc:  # recorded; the test of this step raises it
                rec[name] = exc
                print(f"step {name} failed: {exc!r}\n{p.logs()}")
        yield rec
    finally:
        p.close()


def record(run: dict, name: str) -> dict:
    r = run[name]
    if isinstance(r, BaseException):
        raise r
    return r


# ------------------------------------------------------------------------------------------------ the steps
def step_stream(pipe) -> dict:
    need = int(STREAM_S * FS / N_PER)
    assert pipe.probe.wait_for(lambda: len(pipe.batches) >= need, timeout=STREAM_S * 3 + 30), pipe.logs()
    return {"items": pipe.decoded_batches()[:need], "need": need}


def step_bpfo(pipe) -> dict:
    assert pipe.probe.wait_for(lambda: len(pipe.results_after(0)) >= 2, timeout=30), pipe.logs()
    with pipe.probe.lock:
        _, msg = pipe.spectra[-1]
    return {"spectrum": M.table_from_msg(msg), "result": pipe.results_after(0)[-1], "status": pipe.monitor_status()}


def _settled_results(pipe, after_ns: int, n: int = 3, timeout: float = 30.0) -> list[dict]:
    ok = pipe.probe.wait_for(lambda: len(pipe.results_after(after_ns)) >= n, timeout=timeout)
    assert ok, pipe.logs()
    return pipe.results_after(after_ns)[:n]


def step_grease(pipe) -> dict:
    before = pipe.results_after(0)[-3:]
    t_change = time.time_ns()
    (res,) = pipe.probe.set_parameters("bearing_sensor", {"grease": "LGEV2"})
    # windows that start after the change: end > change + window + one batch
    after = _settled_results(pipe, t_change + int(1.2e9), n=4) if res.successful else []
    return {"result": res, "before": before, "after": after}


def step_speed(pipe) -> dict:
    t_change = time.time_ns()
    (res,) = pipe.probe.set_parameters("bearing_sensor", {"speed_rpm": 1200.0})
    after = _settled_results(pipe, t_change + int(1.2e9), n=2) if res.successful else []
    with pipe.probe.lock:
        _, speed = pipe.speed[-1]
    return {"result": res, "after": after, "speed": speed}


def step_bad_values(pipe) -> dict:
    sp = pipe.probe.set_parameters
    out = {}
    for key, node, values in (
        ("load", "bearing_sensor", {"load_n": -5.0}),
        ("speed0", "bearing_sensor", {"speed_rpm": 0.0}),  # the range of the schema is (0, 20000]
        ("grease", "bearing_sensor", {"grease": "WD40"}),
        ("seed", "bearing_sensor", {"seed": 7}),
        ("atomic", "bearing_sensor", {"load_n": 100.0, "temperature_c": 500.0}),  # all or nothing
    ):
        (out[key],) = sp(node, values)
    out["load_after"] = pipe.probe.get_parameters("bearing_sensor", ["load_n"])
    (out["band"],) = sp("bearing_monitor", {"band_mode": "fixed", "band_low_hz": 5000.0, "band_high_hz": 3000.0})
    (out["window"],) = sp("bearing_monitor", {"window_s": 0.5})
    return out


def step_stop(pipe) -> dict:
    pipe.sensor.signal(signal.SIGINT)
    pipe.sensor.proc.wait(20)
    log = pipe.sensor.log()
    time.sleep(1.0)
    items = pipe.decoded_batches()
    stale = pipe.probe.wait_for(lambda: (pipe.monitor_status() or (0,))[0] == 3, timeout=10)
    pipe.recorder.signal(signal.SIGINT)
    code = pipe.recorder.proc.wait(20)
    return {
        "sensor_log": log,
        "items": items,
        "stale": stale,
        "recorder_code": code,
        "recorder_log": pipe.recorder.log(),
        "bag": pipe.bag,
    }


STEPS = [
    ("stream", step_stream),
    ("bpfo", step_bpfo),
    ("grease", step_grease),
    ("speed", step_speed),
    ("bad_values", step_bad_values),
    ("stop", step_stop),
]


# ------------------------------------------------------------------------------------------------ the tests
def test_stream_complete_exact_stamps_and_rate(run):
    r = record(run, "stream")
    items, need = r["items"], r["need"]
    idx = np.array([b.first_index for _, b in items])
    assert idx[0] == 0  # the sensor waited for its subscribers: nothing missed from sample 0
    assert np.all(np.diff(idx) == N_PER), "gap or duplicate in the sample index"
    assert all(b.n == N_PER and b.sample_rate_hz == FS for _, b in items)
    stamps = np.array([b.stamp_ns for _, b in items])
    start = stamps[0]
    expected = start + np.round(idx * 1e9 / FS).astype(np.int64)
    np.testing.assert_array_equal(stamps, expected)  # exact start + n / fs
    recv = np.array([t for t, _ in items], dtype=np.float64)
    rate = (idx[-1] - idx[0]) / ((recv[-1] - recv[0]) * 1e-9)
    print(f"received {need * N_PER} samples in {need} messages; rate {rate:.1f} Hz ({(rate / FS - 1) * 100:+.3f} %)")
    assert abs(rate / FS - 1) < 0.005
    # each batch is published once its last sample's time has passed, and soon after
    lag = (recv - np.array([b.last_stamp_ns for _, b in items])) * 1e-9
    assert lag.min() > -0.002 and np.median(lag) < 0.1, (lag.min(), np.median(lag))


def test_monitor_sees_bpfo_line(run):
    r = record(run, "bpfo")
    stamp, rows = r["spectrum"]
    f, s = rows["frequency_hz"], rows["amplitude"]
    df = f[1] - f[0]
    sel = (f > 20) & (f < 1.5 * BPFO_1800)
    peak = f[sel][np.argmax(s[sel])]
    k = int(round(BPFO_1800 / df))
    print(
        f"envelope spectrum: {len(f)} bins, df {df:.3f} Hz, peak {peak:.2f} Hz (BPFO {BPFO_1800:.2f} Hz), "
        f"line/median {s[k - 1 : k + 2].max() / np.median(s[sel]):.0f}"
    )
    assert abs(peak - BPFO_1800) <= max(2 * df, 0.01 * BPFO_1800)
    assert abs(r["result"]["bpfo_hz"] - BPFO_1800) < 0.01 * BPFO_1800
    level, message, values = r["status"]
    assert values["decision"] == "outer_race", (level, message)
    assert level in (1, 2)
    assert int(values["lost_samples"]) == 0


def test_grease_change_raises_damping_lowers_line(run):
    r = record(run, "grease")
    assert r["result"].successful, r["result"].reason
    before, after = r["before"], r["after"]
    a0, a1 = np.mean([x["amplitude"] for x in before]), np.mean([x["amplitude"] for x in after])
    # a window may have no usable damping fit (NaN row): average the estimates there are
    assert np.isfinite([x["zeta"] for x in before]).any() and np.isfinite([x["zeta"] for x in after]).any()
    z0, z1 = np.nanmean([x["zeta"] for x in before]), np.nanmean([x["zeta"] for x in after])
    s0 = np.nanmean([x["zeta_std"] for x in before])
    print(f"LGHP2 -> LGEV2: BPFO line {a0:.4g} -> {a1:.4g}, zeta {z0:.4f} (+/- {s0:.4f}) -> {z1:.4f}")
    assert z1 > z0
    assert a1 < a0


def test_speed_change_moves_fault_frequency(run):
    r = record(run, "speed")
    assert r["result"].successful, r["result"].reason
    after = r["after"]
    print(f"1800 -> 1200 r/min: monitor BPFO {after[-1]['bpfo_hz']:.2f} Hz (expected {BPFO_1200:.2f})")
    assert abs(after[-1]["bpfo_hz"] - BPFO_1200) < 0.01 * BPFO_1200
    assert abs(M.speed_from_msg(r["speed"]) - 20.0) < 1e-9


def test_bad_values_refused_with_reason(run):
    r = record(run, "bad_values")
    assert not r["load"].successful and "load_n" in r["load"].reason
    assert not r["speed0"].successful and "speed_rpm" in r["speed0"].reason and "range" in r["speed0"].reason
    assert not r["grease"].successful and "LGEV2" in r["grease"].reason
    assert not r["seed"].successful and "restart" in r["seed"].reason
    print("refused:", r["seed"].reason)
    assert not r["atomic"].successful and "temperature_c" in r["atomic"].reason
    assert r["load_after"] == [42.6]
    assert not r["band"].successful and "band_high_hz" in r["band"].reason
    assert r["window"].successful, r["window"].reason


def test_sigint_stops_cleanly_monitor_stale_bag_complete(run):
    r = record(run, "stop")
    m = re.search(r"published (\d+) samples in (\d+) messages", r["sensor_log"])
    assert m, r["sensor_log"]
    published_samples, published_msgs = int(m.group(1)), int(m.group(2))
    items = r["items"]
    print(
        f"sensor published {published_samples} samples / {published_msgs} messages; "
        f"probe received {sum(b.n for _, b in items)} / {len(items)}"
    )
    assert sum(b.n for _, b in items) == published_samples
    assert r["stale"]  # STALE once the stream has stopped
    # SIGINT to the recorder: a complete, readable bag
    assert r["recorder_code"] == 0, r["recorder_log"]
    bag = r["bag"]
    assert (bag / "metadata.yaml").is_file()
    from rosbags.highlevel import AnyReader

    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        n_samples, first = 0, []
        for c, _t, raw in reader.messages(connections=[c for c in reader.connections if c.topic == "/accel/batch"]):
            b = M.batch_from_msg(reader.deserialize(raw, c.msgtype))
            n_samples += b.n
            first.append(b.first_index)
    print("bag topics:", counts)
    assert counts["/accel/batch"] == published_msgs and n_samples == published_samples
    assert first == sorted(first) and first[0] == 0
    assert counts.get("/speed", 0) >= published_msgs - 5  # subscribed in the same discovery pass, usually
    from bearing_sim_ros.io.rosbag import read_acceleration_mcap

    accel, fs, _meta = read_acceleration_mcap(bag)
    assert fs == FS and accel.size == published_samples
