"""Physical constants and reference values of the model, each defined once."""

from __future__ import annotations

#: Standard gravity (m/s^2), acting downward (-y) on rings, housing and balls.
GRAVITY: float = 9.80665
#: The paper's working radial load (N): the default ``load_n`` and the grease model's reference load
#: (plus the housing's weight, :func:`bearing_sim_ros.model.grease.reference_load_n`).
PAPER_LOAD_N: float = 42.6
#: The paper's working points: (radial load N, shaft speed r/min).
PAPER_WORKING_POINTS: tuple[tuple[float, float], ...] = (
    (23.0, 1200.0),
    (23.0, 1800.0),
    (PAPER_LOAD_N, 1200.0),
    (PAPER_LOAD_N, 1800.0),
)
