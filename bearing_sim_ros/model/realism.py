"""What the virtual sensor starts from: the paper's clean model or a realistic machine (issue 14).

The parameter ``realism`` chooses the defaults of the measurement-chain effects, the sensor noise, the cage
slip and the defect edges' roughness; every parameter given explicitly wins over them.

* ``clean``: the paper's model as the paper shows it -- no background, no structural path, no acquisition
  filters, no noise, strictly periodic impacts (every effect off, every default of the schema). The library's
  default (:class:`~bearing_sim_ros.model.config.SimConfig`, the paper's figures, the tests of the physics).
* ``realistic``: what a real machine and its measurement chain add to the same bearing (:data:`REALISTIC`):
  cage slip 0.7 % (impact intervals jitter), rough defect edges (the width each ball sees varies by 10 % from
  pass to pass: impact amplitudes vary), the machine's own vibration (broadband 300-3000 Hz, 4 m/s^2 RMS;
  shaft and 60 Hz mains lines), two housing / mount modes (2.4 and 6.5 kHz), an ICP high-pass and an
  anti-alias filter, 0.5 m/s^2 sensor noise. The default of the sensor (``bearing_sensor``, ``bearing_fleet``,
  ``bearing-sim simulate``): its figures lie inside the range of the real recordings (docs/realism.md,
  test/test_twin.py).

A structural mode or background corner at or above :data:`~.measurement_chain.MAX_MODE_FRACTION` of the
sampling rate is left out of the realistic defaults at that rate, as the real anti-alias filter leaves it out
of a real recording: ``sample_rate_hz`` 12 kHz keeps the 2.4 kHz mode and drops the 6.5 kHz one.
"""

from __future__ import annotations

from typing import Any

from .measurement_chain import MAX_MODE_FRACTION

__all__ = ["REALISM_CHOICES", "REALISTIC", "REALISTIC_MODES", "realism_defaults"]

#: The values of ``realism``.
REALISM_CHOICES: tuple[str, ...] = ("clean", "realistic")

#: The realistic sensor's structural modes: (frequency Hz, damping ratio, modal gain).
REALISTIC_MODES: tuple[tuple[float, float, float], ...] = ((2400.0, 0.06, 5.0), (6500.0, 0.05, 2.0))

#: The realistic sensor's values (at a sampling rate that keeps every mode; see :func:`realism_defaults`).
#: Chosen so that bench/bench_realism.py's figures lie inside the real recordings' range (docs/realism.md).
REALISTIC: dict[str, Any] = {
    # sensor noise (electrical, white)
    "noise_stddev": 0.5,
    # cage slip: ball-position jitter, 0.7 % of the ball spacing (impact intervals jitter)
    "effects.slip.enabled": True,
    "effects.slip.jitter_percent": 0.7,
    # rough defect edges: the width each ball sees varies by 10 % from pass to pass (impact amplitudes vary)
    "effects.defect_edge.enabled": True,
    "effects.defect_edge.width_cv_percent": 10.0,
    # the machine's own vibration: broadband 300-3000 Hz, 4 m/s^2 RMS; shaft harmonics; 60 Hz mains lines
    "effects.background.enabled": True,
    "effects.background.broadband_rms": 4.0,
    "effects.background.low_hz": 300.0,
    "effects.background.high_hz": 3000.0,
    "effects.background.order": 1,
    "effects.background.shaft_amplitude": 0.3,
    "effects.background.shaft_harmonics": 3,
    "effects.background.shaft_rolloff": 0.5,
    "effects.background.mains_hz": 60.0,
    "effects.background.mains_amplitude": 0.3,
    "effects.background.mains_harmonics": 3,
    "effects.background.mains_rolloff": 0.3,
    # acquisition: ICP high-pass 5 Hz (1st order), anti-alias Butterworth 4th order at 0.45 fs
    "effects.acquisition.enabled": True,
    "effects.acquisition.highpass_hz": 5.0,
    "effects.acquisition.highpass_order": 1,
    "effects.acquisition.antialias_fraction": 0.45,
    "effects.acquisition.antialias_order": 4,
}


def realism_defaults(realism: str, sample_rate_hz: float) -> dict[str, Any]:
    """The values that ``realism`` sets under the explicitly given ones, at ``sample_rate_hz`` (Hz).

    ``clean``: none (the schema's defaults). ``realistic``: :data:`REALISTIC` plus the structural modes of
    :data:`REALISTIC_MODES` that lie below ``MAX_MODE_FRACTION * sample_rate_hz`` (the transfer path is off
    when none does), and the background band's upper corner held below that limit too."""
    if realism not in REALISM_CHOICES:
        raise ValueError(f"realism: {realism!r} is not one of {', '.join(REALISM_CHOICES)}")
    if realism == "clean":
        return {}
    limit = MAX_MODE_FRACTION * float(sample_rate_hz)
    out = dict(REALISTIC)
    # The upper corner stays inside the band the acquisition passes (at 12 kHz: 2.7 kHz).
    out["effects.background.high_hz"] = min(REALISTIC["effects.background.high_hz"], 0.45 * float(sample_rate_hz))
    modes = [m for m in REALISTIC_MODES if m[0] < limit]
    out["effects.transfer_path.enabled"] = bool(modes)
    if modes:
        out["effects.transfer_path.n_modes"] = len(modes)
        for k, (f_hz, zeta, gain) in enumerate(modes, start=1):
            out[f"effects.transfer_path.mode{k}_hz"] = f_hz
            out[f"effects.transfer_path.mode{k}_zeta"] = zeta
            out[f"effects.transfer_path.mode{k}_gain"] = gain
    return out
