"""Geometry of a localised outer-race defect (a slot across the raceway).

The ball, radius r, cannot reach the bottom of a narrow slot: it rests on the slot's edges. With its centre
a distance x from the nearer edge (measured along the raceway), the ball's surface sits below the intact
raceway by the difference of two sagittas, the ball's and the raceway's own (radius R_o, concave):

    H(x) = (r - sqrt(r^2 - x^2)) - (R_o - sqrt(R_o^2 - x^2))

which is largest at the slot centre, x = w/2. The slot depth is only a limit on H: for the paper's
0.2 mm x 1.0 mm slot the ball drops about 1.0 um (1.26 um for the ball's sagitta alone, less 0.24 um of
raceway curvature) and never reaches the 1.0 mm bottom.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def ball_drop(x_m: float, ball_radius_m: float, raceway_radius_m: float, depth_m: float = math.inf) -> float:
    """Drop H (m) of a ball whose centre is ``x_m`` from the supporting edge, limited by ``depth_m``."""
    x = max(0.0, x_m)
    if x >= ball_radius_m:
        return depth_m
    h = (ball_radius_m - math.sqrt(ball_radius_m**2 - x**2)) - (
        raceway_radius_m - math.sqrt(raceway_radius_m**2 - x**2)
    )
    return min(max(h, 0.0), depth_m)


@dataclass(frozen=True)
class OuterRaceDefect:
    """A slot in the outer raceway.

    angle_rad : centre position, from +x towards +y (pi/2 = top, the centre of the load zone).
    width_m : extent in the rolling direction; length_m : axial extent; depth_m : depth (a limit on the drop).
    """

    angle_rad: float
    width_m: float
    length_m: float
    depth_m: float

    def half_angle(self, raceway_radius_m: float) -> float:
        """Angular half-width seen from the bearing centre (rad)."""
        return 0.5 * self.width_m / raceway_radius_m

    def max_drop(self, ball_radius_m: float, raceway_radius_m: float) -> float:
        """The largest drop of the ball into the slot (m), at the slot centre."""
        return ball_drop(0.5 * self.width_m, ball_radius_m, raceway_radius_m, self.depth_m)
