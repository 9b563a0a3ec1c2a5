"""Axial spring preload of a deep-groove ball bearing, and its equivalent in the planar (radial) model.

Small electric motors hold one bearing against a wave spring so that the balls never run unloaded; SKF's rule
for the spring force is ``F_a = k d`` with ``F_a`` in kN, ``d`` the bore in mm and ``k = 0.005 ... 0.01``
(SKF, *Rolling bearings* catalogue, "Preloading with springs"): 125-250 N for a 6205 (25 mm bore).

An axial load pushes the rings apart axially until the balls contact at an angle ``alpha`` set by the
clearance and the groove curvature (Harris & Kotzalas, *Essential concepts of bearing technology*, ch. 7,
"thrust load"):

    F_a / (Z K (B d)^1.5) = sin(alpha) (cos(alpha_0) / cos(alpha) - 1)^1.5,
    cos(alpha_0) = 1 - P_d / (2 B d),   B = f_i + f_o - 1,

``K`` the two contacts' series stiffness (N/m^1.5), ``d`` the ball diameter, ``P_d`` the diametral clearance.
Every ball then carries the normal load ``Q_a = F_a / (Z sin alpha)`` at the normal approach
``delta_a = B d (cos(alpha_0) / cos(alpha) - 1)``.

The simulator's model is planar: it has no axial degree of freedom. It represents the preload by the radial
interference that gives each ball the same normal load with concentric rings, ``-delta_a`` as the radial
clearance (the contacts' stiffness, the contact ellipse and the defect-edge load integration all follow from
the ball load, which is what makes the strike of a ball on a defect). The approximation: the contact-angle
geometry itself (a few degrees off radial) is left out, as the radial model leaves it out without preload.
"""

from __future__ import annotations

import math

from scipy.optimize import brentq

from .geometry import BearingGeometry

__all__ = ["ThrustContact", "thrust_contact", "skf_spring_preload_n"]


def skf_spring_preload_n(bore_mm: float, k: float = 0.0075) -> float:
    """SKF's spring preload for a deep-groove ball bearing, ``F_a = k d`` (N): ``bore_mm`` the bore (mm),
    ``k`` the factor (0.005 ... 0.01; the middle by default)."""
    if not 0.005 <= k <= 0.01:
        raise ValueError(f"k: {k} is outside SKF's range 0.005 ... 0.01")
    return k * bore_mm * 1e3


class ThrustContact:
    """The contact state of a deep-groove ball bearing under a pure axial load.

    Attributes: ``contact_angle_rad`` (alpha), ``free_contact_angle_rad`` (alpha_0, at first touch),
    ``ball_load_n`` (Q_a, N, each ball), ``normal_approach_m`` (delta_a, m, both contacts together).
    """

    def __init__(self, contact_angle_rad: float, free_contact_angle_rad: float, ball_load_n: float, approach_m: float):
        self.contact_angle_rad = contact_angle_rad
        self.free_contact_angle_rad = free_contact_angle_rad
        self.ball_load_n = ball_load_n
        self.normal_approach_m = approach_m

    def __repr__(self) -> str:
        return (
            f"ThrustContact(alpha={math.degrees(self.contact_angle_rad):.2f} deg, "
            f"alpha_0={math.degrees(self.free_contact_angle_rad):.2f} deg, Q={self.ball_load_n:.1f} N, "
            f"delta={self.normal_approach_m * 1e6:.2f} um)"
        )


def thrust_contact(
    geometry: BearingGeometry, axial_load_n: float, clearance_m: float, k_series: float
) -> ThrustContact:
    """The contact angle, ball load and normal approach of ``geometry`` under ``axial_load_n`` (N) with the
    radial clearance ``clearance_m`` (m, each side: half the diametral clearance) and the series contact
    stiffness ``k_series`` (N/m^1.5). Solved by bracketing on alpha (the left side rises monotonically from
    alpha_0)."""
    if axial_load_n < 0.0:
        raise ValueError(f"axial_load_n: {axial_load_n} is negative")
    if clearance_m <= 0.0:
        raise ValueError("a thrust contact angle needs a positive clearance (the rings must move apart)")
    bd = (geometry.groove_ratio_inner + geometry.groove_ratio_outer - 1.0) * geometry.ball_diameter_m
    cos_a0 = 1.0 - (2.0 * clearance_m) / (2.0 * bd)
    alpha_0 = math.acos(cos_a0)
    if axial_load_n == 0.0:
        return ThrustContact(alpha_0, alpha_0, 0.0, 0.0)
    target = axial_load_n / (geometry.n_balls * k_series * bd**1.5)

    def residual(alpha: float) -> float:
        return math.sin(alpha) * (cos_a0 / math.cos(alpha) - 1.0) ** 1.5 - target

    alpha = brentq(residual, alpha_0, 0.5 * math.pi - 1e-9, xtol=1e-14)
    approach = bd * (cos_a0 / math.cos(alpha) - 1.0)
    return ThrustContact(alpha, alpha_0, axial_load_n / (geometry.n_balls * math.sin(alpha)), approach)
