"""Fault-band metrics on a squared envelope spectrum and a fault decision.

In the spirit of MATLAB's ``bearingFaultBands`` / ``faultBandMetrics``: for every kinematic
fault frequency (BPFO, BPFI, BSF, 2xBSF, FTF) and each harmonic order 1..N the tallest line in
a small tolerance band around ``order * f_fault`` (slip makes real lines sit 0.5-2 % off the
nominal value) is measured, together with its sidebands and the local spectral floor.

Detection statistic
-------------------
On a stretch of spectrum with no line, squared SES amplitudes are close to exponentially
distributed (the periodogram of a stationary process), so with the local floor ``m`` taken
as the median of the SES in a window around the harmonic, a bin exceeds ``r * m`` in
amplitude with probability ``exp(-ln2 * r**2)``. The tallest of ``M`` bins in the search band
exceeds it with ``p = 1 - (1 - exp(-ln2 r^2))**M``. For each harmonic we report this
false-alarm probability and the evidence ``-log10 p``.

Decision rule (documented, see :func:`diagnose`)
-----------------------------------------------
1. The *fundamental* (order 1; for the ball, the 2xBSF line) of a fault must be detected:
   evidence >= ``min_evidence`` (default 3, i.e. p <= 1e-3 against local noise).
2. A fault's score is the sum of the evidences of its detected harmonics (each capped at
   ``cap`` so that a single huge line cannot dominate), counting only harmonics whose peak
   frequency is not already explained by a harmonic of a fault with a stronger fundamental
   (e.g. 3xBSF of the 6205 lies 1.5 % from 2xBPFO), and not within the search band of a
   shaft-rate harmonic that is taller than the line (mains and shaft lines in healthy
   machines), unless the fault line is itself clearly separated.
3. The decision is the fault with the largest score if that score is at least
   ``min_score``; otherwise ``'none'``.
4. The confidence is ``s1 / (s1 + s2 + min_score)`` mapped to 0..1 for a fault (s1, s2 the best
   and second-best scores), and ``1 - s1 / min_score`` (clipped) for ``'none'``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bearing_sim_ros.model.geometry import FaultFrequencies

__all__ = [
    "FAULT_NAMES",
    "DECISIONS",
    "FaultBand",
    "fault_bands",
    "fault_band_metrics",
    "diagnose",
    "detection_threshold_db",
]

FAULT_NAMES = ("bpfo", "bpfi", "bsf", "2bsf", "ftf")
DECISIONS = {"bpfo": "outer_race", "bpfi": "inner_race", "2bsf": "ball", "bsf": "ball", "ftf": "cage"}
LN2 = math.log(2.0)


@dataclass(frozen=True)
class FaultBand:
    """One search band: ``fault`` name, harmonic ``order``, nominal ``center_hz``, ``[low_hz, high_hz]``."""

    fault: str
    order: int
    center_hz: float
    low_hz: float
    high_hz: float


def _base_and_sideband(ff: FaultFrequencies) -> dict[str, tuple[float, float]]:
    """Fundamental frequency and sideband spacing (Hz) of each fault."""
    return {
        "bpfo": (ff.bpfo, ff.shaft_hz),
        "bpfi": (ff.bpfi, ff.shaft_hz),
        "bsf": (ff.bsf, ff.ftf),
        "2bsf": (2.0 * ff.bsf, ff.ftf),
        "ftf": (ff.ftf, ff.shaft_hz),
    }


def fault_bands(
    ff: FaultFrequencies, n_harmonics: int = 3, tolerance: float = 0.02, df_hz: float = 0.0
) -> list[FaultBand]:
    """Search bands ``order * f_fault * (1 +- tolerance)`` (at least +-2 bins of ``df_hz``)
    for every fault in :data:`FAULT_NAMES` and order 1..``n_harmonics``."""
    out = []
    for name, (base, _) in _base_and_sideband(ff).items():
        for k in range(1, n_harmonics + 1):
            c = k * base
            half = max(tolerance * c, 2.0 * df_hz)
            out.append(FaultBand(name, k, c, c - half, c + half))
    return out


def _peak(f: np.ndarray, s: np.ndarray, lo: float, hi: float) -> tuple[float, float, int]:
    """Tallest bin in [lo, hi] -> (frequency refined by a parabola on the log, amplitude, n_bins)."""
    i0 = int(np.searchsorted(f, lo, side="left"))
    i1 = int(np.searchsorted(f, hi, side="right"))
    i0, i1 = max(i0, 1), min(i1, f.size)
    if i1 <= i0:
        return float("nan"), 0.0, 0
    j = i0 + int(np.argmax(s[i0:i1]))
    freq = float(f[j])
    if 0 < j < f.size - 1 and s[j - 1] > 0 and s[j + 1] > 0 and s[j] > 0:
        a, b, c = np.log(s[j - 1]), np.log(s[j]), np.log(s[j + 1])
        den = a - 2 * b + c
        if den < 0:
            freq += 0.5 * (a - c) / den * float(f[1] - f[0])
    return freq, float(s[j]), i1 - i0


def _floor(f: np.ndarray, s: np.ndarray, center: float, half_width: float) -> float:
    i0 = max(1, int(np.searchsorted(f, center - half_width)))
    i1 = min(f.size, int(np.searchsorted(f, center + half_width, side="right")))
    if i1 - i0 < 3:
        return float(np.median(s[1:])) if s.size > 1 else 0.0
    return float(np.median(s[i0:i1]))


def _evidence(ratio: float, n_bins: int) -> float:
    """-log10 of the probability that the max of n_bins noise bins exceeds ratio * median."""
    if n_bins <= 0 or not np.isfinite(ratio) or ratio <= 0:
        return 0.0
    q = LN2 * ratio * ratio  # exceedance of one bin: exp(-q)
    if q > 700:
        return (q - math.log(n_bins)) / math.log(10.0)
    p1 = math.exp(-q)
    p = -math.expm1(n_bins * math.log1p(-p1)) if p1 < 1 else 1.0
    return float(-math.log10(max(p, 1e-300)))


def fault_band_metrics(
    f: np.ndarray,
    ses: np.ndarray,
    ff: FaultFrequencies,
    n_harmonics: int = 3,
    tolerance: float = 0.02,
    n_sidebands: int = 1,
    floor_halfwidth: float | None = None,
) -> dict:
    """Fault-band metrics of the squared envelope spectrum ``ses`` on the axis ``f`` (Hz, uniform).

    Parameters
    ----------
    f, ses : as returned by ``squared_envelope_spectrum``, shape (n,).
    ff : kinematic fault frequencies (``fault_frequencies(geometry, shaft_hz)``).
    n_harmonics : harmonic orders 1..N.
    tolerance : relative half-width of each search band (slip), at least 2 bins.
    n_sidebands : number of sideband pairs measured at ``+-j * spacing`` around each harmonic
        (spacing = shaft rate, FTF for the ball lines), searched with the same tolerance in Hz
        as the harmonic.
    floor_halfwidth : half-width (Hz) of the window in which the floor (median) is taken;
        default ``max(0.25 * f_fault, 20 bins)``.

    Returns
    -------
    dict keyed by fault name (``bpfo``, ``bpfi``, ``bsf``, ``2bsf``, ``ftf``), each a dict with

    * ``fundamental_hz`` nominal fault frequency (Hz),
    * ``harmonics``: list of dicts ``order``, ``expected_hz``, ``frequency_hz`` (of the tallest
      bin), ``amplitude`` (SES units), ``floor`` (median SES around), ``snr_db``
      (``20 log10(amplitude / floor)``), ``evidence`` (``-log10`` false-alarm probability),
      ``sidebands``: list of ``offset_hz``, ``frequency_hz``, ``amplitude``;
    * ``band_power``: sum over the harmonic search bands of ``ses**2 / 2`` (SES units squared),
    * ``snr_db``: ``10 log10(sum amplitude^2 / sum floor^2)`` over the harmonics.
    """
    f = np.asarray(f, dtype=float)
    s = np.asarray(ses, dtype=float)
    if f.shape != s.shape or f.ndim != 1 or f.size < 8:
        raise ValueError("fault_band_metrics: f and ses must be 1-D arrays of equal length >= 8")
    df = float(f[1] - f[0])
    out: dict = {}
    for name, (base, spacing) in _base_and_sideband(ff).items():
        harmonics = []
        bp = 0.0
        num = den = 0.0
        fw = floor_halfwidth if floor_halfwidth is not None else max(0.25 * base, 20 * df)
        for k in range(1, n_harmonics + 1):
            c = k * base
            half = max(tolerance * c, 2.0 * df)
            if c + half >= f[-1]:
                break
            freq, amp, nb = _peak(f, s, c - half, c + half)
            fl = _floor(f, s, c, fw)
            i0, i1 = np.searchsorted(f, c - half), np.searchsorted(f, c + half, side="right")
            bp += float(np.sum(s[i0:i1] ** 2) / 2.0)
            ratio = amp / fl if fl > 0 else float("inf")
            sbs = []
            for j in range(1, n_sidebands + 1):
                for sign in (-1.0, 1.0):
                    cs = c + sign * j * spacing
                    if cs - half <= f[1] or cs + half >= f[-1]:
                        continue
                    sf, sa, _ = _peak(f, s, cs - half, cs + half)
                    sbs.append({"offset_hz": sign * j * spacing, "frequency_hz": sf, "amplitude": sa})
            harmonics.append({
                "order": k,
                "expected_hz": c,
                "frequency_hz": freq,
                "amplitude": amp,
                "floor": fl,
                "snr_db": 20.0 * math.log10(ratio) if 0 < ratio < float("inf") else (float("inf") if amp > 0 else -float("inf")),
                "evidence": _evidence(ratio, nb),
                "n_bins": nb,
                "sidebands": sbs,
            })
            num += amp * amp
            den += fl * fl
        out[name] = {
            "fundamental_hz": base,
            "harmonics": harmonics,
            "band_power": bp,
            "snr_db": 10.0 * math.log10(num / den) if den > 0 and num > 0 else -float("inf"),
        }
    return out


def detection_threshold_db(n_bins: int, min_evidence: float = 3.0) -> float:
    """SNR (dB, amplitude over local median) that the tallest of ``n_bins`` noise bins exceeds
    with probability ``10**-min_evidence`` (exponential model of squared SES amplitudes)."""
    n_bins = max(int(n_bins), 1)
    p1 = -math.expm1(math.log1p(-(10.0 ** -min_evidence)) / n_bins)  # single-bin exceedance
    r2 = -math.log(p1) / LN2
    return 10.0 * math.log10(r2)


def diagnose(
    metrics: dict,
    ff: FaultFrequencies | None = None,
    f: np.ndarray | None = None,
    ses: np.ndarray | None = None,
    min_evidence: float = 3.0,
    min_score_db: float = 6.0,
    tolerance: float = 0.02,
    n_sidebands: int = 2,
) -> tuple[str, float, dict]:
    """Fault decision from :func:`fault_band_metrics` output.

    Rule
    ----
    * A harmonic is *detected* when its false-alarm probability against the local floor is
      below ``10**-min_evidence``; its *excess* is its SNR minus the SNR at that threshold (dB).
    * A line is ignored when a shaft-rate harmonic within the tolerance is at least as tall
      (needs ``ff``, ``f``, ``ses``), or when it is *explained* by a fault already chosen:
      within tolerance of ``k * f1 + j * spacing`` (``f1`` = measured fundamental of that fault,
      ``|j| <= n_sidebands``, spacing = shaft rate, FTF for the ball).
    * A fault's score is the sum of the excesses of its detected, unexplained harmonics, and is
      0 unless its fundamental (2xBSF for the ball) is detected and unexplained.
    * Greedy explaining-away: the best-scoring fault is chosen first, its lines are marked as
      explained, the others are re-scored. Decision = best fault if its score >= ``min_score_db``,
      else ``'none'``.
    * Confidence: ``(s1 - s2) / (s1 + min_score_db)`` for a fault (s2 = best re-scored rival),
      ``1 - s1 / min_score_db`` for ``'none'``; both clipped to 0..1.

    Returns ``(decision, confidence, scores)``; ``scores`` maps fault name to its score (dB).
    """
    cands = [n for n in ("bpfo", "bpfi", "2bsf", "ftf") if n in metrics and metrics[n]["harmonics"]]
    df = float(f[1] - f[0]) if f is not None and len(f) > 1 else 0.0

    def shaft_masked(freq: float, amp: float) -> bool:
        if ff is None or f is None or ses is None or ff.shaft_hz <= 0 or not np.isfinite(freq):
            return False
        k = round(freq / ff.shaft_hz)
        if k < 1:
            return False
        c = k * ff.shaft_hz
        if abs(freq - c) > tolerance * c:
            return False
        _, a, _ = _peak(np.asarray(f), np.asarray(ses), c * 0.997 - df, c * 1.003 + df)
        return a >= amp * (1 - 1e-9)

    spacing = {"bpfo": ff.shaft_hz if ff else 0.0, "bpfi": ff.shaft_hz if ff else 0.0,
               "2bsf": ff.ftf if ff else 0.0, "ftf": 0.0}
    explained: list[tuple[float, float]] = []

    def is_explained(freq: float) -> bool:
        return any(abs(freq - c) <= w for c, w in explained)

    def excess(h: dict) -> float:
        if h["evidence"] < min_evidence or is_explained(h["frequency_hz"]):
            return 0.0
        if shaft_masked(h["frequency_hz"], h["amplitude"]):
            return 0.0
        return max(0.0, h["snr_db"] - detection_threshold_db(h.get("n_bins", 1), min_evidence))

    def score(n: str) -> float:
        h = metrics[n]["harmonics"]
        if excess(h[0]) <= 0.0:
            return 0.0
        return float(sum(excess(hk) for hk in h))

    remaining = list(cands)
    scores: dict = {}
    chosen: list[str] = []
    while remaining:
        cur = {n: score(n) for n in remaining}
        best = max(remaining, key=lambda n: cur[n])
        scores[best] = cur[best]
        remaining.remove(best)
        chosen.append(best)
        f1 = metrics[best]["harmonics"][0]["frequency_hz"]
        if cur[best] <= 0 or not np.isfinite(f1):
            for n in remaining:
                scores[n] = cur[n]
            break
        fmax_ = float(f[-1]) if f is not None else 10.0 * f1 * len(metrics[best]["harmonics"])
        for k in range(1, int(fmax_ / f1) + 1):
            for j in range(-n_sidebands, n_sidebands + 1):
                c = k * f1 + j * spacing[best]
                if c > 0:
                    explained.append((c, max(0.005 * c, 2.0 * df)))
    s1 = scores[chosen[0]] if chosen else 0.0
    s2 = scores[chosen[1]] if len(chosen) > 1 else 0.0
    if s1 < min_score_db:
        return "none", float(np.clip(1.0 - s1 / min_score_db, 0.0, 1.0)), scores
    conf = float(np.clip((s1 - s2) / (s1 + min_score_db), 0.0, 1.0))
    return DECISIONS[chosen[0]], conf, scores
