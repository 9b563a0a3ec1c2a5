"""``bearing-sim``: the command-line front end. Each subcommand lives in its own module with
``add_parser(subparsers)`` and ``run(args) -> int``; this file only wires them together."""

from __future__ import annotations

import argparse
import importlib
import sys

from ..model.config import ConfigError
from .common import OneLineParser
from .errors import UserError

SUBCOMMANDS = (
    "simulate",  # bearing_sim_ros.cli.simulate
    "params",
    "frequencies",
    "analyze",
    "calibrate_damping",
    "paper_figures",
    "effects",
    "discrepancy",
    "dataset",  # bearing_sim_ros.cli.dataset (labelled simulated datasets)
    "bag",  # bearing_sim_ros.cli.bag (inspect / reindex bags)
)


class MissingSubcommand(RuntimeError):
    """A subcommand listed in :data:`SUBCOMMANDS` has no module (a broken installation or checkout)."""


def build_parser() -> argparse.ArgumentParser:
    """The ``bearing-sim`` parser with every subcommand of :data:`SUBCOMMANDS`; raises
    :class:`MissingSubcommand` if one's module is missing (it is never skipped silently)."""
    parser = OneLineParser(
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
            raise MissingSubcommand(
                f"subcommand {name!r} is listed but its module bearing_sim_ros.cli.{name} "
                "is missing (broken installation?)"
            ) from None
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``bearing-sim`` with ``argv``; returns the exit code (0 ok, 2 bad input with one line on stderr,
    1 a broken installation, 130 interrupted)."""
    try:
        parser = build_parser()
    except MissingSubcommand as exc:
        print(f"bearing-sim: error: {exc}", file=sys.stderr)
        return 1
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, or a usage error already reported on one line
        return exc.code if isinstance(exc.code, int) else 2
    try:
        return int(args.func(args) or 0)
    except (UserError, ConfigError) as exc:
        print(f"bearing-sim {args.command}: error: {' '.join(str(exc).split()) or type(exc).__name__}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
