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
