"""The import layers of issue 12: the ROS-free library (model, analysis, io, workflows) never loads the ROS
layer (bearing_sim_ros.nodes, rclpy) or the command line (bearing_sim_ros.cli).

Each check imports in a fresh interpreter, so what another test imported does not hide a back-edge.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

LIBRARY = [
    "bearing_sim_ros.io.wire",
    "bearing_sim_ros.io.rosbag",
    "bearing_sim_ros.io.recordings",
    "bearing_sim_ros.analysis.faults",
    "bearing_sim_ros.analysis.damping",
    "bearing_sim_ros.analysis.streaming",
    "bearing_sim_ros.analysis.health",
    "bearing_sim_ros.workflows.paper_study",
]

PROBE = """
import importlib, sys
importlib.import_module(sys.argv[1])
bad = sorted(m for m in sys.modules
             if m == 'rclpy' or m.startswith(('rclpy.', 'bearing_sim_ros.nodes', 'bearing_sim_ros.cli')))
print(' '.join(bad))
"""


@pytest.mark.parametrize("module", LIBRARY)
def test_library_module_loads_no_ros_and_no_cli(module: str) -> None:
    out = subprocess.run([sys.executable, "-c", PROBE, module], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [], f"{module} loads {out.stdout.strip()}"


def test_messages_reexports_the_wire_format() -> None:
    from bearing_sim_ros.io import wire
    from bearing_sim_ros.nodes import messages

    for name in ("Batch", "MessageError", "batch_from_msg", "encode_batch_payload", "TOPIC_BATCH", "BATCH_FIELDS"):
        assert getattr(messages, name) is getattr(wire, name), name


def test_import_linter_contract_is_kept() -> None:
    # the contracts of pyproject.toml over the whole package: the layers (cli -> {workflows, discrepancy, nodes,
    # plotting} -> analysis -> {model, io}) and no rclpy in the library; import-linter is in requirements-test.txt
    from pathlib import Path

    exe = Path(sys.executable).with_name("lint-imports")
    if not exe.exists():
        assert not os.environ.get("CI"), "lint-imports missing under CI (requirements-test.txt)"
        pytest.skip("lint-imports not installed (pip install -r requirements-test.txt)")
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([str(exe), "--no-cache"], cwd=root, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-3000:] + out.stderr[-2000:]
    assert " 0 broken" in out.stdout and "Layers: cli" in out.stdout and "never imports rclpy KEPT" in out.stdout
    assert "do not import the nodes" in out.stdout
