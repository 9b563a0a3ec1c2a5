"""MonitorNode is an ordinary module-level rclpy node: parameters validated in the on-set callback, applied in the
post-set callback (built in this process, in a context of its own; no DDS traffic is needed)."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy")

import rclpy  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from bearing_sim_ros.model.config import ConfigError  # noqa: E402
from bearing_sim_ros.nodes import monitor  # noqa: E402


@pytest.fixture()
def context():
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=67)
    try:
        yield ctx
    finally:
        rclpy.shutdown(context=ctx)


def test_monitor_node_is_a_module_level_node_class():
    assert issubclass(monitor.MonitorNode, Node)
    assert monitor.MonitorNode.__qualname__ == "MonitorNode"
    assert monitor.MonitorNode.__module__ == "bearing_sim_ros.nodes.monitor"


def test_on_set_validates_post_set_applies(context):
    node = monitor.MonitorNode(context=context)
    try:
        assert node.get_fully_qualified_name() == "/bearing_monitor"
        assert node.hardware_id == "bearing_sim" and node.status_name == "/bearing_monitor: bearing 6204"
        # the on-set callback alone only validates: nothing changes
        on_set = node.validate_parameters
        assert on_set in node._on_set_parameters_callbacks
        assert on_set([Parameter("window_s", value=2.0)]).successful
        assert node.p["window_s"] == 1.0
        bad = on_set([Parameter("warn_snr_db", value=20.0)])  # above error_snr_db 12
        assert not bad.successful and "warn_snr_db" in bad.reason
        # a set through the node: validated, then applied by the post-set callback
        (r,) = node.set_parameters([Parameter("window_s", value=2.0)])
        assert r.successful, r.reason
        assert node.p["window_s"] == 2.0 and node.get_parameter("window_s").value == 2.0
        (r,) = node.set_parameters([Parameter("band_mode", value="fixed")])  # band 0..0 Hz
        assert not r.successful and "band_high_hz" in r.reason
        assert node.p["band_mode"] == "kurtogram" and node.get_parameter("band_mode").value == "kurtogram"
        (r,) = node.set_parameters([Parameter("publish_rate_hz", value=5.0)])
        assert not r.successful and "restart" in r.reason
        (r,) = node.set_parameters([Parameter("max_data_age_s", value=30.0)])
        assert r.successful and node.p["max_data_age_s"] == 30.0
    finally:
        node.destroy_node()


def test_namespace_gives_distinct_status_name_and_hardware_id(context):
    node = monitor.MonitorNode(context=context, namespace="/line1/b3")
    try:
        assert node.status_name == "/line1/b3/bearing_monitor: bearing 6204"
        assert node.hardware_id == "bearing_sim/line1/b3"
    finally:
        node.destroy_node()
    assert monitor.default_hardware_id("/") == "bearing_sim"


def test_cross_checks_raise_config_error():
    p = {s.name: s.default for s in monitor.NODE_PARAMS}
    monitor.check_cross(p, 20000.0)
    with pytest.raises(ConfigError, match="window_s"):
        monitor.check_cross({**p, "window_s": 0.05}, 2000.0)  # 100 samples
    with pytest.raises(ConfigError, match="Nyquist"):
        monitor.check_cross({**p, "band_mode": "fixed", "band_low_hz": 100.0, "band_high_hz": 12000.0}, 20000.0)


def _batch(n=100, fs=1000.0, first=5):
    import numpy as np

    from bearing_sim_ros.nodes import messages as M

    return M.batch_msg(np.linspace(-1, 1, n), first, fs, 1_000_000_000, "f")


def test_batch_validation_names_what_is_wrong():
    import numpy as np
    from sensor_msgs.msg import PointField

    from bearing_sim_ros.nodes import messages as M

    b = M.batch_from_msg(_batch())
    assert (b.first_index, b.sample_rate_hz, b.n) == (5, 1000.0, 100)

    def rows_changed(field, value):
        def change(msg):
            rows = np.frombuffer(bytes(msg.data), dtype=M.BATCH_DTYPE).copy()
            rows[field] = value(rows[field])
            msg.data = rows.tobytes()

        return change

    def field_replaced(k, **kw):
        def change(msg):
            f = msg.fields[k]
            args = {"name": f.name, "offset": f.offset, "datatype": f.datatype, "count": f.count}
            args.update(kw)
            msg.fields = [PointField(**args) if i == k else g for i, g in enumerate(msg.fields)]

        return change

    def nan_at_3(a):
        a = a.copy()
        a[3] = np.nan
        return a

    cases = {
        "no field 't'": lambda m: setattr(m, "fields", [f for f in m.fields if f.name != "t"]),
        "needs 4800": lambda m: setattr(m, "width", 200),  # data shorter than width says
        "unknown PointField datatype 9": field_replaced(0, datatype=9),
        "not increasing": rows_changed("t", lambda t: 0.0 * t),  # all t equal
        "not a whole number": rows_changed("index", lambda i: i + 0.5),
        "non-finite": rows_changed("accel_z", nan_at_3),
        "count 2": field_replaced(2, count=2),
        "outside point_step": lambda m: setattr(m, "point_step", 16),
    }
    for text, change in cases.items():
        msg = _batch()
        change(msg)
        with pytest.raises(M.MessageError, match=text):
            M.batch_from_msg(msg)
    assert issubclass(M.MessageError, ValueError)


def test_speed_validation():
    import math

    from sensor_msgs.msg import JointState

    from bearing_sim_ros.nodes import messages as M

    assert M.shaft_hz_from_msg(M.speed_msg(25.0, 0)) == pytest.approx(25.0)
    assert M.shaft_hz_from_msg(M.speed_msg(-25.0, 0)) == pytest.approx(25.0)  # direction dropped
    for msg, text in (
        (JointState(name=["motor"], velocity=[1.0]), "'shaft'"),
        (JointState(name=["shaft"], velocity=[]), "velocity has 0"),
        (JointState(name=["shaft"], velocity=[math.nan]), "nan"),
    ):
        with pytest.raises(M.MessageError, match=text):
            M.shaft_hz_from_msg(msg)


def test_indicators_message_round_trip():
    import math

    from bearing_sim_ros.nodes import messages as M

    values = dict.fromkeys(M.indicator_names(2), 1.5)
    values["damping_ratio"] = math.nan
    msg = M.indicators_msg(values, 2_000_000_001, "f")
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (2, 1)
    assert list(msg.name) == M.indicator_names(2) and not msg.velocity and not msg.effort
    back = M.indicators_from_msg(msg)
    assert list(back) == list(values) and back["bpfo_2x_amplitude"] == 1.5 and math.isnan(back["damping_ratio"])
    assert "bpfo_3x_amplitude" not in back and "decision_outer_race" in back
