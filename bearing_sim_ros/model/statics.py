"""Static load sharing of a radially loaded ball bearing (no defect, rigid rings).

Used for the simulator's starting point and, in the tests, as the quasi-static reference the dynamic
model is compared with (Harris & Kotzalas, ch. 7: load distribution).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq


def ball_loads(
    ring_approach_m: float,
    angles_rad: np.ndarray,
    clearance_m: float,
    stiffness: float,
    load_direction_rad: float = math.pi / 2,
) -> np.ndarray:
    """Ball loads (N) for a relative radial approach of the rings ``ring_approach_m`` towards
    ``load_direction_rad``: Q_j = K (delta_r cos psi_j - c)_+^1.5, psi_j measured from the load direction."""
    psi = np.asarray(angles_rad) - load_direction_rad
    deformation = ring_approach_m * np.cos(psi) - clearance_m
    return stiffness * np.clip(deformation, 0.0, None) ** 1.5


def static_approach(
    radial_load_n: float,
    angles_rad: np.ndarray,
    clearance_m: float,
    stiffness: float,
    load_direction_rad: float = math.pi / 2,
) -> float:
    """Relative ring approach delta_r (m) at which the ball loads balance ``radial_load_n``."""
    if radial_load_n <= 0.0:
        return clearance_m
    psi = np.asarray(angles_rad) - load_direction_rad

    def residual(delta_r: float) -> float:
        q = ball_loads(delta_r, angles_rad, clearance_m, stiffness, load_direction_rad)
        return float(np.sum(q * np.cos(psi))) - radial_load_n

    hi = clearance_m + 1e-9
    while residual(hi) < 0.0:
        hi = clearance_m + 2.0 * (hi - clearance_m) + 1e-9
    return brentq(residual, clearance_m, hi, xtol=1e-15, rtol=1e-12)
