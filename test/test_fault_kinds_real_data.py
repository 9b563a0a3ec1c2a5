"""Fault kinds against CWRU's real inner-race (105) and ball (118) records, and the 'unclear' rule (issue 13).

The simulation is the 6205 (config/bearings.yaml) at the recording's speed and sampling rate with one 0.178 mm
(0.007 in) defect and the motor bearing's axial spring preload (SKF's rule, the middle of 125-250 N; CWRU does not
state it), the model's defaults otherwise (workflows/fault_kinds.py). Reduced: 3 s of each record, 2 s
simulated. The synthetic tests of the decision rule use Rayleigh-distributed SES amplitudes, the noise model of
the detection statistic (analysis/faults.py).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bearing_sim_ros.analysis import faults
from bearing_sim_ros.analysis.envelope import band_kurtosis
from bearing_sim_ros.io.recordings import read_recording
from bearing_sim_ros.workflows.fault_kinds import (
    CWRU_MOTOR_PRELOAD_N,
    envelope_lines,
    first_sidebands_db,
    simulate_like,
)

SECONDS_MEASURED = 3.0
SECONDS_SIMULATED = 2.0
FACTOR_2_DB = 20.0 * math.log10(2.0)


def _measured(shared_data, name: str):
    rec = read_recording(shared_data / "cwru" / name)
    x = rec.signal[: int(SECONDS_MEASURED * rec.sample_rate_hz)]
    return rec, envelope_lines(x, rec.sample_rate_hz, rec.rpm)


@pytest.fixture(scope="module")
def inner(shared_data):
    rec, meas = _measured(shared_data, "12k_Drive_End_IR007_0_105.mat")
    sim = envelope_lines(
        simulate_like("inner", rec.rpm, SECONDS_SIMULATED, axial_preload_n=CWRU_MOTOR_PRELOAD_N),
        rec.sample_rate_hz,
        rec.rpm,
    )
    return meas, sim


@pytest.fixture(scope="module")
def ball(shared_data):
    rec, meas = _measured(shared_data, "12k_Drive_End_B007_0_118.mat")
    sim = envelope_lines(
        simulate_like("ball", rec.rpm, SECONDS_SIMULATED, axial_preload_n=CWRU_MOTOR_PRELOAD_N),
        rec.sample_rate_hz,
        rec.rpm,
    )
    return meas, sim


def test_inner_race_record_and_simulation_share_the_bpfi_family(inner):
    for res in inner:  # measured, simulated
        assert res.decision == "inner_race", (res.scores, res.unclear_reasons)
        bpfi, df = res.fault_frequencies.bpfi, res.frequencies_hz[1]
        h = res.metrics["bpfi"].harmonics
        assert len(h) == 3 and all(hk.evidence >= 3.0 for hk in h)  # BPFI and two harmonics detected
        assert all(abs(hk.frequency_hz - hk.order * bpfi) <= 0.01 * hk.order * bpfi + df for hk in h)
        sb = first_sidebands_db(res, "bpfi")
        assert [s.order for s in sb] == [1, 2, 3]
        # the +- shaft-speed sidebands of the fundamental stand out of the floor, below their carrier
        assert sb[0].lower_evidence >= 3.0 and sb[0].upper_evidence >= 3.0, sb[0]
        assert sb[0].lower_db < 1.0 and sb[0].upper_db < 1.0, sb[0]


def test_inner_race_first_sidebands_relative_to_carrier_agree_within_factor_2(inner):
    """The depth of the shaft-speed modulation: with the preload every ball is loaded all round, so the strikes
    vary with the load zone, not on and off with it (without preload: about -1 dB against -17 to -19 dB)."""
    meas, sim = inner
    m, s = first_sidebands_db(meas, "bpfi")[0], first_sidebands_db(sim, "bpfi")[0]
    assert abs(s.lower_db - m.lower_db) <= FACTOR_2_DB and abs(s.upper_db - m.upper_db) <= FACTOR_2_DB, (m, s)


def test_ball_record_118_is_unclear_and_the_simulated_ball_is_named(ball):
    meas, sim = ball
    # the simulated ball: the 2xBSF family with its +- FTF sidebands, named 'ball'
    assert sim.decision == "ball", (sim.scores, sim.unclear_reasons)
    h2 = sim.metrics["2bsf"].harmonics
    assert all(h.evidence >= 3.0 for h in h2) and abs(h2[0].frequency_hz / (2 * sim.fault_frequencies.bsf) - 1) < 0.01
    s1 = first_sidebands_db(sim, "2bsf")[0]
    assert s1.lower_evidence >= 3.0 and s1.upper_evidence >= 3.0
    # the measured record: its tallest family is the BPFO look-alike, in a band that is not impulsive, and no
    # 2xBSF +- FTF family -- the analysis says 'unclear' instead of a wrong name
    assert meas.decision == faults.UNCLEAR and meas.candidate == "outer_race", (meas.scores, meas.unclear_reasons)
    assert any("not impulsive" in r for r in meas.unclear_reasons)
    assert meas.band_kurtosis < 0.5 <= sim.band_kurtosis
    m1 = first_sidebands_db(meas, "2bsf")[0]
    m_h1 = meas.metrics["2bsf"].harmonics[0]
    assert not (m_h1.evidence >= 3.0 and m1.lower_evidence >= 3.0 and m1.upper_evidence >= 3.0)


# ----------------------------------------------------------------------------- the decision rule, synthetic
FF = faults.FaultFrequencies(shaft_hz=29.95, ftf=11.9, bpfo=107.3, bpfi=162.1, bsf=70.5)
F = np.arange(0.0, 600.0, 0.1)


def _ses(lines: dict[float, float], seed: int = 0) -> np.ndarray:
    """Rayleigh floor (median about 1) with lines ``{frequency Hz: amplitude}`` added at their bins."""
    s = np.random.default_rng(seed).rayleigh(1.0 / math.sqrt(2 * math.log(2)), F.size)
    for f0, a in lines.items():
        s[int(round(f0 / 0.1))] = a
    return s


def _family(f0: float, amp: float, spacing: float = 0.0, sb_amp: float = 0.0) -> dict[float, float]:
    out = {}
    for k in (1, 2, 3):
        out[k * f0] = amp
        if spacing:
            out[k * f0 - spacing] = out[k * f0 + spacing] = sb_amp
    return out


def _diagnose(lines: dict[float, float], **kw) -> faults.Diagnosis:
    s = _ses(lines)
    return faults.diagnose(faults.fault_band_metrics(F, s, FF), FF, F, s, **kw)


def test_inner_race_needs_its_shaft_sidebands():
    d = _diagnose(_family(FF.bpfi, 30.0))
    assert d.decision == faults.UNCLEAR and d.candidate == "inner_race"
    assert any("shaft-speed sideband" in r for r in d.reasons), d.reasons
    d = _diagnose(_family(FF.bpfi, 30.0, FF.shaft_hz, 8.0))
    assert d.decision == "inner_race" and d.reasons == ()


def test_ball_needs_ftf_sidebands_or_a_bsf_line():
    d = _diagnose(_family(2 * FF.bsf, 30.0))
    assert d.decision == faults.UNCLEAR and d.candidate == "ball", d.reasons
    assert _diagnose(_family(2 * FF.bsf, 30.0, FF.ftf, 8.0)).decision == "ball"
    assert _diagnose({**_family(2 * FF.bsf, 30.0), FF.bsf: 10.0}).decision == "ball"


def test_two_kinds_close_are_unclear_one_clearly_ahead_is_named():
    ball = _family(2 * FF.bsf, 30.0, FF.ftf, 8.0)
    close = {**ball, **_family(FF.bpfi, 30.0, FF.shaft_hz, 8.0)}
    d = _diagnose(close)
    assert d.decision == faults.UNCLEAR and any("close" in r for r in d.reasons), d
    ahead = {**ball, **_family(FF.bpfi, 6.0, FF.shaft_hz, 3.0)}
    assert _diagnose(ahead).decision == "ball"


def test_a_non_impulsive_band_is_unclear():
    lines = _family(FF.bpfo, 30.0)
    assert _diagnose(lines, band_kurtosis=2.0).decision == "outer_race"
    d = _diagnose(lines, band_kurtosis=0.2)
    assert d.decision == faults.UNCLEAR and d.candidate == "outer_race" and "not impulsive" in d.reasons[0]
    assert _diagnose({}, band_kurtosis=0.2).decision == "none"  # no line: 'none', not 'unclear'
    decision, confidence, scores = d  # still the 3-tuple of before
    assert decision == faults.UNCLEAR and 0.0 <= confidence <= 1.0 and scores["bpfo"] > 6.0


def test_band_kurtosis_of_noise_and_of_a_strike_train():
    fs, n = 20000.0, 40000
    rng = np.random.default_rng(1)
    noise = rng.standard_normal(n)
    assert abs(band_kurtosis(noise, fs, (2000.0, 6000.0))) < 0.2  # Gaussian: 0
    t = np.arange(n) / fs
    strikes = np.zeros(n)
    for t0 in np.arange(0.0, 2.0, 0.01):  # 100 strikes/s ringing at 4 kHz, time constant 0.5 ms
        m = t >= t0
        strikes[m] += np.exp(-(t[m] - t0) / 5e-4) * np.sin(2 * np.pi * 4000.0 * (t[m] - t0))
    assert band_kurtosis(strikes + 0.02 * noise, fs, (2000.0, 6000.0)) > 3.0  # impulsive
    assert band_kurtosis(np.sin(2 * np.pi * 4000.0 * t), fs, (2000.0, 6000.0)) == pytest.approx(-1.0, abs=0.05)


# ----------------------------------------------------------------------------- the discrepancy workflow
def test_discrepancy_takes_an_inner_race_recording(shared_data, tmp_path):
    from bearing_sim_ros.discrepancy.conditions import (
        InputError,
        baseline_config,
        check_fault_line,
        fault_of,
        read_conditions,
    )
    from bearing_sim_ros.discrepancy.search import Problem

    rec = read_recording(shared_data / "cwru" / "12k_Drive_End_IR007_0_105.mat")
    x = rec.signal[: int(rec.sample_rate_hz)]  # reduced: 1 s
    path = tmp_path / "conditions.yaml"
    path.write_text("fault: inner\nbearing: '6205'\nload_n: 200\n", encoding="utf-8")
    cond = {**read_conditions(str(path)), "speed_rpm": rec.rpm, "sample_rate_hz": rec.sample_rate_hz}
    base = baseline_config(None, cond)
    assert fault_of(base) == "inner" and not base["defect.enabled"] and base["defect.inner.enabled"]
    warnings, line = check_fault_line(x, base)
    assert warnings == [] and line["fault"] == "inner" and line["line"] == "bpfi", line
    assert abs(line["line_hz"] / line["expected_hz"] - 1.0) < 0.01 and line["evidence"] >= 3.0
    # the envelope features follow the BPFI family: the measured sidebands sit far below their carrier, the
    # simulated ones (one simulation at the baseline) near it -- the same discrepancy as the real-data check above
    problem = Problem.build(x, base)
    assert problem.spec.fault == "inner" and problem.spec.fault_key == "bpfi"
    ev = problem.evaluate({})
    names = problem.meas.names
    sb = names.index("ses_sb_db")
    assert np.isfinite(ev.gap) and np.isfinite(problem.meas.values[sb]) and np.isfinite(ev.features.values[sb])
    assert problem.meas.values[sb] < ev.features.values[sb] - FACTOR_2_DB
    # the outer race is still the default, and a wrong kind is one line
    assert fault_of(baseline_config(None, {"bearing": "6205"})) == "outer"
    path.write_text("fault: cage\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"fault: expected one of outer, inner, ball, got 'cage'"):
        read_conditions(str(path))


def test_analyze_cli_says_unclear_with_candidate_and_reasons(shared_data, tmp_path, capsys):
    import json

    from bearing_sim_ros.cli.analyze import main

    out = tmp_path / "118.json"
    assert main([str(shared_data / "cwru" / "12k_Drive_End_B007_0_118.mat"), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "decision: unclear" in text and "candidate outer_race not named: band not impulsive" in text, text
    d = json.loads(out.read_text(encoding="utf-8"))
    assert d["decision"] == "unclear" and d["candidate"] == "outer_race" and 0 <= d["band_kurtosis"] < 0.5
    assert any("not impulsive" in r for r in d["unclear_reasons"])
    assert "damping" in d and d["damping"] == {}  # no fault named: no ring-down fit on the candidate's period
