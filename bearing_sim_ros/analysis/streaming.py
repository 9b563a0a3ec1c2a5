"""One-shot analysis of a window (:func:`analyze_window`) and its streaming form
(:class:`StreamingMonitor`) for the ROS monitor node.

Pipeline: band (given, or fast kurtogram restricted to bands that can hold the fault
harmonics) -> squared envelope spectrum and the band's spectral kurtosis -> fault-band metrics ->
decision (:func:`~bearing_sim_ros.analysis.faults.diagnose`: a named kind, 'none' or 'unclear'; the band's
kurtosis is its impulsive-band check) -> (if a fault is named) damping ratio of the ring-downs from a joint
damped-sinusoid fit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bearing_sim_ros.analysis.damping import ModeDamping, damping_of_mode, find_modes, ring_band
from bearing_sim_ros.analysis.envelope import (
    band_kurtosis,
    cepstrum_prewhiten,
    check_band,
    squared_envelope_spectrum,
)
from bearing_sim_ros.analysis.faults import NONE, FaultMetrics, diagnose, fault_band_metrics, fault_kind
from bearing_sim_ros.analysis.kurtogram import Kurtogram, fast_kurtogram, max_kurtogram_level
from bearing_sim_ros.model.geometry import BearingGeometry, FaultFrequencies, fault_frequencies

__all__ = [
    "MonitorResult",
    "StreamingMonitor",
    "analyze_window",
    "auto_band_limits",
    "dominant_mode_damping",
    "select_band",
    "window_statistics",
]


@dataclass
class MonitorResult:
    """Result of one analysed window (see :class:`StreamingMonitor`)."""

    window_end_index: int  # absolute index of the last sample in the window
    frequencies_hz: np.ndarray  # envelope-spectrum frequency axis (uniform, starting at 0)
    envelope_spectrum: np.ndarray  # squared-envelope spectrum amplitude, same length
    band_hz: tuple[float, float]
    fault_frequencies: FaultFrequencies
    metrics: dict[str, FaultMetrics]  # per fault line key ('bpfo', 'bpfi', 'bsf', '2bsf', 'ftf')
    decision: str  # a FAULT_KINDS decision ('outer_race', 'inner_race', 'ball', 'cage'), 'none' or 'unclear'
    confidence: float  # 0..1
    damping: ModeDamping | None  # the dominant mode's damping ratio, its band and the choice-covering uncertainty
    scores: dict[str, float] | None = None  # per-fault decision scores (dB above detection threshold)
    kurtogram: Kurtogram | None = None
    rms: float = float("nan")  # of the window, mean removed (m/s^2)
    kurtosis: float = float("nan")  # 4th standardised moment of the window (3 for Gaussian noise)
    crest_factor: float = float("nan")  # max |x - mean| / rms
    band_kurtosis: float = float("nan")  # spectral kurtosis of the demodulated band (0 for Gaussian noise)
    candidate: str = NONE  # the best-scoring kind's decision, also when decision is 'unclear'
    unclear_reasons: tuple[str, ...] = ()  # why the candidate was not named (decision 'unclear')


def window_statistics(x: np.ndarray) -> tuple[float, float, float]:
    """``(rms, kurtosis, crest_factor)`` of ``x`` with its mean removed: RMS in the unit of ``x`` (m/s^2),
    kurtosis the 4th standardised moment (3 for Gaussian noise, not the excess), crest factor peak / RMS.
    NaN for an empty or constant window."""
    x = np.asarray(x, dtype=float)
    if x.size == 0:
        return float("nan"), float("nan"), float("nan")
    d = x - x.mean()
    d2 = d * d
    m2 = float(np.mean(d2))
    if not m2 > 0:
        return 0.0, float("nan"), float("nan")
    rms = float(np.sqrt(m2))
    # d2 * d2, not d**4: the same to 1e-16, without numpy's general power (~2 ms on a 1 s window at 20 kHz)
    return rms, float(np.mean(d2 * d2) / (m2 * m2)), float(np.max(np.abs(d)) / rms)


def auto_band_limits(
    ff: FaultFrequencies, fs: float, n_harmonics: int = 3, n_sidebands: int = 2
) -> tuple[float, float]:
    """``(min_bandwidth_hz, fmin_hz)`` for the kurtogram band choice.

    The highest envelope frequency analysed is ``f_env = N * max(BPFO, BPFI, 2 BSF) +
    n_sidebands * shaft``; the demodulation band must be at least ``2 f_env`` wide to pass the
    sidebands at ``+- f_env`` around its centre and must start above ``f_env`` so that the
    direct low-frequency vibration does not enter the envelope. Both are capped so that some
    band of the tree always qualifies.
    """
    f_env = n_harmonics * max(ff.bpfo, ff.bpfi, 2 * ff.bsf) + n_sidebands * ff.shaft_hz
    return min(2.0 * f_env, fs / 8.0), min(f_env, fs / 8.0)


def select_band(
    x: np.ndarray, fs: float, ff: FaultFrequencies, n_harmonics: int = 3, nlevel: int | None = None
) -> Kurtogram:
    """Fast kurtogram of ``x`` with the band restricted by :func:`auto_band_limits`."""
    bw, fmin = auto_band_limits(ff, fs, n_harmonics)
    if nlevel is None:
        nlevel = min(6, max_kurtogram_level(np.asarray(x).size))
    return fast_kurtogram(x, fs, nlevel, min_bandwidth_hz=bw, fmin_hz=fmin)


def dominant_mode_damping(
    x: np.ndarray, fs: float, period_s: float, max_events: int | None = None
) -> ModeDamping | None:
    """Damping ratio of the dominant structural mode of ``x`` (shape (n,), ``fs`` Hz): the highest PSD peak of
    :func:`~bearing_sim_ros.analysis.damping.find_modes`, measured by
    :func:`~bearing_sim_ros.analysis.damping.damping_of_mode` over its bands (kept clear of the other modes) and
    both estimators, so that ``zeta_std`` covers the band and method choice. ``period_s``: the expected impact
    period (s); at most ``max_events`` impacts per band. None when no mode or no usable estimate is found.

    Ring-downs are measured around a structural resonance, not in the kurtogram's band: the latter can sit where
    only the band-pass filter's own ringing is seen; and one mode at a time, since a band holding two modes makes
    the single-mode fit lock onto their mixture.
    """
    modes = find_modes(x, fs, highest_first=True)
    for f0 in modes[:2]:  # the dominant mode, or the next one when it gives no usable estimate
        try:
            return damping_of_mode(x, fs, float(f0), period_s, modes[modes != f0], max_events)
        except (ValueError, np.linalg.LinAlgError):
            continue
    return None


def analyze_window(
    x: np.ndarray,
    fs: float,
    geometry: BearingGeometry,
    shaft_hz: float,
    band_hz: tuple[float, float] | str | None = None,
    n_harmonics: int = 3,
    *,
    tolerance: float = 0.02,
    prewhiten: bool = False,
    damping: bool = True,
    damping_max_events: int | None = 40,
    window_end_index: int | None = None,
    kurtogram: Kurtogram | None = None,
) -> MonitorResult:
    """Analyse one window ``x`` (shape (n,), m/s^2) sampled at ``fs`` Hz.

    ``band_hz=None`` chooses the band by :func:`select_band` (or takes ``kurtogram.band_hz``
    when a cached kurtogram is given); ``band_hz="resonance"`` demodulates around the dominant structural
    resonance (:func:`~bearing_sim_ros.analysis.damping.ring_band`), where the ring-downs, and so the
    lubricant's damping, shape the envelope. ``damping=False`` skips the damping fit. The envelope
    spectrum is returned up to ``max(500 Hz, (N + 2) * max(BPFI, 2 BSF))``.
    """
    x = np.asarray(x, dtype=float)
    if shaft_hz is None or not shaft_hz > 0:
        raise ValueError("analyze_window: shaft speed must be > 0 Hz")
    ff = fault_frequencies(geometry, float(shaft_hz))
    if band_hz is None:
        if kurtogram is None:
            kurtogram = select_band(x, fs, ff, n_harmonics)
        band = kurtogram.band_hz
    elif isinstance(band_hz, str):
        if band_hz != RESONANCE:
            raise ValueError(f"analyze_window: band_hz must be (low, high), None or {RESONANCE!r}")
        band = ring_band(x, fs)
    else:
        band = check_band(band_hz, fs)
    fmax = min(0.5 * fs, max(500.0, (n_harmonics + 2) * max(ff.bpfi, 2 * ff.bsf, ff.bpfo)))
    xe = cepstrum_prewhiten(x) if prewhiten else x
    f, ses = squared_envelope_spectrum(xe, fs, band, fmax=fmax)
    sk = band_kurtosis(xe, fs, band)
    metrics = fault_band_metrics(f, ses, ff, n_harmonics=n_harmonics, tolerance=tolerance)
    diag = diagnose(metrics, ff, f, ses, tolerance=tolerance, band_kurtosis=sk)
    decision, conf, scores = diag
    damp = None
    kind = fault_kind(decision)
    if damping and kind is not None:
        f1 = metrics[kind.key].harmonics[0].frequency_hz
        damp = dominant_mode_damping(x, fs, 1.0 / f1, damping_max_events)
    rms, kurt, crest = window_statistics(x)
    return MonitorResult(
        window_end_index=int(x.size - 1 if window_end_index is None else window_end_index),
        frequencies_hz=f,
        envelope_spectrum=ses,
        band_hz=(float(band[0]), float(band[1])),
        fault_frequencies=ff,
        metrics=metrics,
        decision=decision,
        confidence=conf,
        damping=damp,
        scores=scores,
        kurtogram=kurtogram,
        rms=rms,
        kurtosis=kurt,
        crest_factor=crest,
        band_kurtosis=sk,
        candidate=diag.candidate,
        unclear_reasons=diag.reasons,
    )


RESONANCE = "resonance"


class StreamingMonitor:
    """Sliding-window bearing monitor.

    Samples are pushed with their absolute index; the monitor keeps the last ``window_s``
    seconds. A gap (first_index beyond the next expected index) or a restart (index going
    backwards) resets the window. ``analyze`` runs :func:`analyze_window` on the current window;
    with an automatic band the kurtogram choice is cached and recomputed every
    ``kurtogram_every`` analyses, after a reset, or when window, speed or band change.
    """

    kurtogram_every = 5

    def __init__(
        self,
        sample_rate_hz: float,
        geometry: BearingGeometry,
        window_s: float = 1.0,
        band_hz: tuple[float, float] | None = None,
        n_harmonics: int = 3,
    ):
        if not sample_rate_hz > 0:
            raise ValueError("StreamingMonitor: sample_rate_hz must be > 0")
        self.sample_rate_hz = float(sample_rate_hz)
        self.geometry = geometry
        self.n_harmonics = int(n_harmonics)
        self._shaft_hz: float | None = None
        self._band: tuple[float, float] | str | None = None
        self._buf = np.zeros(0)
        self._count = 0  # valid samples in the buffer (at its end)
        self._next_index: int | None = None
        self._kg: Kurtogram | None = None
        self._kg_age = 0
        self.set_window(window_s)
        self.set_band(band_hz)

    # -- configuration -------------------------------------------------------------------------
    def set_shaft_speed(self, shaft_hz: float) -> None:
        """Shaft speed in Hz (r/min / 60); must be > 0."""
        if not (shaft_hz is not None and np.isfinite(shaft_hz) and shaft_hz > 0):
            raise ValueError(f"StreamingMonitor: shaft speed must be > 0 Hz, got {shaft_hz}")
        if self._shaft_hz is None or abs(shaft_hz - self._shaft_hz) > 0.02 * self._shaft_hz:
            self._kg = None
        self._shaft_hz = float(shaft_hz)

    def set_window(self, window_s: float) -> None:
        """Window length in seconds; the most recent samples that fit are kept."""
        n = int(round(float(window_s) * self.sample_rate_hz))
        if n < 256:
            raise ValueError(f"StreamingMonitor: window of {window_s} s holds fewer than 256 samples")
        keep = min(self._count, n)
        new = np.zeros(n)
        if keep:
            new[n - keep :] = self._buf[self._buf.size - keep :]
        self._buf, self._count = new, keep
        self._kg = None

    def set_band(self, band_hz: tuple[float, float] | str | None) -> None:
        """Demodulation band in Hz, None for the kurtogram choice, or ``"resonance"`` for a band around
        the dominant structural resonance (chosen anew in every window)."""
        if band_hz is None or (isinstance(band_hz, str) and band_hz == RESONANCE):
            self._band = band_hz
        elif isinstance(band_hz, str):
            raise ValueError(f"StreamingMonitor: band must be (low, high) in Hz, None or {RESONANCE!r}")
        else:
            self._band = check_band(band_hz, self.sample_rate_hz)
        self._kg = None

    # -- data ----------------------------------------------------------------------------------
    def push(self, samples: np.ndarray, first_index: int) -> int:
        """Append ``samples`` whose first sample has absolute index ``first_index``.

        Returns the number of missing samples detected (0 if contiguous). After a gap or a
        restart (``first_index`` below the next expected index) the window is reset and starts
        with these samples; samples overlapping what was already received are not counted.
        """
        s = np.asarray(samples, dtype=float).ravel()
        first_index = int(first_index)
        missing = 0
        if self._next_index is not None:
            if first_index > self._next_index:
                missing = first_index - self._next_index
                self._reset()
            elif first_index < self._next_index:
                self._reset()  # restart (index going backwards)
        if s.size == 0:
            self._next_index = first_index if self._next_index is None else self._next_index
            return missing
        if not np.all(np.isfinite(s)):
            # treat non-finite samples as lost data
            self._reset()
            self._next_index = first_index + s.size
            return missing + int(np.count_nonzero(~np.isfinite(s)))
        n = self._buf.size
        if s.size >= n:
            self._buf[:] = s[-n:]
            self._count = n
        else:
            self._buf = np.roll(self._buf, -s.size)
            self._buf[n - s.size :] = s
            self._count = min(n, self._count + s.size)
        self._next_index = first_index + s.size
        return missing

    def _reset(self) -> None:
        self._count = 0
        self._kg = None

    @property
    def ready(self) -> bool:
        """True when the window is full and the shaft speed is known."""
        return self._count >= self._buf.size and self._shaft_hz is not None

    def analyze(self) -> MonitorResult:
        """Analyse the current window (raises ``RuntimeError`` unless :attr:`ready`).

        Every call computes its own damping estimate (nothing is reused from earlier windows): the dominant mode's
        per-mode damping (:func:`dominant_mode_damping`: both estimators in 2-3 bands, the 25 tallest impacts of
        the window per band, the fit with its delete-group jackknife standard error). Cost on this project's
        shared 2-core machine (``bench/bench_monitor_analysis.py``, docs/damping.md "Cost"): 1 s at 20 kHz
        (simulator) or 12 kHz (CWRU 130) CPU median 20-35 ms; wall median 20-32 ms and 95th percentile 26-49 ms at
        load average 4.6, median 41-68 ms and 95th percentile 51-105 ms at load 5-7 (the waits for a core),
        including the kurtogram (~17 ms CPU at 20 kHz, 9 ms at 12 kHz) every :attr:`kurtogram_every` calls.
        """
        if not self.ready or self._shaft_hz is None:
            raise RuntimeError("StreamingMonitor.analyze: window not full or shaft speed unknown")
        x = self._buf
        kg = None
        if self._band is None:
            if self._kg is None or self._kg_age >= self.kurtogram_every:
                ff = fault_frequencies(self.geometry, self._shaft_hz)
                self._kg = select_band(x, self.sample_rate_hz, ff, self.n_harmonics)
                self._kg_age = 0
            self._kg_age += 1
            kg = self._kg
        return analyze_window(
            x,
            self.sample_rate_hz,
            self.geometry,
            self._shaft_hz,
            self._band,
            self.n_harmonics,
            damping=True,
            damping_max_events=25,
            kurtogram=kg,
            window_end_index=(self._next_index - 1) if self._next_index is not None else x.size - 1,
        )
