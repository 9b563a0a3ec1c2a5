"""The linearised model's housing mode against the damping ratio estimated from the simulated signal.

Tolerance 15 %: the estimate comes from defect ring-downs of a nonlinear, time-varying model. (1) The grease
force is clipped at zero (a contact never pulls), so the damping is slightly amplitude-dependent; (2) a
ring-down lasts about 3 time constants, during which the cage turns about 27 deg, and the linearised
housing-mode ratio varies by about 5 % over the cage positions; (3) the estimators have a few per cent of
bias of their own (the analysis tests allow 5 %). Observed: 0.0521 (linear) vs 0.049 (fit) at the default
point, 0.0171 vs 0.016 at c_b = 50 N s/m, 0.0044 vs 0.0043 without grease damping.
"""

import numpy as np
import pytest

from bearing_sim_ros.analysis.damping import estimate_damping
from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.model.linearize import housing_mode_over_cage, linearize
from bearing_sim_ros.model.simulator import BearingSimulator

TOL = 0.15


def test_housing_mode_identified_by_eigenvector():
    lin = linearize(SimConfig())
    m = lin.housing_mode
    # the mode that dominates the housing acceleration after a strike: vertical ring motion, ~1.8 kHz
    assert 1600.0 < m.damped_hz < 2100.0
    assert m.energy_share["inner_y"] + m.energy_share["outer_y"] > 0.9
    assert m.strike_response == max(
        md.strike_response
        for md in lin.modes
        if sum(md.energy_share[k] for k in ("inner_x", "inner_y", "outer_x", "outer_y")) > 0.5
    )
    # the equilibrium is a real one: unloaded balls held on the outer raceway by centrifugal force
    assert np.all(lin.outer_forces_n > 0.05)
    assert abs(lin.outer_forces_n.max() - 46.7) < 3.0


def test_zeta_grows_with_ball_damping():
    z = [linearize(SimConfig({"damping_ns_per_m": c})).housing_mode.zeta for c in (1e-3, 50.0, 150.0)]
    assert z[0] < z[1] < z[2]


def test_cage_sweep_varies_little():
    sw = housing_mode_over_cage(SimConfig(), n_phases=5)
    assert sw.zeta.max() / sw.zeta.min() < 1.1


@pytest.mark.parametrize("c_b", [None, 50.0, 1e-3])  # None: the grease model (192 N s/m)
def test_linearised_zeta_matches_signal_estimate(c_b):
    cfg = SimConfig({"damping_ns_per_m": c_b}) if c_b else SimConfig()
    sim = BearingSimulator(cfg)
    lin = linearize(sim).housing_mode
    fs = sim.sample_rate_hz
    x = sim.advance(int(0.5 * fs))
    band = (0.55 * lin.damped_hz, 1.65 * lin.damped_hz)
    est = estimate_damping(x, fs, band_hz=band, period_s=1.0 / sim.fault_frequencies().bpfo, method="fit")
    assert abs(est.ringing_hz - lin.damped_hz) / lin.damped_hz < 0.03
    assert abs(est.zeta - lin.zeta) / lin.zeta < TOL, (est.zeta, lin.zeta)
