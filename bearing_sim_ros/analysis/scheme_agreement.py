"""Agreement of two simulated accelerations (a solver scheme against a reference), in the figures the paper uses.

Used by ``bench/bench_simulator.py`` and the kernel tests to check a faster integrator against classical RK4
at a much smaller step. Every figure is a relative difference ``|x - x_ref| / |x_ref|`` (dimensionless):

* ``rms``: RMS of the signal;
* ``bpfo_line``: height of the BPFO line of the squared envelope spectrum, demodulated in the reference's
  resonance band (:func:`~bearing_sim_ros.analysis.damping.ring_band`);
* ``zeta``: damping ratio from the joint damped-sinusoid fit of the ring-downs (same band, the reference's
  impacts for both signals, so that the figure compares the signals, not the peak picking);
* ``band_max``: the largest difference of the band RMS levels over ``n_bands`` equal bands from 0 to
  ``0.45 fs`` (Welch PSD); ``band_levels`` the per-band differences; ``band_weighted`` the energy-weighted
  difference of the band levels, ``|L - L_ref|_2 / |L_ref|_2`` (the spectrum's shape where its energy is;
  weak bands 30-40 dB down weigh little), and ``band_top`` the largest difference over the bands within
  20 dB of the strongest;
* ``band_ref_db``: each band's reference level in dB re the strongest band (where a band sits), and
  ``band_of_total``: the largest band-level difference relative to the whole spectrum,
  ``max_i |L_i - L_ref,i| / |L_ref|_2`` (a band's error as a share of the signal, not of the band). The
  criterion of issue 15 is ``band_max`` (every band within 1 %); ``band_of_total`` is reported beside it, not
  instead of it (docs/kernel.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal as ss

from bearing_sim_ros.analysis.damping import estimate_damping, find_impacts, ring_band
from bearing_sim_ros.analysis.envelope import squared_envelope_spectrum


@dataclass(frozen=True)
class Agreement:
    """Relative differences of a signal against a reference (dimensionless); see the module docstring."""

    rms: float
    bpfo_line: float
    zeta: float
    band_max: float
    band_levels: tuple[float, ...]
    zeta_ref: float
    band_weighted: float
    band_top: float
    band_ref_db: tuple[float, ...] = ()
    band_of_total: float = float("nan")

    def worst(self) -> float:
        """The largest of rms, bpfo_line, zeta and band_weighted."""
        return max(self.rms, self.bpfo_line, self.zeta, self.band_weighted)


def _rel(x: float, ref: float) -> float:
    return abs(x - ref) / abs(ref)


def bpfo_line(x: np.ndarray, fs: float, bpfo_hz: float, band_hz: tuple[float, float]) -> float:
    """Height of the BPFO line of the squared envelope spectrum of ``x`` (unit x^2): the tallest bin within
    2 % of ``bpfo_hz`` (Hz), demodulated in ``band_hz`` (Hz)."""
    f, ses = squared_envelope_spectrum(x - np.mean(x), fs, band_hz, fmax=3.0 * bpfo_hz)
    sel = np.abs(f - bpfo_hz) <= max(0.02 * bpfo_hz, 2.0 * (f[1] - f[0]))
    return float(np.max(ses[sel]))


def band_edges(fs: float, n_bands: int = 18, f_max_frac: float = 0.45) -> np.ndarray:
    """Edges (Hz, ``n_bands + 1`` values) of the equal bands of :func:`band_levels`."""
    return np.linspace(0.0, f_max_frac * fs, n_bands + 1)


def band_levels(x: np.ndarray, fs: float, n_bands: int = 18, f_max_frac: float = 0.45) -> np.ndarray:
    """RMS level (unit of x) in each of ``n_bands`` equal bands from 0 to ``f_max_frac * fs``."""
    nper = min(2048, x.size)
    f, p = ss.welch(x - np.mean(x), fs, nperseg=nper)
    edges = band_edges(fs, n_bands, f_max_frac)
    df = f[1] - f[0]
    out = np.empty(n_bands)
    for i in range(n_bands):
        sel = (f >= edges[i]) & (f < edges[i + 1])
        out[i] = np.sqrt(np.sum(p[sel]) * df)
    return out


def agreement(x: np.ndarray, x_ref: np.ndarray, fs: float, bpfo_hz: float, n_bands: int = 18) -> Agreement:
    """The agreement of ``x`` with ``x_ref`` (same length, same start, ``fs`` Hz; BPFO in Hz)."""
    x = np.asarray(x, dtype=float)
    x_ref = np.asarray(x_ref, dtype=float)
    if x.shape != x_ref.shape:
        raise ValueError("agreement: the two signals differ in length")
    band = ring_band(x_ref, fs)
    impacts = find_impacts(x_ref - x_ref.mean(), fs, band, period_s=1.0 / bpfo_hz)
    z_ref = estimate_damping(x_ref - x_ref.mean(), fs, band, method="fit", impacts=impacts).zeta
    z = estimate_damping(x - x.mean(), fs, band, method="fit", impacts=impacts).zeta
    lv = band_levels(x, fs, n_bands)
    lv_ref = band_levels(x_ref, fs, n_bands)
    bands = tuple(float(v) for v in np.abs(lv - lv_ref) / lv_ref)
    top = lv_ref >= lv_ref.max() * 10.0 ** (-20.0 / 20.0)
    return Agreement(
        rms=_rel(float(np.sqrt(np.mean((x - x.mean()) ** 2))), float(np.sqrt(np.mean((x_ref - x_ref.mean()) ** 2)))),
        bpfo_line=_rel(bpfo_line(x, fs, bpfo_hz, band), bpfo_line(x_ref, fs, bpfo_hz, band)),
        zeta=_rel(z, z_ref),
        band_max=max(bands),
        band_levels=bands,
        zeta_ref=float(z_ref),
        band_weighted=float(np.linalg.norm(lv - lv_ref) / np.linalg.norm(lv_ref)),
        band_top=float(np.max(np.asarray(bands)[top])),
        band_ref_db=tuple(float(v) for v in 20.0 * np.log10(lv_ref / lv_ref.max())),
        band_of_total=float(np.max(np.abs(lv - lv_ref)) / np.linalg.norm(lv_ref)),
    )
