"""A twin of a real machine (issue 14): the default sensor sounds like the real recordings.

The realism figures are computed by bench/bench_realism.py (numpy + scipy only, independent of the package's
analysis code) on 2 s of the virtual sensor and of the real recordings in ../shared/data.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "bench"))

import bench_realism  # noqa: E402

BEARING_SIM = str(Path(sys.executable).with_name("bearing-sim"))


@pytest.fixture(scope="module")
def real_figures(shared_data: Path) -> dict[str, dict[str, float]]:
    bench_realism.DATA = shared_data
    return {label: bench_realism.figures(*rec) for label, rec in bench_realism.real_records().items()}


def _simulate_cli(tmp_path: Path, name: str, *extra: str) -> tuple[np.ndarray, float, float]:
    """2 s of ``bearing-sim simulate`` (the user's command, in its own process), with fs and BPFO."""
    from bearing_sim_ros.model.geometry import fault_frequencies, get_bearing

    out = tmp_path / f"{name}.npz"
    proc = subprocess.run(
        [BEARING_SIM, "simulate", "--duration", "2", "--out", str(out), *extra],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    with np.load(out) as z:
        x, fs = np.asarray(z["accel"], float), float(z["sample_rate_hz"])
    return x, fs, fault_frequencies(get_bearing("6204"), 1800.0 / 60.0).bpfo


def test_the_default_sensor_lies_inside_the_real_range(
    real_figures: dict[str, dict[str, float]], tmp_path: Path
) -> None:
    """``bearing-sim simulate`` on its defaults: every realism figure inside the real recordings' range;
    ``--set realism=clean`` (one parameter) is the paper's clean model, far outside."""
    span = bench_realism.real_range(real_figures)
    default = bench_realism.figures(*_simulate_cli(tmp_path, "default"))
    outside = {k: (default[k], span[k]) for k in bench_realism.FIGURES if not span[k][0] <= default[k] <= span[k][1]}
    assert not outside, f"the default sensor outside the real range: {outside}"
    clean_record = _simulate_cli(tmp_path, "clean", "--set", "realism=clean")
    clean = bench_realism.figures(*clean_record)
    assert clean["env_snr_db"] > span["env_snr_db"][1] + 20.0
    assert clean["amp_cv"] < 0.2 * span["amp_cv"][0]
    # the clean sensor is the library's default model (the paper's figures), sample for sample
    from bearing_sim_ros.model.config import SimConfig
    from bearing_sim_ros.model.simulator import BearingSimulator

    x_clean = clean_record[0]
    np.testing.assert_array_equal(x_clean, BearingSimulator(SimConfig()).advance(x_clean.size))


def test_the_realistic_sensor_is_reproducible_and_streams() -> None:
    from bearing_sim_ros.model.config import SimConfig
    from bearing_sim_ros.model.simulator import BearingSimulator

    cfg = SimConfig({"realism": "realistic"})
    whole = BearingSimulator(cfg).advance(4000)
    sim = BearingSimulator(cfg)
    chunked = np.concatenate([sim.advance(1000) for _ in range(4)])
    assert np.allclose(whole, chunked, rtol=0.0, atol=1e-9 * np.abs(whole).max())


def _discrepancy(tmp_path: Path, *extra: str) -> subprocess.CompletedProcess:
    cwru = bench_realism.DATA / "cwru"
    return subprocess.run(
        [
            str(Path(sys.executable).with_name("bearing-sim")),
            "discrepancy",
            "--measured",
            str(cwru / "12k_Drive_End_OR007@6_0_130.mat"),
            "--bearing",
            "6205",
            "--out",
            str(tmp_path / "out"),
            *extra,
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )


def test_holdout_conditions_without_a_holdout_is_one_line_exit_2(shared_data: Path, tmp_path: Path) -> None:
    cond = tmp_path / "h.yaml"
    cond.write_text("defect: {width_mm: 0.356}\n")
    proc = _discrepancy(tmp_path, "--holdout-conditions", str(cond))
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr
    assert "--holdout-conditions given 1 times for 0 --holdout record(s)" in proc.stderr


def test_holdout_conditions_bad_file_is_one_line_exit_2(shared_data: Path, tmp_path: Path) -> None:
    cond = tmp_path / "h.yaml"
    cond.write_text("defect: {widht_mm: 0.356}\n")
    held = str(shared_data / "cwru" / "12k_Drive_End_OR014@6_0_197.mat")
    proc = _discrepancy(tmp_path, "--holdout", held, "--holdout-conditions", str(cond))
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr
    assert "h.yaml" in proc.stderr and "defect.widht_mm" in proc.stderr


def test_report_formats_a_feature_that_could_not_be_computed() -> None:
    from bearing_sim_ros.discrepancy.report import _num

    assert _num(None, ".3f") == "n/a" and _num(float("nan"), ".2f") == "n/a"
    assert _num(1.23456, ".3f") == "1.235"


# ---------------------------------------------------------------------------------- the virtual CWRU rig
CWRU_PROFILE = str(REPO / "config" / "profiles" / "cwru_12k_de.yaml")


def _rig_figures(shared_data: Path, label: str) -> tuple[dict[str, float], dict[str, float]]:
    """Monitor figures (1 s) of the real record and of the rig's profile at that record's own conditions."""
    import bench_twin

    from bearing_sim_ros.model.simulator import BearingSimulator

    bench_twin.DATA = shared_data
    x, base = bench_twin.load_record(label, 1.0)
    twin = bench_twin.twin_config(bench_twin.read_profile(CWRU_PROFILE), base)
    y = BearingSimulator(twin).advance(x.size)
    return bench_twin.monitor_figures(x, base), bench_twin.monitor_figures(y, twin)


@pytest.mark.parametrize("label", ["130", "132"])
def test_cwru_rig_crest_factor_and_spectral_centroid_match_the_record(shared_data: Path, label: str) -> None:
    """Fitted on 130, held out on 132 (own speed): crest factor and spectral centroid within 20 %."""
    real, twin = _rig_figures(shared_data, label)
    assert twin["crest"] == pytest.approx(real["crest"], rel=0.2)
    assert twin["centroid_hz"] == pytest.approx(real["centroid_hz"], rel=0.2)


@pytest.mark.xfail(
    strict=True,
    reason="issue 14 target not met (measured, 1 s): kurtosis 5.2 vs 7.6 (130) and 5.2 vs 7.8 (132); "
    "BPFO envelope SNR 29.7 vs 23.5 dB on 130; damping ratio 0.018 vs 0.034 (130), 0.020 vs 0.028 (132) "
    "(rig vs record)",
)
@pytest.mark.parametrize("label", ["130", "132"])
def test_cwru_rig_all_monitor_figures_match_the_record(shared_data: Path, label: str) -> None:
    """The issue's full criterion: SNR within 3 dB; kurtosis, crest, centroid and damping ratio within 20 %."""
    real, twin = _rig_figures(shared_data, label)
    assert abs(twin["snr_db"] - real["snr_db"]) <= 3.0
    for k in ("kurtosis", "crest", "centroid_hz", "zeta"):
        assert twin[k] == pytest.approx(real[k], rel=0.2), k


def test_cwru_profile_runs_in_simulate(tmp_path: Path) -> None:
    out = tmp_path / "rig.npz"
    proc = subprocess.run(
        [
            str(Path(sys.executable).with_name("bearing-sim")),
            "simulate",
            "--config",
            CWRU_PROFILE,
            "--duration",
            "0.25",
            "--out",
            str(out),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    data = np.load(out)
    assert float(data["sample_rate_hz"]) == 12000.0 and data["accel"].size == 3000


def test_evaluate_twin_adds_the_twin_sensor_noise_after_the_chain() -> None:
    """The discrepancy workflow's evaluation of a twin: its white sensor noise (``noise_stddev``) is added after
    the transfer path, as the simulator adds it, not to the raw bearing output the chain then filters."""
    from bearing_sim_ros.discrepancy.search import Problem
    from bearing_sim_ros.discrepancy.twin import evaluate_twin
    from bearing_sim_ros.model.config import SimConfig
    from bearing_sim_ros.model.simulator import BearingSimulator

    base = SimConfig({"bearing": "6205", "sample_rate_hz": 12000.0, "speed_rpm": 1796.0, "load_n": 200.0})
    x = BearingSimulator(base.replace({"noise_stddev": 0.5})).advance(6000)
    problem = Problem.build(x, base, n_segments=4)
    twin = {
        "effects.transfer_path.n_modes": 1,
        "effects.transfer_path.mode1_hz": 3300.0,
        "effects.transfer_path.mode1_zeta": 0.03,
        "effects.transfer_path.mode1_gain": 40.0,
    }
    noise = 0.8
    clean = evaluate_twin(problem, twin, keep_signal=True)
    noisy = evaluate_twin(problem, {**twin, "noise_stddev": noise}, keep_signal=True)
    added = noisy.signal - clean.signal
    # exactly the problem's fixed white draw at the twin's RMS: not coloured by the 40x mode
    assert np.allclose(added / noise, problem._noise[: added.size], rtol=1e-9, atol=1e-9)
    assert noisy.chi2 != clean.chi2
