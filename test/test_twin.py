"""A twin of a real machine (issue 14): the realistic profile sounds like the real recordings.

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

REALISTIC = str(REPO / "config" / "profiles" / "realistic.yaml")


@pytest.fixture(scope="module")
def real_figures(shared_data: Path) -> dict[str, dict[str, float]]:
    bench_realism.DATA = shared_data
    return {label: bench_realism.figures(*rec) for label, rec in bench_realism.real_records().items()}


def test_realistic_profile_figures_lie_inside_the_real_range(real_figures: dict[str, dict[str, float]]) -> None:
    span = bench_realism.real_range(real_figures)
    realistic = bench_realism.figures(*bench_realism.simulated(REALISTIC))
    outside = {
        k: (realistic[k], span[k]) for k in bench_realism.FIGURES if not span[k][0] <= realistic[k] <= span[k][1]
    }
    assert not outside, f"realistic profile outside the real range: {outside}"
    # and the clean default (the paper's model) stays where it was: far outside, one profile away
    clean = bench_realism.figures(*bench_realism.simulated(None))
    assert clean["env_snr_db"] > span["env_snr_db"][1] + 20.0
    assert clean["amp_cv"] < 0.2 * span["amp_cv"][0]


def test_realistic_profile_is_reproducible_and_streams() -> None:
    from bearing_sim_ros.model.config import load_config
    from bearing_sim_ros.model.simulator import BearingSimulator

    cfg = load_config(REALISTIC)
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
