"""Launch a fleet of virtual bearings in one node (``bearing_fleet``) and a condition monitor per bearing.

    ros2 launch bearing_sim_ros bearing_fleet.launch.py [bearings:=de,fe] [namespace:=line1]
        [fleet_params:=/path/fleet.yaml] [monitor_params:=/path/monitor.yaml] [monitors:=true]

The fleet node ``bearing_fleet`` runs in ``namespace`` and publishes ``<name>/accel/batch`` and
``<name>/speed`` per bearing; each bearing's ``bearing_monitor`` runs in the namespace ``<namespace>/<name>``,
so it subscribes to that bearing's topics with no remapping, and its /diagnostics status is named and
hardware_id'd after that namespace (``bearing_sim/line1/de``, the same hardware_id as the fleet's status of
that bearing). ``bearings:=`` (empty: the one in ``fleet_params``) chooses the bearings; each monitor takes its
bearing preset (``bearing``) from ``<name>.bearing`` in ``fleet_params`` when it is set there, else the monitor
file's. ``monitors:=false`` starts the fleet alone.

Needs a full ROS 2 install (``launch`` / ``launch_ros`` are not on PyPI).
"""

import os

try:
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    from launch import LaunchDescription
except ImportError as exc:  # pragma: no cover - launch is not installable from PyPI
    if (exc.name or "").split(".")[0] not in ("launch", "launch_ros"):
        raise
    raise ImportError(
        f"bearing_fleet.launch.py needs ROS 2 'launch' and 'launch_ros' (a full ROS 2 install; {exc.name!r} is missing)"
    ) from exc
from ament_index_python.packages import get_package_share_directory


def _flat(tree, prefix=""):
    """A parameters file's nested ``ros__parameters`` as {dotted name: value}."""
    out = {}
    for key, value in (tree or {}).items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flat(value, name + "."))
        else:
            out[name] = value
    return out


def _file_params(path):
    """Every ``ros__parameters`` of a parameters file, flattened (later node keys win); {} if unreadable."""
    import yaml

    try:
        with open(path) as f:
            doc = yaml.safe_load(f) or {}
    except (OSError, yaml.YAMLError):
        return {}
    out = {}
    for section in doc.values():
        if isinstance(section, dict):
            out.update(_flat(section.get("ros__parameters")))
    return out


def _nodes(context):
    fleet_params = LaunchConfiguration("fleet_params").perform(context)
    monitor_params = LaunchConfiguration("monitor_params").perform(context)
    namespace = LaunchConfiguration("namespace").perform(context).strip("/")
    given = LaunchConfiguration("bearings").perform(context).strip()
    from_file = _file_params(fleet_params)
    text = given or str(from_file.get("bearings", "de,fe"))
    names = [n.strip() for n in text.split(",") if n.strip()]
    extra = [{"bearings": ",".join(names)}] if given else []
    nodes = [
        Node(
            package="bearing_sim_ros",
            executable="bearing_fleet",
            name="bearing_fleet",
            namespace=namespace,
            parameters=[fleet_params, *extra],
            output="screen",
        )
    ]
    if LaunchConfiguration("monitors").perform(context).lower() in ("true", "1", "yes", "on"):
        for name in names:
            preset = from_file.get(f"{name}.bearing")
            nodes.append(
                Node(
                    package="bearing_sim_ros",
                    executable="bearing_monitor",
                    name="bearing_monitor",
                    namespace=f"{namespace}/{name}" if namespace else name,
                    parameters=[monitor_params, *([{"bearing": str(preset)}] if preset is not None else [])],
                    output="screen",
                )
            )
    return nodes


def generate_launch_description():
    share = get_package_share_directory("bearing_sim_ros")
    return LaunchDescription(
        [
            DeclareLaunchArgument(
                "bearings", default_value="", description="Bearing names, comma-separated (empty: from fleet_params)"
            ),
            DeclareLaunchArgument("namespace", default_value="", description="Namespace of the fleet node"),
            DeclareLaunchArgument(
                "fleet_params",
                default_value=os.path.join(share, "config", "fleet.yaml"),
                description="Parameters file of bearing_fleet",
            ),
            DeclareLaunchArgument(
                "monitor_params",
                default_value=os.path.join(share, "config", "monitor.yaml"),
                description="Parameters file of every bearing_monitor",
            ),
            DeclareLaunchArgument("monitors", default_value="true", description="Start a bearing_monitor per bearing"),
            OpaqueFunction(function=_nodes),
        ]
    )
