"""``bearing-sim params``: every model parameter with its default, unit, range and description."""

from __future__ import annotations

import argparse
import json

import yaml

from ..model.config import SimConfig, param_specs


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "params", help="list the model parameters (names shared by config files, --set and ROS)",
        description="List every model parameter: name, default, unit, allowed range, description.")
    fmt = parser.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="as JSON")
    fmt.add_argument("--yaml", action="store_true", help="the defaults as a nested YAML config file")
    parser.set_defaults(func=run)


def defaults_yaml() -> str:
    """The default configuration as nested YAML, with a comment line of provenance."""
    header = "# bearing_sim_ros model defaults (bearing-sim params --yaml); names as for --set and ROS parameters\n"
    return header + yaml.safe_dump(SimConfig().to_nested(), sort_keys=False)


def run(args: argparse.Namespace) -> int:
    specs = param_specs()
    if args.yaml:
        print(defaults_yaml(), end="")
        return 0
    rows = [{"name": s.name, "default": s.default, "unit": s.unit, "allowed": s.range_text(),
             "runtime": s.runtime, "description": s.description} for s in specs.values()]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    width = max(len(r["name"]) for r in rows)
    for r in rows:
        flag = "*" if r["runtime"] else " "
        print(f"{r['name']:<{width}} {flag} {str(r['default']):>10}  {r['allowed']:<28} {r['description']}")
    print("\n* = may change while running (simulator.update, ROS parameter service)")
    return 0
