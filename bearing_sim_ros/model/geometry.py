"""Bearing geometry presets and kinematic fault frequencies.

All lengths are in metres, angles in radians, frequencies in Hz.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

INCH = 0.0254


@dataclass(frozen=True)
class BearingGeometry:
    """Geometry of a deep-groove ball bearing.

    Attributes
    ----------
    name : preset name.
    n_balls : number of rolling elements Z.
    ball_diameter_m : ball diameter d (m).
    pitch_diameter_m : pitch diameter D_p (m).
    contact_angle_rad : nominal contact angle alpha (rad).
    groove_ratio_inner, groove_ratio_outer : groove radius / ball diameter (f_i, f_o).
    width_m : ring width (m); bounds the axial length of a defect.
    """

    name: str
    n_balls: int
    ball_diameter_m: float
    pitch_diameter_m: float
    contact_angle_rad: float = 0.0
    groove_ratio_inner: float = 0.52
    groove_ratio_outer: float = 0.52
    width_m: float = 14.0e-3

    @property
    def gamma(self) -> float:
        """d cos(alpha) / D_p (dimensionless)."""
        return self.ball_diameter_m * math.cos(self.contact_angle_rad) / self.pitch_diameter_m

    def to_dict(self) -> dict:
        return asdict(self)


# The paper's 6204: Z = 8, d = 7.938 mm. The paper's fault line of 92.19 Hz at 1800 r/min needs
# D_p = 34.25 mm (the catalogue mean diameter (20 + 47) / 2 = 33.5 mm would give 91.57 Hz).
PRESETS: dict[str, BearingGeometry] = {
    "6204": BearingGeometry("6204", 8, 7.938e-3, 34.25e-3, width_m=14.0e-3),
    # CWRU drive end: SKF 6205-2RS JEM.
    "6205": BearingGeometry("6205", 9, 0.3126 * INCH, 1.537 * INCH, width_m=15.0e-3),
    # CWRU fan end: SKF 6203-2RS JEM.
    "6203": BearingGeometry("6203", 8, 0.2656 * INCH, 1.122 * INCH, width_m=12.0e-3),
    # MFPT test bearing (NICE bearing).
    "mfpt": BearingGeometry("mfpt", 8, 0.235 * INCH, 1.245 * INCH, width_m=0.5 * INCH),
}


def get_bearing(name: str) -> BearingGeometry:
    """Return the preset called ``name`` (``6204``, ``6205``, ``6203``, ``mfpt``)."""
    try:
        return PRESETS[str(name)]
    except KeyError:
        raise ValueError(f"bearing: unknown preset {name!r}; allowed: {', '.join(sorted(PRESETS))}") from None


def bearing_from_dict(data: dict) -> BearingGeometry:
    """Build a custom geometry from a mapping (lengths in m or, with ``*_mm`` keys, in mm)."""
    values = dict(data)
    for key in ("ball_diameter", "pitch_diameter", "width"):
        if f"{key}_mm" in values:
            values[f"{key}_m"] = float(values.pop(f"{key}_mm")) * 1e-3
    if "contact_angle_deg" in values:
        values["contact_angle_rad"] = math.radians(float(values.pop("contact_angle_deg")))
    values.setdefault("name", "custom")
    required = ("n_balls", "ball_diameter_m", "pitch_diameter_m")
    missing = [k for k in required if k not in values]
    if missing:
        raise ValueError(f"bearing geometry: missing {', '.join(missing)}")
    geom = BearingGeometry(**values)
    if geom.n_balls < 3 or not 0 < geom.ball_diameter_m < geom.pitch_diameter_m:
        raise ValueError("bearing geometry: need n_balls >= 3 and 0 < ball_diameter < pitch_diameter")
    return geom


@dataclass(frozen=True)
class FaultFrequencies:
    """Kinematic fault frequencies in Hz (no slip)."""

    shaft_hz: float
    bpfo: float
    bpfi: float
    bsf: float
    ftf: float

    def to_dict(self) -> dict:
        return asdict(self)


def fault_frequencies(geometry: BearingGeometry, shaft_hz: float) -> FaultFrequencies:
    """Ball-pass frequencies of outer and inner race, ball spin and cage frequencies (Hz).

    ``shaft_hz`` is the inner-ring rotation rate in Hz (r/min / 60), outer ring fixed.
    BSF is the ball spin frequency (a spall on the ball strikes at twice it).
    """
    g = geometry.gamma
    z = geometry.n_balls
    return FaultFrequencies(
        shaft_hz=shaft_hz,
        bpfo=0.5 * z * shaft_hz * (1.0 - g),
        bpfi=0.5 * z * shaft_hz * (1.0 + g),
        bsf=geometry.pitch_diameter_m / (2.0 * geometry.ball_diameter_m) * shaft_hz * (1.0 - g * g),
        ftf=0.5 * shaft_hz * (1.0 - g),
    )
