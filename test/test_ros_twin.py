"""The virtual CWRU rig's profile (issue 14) runs in the real sensor node: ``ros2 run bearing_sim_ros
bearing_sensor --ros-args --params-file config/profiles/cwru_12k_de.yaml``; its parameters are the profile's."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pytest
import yaml

sys.path.insert(0, str(Path(__file__).parent))

from ros_harness import pick_domain_id  # noqa: E402

pytestmark = [pytest.mark.ros]
DOM = int(os.environ.get("BEARING_TEST_DOMAIN", pick_domain_id())) + 7
PROFILE = Path(__file__).resolve().parents[1] / "config" / "profiles" / "cwru_12k_de.yaml"


def test_sensor_takes_the_cwru_profile(ros2_ws) -> None:
    params = yaml.safe_load(PROFILE.read_text())["/**"]["ros__parameters"]
    proc = ros2_ws.start(
        ["ros2", "run", "bearing_sim_ros", "bearing_sensor", "--ros-args", "--params-file", str(PROFILE)],
        DOM,
        name="twin_sensor",
    )
    try:
        assert proc.wait_for(r"simulator ready", timeout=120), proc.log()[-3000:]
        for name, expect in (
            ("effects.transfer_path.n_modes", f"Integer value is: {params['effects.transfer_path.n_modes']}"),
            ("sample_rate_hz", "Double value is: 12000.0"),
            ("effects.background.enabled", "Boolean value is: True"),
            ("bearing", "String value is: 6205"),
        ):
            # "simulator ready" is logged in the constructor, before the node spins: the CLI may not see the
            # node yet ("Node not found"), so ask again as a user would
            for _ in range(20):
                out = ros2_ws.run(["ros2", "param", "get", "/bearing_sensor", name], DOM)
                if expect in out.stdout or "Node not found" not in out.stdout + out.stderr:
                    break
                time.sleep(0.5)
            assert expect in out.stdout, (name, out.stdout, out.stderr)
        assert proc.alive()
    finally:
        proc.stop()
