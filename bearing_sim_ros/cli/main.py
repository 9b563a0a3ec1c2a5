"""``bearing-sim``: the command-line front end. Each subcommand lives in its own module with
``add_parser(subparsers)`` and ``run(args) -> int``; this file only wires them together."""

from __future__ import annotations

import argparse
import importlib
import sys

from .errors import UserError

SUBCOMMANDS = (
    "simulate",        # bearing_sim_ros.cli.simulate
    "params",
    "frequencies",
    "analyze",
    "calibrate_damping",
    "paper_figures",
    "effects",
    "discrepancy",
    "bag",             # bearing_sim_ros.cli.bag (inspect / reindex bags)
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bearing-sim",
        description="Virtual defective-bearing vibration sensor: simulate, analyse, calibrate, compare.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"bearing_sim_ros.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"bearing_sim_ros.cli.{name}":
                raise
            continue
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"bearing-sim {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
