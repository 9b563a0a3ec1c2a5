"""``bearing-sim effects [--json]``: list the catalogue of optional physical effects."""

from __future__ import annotations

import argparse
import json

from ..model.effects import EFFECTS


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "effects",
        help="list the optional physical effects (the discrepancy candidates)",
        description="List the catalogue of model extensions: parameters, units, bounds and the signature each leaves.",
    )
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.json:
        print(json.dumps([e.to_dict() for e in EFFECTS], indent=2))
        return 0
    for e in EFFECTS:
        print(f"{e.name}: {e.title}")
        print(f"  physics:   {e.physics}")
        print(f"  signature: {e.signature}")
        print(f"  switch:    effects.{e.name}.enabled=true")
        for p in e.params:
            scale = ", log scale" if p.log_scale else ""
            print(
                f"  effects.{e.name}.{p.name} [{p.unit}] default {p.default:g}, bounds [{p.low:g}, {p.high:g}]{scale}:"
                f" {p.description}"
            )
        print()
    return 0
