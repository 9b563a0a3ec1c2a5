"""effects.defect_edge: rough outer-race defect edges, a width drawn per ball and pass (model/kernel.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from bearing_sim_ros.analysis.scheme_agreement import agreement
from bearing_sim_ros.model import kernel as K
from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.model.simulator import BearingSimulator

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))

import bench_realism  # noqa: E402

FS = 20000.0


def _edge(cv_percent: float, **more) -> SimConfig:
    return SimConfig({"effects.defect_edge.enabled": True, "effects.defect_edge.width_cv_percent": cv_percent, **more})


def test_the_width_factor_has_mean_one_the_given_spread_and_no_memory() -> None:
    cv = 0.10
    f = np.array([[K.edge_width_factor(cv, 3.0, j, rev) for rev in range(-50, 1950)] for j in range(9)])
    assert abs(f.mean() - 1.0) < 0.005
    assert f.std() == pytest.approx(cv, rel=0.05)
    # one pass tells nothing of the next, nor of another ball's
    assert abs(np.corrcoef(f[:, :-1].ravel(), f[:, 1:].ravel())[0, 1]) < 0.05
    assert abs(np.corrcoef(f[0], f[1])[0, 1]) < 0.08
    # a function of (seed, ball, pass) only: the same call, the same factor; another seed, others
    assert K.edge_width_factor(cv, 3.0, 4, 17) == K.edge_width_factor(cv, 3.0, 4, 17)
    other = np.array([K.edge_width_factor(cv, 4.0, 0, rev) for rev in range(-50, 1950)])
    assert not np.allclose(other, f[0])


def test_rough_edges_spread_the_impact_amplitudes_not_their_intervals() -> None:
    """bench_realism's independent impact finder on the bearing's own output (no noise, no chain): the clean
    model's impacts are identical; the spread grows with the edges' roughness; the intervals stay periodic
    (cage slip is what jitters them)."""
    rows = {}
    for cv in (0.0, 10.0, 30.0):
        cfg = SimConfig() if cv == 0.0 else _edge(cv)
        sim = BearingSimulator(cfg)
        x = sim.advance(int(2.0 * FS))
        rows[cv] = bench_realism.figures(x, FS, sim.fault_frequencies().bpfo)
    assert rows[0.0]["amp_cv"] < 1.0
    assert 3.0 < rows[10.0]["amp_cv"] < rows[30.0]["amp_cv"] / 1.8
    assert all(r["interval_cv"] < 1.0 for r in rows.values())
    # the BPFO line is still there, well above the floor
    assert rows[30.0]["env_snr_db"] > 25.0


def test_rough_edges_are_reproducible_chunk_invariant_and_seeded() -> None:
    cfg = _edge(20.0, seed=5)
    whole = BearingSimulator(cfg).advance(8000)
    sim = BearingSimulator(cfg)
    np.testing.assert_array_equal(whole, np.concatenate([sim.advance(n) for n in (1000, 3000, 4000)]))
    np.testing.assert_array_equal(whole, BearingSimulator(cfg).advance(8000))
    assert not np.allclose(whole, BearingSimulator(_edge(20.0, seed=6)).advance(8000))


def test_rough_edges_under_the_exponential_scheme_agree_with_fine_rk4() -> None:
    """The same per-pass widths in every integrator (the factor is stateless) and the exponential scheme's event
    refinement at each pass's own edge: krogstad_rk4 at its default step against classical RK4 at 1.25 us on
    0.5 s, the criterion of test_kernel_exp's clean-model check (RMS, BPFO line, damping, bands within 1 %).
    Measured: band_max 0.55 % (0.61 % with the refinement at the nominal edge)."""
    n = int(0.5 * FS)
    ref = BearingSimulator(_edge(20.0, **{"solver.scheme": "rk4", "solver.step_s": 1.0 / (FS * 40)}))
    x_ref = ref.advance(n)
    x = BearingSimulator(_edge(20.0, **{"solver.scheme": "krogstad_rk4"})).advance(n)
    a = agreement(x, x_ref, FS, ref.fault_frequencies().bpfo)
    assert max(a.rms, a.bpfo_line, a.zeta, a.band_weighted, a.band_top, a.band_max) < 0.01, a
