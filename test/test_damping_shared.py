"""The monitor's damping path computes each band's signals once and shares them (docs/damping.md, "Cost"): the
shared path must report what the straightforward one (each estimator on its own, every intermediate recomputed)
reports."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import signal as ss

from bearing_sim_ros.analysis import damping
from bearing_sim_ros.analysis.damping import (
    damping_of_mode,
    estimate_damping,
    find_impacts,
    log_decrement_damping,
    mode_bands,
)
from bearing_sim_ros.analysis.envelope import bandpass

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
import bench_damping_modes  # noqa: E402  (the benchmark's ring-down train)

FS = 12000.0
PERIOD = 1.0 / 107.3
MODES = [(3394.3, 0.0373, 1.0), (5176.2, 0.0158, 0.5)]


@pytest.fixture(scope="module")
def train() -> np.ndarray:
    return bench_damping_modes.ringdown_train(MODES, 1.0, 10.0, np.random.default_rng(5))


def test_per_mode_result_equals_each_estimator_run_on_its_own(train):
    """damping_of_mode (one band-pass, envelope and impact search per band, shared by both estimators) gives, choice
    by choice, what estimate_damping gives when called afresh for each band and method."""
    f0, other = MODES[0][0], [MODES[1][0]]
    md = damping_of_mode(train, FS, f0, PERIOD, other, max_events=25)
    bands = mode_bands(f0, FS, other)
    assert len(md.choices) == 2 * len(bands) and md.n_accepted >= 4
    for c in md.choices:
        impacts = find_impacts(train, FS, c.band_hz, PERIOD, max_events=25)
        d = estimate_damping(train, FS, c.band_hz, PERIOD, method=c.method, impacts=impacts)
        assert c.n_events == d.n_events
        assert c.zeta == pytest.approx(d.zeta, rel=1e-12)
        assert c.ringing_hz == pytest.approx(d.ringing_hz, rel=1e-12)
        assert c.zeta_std == pytest.approx(d.zeta_std, rel=1e-9)


def test_batched_jackknife_refits_equal_separate_refits(train):
    """The delete-group refits run side by side (_refit with a group mask) reach what each refit run alone on its
    subset of ring-downs reaches."""
    y = bandpass(train, FS, (2900.0, 3900.0))
    idx = find_impacts(train, FS, (2900.0, 3900.0), PERIOD)
    starts, ends = idx + 3, np.minimum(idx + 60, np.append(idx[1:], y.size))
    Y, M = damping._stack(y, starts, ends)
    t = np.arange(Y.shape[1]) / FS
    theta0 = np.array([0.0373 * 2 * np.pi * 3394.3, 2 * np.pi * 3394.3])
    groups = np.arange(Y.shape[0]) % 10
    W = (groups[None, :] != np.arange(10)[:, None]).astype(float)
    together = damping._refit(theta0, Y, M, t, FS, W)
    assert together.shape == (10, 2)
    for g in range(10):
        alone = damping._refit(theta0, Y[groups != g], M[groups != g], t, FS)[0]
        assert together[g] == pytest.approx(alone, rel=1e-7)
    # the groups differ from each other (the test would pass trivially if the mask were ignored)
    assert np.ptp(together[:, 0]) > 1e-6 * together[0, 0]


def test_log_decrement_span_and_interpolated_spans_change_nothing(train, monkeypatch):
    """Interpolating only the spans after each impact (at most LOGDEC_SPAN_PERIODS ringing periods) gives the
    per-event values of interpolating the whole signal and reading every span to the next impact."""
    band = (2900.0, 3900.0)
    impacts = find_impacts(train, FS, band, PERIOD, max_events=25)
    # the tallest 25 of ~105 impacts: most spans to the next one are longer than the cap, so the cap is exercised
    assert np.mean(np.diff(impacts) > damping.LOGDEC_SPAN_PERIODS * FS / MODES[0][0]) > 0.5
    short = log_decrement_damping(train, FS, impacts, band)
    monkeypatch.setattr(damping, "LOGDEC_SPAN_PERIODS", 1e9)  # every span reaches the next impact
    full = log_decrement_damping(train, FS, impacts, band)
    assert short.n_events == full.n_events >= 20
    np.testing.assert_allclose(short.per_event, full.per_event, rtol=1e-12)
    y = bandpass(train, FS, band)
    starts = np.array([0, 5, 400, 11990])
    ends = np.array([30, 300, 700, 12000])
    whole = ss.resample_poly(y, 8, 1)
    for seg, a, b in zip(damping._upsample_spans(y, 8, starts, ends), starts, ends, strict=True):
        np.testing.assert_allclose(seg, whole[8 * a : 8 * b], rtol=0, atol=1e-12 * np.abs(whole).max())


@pytest.mark.parametrize("n,nperseg", [(12000, 256), (20000, 512), (20000, 1024), (1023, 1023), (5000, 4096)])
def test_welch_psd_equals_scipy(n, nperseg):
    x = np.random.default_rng(n).normal(size=n) + 2.0
    f, p = ss.welch(x, 12000.0, nperseg=nperseg)
    f2, p2 = damping._welch_psd(x, 12000.0, nperseg)
    np.testing.assert_array_equal(f, f2)
    np.testing.assert_allclose(p2, p, rtol=1e-12, atol=1e-14 * p.max())


def test_cached_filter_design_gives_the_fresh_filter():
    x = np.random.default_rng(1).normal(size=4000)
    for band in [(2000.0, 3000.0), (0.0, 1500.0), (4000.0, 6000.0), (2000.0, 3000.0)]:
        lo, hi = band
        if lo <= 0:
            sos = ss.butter(4, hi, btype="lowpass", fs=FS, output="sos")
        elif hi >= 0.5 * FS * 0.999:
            sos = ss.butter(4, lo, btype="highpass", fs=FS, output="sos")
        else:
            sos = ss.butter(4, [lo, hi], btype="bandpass", fs=FS, output="sos")
        np.testing.assert_array_equal(bandpass(x, FS, band), ss.sosfiltfilt(sos, x - x.mean()))
