"""The monitor's health rule: OK / WARN / ERROR / STALE of one bearing, without ROS.

:func:`assess` turns the decided fault of an analysed window (:class:`~bearing_sim_ros.analysis.streaming.
MonitorResult`) and the :class:`HealthThresholds` into an :class:`Assessment` (level, one-line message, the decided
fault, the values it was decided on). :func:`stream_health` adds what only the live stream knows: no data for too
long (STALE) and malformed messages received recently (at least WARN).

Rule, in order:

1. **Stale data.** When the analysed window's last sample is older than ``max_data_age_s`` (wall clock, or the
   ROS clock, minus the sample's stamp), the result is STALE whatever the spectrum says: a verdict on data a
   minute old is not the bearing's state now. The decided fault and values are still reported.
2. **No fault decided** (``decision == 'none'``): OK.
3. **A fault decided:** its line (:data:`~bearing_sim_ros.analysis.faults.FAULT_KINDS`, the one table of fault
   kinds, kept in :mod:`~bearing_sim_ros.analysis.faults`: decision -> fault-frequency key) is compared with the
   thresholds: ERROR when the line SNR >= ``error_snr_db`` or (``error_amplitude > 0`` and the first-harmonic
   amplitude >= ``error_amplitude``); else WARN on the same tests with the ``warn_*`` thresholds; else OK
   ("signature below thresholds").

Levels are the numbers of ``diagnostic_msgs/DiagnosticStatus`` (0 OK, 1 WARN, 2 ERROR, 3 STALE).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

from bearing_sim_ros.analysis.faults import FAULT_KINDS, FaultKind, FaultMetrics, fault_kind

__all__ = [
    "FAULT_KINDS",
    "FaultKind",
    "FaultLine",
    "HealthLevel",
    "HealthThresholds",
    "Assessment",
    "fault_kind",
    "decided_line",
    "assess",
    "assess_result",
    "stream_health",
]


class HealthLevel(IntEnum):
    """Health levels, numbered as ``diagnostic_msgs/DiagnosticStatus`` levels."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


@dataclass(frozen=True)
class HealthThresholds:
    """Thresholds of the health rule (the monitor's parameters of the same names).

    warn_snr_db, error_snr_db : line SNR (dB) from which the decided fault is WARN / ERROR.
    warn_amplitude, error_amplitude : first-harmonic squared-envelope amplitude ((m/s^2)^2) from which the
        decided fault is WARN / ERROR; 0 switches the amplitude test off.
    max_data_age_s : a result is STALE when its window's last sample is older than this (s); 0 = never.
    stale_timeout_s : the stream is STALE when no message arrived for this long (s).
    bad_message_hold_s : at least WARN for this long (s) after a malformed message.
    """

    warn_snr_db: float = 6.0
    error_snr_db: float = 12.0
    warn_amplitude: float = 0.0
    error_amplitude: float = 0.0
    max_data_age_s: float = 5.0
    stale_timeout_s: float = 2.0
    bad_message_hold_s: float = 10.0

    def __post_init__(self) -> None:
        if self.error_snr_db < self.warn_snr_db:
            raise ValueError(
                f"error_snr_db ({self.error_snr_db:g}) must not be below warn_snr_db ({self.warn_snr_db:g})"
            )
        for name in ("warn_amplitude", "error_amplitude", "max_data_age_s", "stale_timeout_s", "bad_message_hold_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> HealthThresholds:
        """From a mapping holding (some of) the field names, e.g. the monitor's parameter values."""
        names = cls.__dataclass_fields__
        return cls(**{k: float(v) for k, v in values.items() if k in names})


@dataclass(frozen=True)
class FaultLine:
    """The measured line of a fault in the squared envelope spectrum.

    key : fault-frequency key ('bpfo', 'bpfi', '2bsf', 'bsf', 'ftf').
    frequency_hz : frequency of the tallest bin near the first harmonic (Hz).
    amplitude : its squared-envelope amplitude ((m/s^2)^2).
    snr_db : the fault's line SNR over its harmonics (dB).
    """

    key: str
    frequency_hz: float
    amplitude: float
    snr_db: float


@dataclass(frozen=True)
class Assessment:
    """The health of one bearing from one analysed window.

    level : :class:`HealthLevel`.  message : one line for people.
    decision : the analysis' decision ('none' or a :attr:`FaultKind.decision`).  fault : its kind, None for 'none'.
    line : the decided fault's line, None for 'none'.  data_age_s : age of the window's last sample (s), NaN unknown.
    values : the numbers the level was decided on (named, SI units in the name).
    """

    level: HealthLevel
    message: str
    decision: str = "none"
    fault: FaultKind | None = None
    line: FaultLine | None = None
    data_age_s: float = float("nan")
    values: dict[str, float] = field(default_factory=dict)

    @property
    def level_name(self) -> str:
        return self.level.name

    @property
    def stale(self) -> bool:
        return self.level == HealthLevel.STALE


def decided_line(decision: str, metrics: Mapping[str, FaultMetrics]) -> FaultLine | None:
    """The line of the decided fault from the analysis' fault-band ``metrics`` (None for 'none' or no line).

    A ball decision reads the 2xBSF line, or the BSF line when the metrics have no 2xBSF entry."""
    kind = fault_kind(decision)
    if kind is None:
        return None
    key = kind.key
    if key not in metrics and key == "2bsf":
        key = "bsf"
    m = metrics.get(key)
    if m is None:
        return None
    h = m.first
    freq = float(h.frequency_hz) if h is not None else float("nan")
    amp = float(h.amplitude) if h is not None else 0.0
    return FaultLine(key, freq, amp, float(m.snr_db))


def assess(
    decision: str, line: FaultLine | None, thresholds: HealthThresholds, data_age_s: float | None = None
) -> Assessment:
    """The health of one analysed window (see the module docstring for the rule).

    decision : the analysis' decision ('none', 'outer_race', 'inner_race', 'ball', 'cage').
    line : the decided fault's line (:func:`decided_line`); None with a fault decided counts as no evidence.
    data_age_s : now minus the stamp of the window's last sample (s); None or NaN = unknown (not STALE).
    """
    kind = fault_kind(decision)
    age = float("nan") if data_age_s is None else float(data_age_s)
    values: dict[str, float] = {"data_age_s": age}
    if kind is None:
        level, text = HealthLevel.OK, "no fault detected"
    else:
        snr = line.snr_db if line is not None else float("-inf")
        amp = line.amplitude if line is not None else 0.0
        freq = line.frequency_hz if line is not None else float("nan")
        values.update({"snr_db": snr, "amplitude": amp, "frequency_hz": freq})
        t = thresholds
        if snr >= t.error_snr_db or (t.error_amplitude > 0 and amp >= t.error_amplitude):
            level = HealthLevel.ERROR
        elif snr >= t.warn_snr_db or (t.warn_amplitude > 0 and amp >= t.warn_amplitude):
            level = HealthLevel.WARN
        else:
            level = HealthLevel.OK
        if level == HealthLevel.OK:
            text = f"{kind.display} signature below thresholds"
        else:
            text = (
                f"{kind.display} fault indicated: {kind.line_name} {freq:.2f} Hz, SNR {snr:.1f} dB, "
                f"line {amp:.3g} (m/s^2)^2"
            )
    limit = thresholds.max_data_age_s
    if limit > 0 and math.isfinite(age) and age > limit:
        text = f"stale data: analysed window ended {age:.1f} s ago (max_data_age_s {limit:g} s); was: {text}"
        level = HealthLevel.STALE
    return Assessment(level, text, decision if kind is not None else "none", kind, line, age, values)


def assess_result(result: Any, thresholds: HealthThresholds, data_age_s: float | None = None) -> Assessment:
    """:func:`assess` of a :class:`~bearing_sim_ros.analysis.streaming.MonitorResult` (its decision and metrics)."""
    return assess(result.decision, decided_line(result.decision, result.metrics), thresholds, data_age_s)


def stream_health(
    assessment: Assessment | None,
    thresholds: HealthThresholds,
    idle_s: float | None,
    bad_age_s: float | None = None,
    bad_reason: str = "",
) -> tuple[HealthLevel, str]:
    """Level and message of the live stream: the last ``assessment`` overruled by the stream's state.

    idle_s : seconds since the last accelerometer message, None if none ever arrived -> STALE when None or
        above ``stale_timeout_s``.
    bad_age_s : seconds since the last malformed message (None: never); within ``bad_message_hold_s`` the level
        is at least WARN and the message says why.
    """
    if idle_s is None:
        return HealthLevel.STALE, "no accelerometer data received yet"
    if idle_s > thresholds.stale_timeout_s:
        return HealthLevel.STALE, f"stream stopped: no accel/batch for {idle_s:.1f} s"
    if assessment is None:
        level, text = HealthLevel.OK, "waiting for a full analysis window"
    else:
        level, text = assessment.level, assessment.message
    if bad_age_s is not None and bad_age_s <= thresholds.bad_message_hold_s:
        if level < HealthLevel.WARN:
            level = HealthLevel.WARN
        text = f"{text}; malformed messages received (last {bad_age_s:.1f} s ago: {bad_reason})"
    return level, text
