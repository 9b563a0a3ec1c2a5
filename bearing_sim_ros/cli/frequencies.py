"""``bearing-sim frequencies``: kinematic fault frequencies (Hz) as JSON."""

from __future__ import annotations

import argparse
import json

from ..model.geometry import fault_frequencies, get_bearing
from .common import add_config_args, config_from_args


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "frequencies",
        help="BPFO, BPFI, BSF, FTF in Hz as JSON",
        description="Print the kinematic fault frequencies (Hz) of the configured bearing and speed as JSON.",
    )
    add_config_args(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    config = config_from_args(args)
    geom = get_bearing(config["bearing"])
    ff = fault_frequencies(geom, config["speed_rpm"] / 60.0)
    out = {
        "bearing": geom.name,
        "speed_rpm": config["speed_rpm"],
        **ff.to_dict(),
        "geometry": {
            "n_balls": geom.n_balls,
            "ball_diameter_mm": geom.ball_diameter_m * 1e3,
            "pitch_diameter_mm": geom.pitch_diameter_m * 1e3,
            "contact_angle_deg": 0.0 if geom.contact_angle_rad == 0 else geom.contact_angle_rad * 57.29577951308232,
        },
    }
    print(json.dumps(out, indent=2))
    return 0
