"""Arguments shared by several subcommands."""

from __future__ import annotations

import argparse

from ..model.config import ConfigError, SimConfig, load_config
from .errors import UserError


def add_config_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", metavar="YAML", help="model parameters (flat or nested names, or a ROS "
                        "parameter file)")
    parser.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append", default=[],
                        help="override one parameter, e.g. --set load_n=23 --set effects.slip.enabled=true")


def config_from_args(args: argparse.Namespace) -> SimConfig:
    try:
        return load_config(args.config, args.overrides)
    except ConfigError as exc:
        raise UserError(str(exc)) from None
