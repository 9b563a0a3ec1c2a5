"""Shared test fixtures: ``shared_data`` (the directory of the real CWRU / MFPT recordings, skipping when it is
absent) and ``ros2_ws`` (this package colcon-built into a scratch workspace for the real ros2 CLI)."""

from __future__ import annotations

import os
from pathlib import Path

# One BLAS thread per process: the suite runs two pytest-xdist workers on a 2-core machine, and OpenBLAS's
# spinning threads made the discrepancy features of a 1 s record cost 0.77 s CPU instead of 0.053 s
# (identical values). The environment variable reaches the subprocesses (CLI runs, ROS nodes); threadpoolctl
# limits the pools of this process, which pytest's plugins may have loaded already.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
from threadpoolctl import threadpool_limits  # noqa: E402

_BLAS_LIMIT = threadpool_limits(1)

import pytest  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def data_dir() -> Path:
    """Where the real CWRU / MFPT recordings are: $BEARING_DATA_DIR or ../shared/data."""
    env = os.environ.get("BEARING_DATA_DIR")
    return Path(env) if env else REPO.parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    path = data_dir()
    if not path.is_dir():
        pytest.skip(f"real bearing data not found at {path} (set BEARING_DATA_DIR)")
    return path


@pytest.fixture(scope="session")
def ros2_ws(tmp_path_factory):
    """This package built with ``colcon build`` into a scratch workspace (see ``test/ros2_cli.py``).

    Skips without the real ros2 CLI, except under CI, where that is a failure."""
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from ros2_cli import Ros2Workspace, require_ros2

    require_ros2()
    ws = Ros2Workspace(tmp_path_factory.mktemp("ros2_ws"))
    try:
        yield ws
    finally:
        ws.close()


# Test lanes (markers registered in setup.cfg). `ros`: the module starts ROS nodes or the ros2 CLI; `real_data`:
# the test reads ../shared/data; `slow`: the modules below, each taking more than about 20 s alone on this
# 2-core machine (from the durations report of a full run). The fast lane for a developer's loop:
#     .venv/bin/python -m pytest -q -n 2 --dist loadgroup -m "not slow and not ros"
ROS_MODULES = ("test_ros_", "test_bag_crash", "test_bag_format", "test_launch_testing", "test_readme_ros_commands")
SLOW_MODULES = ("test_discrepancy",)


def pytest_collection_modifyitems(config, items):
    for item in items:
        module = Path(str(item.fspath)).stem
        if module.startswith(ROS_MODULES):
            item.add_marker(pytest.mark.ros)
            # Under pytest-xdist (`-n 2 --dist loadgroup`, the README's test command) the ROS tests share one
            # worker: run one at a time they never meet on a DDS domain, and they keep one core's worth of
            # timing headroom while the other worker runs the CPU-bound simulation tests.
            item.add_marker(pytest.mark.xdist_group("ros"))
        if "shared_data" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.real_data)
        if module in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)
