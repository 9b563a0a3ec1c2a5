"""Axial spring preload (model/preload.py): Harris' thrust-contact relation against the Hertz law, SKF's rule,
and the simulated load sharing of a preloaded bearing against rigid-ring statics."""

import math

import numpy as np
import pytest

from bearing_sim_ros.model.config import ConfigError, SimConfig
from bearing_sim_ros.model.geometry import get_bearing
from bearing_sim_ros.model.hertz import raceway_contacts, series_stiffness
from bearing_sim_ros.model.preload import skf_spring_preload_n, thrust_contact
from bearing_sim_ros.model.simulator import BearingSimulator
from bearing_sim_ros.model.statics import ball_loads, static_approach

GEOM = get_bearing("6205")
K_SERIES = series_stiffness(*(c.stiffness for c in raceway_contacts(GEOM)))


@pytest.mark.parametrize("axial_n", [10.0, 187.5, 1000.0])
def test_thrust_contact_ball_load_obeys_the_hertz_law(axial_n):
    """Two routes to the ball load: the statics Q = F_a / (Z sin alpha) and the Hertz law Q = K delta^1.5 at
    the approach that the contact-angle geometry gives; the solved alpha makes them agree."""
    tc = thrust_contact(GEOM, axial_n, 5e-6, K_SERIES)
    assert tc.ball_load_n == pytest.approx(K_SERIES * tc.normal_approach_m**1.5, rel=1e-8)
    assert tc.ball_load_n * GEOM.n_balls * math.sin(tc.contact_angle_rad) == pytest.approx(axial_n, rel=1e-12)
    assert tc.contact_angle_rad > tc.free_contact_angle_rad


def test_contact_angle_grows_with_load_from_the_free_angle():
    angles = [thrust_contact(GEOM, f, 5e-6, K_SERIES).contact_angle_rad for f in (1e-3, 50.0, 200.0, 2000.0)]
    free = thrust_contact(GEOM, 0.0, 5e-6, K_SERIES).free_contact_angle_rad
    assert angles[0] == pytest.approx(free, abs=1e-3) and np.all(np.diff(angles) > 0)
    # the free angle: cos(alpha_0) = 1 - P_d / (2 B d); a larger clearance, a larger angle
    assert thrust_contact(GEOM, 0.0, 15e-6, K_SERIES).free_contact_angle_rad > free


def test_skf_rule_and_bad_input():
    assert skf_spring_preload_n(25.0) == pytest.approx(187.5)
    assert skf_spring_preload_n(25.0, 0.005) == pytest.approx(125.0)
    with pytest.raises(ValueError, match="k"):
        skf_spring_preload_n(25.0, 0.02)
    with pytest.raises(ValueError, match="negative"):
        thrust_contact(GEOM, -1.0, 5e-6, K_SERIES)
    with pytest.raises(ConfigError, match="axial_preload_n.*clearance"):
        SimConfig({"bearing": "6205", "axial_preload_n": 100.0, "clearance_um": 0.0})


def test_preloaded_bearing_loads_every_ball_as_rigid_ring_statics_says():
    """No ball runs unloaded under the preload (without it, two or three of nine carry the load), and the
    largest and smallest ball loads are the rigid-ring load sharing of the preloaded bearing (the interference
    that the preload stands for, Harris ch. 7) within 2 %."""
    cfg = {"bearing": "6205", "defect.enabled": False, "solver.settle_s": 0.2, "sample_rate_hz": 12000.0}
    sim = BearingSimulator(SimConfig({**cfg, "axial_preload_n": 187.5}))
    d = sim.derived
    tc = thrust_contact(GEOM, 187.5, 5e-6, K_SERIES)
    assert d.clearance == pytest.approx(-tc.normal_approach_m)
    n = int(round(sim.sample_rate_hz / sim.fault_frequencies().bpfo))  # one ball pass
    _, trace = sim.advance(n, trace=True, trace_stride=1)
    z = GEOM.n_balls
    angles = math.pi / 2 + 2 * math.pi * np.arange(z) / z  # a ball at the load's centre
    static = ball_loads(
        static_approach(d.radial_load, angles, d.clearance, d.k_series), angles, d.clearance, d.k_series
    )
    assert trace.outer_force.min() > 0.5 * tc.ball_load_n
    assert trace.outer_force.max() == pytest.approx(static.max(), rel=0.02)
    assert trace.outer_force.min() == pytest.approx(static.min(), rel=0.02)
    _, free = BearingSimulator(SimConfig(cfg)).advance(n, trace=True, trace_stride=1)
    assert (free.outer_force < 1.0).sum(axis=1).min() >= z - 3
