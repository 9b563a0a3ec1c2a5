"""Hertz constants and contact ellipse against the formulas, with numbers worked out by hand for the
paper's 6204 (d = 7.938 mm, D_p = 34.25 mm, f = 0.52, E = 208 GPa, nu = 0.3)."""

import math

import pytest

from bearing_sim_ros.model.defect import ball_drop
from bearing_sim_ros.model.geometry import get_bearing
from bearing_sim_ros.model.hertz import edge_load_fraction, raceway_contacts, series_stiffness

# Worked by hand: r = 3.969 mm, inner race 13.156 mm, outer race 21.094 mm, groove 4.12776 mm.
# R_x = 1/(1/r +- 1/R_race), R_y = 1/(1/r - 1/r_groove); k, E, F by the Hamrock-Brewe fits.
HAND = {
    "inner": dict(
        rx=3.04912e-3, ry=103.194e-3, k=9.7102, E=1.01793, F=3.64885, K=2.5893e10, a20=0.362163e-3, b20=37.2972e-6
    ),
    "outer": dict(
        rx=4.88888e-3, ry=103.194e-3, k=7.1916, E=1.02857, F=3.36450, K=2.73326e10, a20=0.346206e-3, b20=48.1403e-6
    ),
}


@pytest.fixture(scope="module")
def contacts():
    inner, outer = raceway_contacts(get_bearing("6204"), 208e9, 0.3)
    return {"inner": inner, "outer": outer}


@pytest.mark.parametrize("side", ["inner", "outer"])
def test_hertz_constants_match_hand_computation(contacts, side):
    c, h = contacts[side], HAND[side]
    assert c.rx == pytest.approx(h["rx"], rel=1e-4)
    assert c.ry == pytest.approx(h["ry"], rel=1e-4)
    assert c.kappa == pytest.approx(h["k"], rel=1e-4)
    assert c.elliptic_e == pytest.approx(h["E"], rel=1e-4)
    assert c.elliptic_f == pytest.approx(h["F"], rel=1e-4)
    assert c.stiffness == pytest.approx(h["K"], rel=1e-4)


@pytest.mark.parametrize("side", ["inner", "outer"])
def test_contact_ellipse_semi_axes_at_20_newton(contacts, side):
    a, b = contacts[side].semi_axes(20.0)
    assert a == pytest.approx(HAND[side]["a20"], rel=1e-4)
    assert b == pytest.approx(HAND[side]["b20"], rel=1e-4)
    # Peak pressure from its definition, and the ellipse elongated across the groove.
    assert contacts[side].peak_pressure(20.0) == pytest.approx(3 * 20.0 / (2 * math.pi * a * b), rel=1e-12)
    assert a / b == pytest.approx(contacts[side].kappa, rel=1e-9)


def test_stiffnesses_near_model_md_values(contacts):
    # ../shared/MODEL.md: K_i about 2.6e10, K_o about 2.7e10, in series about 9.4e9 N/m^1.5.
    k_s = series_stiffness(contacts["inner"].stiffness, contacts["outer"].stiffness)
    assert contacts["inner"].stiffness == pytest.approx(2.6e10, rel=0.02)
    assert contacts["outer"].stiffness == pytest.approx(2.7e10, rel=0.02)
    assert k_s == pytest.approx(9.4e9, rel=0.02)
    # Series springs: both contacts carry the same load, deflections add.
    q = 30.0
    d_sum = (q / contacts["inner"].stiffness) ** (2 / 3) + (q / contacts["outer"].stiffness) ** (2 / 3)
    assert (q / k_s) ** (2 / 3) == pytest.approx(d_sum, rel=1e-12)


def test_edge_load_fraction_integrates_the_hertz_strip_load():
    # The strip load 1 - u^2 integrated numerically (midpoint rule) against G(u2) - G(u1).
    n = 200000
    for lo, hi in [(-1, 1), (-1, 0), (-0.3, 0.7), (0.5, 3.0), (-5, -1)]:
        lo_c, hi_c = max(lo, -1), min(hi, 1)
        if hi_c <= lo_c:
            expected = 0.0
        else:
            du = (hi_c - lo_c) / n
            expected = sum(1 - (lo_c + (i + 0.5) * du) ** 2 for i in range(0, n, 100)) * du * 100 * 0.75
        assert edge_load_fraction(lo, hi) == pytest.approx(expected, abs=2e-4)
    assert edge_load_fraction(-1, 1) == pytest.approx(1.0)


def test_ball_drop_into_the_paper_defect():
    # 0.2 mm slot: the ball's sagitta over 0.1 mm is 1.2598 um, the raceway's 0.2370 um: drop 1.0228 um.
    r, r_o = 7.938e-3 / 2, 34.25e-3 / 2 + 7.938e-3 / 2
    drop = ball_drop(0.1e-3, r, r_o, depth_m=1.0e-3)
    assert drop == pytest.approx(1.0228e-6, rel=1e-3)
    assert drop < 1.0e-3  # never reaches the 1.0 mm bottom
    assert ball_drop(0.1e-3, r, r_o, depth_m=0.5e-6) == pytest.approx(0.5e-6)
