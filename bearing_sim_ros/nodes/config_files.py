"""The shipped ROS 2 parameter files ``config/sensor.yaml`` and ``config/monitor.yaml``, generated from the
parameter schema (the model's :func:`~bearing_sim_ros.model.config.param_specs` plus each node's
``NODE_PARAMS``).

Kept apart from :mod:`bearing_sim_ros.nodes.params` so that the parameter helpers, which the nodes import, do
not import the nodes back (issue 12). Regenerate after a parameter change::

    python -m bearing_sim_ros.nodes.config_files          # writes into ./config
"""

from __future__ import annotations

import sys
from pathlib import Path

from . import monitor, sensor
from .params import params_yaml

HEADER = (
    "# Generated from the parameter schema (bearing_sim_ros/model/config.py param_specs() + node parameters).\n"
    "# Regenerate: python -m bearing_sim_ros.nodes.config_files\n"
)


def write_config_files(directory: str = "config") -> None:
    """Write ``sensor.yaml`` and ``monitor.yaml`` (every parameter at its default, commented) into
    ``directory``."""
    out = Path(directory)
    sensor_specs = list(sensor.all_specs().values())
    (out / "sensor.yaml").write_text(HEADER + params_yaml("bearing_sensor", sensor_specs))
    (out / "monitor.yaml").write_text(HEADER + params_yaml("bearing_monitor", monitor.NODE_PARAMS))


def main(argv: list[str] | None = None) -> int:
    """``python -m bearing_sim_ros.nodes.config_files [DIRECTORY]`` (default ``config``); 0, or 2 with one line."""
    args = sys.argv[1:] if argv is None else argv
    if len(args) > 1:
        print("config_files: expected at most one argument, the output directory", file=sys.stderr)
        return 2
    try:
        write_config_files(args[0] if args else "config")
    except OSError as exc:
        print(f"config_files: cannot write {exc.filename}: {exc.strerror}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
