"""Damping estimators on synthetic ring-down trains of known damping ratio (20 dB SNR)."""

import numpy as np
import pytest

from bearing_sim_ros.analysis.damping import (
    estimate_damping,
    find_impacts,
    fit_damped_sinusoid,
    log_decrement_damping,
    zeta_from_log_decrement,
)


def ringdown_train(zeta, fn, fs, period, duration, snr_db, rng):
    """Impacts every ``period`` s (+-2 % jitter, amplitude 0.7..1.3, random phase), white noise."""
    n = int(duration * fs)
    t = np.arange(n) / fs
    x = np.zeros(n)
    wn = 2 * np.pi * fn
    wd, sig = wn * np.sqrt(1 - zeta**2), zeta * wn
    onsets = np.arange(0.002, duration - period, period)
    onsets = onsets + rng.uniform(-0.02, 0.02, onsets.size) * period
    for t0 in onsets:
        i0 = int(np.ceil(t0 * fs))
        tt = t[i0:] - t0
        x[i0:] += rng.uniform(0.7, 1.3) * np.exp(-sig * tt) * np.sin(wd * tt + rng.uniform(0, 2 * np.pi))
    p = np.mean(x**2)
    return x + rng.normal(0.0, np.sqrt(p / 10 ** (snr_db / 10)), n), wd / (2 * np.pi)


CASES = [  # zeta, ringing Hz, fs
    (0.005, 3000.0, 20000.0),
    (0.02, 3530.0, 12000.0),  # 3.4 samples per cycle, as CWRU
    (0.05, 3000.0, 20000.0),
    (0.1, 3530.0, 12000.0),  # 3.4 samples per cycle, heavy damping
]


@pytest.mark.parametrize("zeta,fn,fs", CASES)
def test_fit_bias_below_5_percent(zeta, fn, fs):
    rng = np.random.default_rng(int(zeta * 1e4))
    est = []
    for _ in range(6):
        x, fd = ringdown_train(zeta, fn, fs, 0.01, 0.5, 20.0, rng)
        e = estimate_damping(x, fs, None, period_s=0.01, method="fit")
        assert e.n_events >= 30
        assert abs(e.ringing_hz - fd) < 0.01 * fd
        est.append(e.zeta)
    assert abs(np.mean(est) / zeta - 1) < 0.05


def test_fit_uncertainty_coverage():
    """1-sigma interval covers the truth in 55-80 % of 48 trials; 2-sigma in >= 85 %."""
    rng = np.random.default_rng(7)
    hit1 = hit2 = 0
    n = 48
    for k in range(n):
        zeta, fn, fs = CASES[k % len(CASES)]
        x, _ = ringdown_train(zeta, fn, fs, 0.01, 0.3, 20.0, rng)
        e = fit_damped_sinusoid(x, fs, find_impacts(x, fs, None, 0.01))
        err = abs(e.zeta - zeta)
        hit1 += err <= e.zeta_std
        hit2 += err <= 2 * e.zeta_std
    assert 0.55 <= hit1 / n <= 0.80, hit1 / n
    assert hit2 / n >= 0.85, hit2 / n


def test_log_decrement_3p4_samples_per_cycle():
    rng = np.random.default_rng(3)
    x, _ = ringdown_train(0.02, 3530.0, 12000.0, 0.01, 0.5, 20.0, rng)
    e = log_decrement_damping(x, 12000.0, find_impacts(x, 12000.0, None, 0.01))
    assert e.n_events >= 20
    assert abs(e.zeta / 0.02 - 1) < 0.15


def test_log_decrement_formula():
    zeta = 0.03
    L = 2 * np.pi * zeta / np.sqrt(1 - zeta**2)
    assert zeta_from_log_decrement(L) == pytest.approx(zeta, rel=1e-12)
