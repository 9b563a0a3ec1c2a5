from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

package_name = "bearing_sim_ros"
HERE = Path(__file__).resolve().parent


def _requirements() -> list[str]:
    """The requirement lines of requirements.txt (comments and blank lines dropped)."""
    lines = (HERE / "requirements.txt").read_text().splitlines()
    return [r for r in (line.split("#", 1)[0].strip() for line in lines) if r]


setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "bench"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        *[
            ("share/" + package_name + "/config/" + sub, glob(f"config/{sub}/*.yaml"))
            for sub in ("datasets", "scenarios", "profiles")
        ],
    ],
    # ROS wheels stay out of install_requires so that colcon builds on a full ROS install do not pull them.
    # One list of the library's dependencies: requirements.txt (also what `pip install -r` reads on a full ROS
    # install, where colcon builds the package itself).
    install_requires=_requirements(),
    extras_require={"test": ["pytest>=8.0,<9", "rosbags>=0.10"]},
    zip_safe=True,
    maintainer="bearing_sim_ros maintainers",
    maintainer_email="bearing-sim@example.org",
    description="Virtual defective-bearing vibration sensor for ROS 2 with a condition-monitoring companion.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "bearing-sim = bearing_sim_ros.cli.main:main",
            "bearing_sensor = bearing_sim_ros.nodes.sensor:main",
            "bearing_fleet = bearing_sim_ros.nodes.fleet:main",
            "bearing_monitor = bearing_sim_ros.nodes.monitor:main",
            "bearing_recorder = bearing_sim_ros.nodes.recorder:main",
            "bearing_param = bearing_sim_ros.nodes.param_tool:main",
        ],
    },
)
