"""Issue 14's effects as candidates of the discrepancy search, and nuisances held to physical ranges.

Synthetic proofs on short (1 s) records: a hidden transfer-path mode, a hidden 2-mode path (2 modes chosen), a
hidden machine background and a hidden defect size are each named with their parameters within 20 % (or inside
the reported range); with nothing hidden none of the new effects is added. The candidate lists are narrowed to
the effects each case is about and, except for the transfer path (whose damping ratio needs the full budget),
the refine budget to ``REFINE`` evaluations per parameter (the workflow's default is 24; suite time), the search
itself is the workflow's (the full catalogue at the full budget: the
hidden-effect benchmark, bench/bench_discrepancy.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from bearing_sim_ros.discrepancy.conditions import InputError, baseline_config, load_range_of, read_conditions
from bearing_sim_ros.discrepancy.generator import cwru_like_base
from bearing_sim_ros.discrepancy.report import implausible_nuisances, run_discrepancy, write_outputs
from bearing_sim_ros.discrepancy.search import (
    CANDIDATES,
    Path,
    Problem,
    run_simulation,
    screen_candidates,
    select_effects,
)
from bearing_sim_ros.model.config import SimConfig, load_config
from bearing_sim_ros.model.simulator import BearingSimulator

FS = 12000.0
REFINE = 10


def _measured(hidden: dict, seed: int = 77, duration_s: float = 1.0, gain: float = 0.7, noise: float = 0.02):
    """A "measured" record: the model with ``hidden`` parameters, white noise (``noise`` of the RMS) and a gain;
    returns ``(signal, baseline configuration)`` (the baseline knows nothing of ``hidden``)."""
    base = SimConfig(cwru_like_base())
    # a step the stiff case (1500 N) needs is found as the workflow finds it (the active scheme's step reduced)
    x = run_simulation(base.replace({**hidden, "seed": seed}), int(duration_s * FS))
    rng = np.random.default_rng(seed + 1)
    return gain * (x + noise * float(np.std(x)) * rng.standard_normal(x.size)), base


def _within(truth: dict, params: dict, uncertainty: dict) -> None:
    for k, v in truth.items():
        est = params[k]
        lo, hi = uncertainty.get(k, [est, est])
        assert abs(est - v) <= 0.2 * abs(v) or lo <= v <= hi, (k, est, v, lo, hi)


def _mode(k: int, f: float, zeta: float, gain: float) -> dict:
    p = "effects.transfer_path."
    return {f"{p}mode{k}_hz": f, f"{p}mode{k}_zeta": zeta, f"{p}mode{k}_gain": gain}


def test_new_effects_are_candidates():
    assert {"transfer_path", "background", "defect_size", "acquisition"} <= set(CANDIDATES)


def test_output_side_candidate_reuses_the_simulation():
    """A transfer path / background point filters the cached bearing simulation: the same signal as the
    simulator with the effect switched on, and no new bearing simulation."""
    x, base = _measured({})
    p = Problem.build(x, base)
    chain = {
        "effects.transfer_path.n_modes": 1,
        **_mode(1, 2500.0, 0.03, 5.0),
        "effects.background.broadband_rms": 3.0,
        "effects.background.low_hz": 50.0,
        "effects.background.high_hz": 3000.0,
    }
    a = p.evaluate(chain, keep_signal=True)
    b = p.evaluate({**chain, "effects.transfer_path.mode1_gain": 4.0}, keep_signal=True)
    assert p.n_raw_reused >= 1 and len(p._raw) == 1  # one bearing simulation for both points
    direct = BearingSimulator(p.config_for(chain)).advance(x.size)
    rs = float(np.std(direct))
    nf = p.noise_fraction
    expected = direct + (nf / np.sqrt(1 - nf * nf)) * rs * p._noise[: x.size]
    np.testing.assert_allclose(a.signal, expected, rtol=0, atol=1e-9 * rs)
    assert a.chi2 != b.chi2


@pytest.mark.slow
def test_hidden_transfer_path_mode_named_one_mode():
    truth = _mode(1, 2600.0, 0.04, 6.0)
    x, base = _measured({"effects.transfer_path.enabled": True, "effects.transfer_path.n_modes": 1, **truth})
    p = Problem.build(x, base)
    before, steps, _, _ = select_effects(p, {}, max_effects=1, candidates=("housing_resonance", "transfer_path"))
    assert [s.fit.effect for s in steps] == ["transfer_path"]  # not the housing resonance
    assert steps[0].fit.params["effects.transfer_path.n_modes"] == 1
    _within(truth, steps[0].fit.params, steps[0].fit.uncertainty)
    assert steps[-1].fit.evaluation.gap <= 0.5 * before.gap


@pytest.mark.slow
@pytest.mark.long  # about 1 min, three selection rounds; one mode is proven in the suite (the test above)
def test_hidden_two_mode_path_two_modes_chosen():
    truth = {**_mode(1, 1700.0, 0.05, 5.0), **_mode(2, 3900.0, 0.03, 8.0)}
    x, base = _measured({"effects.transfer_path.enabled": True, "effects.transfer_path.n_modes": 2, **truth})
    p = Problem.build(x, base)
    before, steps, _, _ = select_effects(p, {}, max_effects=3, candidates=("transfer_path",))
    assert [s.fit.effect for s in steps] == ["transfer_path", "transfer_path"]  # a third mode does not pay
    fitted: dict = {}
    unc: dict = {}
    for s in steps:
        fitted.update(s.fit.params)
        unc.update(s.fit.uncertainty)
    assert fitted["effects.transfer_path.n_modes"] == 2
    # the modes come in the order the evidence took them: match each hidden mode to the nearest fitted one
    for k in (1, 2):
        f_true = truth[f"effects.transfer_path.mode{k}_hz"]
        j = min((1, 2), key=lambda j: abs(np.log(fitted[f"effects.transfer_path.mode{j}_hz"] / f_true)))
        sub_truth = {
            f"effects.transfer_path.mode{j}_{q}": truth[f"effects.transfer_path.mode{k}_{q}"]
            for q in ("hz", "zeta", "gain")
        }
        _within(sub_truth, fitted, unc)
    assert steps[-1].fit.evaluation.gap <= 0.5 * before.gap


@pytest.mark.slow
def test_hidden_background_named():
    truth = {
        "effects.background.broadband_rms": 8.0,
        "effects.background.low_hz": 80.0,
        "effects.background.high_hz": 2000.0,
    }
    held = {"effects.background.order": 2, "effects.background.shaft_amplitude": 0.0}
    held["effects.background.mains_amplitude"] = 0.0
    x, base = _measured({"effects.background.enabled": True, **truth, **held})
    p = Problem.build(x, base)
    before, steps, _, _ = select_effects(
        p, {}, max_effects=1, candidates=("background", "transfer_path"), refine_evals=REFINE
    )
    assert [s.fit.effect for s in steps] == ["background"]
    _within(truth, steps[0].fit.params, steps[0].fit.uncertainty)
    assert steps[-1].fit.evaluation.gap <= 0.5 * before.gap


@pytest.mark.slow
def test_hidden_defect_size_named():
    truth = {"effects.defect_size.width_mm": 0.6}
    x, base = _measured({"effects.defect_size.enabled": True, **truth})
    p = Problem.build(x, base)
    before, steps, _, _ = select_effects(
        p, {}, max_effects=1, candidates=("defect_size", "clearance"), refine_evals=REFINE
    )
    assert [s.fit.effect for s in steps] == ["defect_size"]
    _within(truth, steps[0].fit.params, steps[0].fit.uncertainty)
    assert steps[-1].fit.evaluation.gap <= 0.5 * before.gap


@pytest.mark.slow
def test_hidden_acquisition_named_where_the_roll_off_shows():
    truth = {"effects.acquisition.highpass_hz": 60.0, "effects.acquisition.antialias_fraction": 0.36}
    held = {"effects.acquisition.highpass_order": 2, "effects.acquisition.antialias_order": 8}
    x, base = _measured({"effects.acquisition.enabled": True, **truth, **held})
    p = Problem.build(x, base)
    before, steps, _, _ = select_effects(p, {}, max_effects=1, candidates=("acquisition", "background"))
    assert [s.fit.effect for s in steps] == ["acquisition"]
    _within(truth, steps[0].fit.params, steps[0].fit.uncertainty)
    assert steps[-1].fit.evaluation.gap <= 0.5 * before.gap


def test_acquisition_screened_only_where_the_roll_off_shows():
    x, base = _measured({})
    p = Problem.build(x, base)
    table = screen_candidates(p, Path({}, [], 0, p.evaluate({})), ("acquisition",), 1, 0, False, lambda s: None)
    assert "skipped" in table["acquisition"]


@pytest.mark.slow
def test_output_side_screening_is_the_same_on_two_workers():
    """The output-side candidates' batches (bearing simulations first, then the filters on the workers) and
    side-by-side refines give the serial run's results exactly."""
    from bearing_sim_ros.batch import make_executor

    x, base = _measured({"effects.transfer_path.enabled": True, **_mode(1, 2600.0, 0.04, 6.0)}, duration_s=0.5)

    def screening(executor):
        p = Problem.build(x, base, n_segments=4, executor=executor)
        path = Path({}, [], 0, p.evaluate({}))
        t = screen_candidates(p, path, ("transfer_path", "background"), 2, 3, False, lambda s: None)
        return {e: (v["parameters"], v["delta_bic"], v["gap_after"]) for e, v in t.items()}, p

    serial, p1 = screening(None)
    with make_executor(2) as ex:
        parallel, p2 = screening(ex)
    assert parallel == serial
    assert set(p2._cache) == set(p1._cache) and p2.n_batched > 0


@pytest.mark.slow
def test_nothing_hidden_adds_none_of_the_new_effects():
    x, base = _measured({}, seed=81)
    p = Problem.build(x, base)
    new = ("transfer_path", "background", "defect_size", "acquisition")
    _, steps, table, _ = select_effects(p, {}, max_effects=1, candidates=new, refine_evals=REFINE)
    assert steps == []
    assert set(table) == set(new)  # each screened (or skipped: no roll-off), none passed


# ------------------------------------------------------------------------------ nuisances held to physics
def test_load_tolerance_in_conditions(tmp_path):
    cond = tmp_path / "cond.yaml"
    cond.write_text("bearing: '6205'\nload_n: 200\nload_tolerance_n: 80\n")
    c = read_conditions(str(cond))
    assert load_range_of(c) == (120.0, 280.0)
    assert baseline_config(None, c)["load_n"] == 200.0  # the tolerance is a range, not a model parameter
    assert load_range_of({"load_n": 200.0}) is None
    for text, what in (
        ("load_tolerance_n: 80\n", "needs load_n"),
        ("load_n: 200\nload_tolerance_n: 250\n", "must be below load_n"),
        ("load_n: 200\nload_tolerance_n: -1\n", ">= 0"),
        ("load_n: 200\nload_tolerance_n: lots\n", "expected a number"),
    ):
        cond.write_text(text)
        with pytest.raises(InputError) as exc:
            read_conditions(str(cond))
        assert what in str(exc.value) and "\n" not in str(exc.value)


def test_implausible_nuisance_lines():
    assert implausible_nuisances(200.0, (120.0, 280.0), 1.0) == []
    (line,) = implausible_nuisances(279.5, (120.0, 280.0), 1.0)
    assert "load at the upper bound" in line and "120-280 N" in line
    (line,) = implausible_nuisances(150.0, (120.0, 280.0), 0.015)
    assert "transmission gain 0.015 outside its bounds 0.1-10" in line
    assert len(implausible_nuisances(120.0, (120.0, 280.0), 20.0, 0.5)) == 3


@pytest.mark.slow
def test_load_held_to_the_rig_range_and_flagged(tmp_path):
    """The record is made at 1500 N (and a gain of 0.003); the conditions say 200 +- 100 N: the fitted load stays
    inside 100-300 N, and report.md / model.yaml say the fit needs an implausible load and gain."""
    x, base = _measured({"load_n": 1500.0}, gain=0.003)
    res = run_discrepancy(
        x, base, fit_load_nuisance=True, load_range=(100.0, 300.0), candidates=(), progress=False, max_effects=1
    )
    load = res.fixed["load_n"]
    assert 100.0 <= load <= 300.0
    lines = res.implausible_nuisances()
    assert any("load at the upper bound" in s for s in lines), lines
    assert any("transmission gain" in s for s in lines), lines
    write_outputs(res, tmp_path, figures=False)
    md = (tmp_path / "report.md").read_text()
    assert "implausible nuisance: load at the upper bound" in md
    model = (tmp_path / "model.yaml").read_text()
    assert "# IMPLAUSIBLE: the fit needs an implausible nuisance: load" in model
    cfg = load_config(tmp_path / "model.yaml")
    assert 0.1 <= cfg["effects.transmission.gain"] <= 10.0 and 100.0 <= cfg["load_n"] <= 300.0


def test_bad_load_tolerance_via_the_cli_is_one_line_exit_2(tmp_path, capsys):
    from bearing_sim_ros.cli.main import main as cli

    cond = tmp_path / "cond.yaml"
    cond.write_text("bearing: '6205'\nload_tolerance_n: 50\n")
    rc = cli(["discrepancy", "--measured", str(tmp_path / "m.npz"), "--conditions", str(cond), "--out", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "\n" not in err and "load_tolerance_n needs load_n" in err


# ------------------------------------------------------------------------------ the machine's discrete lines
#: The hidden mains lines: a 50 Hz supply (set in the conditions) so that at the CWRU-like 1796 rpm the lines at
#: 50, 100, 200 and 250 Hz are resolved in a 1 s record (60 Hz mains: 60-360 Hz lie 0.1-0.8 Hz from the even
#: shaft harmonics, unresolvable in 1 s); 150 and 300 Hz lie 0.3 / 0.7 Hz from 5x / 10x shaft and are no features.
MAINS = {"effects.background.mains_hz": 50.0}
LINES_TRUTH = {"effects.background.mains_amplitude": 0.3, "effects.background.mains_rolloff": 0.3}
LINES_HIDDEN = {
    "effects.background.enabled": True,
    "effects.background.broadband_rms": 0.0,
    "effects.background.shaft_amplitude": 0.0,
    "effects.background.mains_harmonics": 6,
    **LINES_TRUTH,
}


def _measured_at_50_hz(hidden: dict, seed: int = 77):
    x, base = _measured({**MAINS, **hidden}, seed=seed)
    return x, base.replace(MAINS)  # the conditions name the supply frequency


def test_mains_line_features_only_where_the_record_shows_them():
    """A mains harmonic becomes a ``line@F`` feature when the record shows a prominent line there, not within
    1.5 bins of a shaft harmonic or a fault line (the bearing makes those), and never otherwise."""
    from bearing_sim_ros.discrepancy.search import mains_line_frequencies
    from bearing_sim_ros.model.geometry import fault_frequencies, get_bearing

    ff = fault_frequencies(get_bearing("6205"), 1796.0 / 60.0)
    t = np.arange(int(FS)) / FS
    rng = np.random.default_rng(3)
    noise = rng.standard_normal(t.size)
    tones = sum(0.2 * np.cos(2 * np.pi * f * t + 1.0) for f in (50.0, 100.0, 150.0, 250.0))
    # 150 Hz: 0.33 Hz from 5x shaft; 200 Hz: no line there
    assert mains_line_frequencies(noise + tones, FS, ff, 50.0) == (50.0, 100.0, 250.0)
    assert mains_line_frequencies(noise, FS, ff, 50.0) == ()
    tones60 = sum(0.2 * np.cos(2 * np.pi * f * t) for f in (60.0, 120.0, 180.0, 240.0, 300.0, 360.0))
    assert mains_line_frequencies(noise + tones60, FS, ff, 60.0) == ()  # each within 0.8 Hz of a shaft harmonic
    long = np.arange(int(10 * FS)) / FS  # 0.1 Hz bins: 120 / 180 / 360 Hz resolved from 4x / 6x / 12x shaft
    tones60 = sum(0.2 * np.cos(2 * np.pi * f * long) for f in (60.0, 120.0, 180.0, 240.0, 300.0, 360.0))
    found = mains_line_frequencies(rng.standard_normal(long.size) + tones60, FS, ff, 60.0)
    assert found == (120.0, 180.0, 240.0, 300.0, 360.0)  # 60 Hz: 0.13 Hz (1.3 bins) from 2x shaft
    x, base = _measured_at_50_hz(LINES_HIDDEN)
    p = Problem.build(x, base)
    assert p.mains_lines_hz == (50.0, 100.0, 200.0, 250.0)
    assert {"line@50", "line@100", "line@200", "line@250"} <= set(p.meas.names)


@pytest.mark.slow
def test_hidden_mains_lines_named():
    """Hidden mains lines (the simulator's background lines, no broadband part) -> the search names the
    background's lines (``machine_lines``), not its broadband part, with the 2x line-frequency amplitude and the
    other harmonics' ratio within 20 % (or inside the reported range); the lines step leaves the 1x shaft line
    (the unbalance's evidence) where the baseline has it. About 7 s (the workflow's full refine budget for the
    best candidate: the harmonic ratio needs it)."""
    from bearing_sim_ros.discrepancy.search import step_name

    x, base = _measured_at_50_hz(LINES_HIDDEN)
    p = Problem.build(x, base)
    # both screened, the better one refined with the workflow's budget
    before, steps, table, _ = select_effects(
        p, {}, max_effects=1, candidates=("machine_lines", "background"), refine_top=1
    )
    assert [step_name(s.fit) for s in steps] == ["machine_lines"]
    assert [s.fit.effect for s in steps] == ["background"]  # reported as the catalogue's background
    fit = steps[0].fit
    assert fit.params["effects.background.broadband_rms"] == 0.0
    _within(LINES_TRUTH, fit.params, fit.uncertainty)
    assert fit.evaluation.gap <= 0.5 * before.gap
    i = p.meas.names.index("line_1x")  # the unbalance's line: the lines step adds nothing there
    assert abs(fit.evaluation.features.values[i] - before.features.values[i]) < 0.5
    assert table["machine_lines"]["delta_bic"] > table["background"]["delta_bic"]


@pytest.mark.slow
def test_no_mains_lines_not_named_and_a_hidden_unbalance_stays_unbalance():
    """Nothing hidden, or a hidden unbalance: the record shows no line at the mains harmonics, the lines step is
    not screened and the unbalance passes the evidence rule (a screening of both at the coarse grid, a few seconds)."""
    x, base = _measured({}, seed=81)
    p = Problem.build(x, base.replace(MAINS))
    assert p.mains_lines_hz == ()
    table = screen_candidates(p, Path({}, [], 0, p.evaluate({})), ("machine_lines",), 1, 0, False, lambda s: None)
    assert "skipped" in table["machine_lines"]
    x, base = _measured({"effects.unbalance.enabled": True, "effects.unbalance.mass_eccentricity_kg_m": 5e-3})
    p = Problem.build(x, base.replace(MAINS))
    path = Path({}, [], 0, p.evaluate({}))
    table = screen_candidates(p, path, ("unbalance", "machine_lines"), 1, 0, False, lambda s: None)
    assert "skipped" in table["machine_lines"]
    assert table["unbalance"]["delta_bic"] >= 10.0
