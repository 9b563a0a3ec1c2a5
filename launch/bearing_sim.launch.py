"""Launch the virtual bearing sensor, its condition monitor and (optionally) the recorder.

    ros2 launch bearing_sim_ros bearing_sim.launch.py [namespace:=line1/bearing3] [record:=true]
        [bag:=/data/run1] [sensor_params:=/path/sensor.yaml] [monitor_params:=/path/monitor.yaml]

Needs a full ROS 2 install (``launch`` / ``launch_ros`` are not on PyPI). Without it, run
``python -m bearing_sim_ros.nodes.run_all`` (sensor + monitor as two processes).
"""

import os

try:
    from ament_index_python.packages import get_package_share_directory
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument
    from launch.conditions import IfCondition
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node
except ImportError as exc:  # pragma: no cover - launch is not installable from PyPI
    raise ImportError(
        "bearing_sim.launch.py needs ROS 2 'launch' and 'launch_ros' (a full ROS 2 install); "
        "without them run: python -m bearing_sim_ros.nodes.run_all") from exc


def generate_launch_description():
    share = get_package_share_directory("bearing_sim_ros")
    namespace = LaunchConfiguration("namespace")
    record = LaunchConfiguration("record")
    return LaunchDescription([
        DeclareLaunchArgument("namespace", default_value="", description="Namespace of all three nodes"),
        DeclareLaunchArgument("sensor_params", default_value=os.path.join(share, "config", "sensor.yaml"),
                              description="Parameters file of bearing_sensor"),
        DeclareLaunchArgument("monitor_params", default_value=os.path.join(share, "config", "monitor.yaml"),
                              description="Parameters file of bearing_monitor"),
        DeclareLaunchArgument("record", default_value="false", description="Also start bearing_recorder"),
        DeclareLaunchArgument("bag", default_value="", description="Bag directory of the recorder "
                              "(empty: bearing_bag_<date>_<time>)"),
        Node(package="bearing_sim_ros", executable="bearing_sensor", name="bearing_sensor",
             namespace=namespace, parameters=[LaunchConfiguration("sensor_params")], output="screen"),
        Node(package="bearing_sim_ros", executable="bearing_monitor", name="bearing_monitor",
             namespace=namespace, parameters=[LaunchConfiguration("monitor_params")], output="screen"),
        Node(package="bearing_sim_ros", executable="bearing_recorder", name="bearing_recorder",
             namespace=namespace, parameters=[{"output": LaunchConfiguration("bag")}], output="screen",
             condition=IfCondition(record)),
    ])
