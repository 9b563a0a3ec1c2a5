"""The parameter schema's building blocks: :class:`ParamSpec` (one parameter) and :class:`ConfigError`.

A module of its own so that :mod:`.config` (the base model's parameters) and :mod:`.effects` (the
optional effects' parameters) both import it without importing each other.
"""

from __future__ import annotations

import math
import reprlib
from dataclasses import dataclass
from typing import Any

__all__ = ["ConfigError", "ParamSpec", "MAX_ECHO", "clip", "show"]


class ConfigError(ValueError):
    """An invalid parameter: the message names the field and the allowed values."""


#: Longest echo of user content (a value, a key, a YAML problem) inside one error message (characters).
MAX_ECHO = 200

_REPR = reprlib.Repr()
_REPR.maxstring = MAX_ECHO
_REPR.maxother = MAX_ECHO
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 6
_REPR.maxlevel = 3


def clip(text: str, limit: int = MAX_ECHO) -> str:
    """``text`` on one line, at most ``limit`` characters (an ellipsis marks a cut)."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def show(value: Any) -> str:
    """A short ``repr`` of a user-given value for an error message (nested values cut, at most
    :data:`MAX_ECHO` characters), cheap even for a huge value."""
    return clip(_REPR.repr(value))


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: type, default, bounds, unit and description.

    ``runtime`` marks parameters that a running simulator (and the ROS node) accepts without restart.
    """

    name: str
    type: type
    default: Any
    description: str
    unit: str = ""
    min: float | None = None
    max: float | None = None
    choices: tuple[str, ...] | None = None
    runtime: bool = False
    min_exclusive: bool = False

    def check(self, value: Any) -> Any:
        """Coerce ``value`` to this parameter's type and check it; raise :class:`ConfigError`."""
        name = self.name
        if self.type is bool:
            if isinstance(value, str):
                low = value.strip().lower()
                if low in ("true", "1", "yes", "on"):
                    return True
                if low in ("false", "0", "no", "off"):
                    return False
                raise ConfigError(f"{name}: {show(value)} is not a boolean (true/false)")
            if isinstance(value, (bool, int)) and value in (0, 1):
                return bool(value)
            raise ConfigError(f"{name}: {show(value)} is not a boolean (true/false)")
        if self.type is str:
            value = str(value)
            if self.choices is not None:
                canon = {c.replace(" ", "").upper(): c for c in self.choices}
                key = value.replace(" ", "").upper()
                if key not in canon:
                    raise ConfigError(f"{name}: unknown value {show(value)}; allowed: {', '.join(self.choices)}")
                value = canon[key]
            return value
        # numbers
        if isinstance(value, bool):
            raise ConfigError(f"{name}: expected a number, got {show(value)}")
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{name}: expected a number{self._unit()}, got {show(value)}") from None
        if not math.isfinite(number):
            raise ConfigError(f"{name}: {show(value)} is not a finite number; allowed {self.range_text()}")
        if self.type is int:
            if number != int(number):
                raise ConfigError(f"{name}: expected an integer, got {show(value)}")
            number = int(number)
        low_bad = self.min is not None and (number <= self.min if self.min_exclusive else number < self.min)
        high_bad = self.max is not None and number > self.max
        if low_bad or high_bad:
            raise ConfigError(f"{name}: {show(value)} is out of range; allowed {self.range_text()}")
        return number

    def _unit(self) -> str:
        return f" in {self.unit}" if self.unit else ""

    def range_text(self) -> str:
        if self.choices is not None:
            return "one of " + ", ".join(self.choices)
        lo = "-inf" if self.min is None else f"{self.min:g}"
        hi = "inf" if self.max is None else f"{self.max:g}"
        left = "(" if self.min_exclusive or self.min is None else "["
        return f"{left}{lo}, {hi}]{(' ' + self.unit) if self.unit else ''}"
