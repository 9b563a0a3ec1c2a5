"""Grease properties and the ball-raceway damping coefficient c_b they give.

Formula (an empirical power law, this package's own model):

    c_b = c_ref * (nu(T) / nu_ref)^A * (n / n_ref)^(-B) * (W / W_ref)^(-C)

- ``nu(T)``: base-oil kinematic viscosity at the operating temperature, interpolated between the
  SKF datasheet values at 40 and 100 degC by Walther's equation (ASTM D341):
  ``log10(log10(nu + 0.7)) = a - b log10(T_K)``.
- ``n``: shaft speed (r/min); ``W``: radial load carried by the bearing (N).
- Reference point: ``c_ref = 200 N s/m`` for ``nu_ref = 110 mm^2/s`` (LGMT 2 at 40 degC), ``n_ref = 1800 r/min``,
  ``W_ref = 42.6 N + housing weight``. That puts the paper's working points inside the 150-350 N s/m that
  Mitsuya et al. measured on 6200 bearings and inside Kramer's (0.25-2.5) 1e-5 s x K_lin range.
- Exponents ``A = 0.3, B = 0.25, C = 0.2``: chosen to reproduce the three trends the paper reports in its
  figure 9 (c_b rises with viscosity, falls with speed and with load; the latter two agree with Nonato &
  Cavalca's EHL point-contact results). The paper's own values are lost from our copy: these exponents are
  assumptions, and the intended use is to calibrate c_b against a measured damping ratio
  (``bearing-sim calibrate-damping``) and pass it as ``damping_ns_per_m``, which overrides this model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .constants import GRAVITY, PAPER_LOAD_N


@dataclass(frozen=True)
class Grease:
    """An SKF grease: base-oil kinematic viscosity (mm^2/s) at 40 and 100 degC."""

    name: str
    title: str
    nu40_mm2_s: float
    nu100_mm2_s: float

    def viscosity(self, temperature_c: float) -> float:
        """Base-oil kinematic viscosity (mm^2/s) at ``temperature_c`` by Walther's equation."""
        t1, t2 = math.log10(313.15), math.log10(373.15)
        y1 = math.log10(math.log10(self.nu40_mm2_s + 0.7))
        y2 = math.log10(math.log10(self.nu100_mm2_s + 0.7))
        slope = (y2 - y1) / (t2 - t1)
        y = y1 + slope * (math.log10(temperature_c + 273.15) - t1)
        return 10.0 ** (10.0**y) - 0.7


GREASES: dict[str, Grease] = {
    "LGHP2": Grease("LGHP2", "SKF LGHP 2", 96.0, 10.5),
    "LGMT2": Grease("LGMT2", "SKF LGMT 2", 110.0, 11.0),
    "LGEV2": Grease("LGEV2", "SKF LGEV 2", 1020.0, 58.0),
}

C_REF_NS_PER_M = 200.0
NU_REF_MM2_S = 110.0
SPEED_REF_RPM = 1800.0
VISCOSITY_EXPONENT = 0.3
SPEED_EXPONENT = 0.25
LOAD_EXPONENT = 0.2


def get_grease(name: str) -> Grease:
    try:
        return GREASES[name.replace(" ", "").upper()]
    except KeyError:
        raise ValueError(f"grease: unknown grease {name!r}; allowed: {', '.join(GREASES)}") from None


def reference_load_n(outer_mass_kg: float) -> float:
    """The grease model's reference radial load ``W_ref`` (N): the paper's 42.6 N plus the housing's weight
    (``outer_mass_kg`` in kg)."""
    return PAPER_LOAD_N + outer_mass_kg * GRAVITY


def ball_raceway_damping(
    grease: str, speed_rpm: float, radial_load_n: float, temperature_c: float, reference_load_n: float
) -> float:
    """Ball-raceway viscous damping coefficient c_b (N s/m) from the grease model (see module docstring):
    ``speed_rpm`` in r/min, ``radial_load_n`` and ``reference_load_n`` (:func:`reference_load_n`) in N,
    ``temperature_c`` in degC."""
    nu = get_grease(grease).viscosity(temperature_c)
    speed = max(speed_rpm, 1.0)
    load = max(radial_load_n, 1.0)
    return (
        C_REF_NS_PER_M
        * (nu / NU_REF_MM2_S) ** VISCOSITY_EXPONENT
        * (speed / SPEED_REF_RPM) ** -SPEED_EXPONENT
        * (load / reference_load_n) ** -LOAD_EXPONENT
    )
