"""Run ``test/launch/pipeline_checks.launch.py`` with the real ``launch_test`` command (launch_testing), in a
colcon-built workspace, as ``colcon test`` runs a ROS package's launch tests."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import pick_domain_id  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow]
LAUNCH_TEST = Path(__file__).parent / "launch" / "pipeline_checks.launch.py"


def test_launch_file_passes_its_launch_tests(ros2_ws, tmp_path):
    bag = tmp_path / "bag"
    r = ros2_ws.run(
        ["env", f"BEARING_LAUNCH_TEST_BAG={bag}", "launch_test", str(LAUNCH_TEST)],
        (pick_domain_id() + 23) % 100 + 1,
        timeout=400,
        cwd=tmp_path,
    )
    out = r.stdout + r.stderr
    assert r.returncode == 0, out[-6000:]
    # launch_test prints unittest's summary for the active and the post-shutdown tests
    assert out.count("OK") >= 2 and "FAILED" not in out, out[-6000:]
