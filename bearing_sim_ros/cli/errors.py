"""Errors a command reports as one line (exit code 2) instead of a traceback."""

from __future__ import annotations

from ..model.config import ConfigError
from ..model.simulator import SimulationDiverged


class UserError(Exception):
    """Bad input from the user: a message, no traceback."""


#: Exceptions that mean "bad input or impossible request" everywhere in the library.
INPUT_ERRORS: tuple[type[BaseException], ...] = (ConfigError, SimulationDiverged, FileNotFoundError)


def as_user_error(exc: BaseException) -> UserError:
    return UserError(str(exc))
