"""Measured vs simulated envelope spectra of the CWRU inner-race and ball records (issue 13).

The CWRU drive-end bearing is an SKF 6205 (``config/bearings.yaml``); the 0.007 in faults are 0.178 mm wide.
The bearing sits in a 2 hp induction motor; a motor's bearings run under an axial spring preload (the model's
``axial_preload_n``): CWRU does not state its force, so :data:`CWRU_MOTOR_PRELOAD_N` takes the middle of SKF's
rule for the 25 mm bore (:func:`~bearing_sim_ros.model.preload.skf_spring_preload_n`: 125-250 N), a fact of the
bearing's mounting, not a figure fitted to a record. :func:`simulate_like` simulates a record with one defect
kind at a recording's speed and sampling rate (everything else the model's defaults, which the module states, not
fitted to the record); :func:`envelope_lines` analyses any
record the same way (:func:`~bearing_sim_ros.analysis.streaming.analyze_window`, the fault decision included) and
:func:`first_sidebands_db` reads the first sidebands of a line family relative to their carrier. Used by
``test/test_fault_kinds_real_data.py`` and ``bench/plot_fault_envelopes.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bearing_sim_ros.analysis.faults import sideband_evidence
from bearing_sim_ros.analysis.streaming import MonitorResult, analyze_window
from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.model.geometry import get_bearing
from bearing_sim_ros.model.preload import skf_spring_preload_n
from bearing_sim_ros.model.simulator import BearingSimulator

__all__ = [
    "CWRU_FAULT_WIDTH_MM",
    "CWRU_MOTOR_PRELOAD_N",
    "KIND_PARAMS",
    "Sidebands",
    "simulate_like",
    "envelope_lines",
    "first_sidebands_db",
]

CWRU_FAULT_WIDTH_MM = 0.007 * 25.4  #: the CWRU 0.007 in fault width (0.178 mm)
CWRU_MOTOR_PRELOAD_N = skf_spring_preload_n(25.0)  #: SKF's spring preload for a 25 mm bore, k = 0.0075 (187.5 N)

#: Model parameters of one defect kind alone (the outer-race defect, on by default, switched off for the others).
KIND_PARAMS: dict[str, dict[str, object]] = {
    "outer": {"defect.enabled": True, "defect.width_mm": CWRU_FAULT_WIDTH_MM},
    "inner": {"defect.enabled": False, "defect.inner.enabled": True, "defect.inner.width_mm": CWRU_FAULT_WIDTH_MM},
    "ball": {"defect.enabled": False, "defect.ball.enabled": True, "defect.ball.width_mm": CWRU_FAULT_WIDTH_MM},
}


def simulate_like(
    kind: str,
    speed_rpm: float,
    seconds: float,
    sample_rate_hz: float = 12000.0,
    bearing: str = "6205",
    noise_stddev: float = 0.2,
    seed: int = 0,
    **params: object,
) -> np.ndarray:
    """Simulated acceleration (m/s^2), shape ``(round(seconds * sample_rate_hz),)``, of a ``bearing`` at
    ``speed_rpm`` (r/min) with one defect of ``kind`` ('outer', 'inner', 'ball'; :data:`KIND_PARAMS`, width
    0.178 mm), white sensor noise ``noise_stddev`` (m/s^2); ``params``: further model parameters by dotted name
    (``**{"load_n": 100.0}``). The model's defaults elsewhere (load, clearance, grease, structure)."""
    if kind not in KIND_PARAMS:
        raise ValueError(f"kind: {kind!r} is not one of {', '.join(KIND_PARAMS)}")
    cfg = {
        "bearing": bearing,
        "speed_rpm": float(speed_rpm),
        "sample_rate_hz": float(sample_rate_hz),
        "noise_stddev": float(noise_stddev),
        "seed": int(seed),
        **KIND_PARAMS[kind],
        **params,
    }
    sim = BearingSimulator(SimConfig(cfg))
    return np.asarray(sim.advance(int(round(seconds * sample_rate_hz))), dtype=float)


def envelope_lines(
    x: np.ndarray,
    sample_rate_hz: float,
    speed_rpm: float,
    bearing: str = "6205",
    band_hz: tuple[float, float] | None = None,
    n_harmonics: int = 3,
) -> MonitorResult:
    """:func:`~bearing_sim_ros.analysis.streaming.analyze_window` of ``x`` (m/s^2) at ``speed_rpm`` (r/min),
    band from the fast kurtogram unless ``band_hz`` (Hz) is given, no damping fit."""
    return analyze_window(
        np.asarray(x, dtype=float),
        float(sample_rate_hz),
        get_bearing(bearing),
        float(speed_rpm) / 60.0,
        band_hz,
        n_harmonics,
        damping=False,
    )


@dataclass(frozen=True)
class Sidebands:
    """The first sideband pair of one harmonic: ``order``, carrier frequency (Hz), ``lower_db`` / ``upper_db``
    (sideband amplitude over carrier amplitude, dB) and each sideband's evidence (``-log10`` false-alarm
    probability against the carrier's local floor)."""

    order: int
    carrier_hz: float
    lower_db: float
    upper_db: float
    lower_evidence: float
    upper_evidence: float

    @property
    def mean_db(self) -> float:
        """Mean of the two sidebands' amplitudes over the carrier, dB."""
        return 20.0 * math.log10(0.5 * (10 ** (self.lower_db / 20) + 10 ** (self.upper_db / 20)))


def first_sidebands_db(result: MonitorResult, key: str) -> list[Sidebands]:
    """The first sidebands (+- shaft rate; +- FTF for 'bsf' / '2bsf') of each harmonic of line ``key`` of
    ``result`` relative to their carrier (:class:`Sidebands`); harmonics without both sidebands are left out."""
    out = []
    for h in result.metrics[key].harmonics:
        first = min((abs(sb.offset_hz) for sb in h.sidebands), default=0.0)
        pair = sorted((sb for sb in h.sidebands if abs(sb.offset_hz) <= first * (1 + 1e-9)), key=lambda s: s.offset_hz)
        if len(pair) != 2 or not h.amplitude > 0:
            continue
        lo, hi = pair
        db = [20.0 * math.log10(max(sb.amplitude, 1e-300) / h.amplitude) for sb in pair]
        out.append(Sidebands(h.order, h.frequency_hz, db[0], db[1], sideband_evidence(h, lo), sideband_evidence(h, hi)))
    return out
