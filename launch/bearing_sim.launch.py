"""Launch the virtual bearing sensor, its condition monitor and (optionally) the recorder.

    ros2 launch bearing_sim_ros bearing_sim.launch.py [namespace:=line1/bearing3] [record:=true]
        [bag:=/data/run1] [sensor_params:=/path/sensor.yaml] [monitor_params:=/path/monitor.yaml]

The shipped parameter files are keyed ``/**:`` (any node, any namespace), so an edited copy applies under any
``namespace:=`` too. With ``record:=true`` the sensor waits for its two accel/batch subscribers (monitor and
recorder, ``wait_for_subscribers: 2``) before it streams, so the bag starts at sample index 0.

Needs a full ROS 2 install (``launch`` / ``launch_ros`` are not on PyPI). Without it, run
``python -m bearing_sim_ros.nodes.run_all`` (sensor + monitor as two processes).
"""

import os

try:
    from launch.actions import DeclareLaunchArgument
    from launch.conditions import IfCondition, UnlessCondition
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    from launch import LaunchDescription
except ImportError as exc:  # pragma: no cover - launch is not installable from PyPI
    if (exc.name or "").split(".")[0] not in ("launch", "launch_ros"):
        raise  # another module is missing (e.g. a dependency of launch): let it say its own name
    raise ImportError(
        f"bearing_sim.launch.py needs ROS 2 'launch' and 'launch_ros' (a full ROS 2 install; "
        f"{exc.name!r} is missing); without them run: python -m bearing_sim_ros.nodes.run_all"
    ) from exc
from ament_index_python.packages import get_package_share_directory

#: accel/batch subscribers the sensor waits for with record:=true: the monitor and the recorder.
RECORD_SUBSCRIBERS = 2


def generate_launch_description():
    share = get_package_share_directory("bearing_sim_ros")
    namespace = LaunchConfiguration("namespace")
    record = LaunchConfiguration("record")
    sensor_params = LaunchConfiguration("sensor_params")

    def sensor(condition, extra):
        return Node(
            package="bearing_sim_ros",
            executable="bearing_sensor",
            name="bearing_sensor",
            namespace=namespace,
            parameters=[sensor_params] + extra,
            output="screen",
            condition=condition,
        )

    return LaunchDescription(
        [
            DeclareLaunchArgument("namespace", default_value="", description="Namespace of all three nodes"),
            DeclareLaunchArgument(
                "sensor_params",
                default_value=os.path.join(share, "config", "sensor.yaml"),
                description="Parameters file of bearing_sensor",
            ),
            DeclareLaunchArgument(
                "monitor_params",
                default_value=os.path.join(share, "config", "monitor.yaml"),
                description="Parameters file of bearing_monitor",
            ),
            DeclareLaunchArgument(
                "record",
                default_value="false",
                description="Also start bearing_recorder (the sensor then waits for it, so the bag starts at sample 0)",
            ),
            DeclareLaunchArgument(
                "bag", default_value="", description="Bag directory of the recorder (empty: bearing_bag_<date>_<time>)"
            ),
            # with record:=true the sensor starts streaming once monitor and recorder subscribe (wait_timeout_s
            # from the parameters file bounds the wait); without it, the parameters file decides
            sensor(IfCondition(record), [{"wait_for_subscribers": RECORD_SUBSCRIBERS}]),
            sensor(UnlessCondition(record), []),
            Node(
                package="bearing_sim_ros",
                executable="bearing_monitor",
                name="bearing_monitor",
                namespace=namespace,
                parameters=[LaunchConfiguration("monitor_params")],
                output="screen",
            ),
            Node(
                package="bearing_sim_ros",
                executable="bearing_recorder",
                name="bearing_recorder",
                namespace=namespace,
                parameters=[{"output": LaunchConfiguration("bag")}],
                output="screen",
                condition=IfCondition(record),
            ),
        ]
    )
