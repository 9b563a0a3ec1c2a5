"""The monitor's OK / WARN / ERROR / STALE rule (analysis/health.py), without ROS."""

import math

import numpy as np
import pytest

from bearing_sim_ros.analysis import faults
from bearing_sim_ros.analysis.faults import FaultMetrics, Harmonic
from bearing_sim_ros.analysis.health import (
    FAULT_KINDS,
    FaultLine,
    HealthLevel,
    HealthThresholds,
    assess,
    assess_result,
    decided_line,
    fault_kind,
    stream_health,
)

T = HealthThresholds(
    warn_snr_db=6.0, error_snr_db=12.0, max_data_age_s=5.0, stale_timeout_s=2.0, bad_message_hold_s=10.0
)


def line(snr: float, amp: float = 0.01, key: str = "bpfo", freq: float = 92.19) -> FaultLine:
    return FaultLine(key, freq, amp, snr)


def test_fault_kind_table_is_the_one_mapping():
    assert [k.decision for k in FAULT_KINDS] == ["outer_race", "inner_race", "ball", "cage"]
    assert {k.decision: k.key for k in FAULT_KINDS} == {
        "outer_race": "bpfo",
        "inner_race": "bpfi",
        "ball": "2bsf",
        "cage": "ftf",
    }
    assert fault_kind("none") is None
    assert fault_kind("inner_race").line_name == "BPFI"
    assert FAULT_KINDS is faults.FAULT_KINDS and fault_kind is faults.fault_kind  # one table, kept in faults


def test_diagnose_decides_through_the_table():
    # a lone strong line family at each kind's fundamental is decided as that kind (and nothing else is a
    # candidate); the inner race and the ball need their signature, +-shaft / +-FTF sidebands (else 'unclear':
    # test_fault_kinds_real_data.py)
    f = np.linspace(0.0, 500.0, 5001)
    rng = np.random.default_rng(3)
    for kind in FAULT_KINDS:
        ses = rng.exponential(1.0, f.size)
        ff = faults.FaultFrequencies(shaft_hz=29.95, ftf=11.9, bpfo=107.3, bpfi=162.1, bsf=70.5)
        f0 = {"bpfo": ff.bpfo, "bpfi": ff.bpfi, "2bsf": 2 * ff.bsf, "ftf": ff.ftf}[kind.key]
        for k in range(1, 4):
            ses[int(round(k * f0 / 0.1))] = 400.0
        metrics = faults.fault_band_metrics(f, ses, ff)
        if kind.key in ("bpfi", "2bsf"):
            sb = ff.shaft_hz if kind.key == "bpfi" else ff.ftf
            ses[int(round((f0 - sb) / 0.1))] = ses[int(round((f0 + sb) / 0.1))] = 100.0
            metrics = faults.fault_band_metrics(f, ses, ff)
        decision, confidence, scores = faults.diagnose(metrics)
        assert decision == kind.decision, (kind, scores)
        assert 0.0 < confidence <= 1.0 and set(scores) <= {k.key for k in FAULT_KINDS}
        assert metrics[kind.key].to_jsonable()["harmonics"][0]["order"] == 1


def test_no_fault_is_ok():
    a = assess("none", None, T, data_age_s=0.1)
    assert a.level == HealthLevel.OK and a.level_name == "OK"
    assert a.fault is None and a.decision == "none"
    assert a.message == "no fault detected"


@pytest.mark.parametrize(
    "snr, level",
    [
        (5.99, HealthLevel.OK),
        (6.0, HealthLevel.WARN),
        (11.99, HealthLevel.WARN),
        (12.0, HealthLevel.ERROR),
        (40.0, HealthLevel.ERROR),
        (-math.inf, HealthLevel.OK),
    ],
)
def test_snr_boundaries(snr, level):
    a = assess("outer_race", line(snr), T, data_age_s=0.2)
    assert a.level == level
    assert a.fault.key == "bpfo" and a.values["snr_db"] == snr
    if level == HealthLevel.OK:
        assert "below thresholds" in a.message
    else:
        assert a.message.startswith("outer race fault indicated: BPFO 92.19 Hz")


def test_amplitude_thresholds_raise_level_and_zero_means_off():
    quiet = line(snr=0.0, amp=0.5)
    assert assess("inner_race", quiet, T).level == HealthLevel.OK  # amplitude tests off (0)
    t = HealthThresholds(warn_amplitude=0.4, error_amplitude=0.6)
    assert assess("inner_race", quiet, t).level == HealthLevel.WARN
    assert assess("inner_race", line(0.0, amp=0.6), t).level == HealthLevel.ERROR
    assert assess("inner_race", line(0.0, amp=0.39), t).level == HealthLevel.OK
    # SNR or amplitude: the higher level wins
    assert assess("inner_race", line(13.0, amp=0.1), t).level == HealthLevel.ERROR


def test_stale_data_is_stale_not_ok_or_error():
    err = assess("outer_race", line(30.0), T, data_age_s=60.0)
    assert err.level == HealthLevel.STALE and err.stale
    assert "stale data" in err.message and "60.0 s" in err.message
    assert err.fault.decision == "outer_race"  # what was seen is still said
    ok = assess("none", None, T, data_age_s=5.01)
    assert ok.level == HealthLevel.STALE
    assert assess("outer_race", line(30.0), T, data_age_s=5.0).level == HealthLevel.ERROR  # at the limit
    assert assess("outer_race", line(30.0), T, data_age_s=None).level == HealthLevel.ERROR  # unknown age
    never = HealthThresholds(max_data_age_s=0.0)
    assert assess("outer_race", line(30.0), never, data_age_s=1e6).level == HealthLevel.ERROR


def test_decided_line_reads_the_right_metrics():
    def fm(freq: float, amp: float, snr: float) -> FaultMetrics:
        h = Harmonic(
            order=1,
            expected_hz=freq,
            frequency_hz=freq,
            amplitude=amp,
            floor=amp / 10,
            snr_db=snr,
            evidence=5.0,
            n_bins=9,
        )
        return FaultMetrics(fundamental_hz=freq, harmonics=(h,), band_power=amp**2, snr_db=snr)

    metrics = {"bpfo": fm(92.0, 0.3, 20.0), "bsf": fm(40.0, 0.1, 7.0)}
    assert decided_line("outer_race", metrics) == FaultLine("bpfo", 92.0, 0.3, 20.0)
    assert decided_line("ball", metrics).key == "bsf"  # no 2xBSF entry: the BSF line
    assert decided_line("none", metrics) is None
    assert decided_line("cage", metrics) is None

    class Result:
        decision = "ball"

    Result.metrics = metrics
    assert assess_result(Result(), T).level == HealthLevel.WARN


def test_stream_health_idle_and_bad_messages():
    err = assess("outer_race", line(30.0), T, data_age_s=0.1)
    assert stream_health(err, T, idle_s=None)[0] == HealthLevel.STALE
    level, text = stream_health(err, T, idle_s=2.5)
    assert level == HealthLevel.STALE and "stream stopped" in text
    assert stream_health(err, T, idle_s=0.5) == (HealthLevel.ERROR, err.message)
    ok = assess("none", None, T, data_age_s=0.1)
    level, text = stream_health(ok, T, idle_s=0.5, bad_age_s=3.0, bad_reason="no field 't'")
    assert level == HealthLevel.WARN and "no field 't'" in text
    assert stream_health(err, T, idle_s=0.5, bad_age_s=3.0, bad_reason="x")[0] == HealthLevel.ERROR
    assert stream_health(ok, T, idle_s=0.5, bad_age_s=10.5, bad_reason="x")[0] == HealthLevel.OK


def test_thresholds_validated():
    with pytest.raises(ValueError, match="error_snr_db"):
        HealthThresholds(warn_snr_db=10.0, error_snr_db=5.0)
    with pytest.raises(ValueError, match="max_data_age_s"):
        HealthThresholds(max_data_age_s=-1.0)
    t = HealthThresholds.from_mapping({"warn_snr_db": 3, "error_snr_db": 4, "window_s": 1.0})
    assert (t.warn_snr_db, t.error_snr_db) == (3.0, 4.0)
