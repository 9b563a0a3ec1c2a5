"""Growth laws of a localised defect: the defect width (mm, in the rolling direction) as a function of the
running time (s) or of the number of over-rolling cycles.

A spall widens as the balls keep striking its trailing edge. Two documented, deliberately simple laws:

``exponential`` (growth that saturates; the default)
    w(t) = w_max - (w_max - w0) exp(-t / tau)

    w0 (mm) the width at t = 0, w_max (mm) the limit it tends to, tau (s) the time constant (after tau the
    width has gone 63 % of the way from w0 to w_max). dw/dt = (w_max - w) / tau: fastest at the start.

``linear``
    w(t) = min(w0 + rate t, w_max),  rate = (w_max - w0) / tau  (mm/s): the limit is reached at t = tau.

``paris`` (Paris-like accelerating growth, da/dN = C a^m with m > 1, here in time)
    dw/dt = (w0 / (tau (m - 1))) (w / w0)^m  ->  w(t) = w0 (1 - t / tau)^(-1 / (m - 1)),  clipped to w_max.

    tau (s) is the (finite) blow-up time of the unclipped law: the width grows slowly at first and ever
    faster, as a crack-like spall does; it reaches w_max at t = tau (1 - (w0 / w_max)^(m - 1)).

A cycle count is converted to time by the over-rolling frequency (cycles / Hz = s):
:func:`defect_width_mm_at_cycles`. The laws are pure functions: the caller (a scenario) decides when to
evaluate them and passes the width to the simulator (``defect.width_mm`` / ``defect.inner.width_mm`` /
``defect.ball.width_mm``, all changeable at run time).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

__all__ = ["GROWTH_LAWS", "GrowthLaw", "defect_width_mm", "defect_width_mm_at_cycles"]

#: The known law names.
GROWTH_LAWS: tuple[str, ...] = ("exponential", "linear", "paris")


@dataclass(frozen=True)
class GrowthLaw:
    """A defect-growth law and its parameters.

    law : one of :data:`GROWTH_LAWS`.
    w0_mm : width at t = 0 (mm, > 0).
    w_max_mm : limit width (mm, >= w0_mm).
    tau_s : time constant (s, > 0): exponential time constant, linear time to the limit, Paris blow-up time.
    exponent : Paris exponent m (> 1; only the ``paris`` law uses it).
    """

    law: str = "exponential"
    w0_mm: float = 0.2
    w_max_mm: float = 2.0
    tau_s: float = 3600.0
    exponent: float = 3.0

    def __post_init__(self) -> None:
        if self.law not in GROWTH_LAWS:
            raise ValueError(f"growth law: unknown law {self.law!r}; allowed: {', '.join(GROWTH_LAWS)}")
        for name in ("w0_mm", "w_max_mm", "tau_s", "exponent"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"growth law: {name} must be a finite number, got {value!r}")
        if self.w0_mm <= 0.0:
            raise ValueError(f"growth law: w0_mm must be > 0 mm, got {self.w0_mm:g}")
        if self.w_max_mm < self.w0_mm:
            raise ValueError(f"growth law: w_max_mm ({self.w_max_mm:g} mm) is below w0_mm ({self.w0_mm:g} mm)")
        if self.tau_s <= 0.0:
            raise ValueError(f"growth law: tau_s must be > 0 s, got {self.tau_s:g}")
        if self.law == "paris" and self.exponent <= 1.0:
            raise ValueError(f"growth law: the paris exponent must be > 1, got {self.exponent:g}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> GrowthLaw:
        """A law from a mapping of the field names (missing fields take the defaults); unknown keys and bad
        values raise ``ValueError`` with one line naming them."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(
                f"growth law: unknown key(s) {', '.join(map(str, unknown))}; allowed: {', '.join(sorted(known))}"
            )
        kwargs: dict[str, Any] = {}
        for key, value in values.items():
            if key == "law":
                kwargs[key] = str(value)
                continue
            try:
                kwargs[key] = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"growth law: {key} must be a number, got {value!r}") from None
        return cls(**kwargs)


def defect_width_mm(t_s: float, law: GrowthLaw) -> float:
    """The defect width (mm) after ``t_s`` seconds of running under ``law`` (t_s < 0 counts as 0)."""
    t = max(0.0, float(t_s))
    w0, w_max, tau = law.w0_mm, law.w_max_mm, law.tau_s
    if law.law == "exponential":
        return w_max - (w_max - w0) * math.exp(-t / tau)
    if law.law == "linear":
        return min(w0 + (w_max - w0) * t / tau, w_max)
    # paris: w0 (1 - t/tau)^(-1/(m-1)), clipped to w_max (and at/after the blow-up time).
    if t >= tau:
        return w_max
    return min(w0 * (1.0 - t / tau) ** (-1.0 / (law.exponent - 1.0)), w_max)


def defect_width_mm_at_cycles(cycles: float, over_rolling_hz: float, law: GrowthLaw) -> float:
    """The defect width (mm) after ``cycles`` over-rollings at ``over_rolling_hz`` (Hz: e.g. the BPFO for an
    outer-race defect, BPFI for an inner-race one, 2 BSF for a ball defect): :func:`defect_width_mm` at
    ``t = cycles / over_rolling_hz`` seconds."""
    if not over_rolling_hz > 0.0:
        raise ValueError(f"growth law: over_rolling_hz must be > 0 Hz, got {over_rolling_hz!r}")
    return defect_width_mm(float(cycles) / over_rolling_hz, law)
