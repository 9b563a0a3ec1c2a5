"""Reduced but honest hidden-effect tests of the discrepancy workflow (full version: bench/bench_discrepancy.py).

Short (1-2 s) records: a hidden resonance found through the CLI, a hidden damping found by the whole search, a
hidden unbalance fitted, a waviness order fit and a nothing-hidden case (the full search on the unbalance and
on a pair are ``long`` tests); the same thresholds as the issue: the hidden effects named, their parameters
within 20 % (or inside the reported range), the gap halved.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from bearing_sim_ros.cli.main import main as cli
from bearing_sim_ros.discrepancy.conditions import InputError, check_fault_line, check_signal
from bearing_sim_ros.discrepancy.generator import cwru_like_base, generate
from bearing_sim_ros.discrepancy.report import run_discrepancy
from bearing_sim_ros.discrepancy.search import PHYSICS_CANDIDATES, Problem, fit_candidate
from bearing_sim_ros.model.config import SimConfig, load_config


def _ok(truth_params, fit):
    for k, v in truth_params.items():
        if k.endswith(".enabled"):
            continue
        est = fit.params[k]
        lo, hi = fit.uncertainty.get(k, [est, est])
        assert abs(est - v) <= 0.2 * abs(v) or lo <= v <= hi, (k, est, v, lo, hi)


def test_effects_cli_json(capsys):
    assert cli(["effects", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert {e["name"] for e in data} >= {
        "housing_resonance",
        "slip",
        "unbalance",
        "clearance",
        "damping",
        "waviness",
        "transmission",
    }


def test_candidates_option_takes_names_and_groups_and_refuses_others(tmp_path, capsys):
    from bearing_sim_ros.cli.discrepancy import candidate_list

    assert candidate_list("physics") == PHYSICS_CANDIDATES
    assert candidate_list("damping, machine,damping")[:2] == ("damping", "transfer_path")
    args = ["discrepancy", "--measured", "m.csv", "--out", str(tmp_path / "o"), "--candidates", "physics,grease"]
    assert cli(args) == 2
    assert "unknown candidate 'grease'; allowed: physics, machine, all, housing_resonance" in capsys.readouterr().err


def test_hidden_resonance_via_cli(tmp_path, capsys):
    rng = np.random.default_rng(7)
    # the conditions file names the scheme too: the record and the CLI's search on krogstad_rk4 (faster)
    base = {**cwru_like_base(), "solver.scheme": "krogstad_rk4"}
    x, truth = generate(["housing_resonance"], rng, base=base, duration_s=1.0)
    fs = truth["base"]["sample_rate_hz"]
    path = tmp_path / "meas.csv"
    np.savetxt(path, np.column_stack([np.arange(x.size) / fs, x]), delimiter=",", header="t,accel", comments="")
    cond = tmp_path / "cond.yaml"
    cond.write_text(
        "\n".join(f"{k}: {v!r}" if isinstance(v, str) else f"{k}: {v}" for k, v in truth["base"].items()) + "\n"
    )
    out = tmp_path / "out"
    # one selection round among the bearing's own effects (as the tests below): this test is about the CLI and
    # its outputs; whether a second effect is (wrongly) added after a single hidden one is tested on the full
    # two-round search below (damping, none)
    assert (
        cli(
            [
                "discrepancy",
                "--measured",
                str(path),
                "--conditions",
                str(cond),
                "--duration",
                "1",
                "--max-effects",
                "1",
                "--candidates",
                "physics",
                "--out",
                str(out),
                "--quiet",
            ]
        )
        == 0
    )
    rep = json.loads((out / "report.json").read_text())
    assert rep["conclusion"] == ["housing_resonance"]
    assert set(rep["steps"][0]["candidates"]) <= set(PHYSICS_CANDIDATES)  # screened: only the ones asked for
    assert rep["gap_after"] <= 0.5 * rep["gap_before"]
    step = rep["steps"][0]
    for k, v in truth["parameters"].items():
        if k.endswith(".enabled"):
            continue
        lo, hi = step["parameter_uncertainty"][k]
        assert abs(step["parameters"][k] - v) <= 0.2 * v or lo <= v <= hi
    cfg = load_config(out / "model.yaml")  # accepted by `bearing-sim simulate --config`
    assert cfg["effects.housing_resonance.enabled"]
    assert (out / "spectra.png").exists() and (out / "feature_gap.png").exists()
    assert "Conclusion" in (out / "report.md").read_text()


# The suite's reduced search: the hidden-effect tests below search the bearing-physics candidates they are
# about (search.PHYSICS_CANDIDATES). The whole catalogue (with issue 14's MACHINE_CANDIDATES) is judged on the
# same hidden cases by bench/bench_discrepancy.py (34 cases; with all ten case by case the same effects,
# parameters and gaps as with these six) and the new candidates by test_discrepancy_catalogue.py; screening
# all ten here would add about 2 minutes to a suite that must stay under 10.


def _hidden(effect: str, seed: int, duration_s: float):
    # Record and search on krogstad_rk4, as the benchmark runs (--scheme krogstad_rk4: its 34 cases give the
    # same conclusions as with rk4) at about 1.6x the speed.
    base = {**cwru_like_base(), "solver.scheme": "krogstad_rk4"}
    x, truth = generate([effect], np.random.default_rng(seed), base=base, duration_s=duration_s)
    return x, truth, SimConfig(base)


@pytest.mark.parametrize(
    "effect,seed,duration_s",
    [
        ("damping", 108, 1.0),
        # about 3 min: the unbalance is searched for in full by bench/bench_discrepancy.py; the suite fits it
        # alone (test_hidden_unbalance_fitted)
        pytest.param("unbalance", 3, 2.0, marks=pytest.mark.long),
    ],
)
def test_hidden_effect_found(effect, seed, duration_s):
    # The unbalance draw (1.2e-3 kg m, near the catalogue's lower bound) is tested on a 2 s record, the length
    # the issue sets for the workflow: on 1 s its gap ratio was 0.52, just short of the halving.
    x, truth, base = _hidden(effect, seed, duration_s)
    res = run_discrepancy(x, base, progress=False, candidates=PHYSICS_CANDIDATES)
    assert res.effects == [effect]
    _ok(truth["parameters"], res.steps[0].fit)
    assert res.final.gap <= 0.5 * res.baseline.gap  # the criterion: the gap shrinks by at least half


def test_hidden_unbalance_fitted():
    """The suite's reduced unbalance case (the full search, which names it among the six candidates, is the
    long test above): the same 2 s record, the unbalance's own fit recovers the hidden mass eccentricity and
    at least halves the gap."""
    x, truth, base = _hidden("unbalance", 3, 2.0)
    problem = Problem.build(x, base)
    baseline = problem.evaluate({})
    fit = fit_candidate(problem, "unbalance", {})
    _ok(truth["parameters"], fit)
    assert fit.evaluation.gap <= 0.5 * baseline.gap


@pytest.mark.long  # about 2-3 min: the pairs are judged by bench/bench_discrepancy.py (10 pairs, 9/10 found)
def test_two_hidden_effects_found_jointly():
    # clearance 26 um + damping x0.33: on its own a waviness explains the baseline's residual slightly better
    # than a clearance (delta QBIC 192 vs 181); only the branch that starts with the clearance reaches the
    # pair, and the pair wins on the common-dispersion QBIC.
    x, truth = generate(["clearance", "damping"], np.random.default_rng(117), duration_s=1.0)
    res = run_discrepancy(x, SimConfig(cwru_like_base()), progress=False, candidates=PHYSICS_CANDIDATES)
    assert sorted(res.effects) == ["clearance", "damping"]
    # the waviness branch was explored and lost on the QBIC
    assert any("waviness" in b["effects"] and not b["chosen"] for b in res.branches)
    for step in res.steps:
        _ok({k: v for k, v in truth["parameters"].items() if k.startswith(f"effects.{step.fit.effect}.")}, step.fit)
    assert res.final.gap <= 0.5 * res.baseline.gap


def test_waviness_order_read_from_the_lines():
    # order 22, 0.94 um (the benchmark's seed 115): the whole chi2 jumps with the amplitude (the ring-down fit
    # changes mode), so at two screening amplitudes order 14 looked best; the line-only chi2 profiled over the
    # amplitude picks the order whose lines sit at the measured line frequencies
    x, truth = generate(["waviness"], np.random.default_rng(115), duration_s=1.0)
    problem = Problem.build(x, SimConfig(cwru_like_base()))
    fit = fit_candidate(problem, "waviness", {}, refine_evals=14)
    assert fit.params["effects.waviness.order"] == truth["parameters"]["effects.waviness.order"] == 22
    _ok(truth["parameters"], fit)


def test_nothing_hidden_concludes_none():
    x, _ = generate([], np.random.default_rng(11), duration_s=1.0)
    res = run_discrepancy(x, SimConfig(cwru_like_base()), progress=False, candidates=PHYSICS_CANDIDATES)
    assert res.conclusion == "none"


def test_bad_input():
    fs = 12000.0
    x, _ = generate([], np.random.default_rng(1), duration_s=1.0)
    with pytest.raises(InputError, match="too short"):
        check_signal(x[:2000], fs)
    y = x.copy()
    y[10] = np.nan
    with pytest.raises(InputError, match="NaN"):
        check_signal(y, fs)
    with pytest.raises(InputError, match="clipped"):
        check_signal(np.clip(x, -0.3 * np.abs(x).max(), 0.3 * np.abs(x).max()), fs)
    # conditions 15 % off the data's own fault line
    wrong = SimConfig({**cwru_like_base(), "speed_rpm": 1796.0 * 1.15})
    with pytest.raises(InputError, match="contradict"):
        check_fault_line(x, wrong)
    warnings, info = check_fault_line(x, SimConfig(cwru_like_base()))
    assert abs(info["line_hz"] - info["expected_bpfo_hz"]) < 0.02 * info["expected_bpfo_hz"]


def test_line_feature_resolves_weak_shaft_line():
    """The coherent whole-record line fit reads a 1x line against the whole-record floor (3 x below a 0.125 s
    segment's), with a small bootstrap error; with no line it reads about the coherent floor (finite, small
    spread: the generalised log, not the wild dB scatter of a noise amplitude)."""
    from bearing_sim_ros.discrepancy.features import FeatureSpec, compute_features, default_band_edges, line_floors
    from bearing_sim_ros.model.geometry import fault_frequencies, get_bearing

    fs, n = 12000.0, 12000
    ff = fault_frequencies(get_bearing("6205"), 1796.0 / 60.0)
    rng = np.random.default_rng(0)
    noise = rng.standard_normal(n)
    t = np.arange(n) / fs
    spec = FeatureSpec(fs=fs, ff=ff, band_edges_hz=default_band_edges(fs), ring=False)
    spec.line_floors = line_floors(noise, fs, [f for _, f in spec.line_freqs], spec.n_segments)
    with_line = compute_features(noise + 0.08 * np.sin(2 * np.pi * ff.shaft_hz * t), spec)
    without = compute_features(noise, spec)
    i = with_line.names.index("line_1x")
    # 0.08 amplitude re RMS 1 (-22 dB): a 1500-sample segment's amplitude floor is about sqrt(pi / 1500) = 0.046,
    # the whole-record coherent floor sqrt(pi / 12000) = 0.016 (-36 dB)
    assert 0.01 < spec.line_floors[0] < 0.025
    assert abs(with_line.values[i] - 20 * np.log10(0.08 + spec.line_floors[0])) < 2.0
    assert with_line.values[i] - without.values[i] > 5.0
    assert with_line.std[i] < 2.5 and without.std[i] < 3.0


def test_resonance_search_follows_antialias_cutoff():
    from bearing_sim_ros.discrepancy.search import search_bounds

    assert search_bounds("housing_resonance", "natural_frequency_hz", 12000.0)[1] == pytest.approx(0.39 * 12000)
    assert search_bounds("housing_resonance", "natural_frequency_hz", 12000.0, 0.47)[1] == pytest.approx(0.46 * 12000)


def test_line_phasors_zoom_equals_the_direct_periodogram():
    """The zoomed periodogram of line_phasors (chirp-z, scipy.signal.zoom_fft) picks the frequency the direct
    sum over complex exponentials picks, and the amplitudes agree to 1e-9 (random lines in noise)."""
    from scipy import signal as ss

    from bearing_sim_ros.discrepancy.features import line_phasors

    rng = np.random.default_rng(3)
    fs, n = 12000.0, 12000
    t = np.arange(n) / fs
    for _ in range(20):
        f_line = rng.uniform(20.0, 2000.0)
        x = rng.normal(size=n) + rng.uniform(0.2, 2.0) * np.sin(2 * np.pi * f_line * (1 + 0.001) * t + 1.0)
        _, f_used = line_phasors(x, fs, [f_line], nseg=8)
        xc = x - x.mean()
        cand = f_line * (1.0 + np.linspace(-0.003, 0.003, 13))
        direct = np.array([abs(np.dot(xc, np.exp(-2j * np.pi * fc * t))) for fc in cand])
        zoom = np.abs(ss.zoom_fft(xc, [cand[0], cand[-1]], m=13, fs=fs, endpoint=True))
        np.testing.assert_allclose(zoom, direct, rtol=1e-9, atol=1e-9 * direct.max())
        assert f_used[0] == cand[int(np.argmax(direct))]
