"""``--workers`` / ``--scheduler``: where a command runs its batches of simulations (bearing_sim_ros.batch)."""

from __future__ import annotations

import argparse

from ..batch import Executor, SchedulerError, make_executor
from .common import int_range
from .errors import UserError


def add_executor_args(parser: argparse.ArgumentParser) -> None:
    """Add ``--workers N`` and ``--scheduler ADDRESS`` to ``parser``."""
    parser.add_argument(
        "--workers",
        type=int_range(1, 1024),
        default=None,
        metavar="N",
        help="simulations run at once in local worker processes (default: all cores this process may use; "
        "1: serial, in this process); the result does not depend on it",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the simulations on a Dask cluster instead: tcp://host:8786 (a running dask scheduler; "
        "--workers is ignored) or 'local' (a Dask LocalCluster of --workers processes)",
    )


def executor_from_args(args: argparse.Namespace) -> Executor:
    """The executor ``--workers`` / ``--scheduler`` ask for; a bad or unreachable scheduler: one line."""
    try:
        return make_executor(getattr(args, "workers", None), getattr(args, "scheduler", None))
    except SchedulerError as exc:
        raise UserError(f"--scheduler: {exc}") from None
