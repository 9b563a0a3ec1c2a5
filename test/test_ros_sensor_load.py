"""The sensor under load, started with the real ``ros2 run`` (issue 11 items 3 and 5). No timing assertions:
requests and samples are counted, the lag is read from the stream's own stamps.

* every ``set_parameters`` request of a 200 requests/s burst for 10 s is answered (and the last value
  holds);
* after the process is stopped (SIGSTOP) for 3 s the stream skips ahead instead of staying behind: a marked
  gap in the sample index, counted in ``/diagnostics`` and in the sensor's summary, and the batch after the
  gap is on the wall clock of the resume (by its stamps).
"""

from __future__ import annotations

import os
import re
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import Probe, pick_domain_id  # noqa: E402

from bearing_sim_ros.nodes import messages as M  # noqa: E402

pytestmark = [pytest.mark.ros]
DOM = int(os.environ.get("BEARING_TEST_DOMAIN", pick_domain_id())) + 1
FS = 20000.0
N_PER = 1000
MAX_LAG_S = 1.0


def _start_sensor(ws, name: str, *params: str):
    proc = ws.start(
        [
            "ros2",
            "run",
            "bearing_sim_ros",
            "bearing_sensor",
            "--ros-args",
            "-p",
            f"sample_rate_hz:={FS}",
            "-p",
            f"samples_per_message:={N_PER}",
            "-p",
            f"max_lag_s:={MAX_LAG_S}",
            *params,
        ],
        DOM,
        name=name,
    )
    if not proc.wait_for(r"simulator ready", timeout=120):
        proc.stop()
        pytest.fail("the sensor did not start:\n" + proc.log()[-3000:])
    return proc


def test_parameter_burst_every_request_answered(ros2_ws):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from rclpy.qos import qos_profile_parameters

    # realtime:=false: the stream thread never idles, as in a sensor that cannot keep up (CPU-starved); the
    # parameter service must still answer every request
    sensor = _start_sensor(ros2_ws, "burst_sensor", "-p", "realtime:=false")
    probe = Probe(DOM, name="burst_probe")
    try:
        # the client's response queue as deep as the node's request queue (qos_profile_parameters, depth
        # 1000; the default client depth is 10): answers the probe is slow to take are not overwritten
        client = probe.node.create_client(
            SetParameters, "/bearing_sensor/set_parameters", qos_profile=qos_profile_parameters
        )
        assert client.wait_for_service(timeout_sec=60), sensor.log()[-3000:]
        # 10 s at 200/s, as in issue 11: a node that serves ~60/s overflows the service queue (depth 1000)
        rate, seconds = 200.0, 10.0
        n = int(rate * seconds)
        values = [20.0 + (i % 50) for i in range(n)]
        futures = []
        t0 = time.monotonic()
        for i, value in enumerate(values):
            req = SetParameters.Request(parameters=[Parameter("load_n", value=value).to_parameter_msg()])
            futures.append(client.call_async(req))
            pause = t0 + (i + 1) / rate - time.monotonic()  # pacing of the burst, not a measurement
            if pause > 0:
                time.sleep(pause)
        probe.wait_for(lambda: all(f.done() for f in futures), timeout=60)
        answered = [f for f in futures if f.done() and f.result() is not None]
        print(f"{len(answered)} of {n} requests answered")
        if len(answered) != n:
            code = sensor.stop()
            print(sensor.log()[-500:])
        assert len(answered) == n
        assert all(f.result().results[0].successful for f in answered)
        assert probe.get_parameters("bearing_sensor", ["load_n"]) == [values[-1]]
        assert sensor.alive()
    finally:
        probe.close()
        code = sensor.stop()
    assert code == 0, sensor.log()[-3000:]
    m = re.search(r"(\d+) parameter changes applied at (\d+) batch boundaries", sensor.log())
    assert m, sensor.log()[-3000:]
    print(m.group(0))
    assert int(m.group(1)) == n  # every request changed load_n (consecutive values differ)


def test_stopped_for_3_s_skips_ahead_marked_counted_and_caught_up(ros2_ws):

    probe = Probe(DOM, name="lag_probe")
    try:
        _skip_ahead(ros2_ws, probe)
    finally:
        probe.close()


def _skip_ahead(ros2_ws, probe) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import PointCloud2

    reliable = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
    batches = probe.subscribe(PointCloud2, M.TOPIC_BATCH, qos=reliable)
    diags = probe.subscribe(DiagnosticArray, M.TOPIC_DIAGNOSTICS)
    sensor = _start_sensor(ros2_ws, "lag_sensor", "-p", "wait_for_subscribers:=1")
    try:
        assert probe.wait_for(lambda: len(batches) >= 20, timeout=120), sensor.log()[-3000:]
        sensor.signal(signal.SIGSTOP)  # ros2 run and the node: no CPU at all for 3 s
        time.sleep(3.0)
        t_resume = time.time_ns()
        sensor.signal(signal.SIGCONT)
        with probe.lock:
            n_before = len(batches)
        assert probe.wait_for(lambda: len(batches) >= n_before + 20, timeout=120), sensor.log()[-3000:]

        def skip_status():
            with probe.lock:
                items = list(diags)
            for _, arr in items:
                for st in arr.status:
                    values = {kv.key: kv.value for kv in st.values}
                    if "bearing_sensor" in st.name and int(values.get("skips", 0)) >= 1:
                        return M.level_of(st), st.message, values
            return None

        assert probe.wait_for(lambda: skip_status() is not None, timeout=30), sensor.log()[-3000:]
        level, message, values = skip_status()
        print("diagnostics:", level, message, {k: values[k] for k in ("skips", "samples_skipped", "last_lag_s")})
        assert level == 1 and "behind" in message
    finally:
        code = sensor.stop()
    log = sensor.log()
    assert code == 0, log[-3000:]
    m = re.search(r"published (\d+) samples in (\d+) messages \((\d+) late, (\d+) skips, (\d+) samples skipped", log)
    assert m, log[-3000:]
    published, skips, skipped = int(m.group(1)), int(m.group(4)), int(m.group(5))
    assert probe.wait_for(lambda: sum(M.batch_from_msg(b).n for _, b in batches) >= published, timeout=30)
    decoded = [M.batch_from_msg(b) for _, b in batches]
    idx = np.array([b.first_index for b in decoded])
    steps = np.diff(idx)
    assert np.all(steps >= N_PER), "a duplicate or a step back in the sample index"
    gaps = steps - N_PER
    print(
        f"published {published} samples, {skips} skips, {skipped} skipped; gaps in the index: {gaps[gaps > 0].tolist()}"
    )
    # every skip is a marked gap in the index, and the gaps are exactly what the sensor counted
    assert int(np.count_nonzero(gaps)) == skips >= 1
    assert int(gaps.sum()) == skipped
    assert int(values["samples_skipped"]) <= skipped
    # the gap over the stop covers the 3 s less one batch each side (a lower bound, whatever the load)
    assert gaps.max() >= 3.0 * FS - 2 * N_PER
    # the first batch after that gap is on the wall clock of the resume (by its stamps): caught up, not
    # late by the 3 s
    landing = decoded[int(np.argmax(gaps)) + 1]
    assert landing.last_stamp_ns >= t_resume - int(MAX_LAG_S * 1e9)
