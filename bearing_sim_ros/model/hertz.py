"""Hertzian point contact of a ball on a raceway (Harris & Kotzalas; Hamrock & Brewe 1983 fits).

Lengths in m, forces in N, stiffness K in N/m^1.5 so that ``Q = K * delta**1.5``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .geometry import BearingGeometry


@dataclass(frozen=True)
class HertzContact:
    """Constants of one ball-raceway contact.

    Attributes
    ----------
    rx, ry : effective radii of curvature in the rolling (x) and transverse (y) directions (m).
    r_eff : effective radius R = 1 / (1/rx + 1/ry) (m).
    kappa : ellipticity k = a / b (Hamrock-Brewe fit).
    elliptic_e, elliptic_f : approximations of the complete elliptic integrals E and F.
    e_eff : effective modulus E' (Pa).
    stiffness : K in Q = K delta^1.5 (N/m^1.5).
    """

    rx: float
    ry: float
    r_eff: float
    kappa: float
    elliptic_e: float
    elliptic_f: float
    e_eff: float
    stiffness: float

    def semi_axes(self, load_n: float) -> tuple[float, float]:
        """Semi-axes (a across the groove, b along the rolling direction) in m for ball load Q (N)."""
        q = max(load_n, 0.0)
        base = 6.0 * self.elliptic_e * q * self.r_eff / (math.pi * self.e_eff)
        a = (self.kappa**2 * base) ** (1.0 / 3.0)
        b = (base / self.kappa) ** (1.0 / 3.0)
        return a, b

    @property
    def b_coefficient(self) -> float:
        """b = b_coefficient * Q^(1/3): the rolling-direction semi-axis per cube root of load (m / N^(1/3))."""
        return (6.0 * self.elliptic_e * self.r_eff / (math.pi * self.kappa * self.e_eff)) ** (1.0 / 3.0)

    def peak_pressure(self, load_n: float) -> float:
        """Maximum Hertz pressure p0 = 3 Q / (2 pi a b) (Pa)."""
        a, b = self.semi_axes(load_n)
        return 0.0 if a == 0.0 else 3.0 * load_n / (2.0 * math.pi * a * b)

    def deflection(self, load_n: float) -> float:
        """Mutual approach delta (m) under load Q (N)."""
        return (max(load_n, 0.0) / self.stiffness) ** (2.0 / 3.0)

    def linear_stiffness(self, load_n: float) -> float:
        """Tangent stiffness dQ/d(delta) = 1.5 K delta^0.5 (N/m) at load Q."""
        return 1.5 * self.stiffness * math.sqrt(self.deflection(load_n))


def effective_modulus(youngs_modulus_pa: float, poisson_ratio: float) -> float:
    """E' for two bodies of the same material: 2 / E' = 2 (1 - nu^2) / E."""
    return youngs_modulus_pa / (1.0 - poisson_ratio**2)


def hertz_contact(rx: float, ry: float, youngs_modulus_pa: float = 208e9, poisson_ratio: float = 0.3) -> HertzContact:
    """Contact constants for effective radii ``rx`` (rolling direction) and ``ry`` (transverse), with ry >= rx."""
    if rx <= 0 or ry <= 0:
        raise ValueError("hertz_contact: effective radii must be positive (conforming contact?)")
    ratio = ry / rx
    kappa = 1.0339 * ratio**0.636
    e_int = 1.0003 + 0.5968 / ratio
    f_int = 1.5277 + 0.6023 * math.log(ratio)
    r_eff = 1.0 / (1.0 / rx + 1.0 / ry)
    e_eff = effective_modulus(youngs_modulus_pa, poisson_ratio)
    stiffness = math.pi * kappa * e_eff * math.sqrt(2.0 * e_int * r_eff / (9.0 * f_int**3))
    return HertzContact(rx, ry, r_eff, kappa, e_int, f_int, e_eff, stiffness)


def raceway_contacts(
    geometry: BearingGeometry, youngs_modulus_pa: float = 208e9, poisson_ratio: float = 0.3
) -> tuple[HertzContact, HertzContact]:
    """Inner and outer ball-raceway contacts of a deep-groove ball bearing.

    Rolling direction: ball (convex, radius d/2) on the inner raceway (convex, radius D_p/2 - d/2) or the
    outer raceway (concave, radius D_p/2 + d/2). Transverse: ball on the groove (concave, radius f d).
    """
    r = 0.5 * geometry.ball_diameter_m
    rp = 0.5 * geometry.pitch_diameter_m
    cos_a = math.cos(geometry.contact_angle_rad)
    race_i = (rp - r * cos_a) / cos_a
    race_o = (rp + r * cos_a) / cos_a
    inner = hertz_contact(
        1.0 / (1.0 / r + 1.0 / race_i),
        1.0 / (1.0 / r - 1.0 / (geometry.groove_ratio_inner * 2 * r)),
        youngs_modulus_pa,
        poisson_ratio,
    )
    outer = hertz_contact(
        1.0 / (1.0 / r - 1.0 / race_o),
        1.0 / (1.0 / r - 1.0 / (geometry.groove_ratio_outer * 2 * r)),
        youngs_modulus_pa,
        poisson_ratio,
    )
    return inner, outer


def series_stiffness(k_inner: float, k_outer: float) -> float:
    """Stiffness of the two contacts of one ball in series: K = (K_i^(-2/3) + K_o^(-2/3))^(-3/2)."""
    return (k_inner ** (-2.0 / 3.0) + k_outer ** (-2.0 / 3.0)) ** -1.5


def edge_load_fraction(u_low: float, u_high: float) -> float:
    """Fraction of a Hertz contact's load carried between ``u_low`` and ``u_high`` (in units of the
    semi-axis b along the rolling direction, ellipse centred at 0): G(u_high) - G(u_low) with
    G(u) = (3/4)(u - u^3/3), u clipped to [-1, 1]. Integrating the elliptical pressure
    p0 sqrt(1 - x^2/b^2 - y^2/a^2) across the ellipse width gives a strip load proportional to 1 - x^2/b^2,
    whose normalised integral is G (the paper's equation 7)."""

    def g(u: float) -> float:
        u = min(1.0, max(-1.0, u))
        return 0.75 * (u - u**3 / 3.0)

    return max(0.0, g(u_high) - g(u_low))
