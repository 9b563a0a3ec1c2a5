"""Figures shared by the command-line tools (matplotlib, Agg backend: no screen needed)."""

from __future__ import annotations

import numpy as np


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_signal_overview(
    accel: np.ndarray, fs: float, path: str, title: str = "", band_hz: tuple[float, float] | None = None
) -> None:
    """Three panels: the first 50 ms of the signal, its amplitude spectrum, its squared envelope spectrum."""
    from .analysis.envelope import squared_envelope_spectrum

    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), constrained_layout=True)
    n = min(accel.size, int(0.05 * fs))
    t = np.arange(n) / fs * 1e3
    axes[0].plot(t, accel[:n], lw=0.8)
    axes[0].set(xlabel="time (ms)", ylabel="acceleration (m/s$^2$)", title=title or "housing acceleration")
    window = np.hanning(accel.size)
    spec = np.abs(np.fft.rfft(accel * window)) * 2.0 / window.sum()
    freq = np.fft.rfftfreq(accel.size, 1.0 / fs)
    axes[1].semilogy(freq, spec, lw=0.6)
    axes[1].set(xlabel="frequency (Hz)", ylabel="amplitude (m/s$^2$)", title="spectrum")
    if band_hz is None:
        band_hz = (0.05 * fs, 0.4 * fs)
    f, ses = squared_envelope_spectrum(accel, fs, band_hz, fmax=1000.0)
    axes[2].plot(f, ses, lw=0.8)
    axes[2].set(
        xlabel="frequency (Hz)",
        ylabel="amplitude (m$^2$/s$^4$)",
        title=f"squared envelope spectrum, band {band_hz[0]:.0f}-{band_hz[1]:.0f} Hz",
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)
