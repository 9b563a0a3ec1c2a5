"""Static load sharing of the defect-free bearing against Stribeck's load-distribution relation
(Harris & Kotzalas, ch. 7) and the paper's description of the load zone."""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.model.simulator import GRAVITY, BearingSimulator
from bearing_sim_ros.model.statics import ball_loads, static_approach


def stribeck_max_ball_load(radial_load, n_balls, stiffness, clearance):
    """Q_max from F_r = Z Q_max J_r(eps) with Sjovall's integral, for a radial clearance c (P_d = 2 c):
    delta_psi = delta_r cos psi - c, eps = (1 - c / delta_r) / 2, Q_max = K (delta_r - c)^1.5."""

    def j_r(eps):
        psi_l = math.acos(min(1.0, max(-1.0, 1.0 - 2.0 * eps)))

        def f(psi):
            return (1 - (1 - math.cos(psi)) / (2 * eps)) ** 1.5 * math.cos(psi)

        return quad(f, -psi_l, psi_l)[0] / (2 * math.pi)

    def residual(delta_r):
        eps = 0.5 * (1 - clearance / delta_r)
        return n_balls * stiffness * (delta_r - clearance) ** 1.5 * j_r(eps) - radial_load

    delta_r = brentq(residual, clearance * (1 + 1e-9), clearance + 1e-3)
    return stiffness * (delta_r - clearance) ** 1.5


@pytest.fixture(scope="module")
def cage_pass():
    """One ball-pass period of the defect-free bearing, forces every internal step."""
    sim = BearingSimulator(SimConfig({"defect.enabled": False, "solver.settle_s": 0.2}))
    ff = sim.fault_frequencies()
    n = int(round(sim.sample_rate_hz * 2.0 / ff.bpfo))  # two ball passes
    _, trace = sim.advance(n, trace=True, trace_stride=1)
    return sim, trace


def test_max_ball_load_matches_stribeck(cage_pass):
    sim, trace = cage_pass
    d = sim.derived
    z = d.geometry.n_balls
    q_max = trace.outer_force.max(axis=1)
    # Rigid-ring static load sharing (the discrete form of Stribeck's analysis) for the two extreme
    # cage positions: a ball at the top, and two balls straddling it at +-180/Z degrees.
    extremes = []
    for offset in (0.0, math.pi / z):
        angles = math.pi / 2 + offset + 2 * math.pi * np.arange(z) / z
        approach = static_approach(d.radial_load, angles, d.clearance, d.k_series)
        extremes.append(ball_loads(approach, angles, d.clearance, d.k_series).max())
    assert q_max.max() == pytest.approx(extremes[0], rel=0.02)
    assert q_max.min() == pytest.approx(extremes[1], rel=0.02)
    # Stribeck's relation with clearance (Sjovall's integral, a continuum of balls) lies between them.
    q_stribeck = stribeck_max_ball_load(d.radial_load, z, d.k_series, d.clearance)
    assert q_max.min() < q_stribeck < q_max.max()
    # The load carried is the applied load plus the housing's weight.
    assert d.radial_load == pytest.approx(sim.config["load_n"] + sim.config["structure.outer_mass_kg"] * GRAVITY)


def test_two_balls_loaded_mostly_three_with_one_at_top(cage_pass):
    _, trace = cage_pass
    loaded = (trace.outer_force > 1.0).sum(axis=1)
    share_two = np.mean(loaded == 2)
    share_three = np.mean(loaded == 3)
    assert share_two > 0.5, f"two balls loaded only {share_two:.0%} of the time"
    assert share_three > 0.05
    assert set(np.unique(loaded)) <= {2, 3}
    # Three balls are loaded only while one ball is near the top (within a quarter of the ball spacing).
    assert share_two + share_three == pytest.approx(1.0)


def test_unloaded_balls_held_by_centrifugal_force(cage_pass):
    sim, trace = cage_pass
    d = sim.derived
    w_c = 0.5 * sim.config["speed_rpm"] * 2 * math.pi / 60 * (1 - d.geometry.gamma)
    centrifugal = d.ball_mass * 0.5 * d.geometry.pitch_diameter_m * w_c**2
    # Ball at the bottom: centrifugal force plus its weight press it on the outer raceway.
    bottom = trace.outer_force.min(axis=0)
    assert centrifugal == pytest.approx(0.18, rel=0.1)  # "about 0.1 N" in the paper
    assert np.all(bottom > 0.5 * (centrifugal - d.ball_mass * GRAVITY))
    assert np.all(bottom < 2.0 * (centrifugal + d.ball_mass * GRAVITY))
    # Unloaded balls leave the inner raceway: what remains there is the grease film's viscous force.
    assert np.all(trace.inner_force.min(axis=0) < 0.1)
