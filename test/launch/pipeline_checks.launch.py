"""launch_testing checks of ``bearing_sim.launch.py``, run by ``launch_test`` as ROS packages run theirs.

    BEARING_LAUNCH_TEST_BAG=/tmp/run1 launch_test test/launch/pipeline_checks.launch.py   (sourced workspace)

``test/test_launch_testing.py`` runs this with the real ``launch_test`` command in a colcon-built workspace. It
includes the installed launch file with a namespace, the recorder on, and a parameters file, then, while the
nodes run: the sensor streams contiguous batches in the namespace, the monitor publishes its indicators there,
the recorder records; after Ctrl-C (launch_testing's shutdown): every process exited with code 0 and the bag
starts at sample index 0 with no gap.
"""

import os
import time
import unittest

import launch_testing
import launch_testing.actions
import launch_testing.asserts
import pytest
from ament_index_python.packages import get_package_share_directory
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource

import launch

NAMESPACE = "lt/b1"
BAG = os.environ.get("BEARING_LAUNCH_TEST_BAG", "/tmp/bearing_launch_test_bag")


@pytest.mark.launch_test
def generate_test_description():
    share = get_package_share_directory("bearing_sim_ros")
    include = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(os.path.join(share, "launch", "bearing_sim.launch.py")),
        launch_arguments={"namespace": NAMESPACE, "record": "true", "bag": BAG}.items(),
    )
    return launch.LaunchDescription([include, launch_testing.actions.ReadyToTest()]), {"bag": BAG}


class TestRunningPipeline(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        import rclpy

        rclpy.init()
        cls.node = rclpy.create_node("launch_test_probe")

    @classmethod
    def tearDownClass(cls):
        import rclpy

        cls.node.destroy_node()
        rclpy.shutdown()

    def _collect(self, msg_type, topic, count, timeout, qos=10):
        import rclpy

        got = []
        sub = self.node.create_subscription(msg_type, topic, got.append, qos)
        try:
            deadline = time.monotonic() + timeout
            while len(got) < count and time.monotonic() < deadline:
                rclpy.spin_once(self.node, timeout_sec=0.1)
        finally:
            self.node.destroy_subscription(sub)
        return got

    def test_sensor_streams_contiguous_batches_in_the_namespace(self, proc_output):
        from sensor_msgs.msg import PointCloud2

        from bearing_sim_ros.nodes import messages as M

        batches = [
            M.batch_from_msg(m)
            for m in self._collect(PointCloud2, f"/{NAMESPACE}/{M.TOPIC_BATCH}", 30, timeout=120.0, qos=100)
        ]
        self.assertGreaterEqual(len(batches), 30)
        for a, b in zip(batches, batches[1:], strict=False):
            self.assertEqual(b.first_index, a.first_index + a.n, "batches are not contiguous")
        self.assertEqual(batches[0].sample_rate_hz, 20000.0)

    def test_monitor_reports_on_diagnostics_with_its_namespace(self, proc_output):
        from diagnostic_msgs.msg import DiagnosticArray

        deadline = time.monotonic() + 60.0
        names = set()
        while time.monotonic() < deadline and not any("bearing_monitor" in n for n in names):
            for arr in self._collect(DiagnosticArray, "/diagnostics", 1, timeout=5.0):
                names.update(st.name for st in arr.status)
        monitor = [n for n in names if "bearing_monitor" in n]
        self.assertTrue(monitor, f"no monitor status among {names}")
        self.assertTrue(all(n.startswith(f"/{NAMESPACE}/bearing_monitor") for n in monitor), monitor)


@launch_testing.post_shutdown_test()
class TestAfterShutdown(unittest.TestCase):
    def test_every_process_exited_cleanly(self, proc_info):
        launch_testing.asserts.assertExitCodes(proc_info)

    def test_bag_starts_at_sample_zero_without_gaps(self, proc_info, bag):
        from bearing_sim_ros.io.rosbag import read_acceleration_mcap

        accel, fs, meta = read_acceleration_mcap(bag)
        self.assertEqual(meta["first_index"], 0)
        self.assertEqual(meta["missing_samples"], 0)
        self.assertGreater(accel.size, 0)
