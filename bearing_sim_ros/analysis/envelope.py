"""Envelope analysis: band-pass, Hilbert envelope, squared envelope spectrum, cepstrum pre-whitening.

All functions are stateless and take plain arrays. Frequencies are in Hz, signals in any
consistent unit (the library uses m/s^2); the squared envelope spectrum is then in (m/s^2)^2.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy import fft as sfft
from scipy import signal as ss

__all__ = [
    "check_band",
    "bandpass",
    "analytic_band",
    "squared_envelope",
    "squared_envelope_spectrum",
    "band_kurtosis",
    "cepstrum_prewhiten",
]


def check_band(band_hz: tuple[float, float], fs: float) -> tuple[float, float]:
    """Validate a pass band ``(f_low, f_high)`` in Hz against the sampling rate ``fs`` (Hz).

    Raises ``ValueError`` unless ``0 <= f_low < f_high <= fs / 2``.
    """
    lo, hi = float(band_hz[0]), float(band_hz[1])
    if not (np.isfinite(lo) and np.isfinite(hi)) or lo < 0 or hi <= lo:
        raise ValueError(f"band: need 0 <= low < high, got ({lo:g}, {hi:g}) Hz")
    if hi > 0.5 * fs * (1 + 1e-9):
        raise ValueError(
            f"band: upper edge {hi:g} Hz is above the Nyquist frequency {0.5 * fs:g} Hz "
            f"(sampling rate {fs:g} Hz cannot hold this band)"
        )
    return lo, min(hi, 0.5 * fs)


def _band_mask(n: int, fs: float, band_hz: tuple[float, float], taper_hz: float | None) -> np.ndarray:
    """Real-valued spectral weight on the one-sided rfft grid (length n//2+1), raised-cosine edges."""
    f = np.fft.rfftfreq(n, 1.0 / fs)
    lo, hi = band_hz
    if taper_hz is None:
        taper_hz = 0.05 * (hi - lo)
    w = np.zeros_like(f)
    inside = (f >= lo) & (f <= hi)
    w[inside] = 1.0
    if taper_hz > 0:
        for edge, sign in ((lo, -1.0), (hi, 1.0)):
            d = sign * (f - edge)  # distance outside the band
            ramp = (d > 0) & (d < taper_hz)
            w[ramp] = 0.5 * (1.0 + np.cos(np.pi * d[ramp] / taper_hz))
    w[0] = 0.0 if lo > 0 else w[0]
    return w


def bandpass(x: np.ndarray, fs: float, band_hz: tuple[float, float], order: int = 4) -> np.ndarray:
    """Zero-phase Butterworth band-pass of ``x`` (shape (n,)), sampling rate ``fs`` Hz.

    ``band_hz = (f_low, f_high)`` in Hz; ``f_low = 0`` gives a low-pass, ``f_high = fs/2`` a high-pass.
    ``order`` is the order of the prototype (the zero-phase result has twice the attenuation).
    Returns an array of the same shape.
    """
    x = np.asarray(x, dtype=float)
    lo, hi = check_band(band_hz, fs)
    nyq = 0.5 * fs
    if lo <= 0 and hi >= nyq:
        return x - x.mean()
    return ss.sosfiltfilt(_butter_sos(order, lo, hi, float(fs)).copy(), x - x.mean())


@functools.lru_cache(maxsize=256)
def _butter_sos(order: int, lo: float, hi: float, fs: float) -> np.ndarray:
    """The Butterworth sections of :func:`bandpass` (designed once per order, band and rate: the design costs
    about as much as the filtering of a 1 s window). Shared between calls: use a copy."""
    if lo <= 0:
        sos = ss.butter(order, hi, btype="lowpass", fs=fs, output="sos")
    elif hi >= 0.5 * fs * 0.999:
        sos = ss.butter(order, lo, btype="highpass", fs=fs, output="sos")
    else:
        sos = ss.butter(order, [lo, hi], btype="bandpass", fs=fs, output="sos")
    return sos


def analytic_band(
    x: np.ndarray, fs: float, band_hz: tuple[float, float] | None = None, taper_hz: float | None = None
) -> np.ndarray:
    """Analytic (complex) signal of ``x`` restricted to ``band_hz`` (Hz), computed in the frequency domain.

    The one-sided spectrum is weighted by a flat-top window with raised-cosine edges of width
    ``taper_hz`` (default 5 % of the bandwidth), doubled and inverse transformed; ``band_hz=None``
    keeps the whole band (then this is ``scipy.signal.hilbert`` of the mean-removed signal).
    Returns complex array, shape (n,). ``real`` is the band-passed signal, ``abs`` its envelope.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    X = sfft.rfft(x - x.mean())
    if band_hz is not None:
        band = check_band(band_hz, fs)
        X = X * _band_mask(n, fs, band, taper_hz)
    full = np.zeros(n, dtype=complex)
    m = X.size
    full[:m] = X
    full[1 : (n + 1) // 2] *= 2.0  # positive frequencies doubled, Nyquist (even n) kept once
    return sfft.ifft(full)


def squared_envelope(
    x: np.ndarray, fs: float, band_hz: tuple[float, float] | None = None, taper_hz: float | None = None
) -> np.ndarray:
    """Squared envelope ``|analytic_band(x)|**2`` of the band-passed signal, shape (n,), unit x^2."""
    z = analytic_band(x, fs, band_hz, taper_hz)
    return z.real**2 + z.imag**2


def band_kurtosis(
    x: np.ndarray, fs: float, band_hz: tuple[float, float] | None = None, taper_hz: float | None = None
) -> float:
    """Spectral kurtosis of ``x`` in ``band_hz`` (Hz): ``mean(|z|^4) / mean(|z|^2)^2 - 2`` of the analytic band
    signal ``z`` (:func:`analytic_band`); dimensionless, 0 for Gaussian noise, -1 for a pure tone, about
    ``1/d - 2`` for bursts of equal energy that fill a fraction ``d`` of the time (a train of defect strikes).
    NaN for a signal with no energy in the band."""
    p = squared_envelope(x, fs, band_hz, taper_hz)
    m = float(np.mean(p))
    if not m > 0:
        return float("nan")
    return float(np.mean(p * p) / (m * m) - 2.0)


def squared_envelope_spectrum(
    x: np.ndarray,
    fs: float,
    band_hz: tuple[float, float] | None = None,
    *,
    prewhiten: bool = False,
    window: str | None = "hann",
    fmax: float | None = None,
    taper_hz: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Squared envelope spectrum (SES) of ``x`` in the band ``band_hz``.

    Parameters
    ----------
    x : signal, shape (n,).
    fs : sampling rate in Hz.
    band_hz : demodulation band ``(f_low, f_high)`` in Hz; ``None`` = whole band (no filtering).
    prewhiten : apply :func:`cepstrum_prewhiten` first (removes discrete components).
    window : window applied to the squared envelope before the FFT (``None`` = rectangular);
        the amplitude is corrected for the window's coherent gain.
    fmax : truncate the returned axis at this frequency (Hz).

    Returns
    -------
    f : frequency axis in Hz, shape (n//2+1,) (or fewer with ``fmax``), uniform from 0 with
        spacing ``fs / n``.
    ses : one-sided amplitude spectrum of the mean-removed squared envelope, same shape, in x^2
        (a line of amplitude A in the squared envelope appears with height A). ``ses[0] = 0``.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 8:
        raise ValueError("squared_envelope_spectrum: need a 1-D signal of at least 8 samples")
    if prewhiten:
        x = cepstrum_prewhiten(x)
    env = squared_envelope(x, fs, band_hz, taper_hz)
    env = env - env.mean()
    n = env.size
    if window is None:
        w = np.ones(n)
    else:
        w = ss.get_window(window, n, fftbins=True)
    S = np.abs(sfft.rfft(env * w)) * (2.0 / w.sum())
    S[0] = 0.0
    f = np.fft.rfftfreq(n, 1.0 / fs)
    if fmax is not None:
        k = np.searchsorted(f, fmax, side="right")
        f, S = f[:k], S[:k]
    return f, S


def cepstrum_prewhiten(x: np.ndarray) -> np.ndarray:
    """Cepstrum pre-whitening (Randall, Sawalhi & Coats 2011), shape (n,) -> (n,).

    Sets the real cepstrum to zero except at quefrency 0, i.e. replaces the amplitude spectrum
    by a constant while keeping the phase: ``ifft(X / |X|)``. This removes discrete (periodic)
    components and the resonance colouring at once, leaving impulsive content; the result is
    scaled to the RMS of the input so that it stays in the input's unit.
    """
    x = np.asarray(x, dtype=float)
    X = sfft.rfft(x - x.mean())
    mag = np.abs(X)
    floor = 1e-12 * (mag.max() if mag.size else 1.0)
    y = sfft.irfft(X / np.maximum(mag, floor), n=x.size)
    rms_in = np.sqrt(np.mean((x - x.mean()) ** 2))
    rms_out = np.sqrt(np.mean(y**2))
    return y * (rms_in / rms_out) if rms_out > 0 else y
