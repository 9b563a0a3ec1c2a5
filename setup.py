from glob import glob

from setuptools import find_packages, setup

package_name = "bearing_sim_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "bench"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    # ROS wheels stay out of install_requires so that colcon builds on a full ROS install do not pull them.
    install_requires=[
        "numpy>=1.26",
        "scipy>=1.11",
        "numba>=0.59",
        "pyyaml>=6.0",
        "matplotlib>=3.8",
        "tqdm>=4.66",
        "mcap>=1.1",
        "mcap-ros2-support>=0.5",
    ],
    extras_require={"test": ["pytest>=8.0", "rosbags>=0.10"]},
    zip_safe=True,
    maintainer="bearing_sim_ros maintainers",
    maintainer_email="bearing-sim@example.org",
    description="Virtual defective-bearing vibration sensor for ROS 2 with a condition-monitoring companion.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "bearing-sim = bearing_sim_ros.cli.main:main",
            "bearing_sensor = bearing_sim_ros.nodes.sensor:main",
            "bearing_monitor = bearing_sim_ros.nodes.monitor:main",
            "bearing_recorder = bearing_sim_ros.nodes.recorder:main",
            "bearing_param = bearing_sim_ros.nodes.param_tool:main",
        ],
    },
)
