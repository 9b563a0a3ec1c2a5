"""Geometry of localised defects: a slot across the outer raceway, across the inner raceway, or on a ball.

The ball, radius r, cannot reach the bottom of a narrow slot: it rests on the slot's edges. With its centre
a distance x from the nearer edge (measured along the raceway), the ball's surface sits below the intact
raceway by the sum or difference of two sagittas, the ball's and the raceway's own (radius R):

    outer raceway (concave, curving towards the ball):  H(x) = (r - sqrt(r^2 - x^2)) - (R_o - sqrt(R_o^2 - x^2))
    inner raceway (convex, curving away from the ball):  H(x) = (r - sqrt(r^2 - x^2)) + (R_i - sqrt(R_i^2 - x^2))

which is largest at the slot centre, x = w/2. The slot depth is only a limit on H: for the paper's
0.2 mm x 1.0 mm slot the ball drops about 1.0 um (1.26 um for the ball's sagitta alone, less 0.24 um of
raceway curvature) and never reaches the 1.0 mm bottom; the same slot in the inner raceway of the 6204
drops it 1.26 + 0.38 = 1.64 um.

A slot on the ball's surface gives the same gap against each raceway in turn (its edges are then on the
ball): the concave formula against the outer raceway, the convex one against the inner raceway.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


def ball_drop(
    x_m: float, ball_radius_m: float, raceway_radius_m: float, depth_m: float = math.inf, convex: bool = False
) -> float:
    """Drop H (m) of a ball whose centre is ``x_m`` (m) from the supporting edge, limited by ``depth_m`` (m).

    ``convex=False``: a concave raceway (the outer race; the sagittas subtract); ``convex=True``: a convex
    raceway (the inner race; they add)."""
    x = max(0.0, x_m)
    if x >= ball_radius_m:
        return depth_m
    sign = 1.0 if convex else -1.0
    h = (ball_radius_m - math.sqrt(ball_radius_m**2 - x**2)) + sign * (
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


@dataclass(frozen=True)
class InnerRaceDefect:
    """A slot in the inner raceway, turning with the shaft.

    angle_rad : centre position at t = 0 in the shaft frame, from +x towards +y (then + the shaft angle).
    width_m : extent in the rolling direction; depth_m : depth (a limit on the drop).
    """

    angle_rad: float
    width_m: float
    depth_m: float

    def max_drop(self, ball_radius_m: float, raceway_radius_m: float) -> float:
        """The largest drop of the ball into the slot (m), at the slot centre (convex raceway)."""
        return ball_drop(0.5 * self.width_m, ball_radius_m, raceway_radius_m, self.depth_m, convex=True)


@dataclass(frozen=True)
class BallDefect:
    """A slot on one ball's rolling circumference, turning with the ball's spin.

    index : which ball (0 = the ball at angle 0 at t = 0).
    angle_rad : spin phase at t = 0, the slot centre's angle from the ball's outward radial direction
        (0 = facing the outer raceway, pi = facing the inner raceway).
    width_m : extent along the ball's circumference; depth_m : depth (a limit on the drop).
    """

    index: int
    angle_rad: float
    width_m: float
    depth_m: float

    def max_drop(self, ball_radius_m: float, raceway_radius_m: float, convex: bool) -> float:
        """The largest drop (m) of the slot over a raceway of radius ``raceway_radius_m`` (m): ``convex=True``
        for the inner raceway, ``False`` for the outer."""
        return ball_drop(0.5 * self.width_m, ball_radius_m, raceway_radius_m, self.depth_m, convex=convex)
