"""Envelope spectrum and kurtogram on synthetic impulse trains; openconmo as an oracle if installed."""

import numpy as np
import pytest

from bearing_sim_ros.analysis.envelope import cepstrum_prewhiten, squared_envelope_spectrum
from bearing_sim_ros.analysis.kurtogram import fast_kurtogram


def impulse_train(fs=20000.0, dur=1.0, period=1 / 97.0, fc=6100.0, zeta=0.03, amp=3.0, seed=0):
    rng = np.random.default_rng(seed)
    n = int(fs * dur)
    t = np.arange(n) / fs
    x = rng.normal(0, 1, n)
    for t0 in np.arange(0.003, dur, period):
        i0 = int(np.ceil(t0 * fs))
        tt = t[i0:] - t0
        x[i0:] += amp * np.exp(-zeta * 2 * np.pi * fc * tt) * np.sin(2 * np.pi * fc * tt)
    return x


def test_ses_line_within_one_bin():
    fs, period = 20000.0, 1 / 97.0
    x = impulse_train(fs, period=period)
    kg = fast_kurtogram(x, fs)
    f, S = squared_envelope_spectrum(x, fs, kg.band_hz, fmax=400)
    m = f > 20
    peak = f[m][np.argmax(S[m])]
    assert abs(peak - 1 / period) <= f[1] - f[0]


def test_kurtogram_band_contains_carrier():
    fs = 20000.0
    for fc in (2500.0, 6100.0, 8300.0):
        x = impulse_train(fs, fc=fc, seed=int(fc))
        kg = fast_kurtogram(x, fs)
        assert kg.band_hz[0] <= fc <= kg.band_hz[1], (fc, kg.band_hz)
        assert kg.kurtosis_max > 1.0


def test_kurtogram_noise_is_flat():
    x = np.random.default_rng(1).normal(size=2**15)
    kg = fast_kurtogram(x, 1.0)  # default depth keeps >= 512 samples per node
    assert (
        max(float(np.max(np.abs(k))) for k in kg.kurtosis) < 0.6
    )  # sd of a 512-sample node's kurtosis ~ 0.1; max over ~400 cells


def test_prewhitening_removes_discrete_line():
    fs = 20000.0
    x = impulse_train(fs)
    t = np.arange(x.size) / fs
    y = x + 40 * np.sin(2 * np.pi * 1234.0 * t)  # strong tone masks the impacts
    z = cepstrum_prewhiten(y)
    Z = np.abs(np.fft.rfft(z))
    k = int(round(1234.0 * x.size / fs))
    assert Z[k] / np.median(Z) < 1.5  # the tone no longer stands out (flat amplitude spectrum)
    assert np.sqrt(np.mean(z**2)) == pytest.approx(np.std(y), rel=1e-6)  # RMS kept


def test_against_openconmo():
    oc_env = pytest.importorskip("openconmo.benchmark_methods")
    oc_kurt = pytest.importorskip("openconmo.kurtogram")
    fs = 20000.0
    x = impulse_train(fs)
    # full-band squared envelope spectrum, rectangular window: same definition as openconmo.envelope
    f1, S1 = squared_envelope_spectrum(x, fs, None, window=None)
    f2, S2 = oc_env.envelope(x.copy() - x.mean(), fs)
    k = min(f1.size, f2.size)
    np.testing.assert_allclose(f1[1:k], f2[1:k])
    np.testing.assert_allclose(S1[1:k], S2[1:k], rtol=1e-6, atol=1e-9 * S2.max())
    # the two kurtograms (different filter designs) agree on where the impulsive band is
    _, _, _, fc_oc, bw_oc = oc_kurt.fast_kurtogram(x.copy(), fs, nlevel=6)
    kg = fast_kurtogram(x, fs, 6)
    assert kg.band_hz[0] - bw_oc <= fc_oc <= kg.band_hz[1] + bw_oc
    assert abs(kg.center_hz - fc_oc) < max(kg.bandwidth_hz, bw_oc)
