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

Decision rule (what :func:`diagnose` does)
------------------------------------------
The answer is one of the :data:`FAULT_KINDS` decisions (``'outer_race'``, ``'inner_race'``, ``'ball'``,
``'cage'``), ``'none'`` (no fault line) or ``'unclear'`` (:data:`UNCLEAR`: fault lines are there, but the evidence
does not single out one kind -- a wrong name is worse than no name).

1. A harmonic counts when it is *detected* (evidence >= ``min_evidence``, default 3, i.e. false-alarm
   probability <= 1e-3 against the local floor), is not *masked* by a shaft-rate harmonic within the
   tolerance that is at least as tall, and is not *explained* by a fault already chosen (within
   ``max(0.5 %, 2 bins)`` of ``k * f1 + j * spacing`` of that fault, ``f1`` its measured fundamental,
   ``k >= 0``, ``|j| <= n_sidebands``, spacing = shaft rate, FTF for the ball: ``k = 0`` is the modulation's own
   lines, e.g. the FTF line of a ball carried round the load zone by the cage). Its *excess* is its SNR minus the SNR
   at the detection threshold (dB, :func:`detection_threshold_db`).
2. A fault's score is the sum of the excesses of its counted harmonics, and 0 unless its fundamental
   counts. The candidates are the line keys of :data:`FAULT_KINDS`: BPFO (outer race), BPFI (inner race),
   2xBSF (ball -- a ball strikes both races, so at twice the ball spin) and FTF (cage); the BSF line is
   measured, and serves as evidence of the ball (step 5), but is not a candidate of its own.
3. Greedy explaining-away: the best-scoring fault is chosen, its harmonics and sidebands are marked as
   explained, the others are re-scored, and so on. One precedence: when the cage (FTF) scores best but the ball
   (2xBSF) also scores at least ``min_score_db`` and has its signature (step 5), the ball is chosen first (needs
   ``ff``: the ball then explains the FTF lines) -- a ball defect carried round the load zone by the cage shows
   the FTF lines too, a cage fault does not show the 2xBSF family. ``s1`` is the first chosen fault's score,
   ``s2`` the best re-scored rival's.
4. ``s1 < min_score_db`` (default 6 dB): ``'none'``, confidence ``1 - s1 / min_score_db``.
5. Otherwise the first chosen fault is *named* only when all its checks pass, else the answer is ``'unclear'``
   (the failed checks in :attr:`Diagnosis.reasons`, the would-be kind in :attr:`Diagnosis.candidate`):

   * *margin*: ``s1 - s2 >= min_score_db`` -- the winner beats its rival by as much as a fault must beat
     no fault (two kinds close -> unclear);
   * *impulsive band* (when the caller passes ``band_kurtosis``, the spectral kurtosis of the demodulated
     band, 0 for Gaussian noise): ``band_kurtosis >= min_kurtosis`` (default 0.5). A localised defect strikes:
     ring-downs that fill a fraction ``d`` of the time give a kurtosis of about ``1/d - 2``, so 0.5 means a strike
     train filling at most 40 % of the time. Periodic envelope lines in a band that is not impulsive
     (modulated noise, electrical or rig lines) are not named as a bearing fault;
   * *family signature*: the inner race needs at least one detected ``+-`` shaft-speed sideband around a counted
     BPFI harmonic (the defect turns with the shaft through the load zone); the ball needs a detected
     ``+-`` FTF sideband around a counted 2xBSF harmonic, or a detected BSF fundamental (the ball is carried
     round by the cage and strikes each race once per spin). A sideband is detected when its amplitude
     against its harmonic's floor has evidence >= ``min_evidence`` over the same number of bins. The outer race
     and the cage need nothing more than their line family.

   Confidence of a named fault: ``(s1 - s2) / (s1 + min_score_db)``, clipped to 0..1; of ``'unclear'``: the same
   number for the candidate (how far it is from being named is in the reasons).

Results are typed: :func:`fault_band_metrics` returns ``{line key: FaultMetrics}`` (:class:`FaultMetrics`,
:class:`Harmonic`, :class:`Sideband`), :func:`diagnose` a :class:`Diagnosis`; ``to_jsonable()`` gives the
plain dicts that ``bearing-sim analyze --json`` writes.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, NamedTuple

import numpy as np

from bearing_sim_ros.model.geometry import FaultFrequencies

__all__ = [
    "FAULT_NAMES",
    "FAULT_KINDS",
    "FaultKind",
    "fault_kind",
    "FaultBand",
    "Sideband",
    "Harmonic",
    "FaultMetrics",
    "Diagnosis",
    "fault_bands",
    "fault_band_metrics",
    "diagnose",
    "detection_threshold_db",
    "sideband_evidence",
    "UNCLEAR",
    "NONE",
]

FAULT_NAMES = ("bpfo", "bpfi", "bsf", "2bsf", "ftf")  # the lines measured by fault_band_metrics
NONE = "none"  #: decision: no fault line
UNCLEAR = "unclear"  #: decision: fault lines, but the evidence does not single out one kind
LN2 = math.log(2.0)


@dataclass(frozen=True)
class FaultKind:
    """One fault kind: the analysis' decision name, the fault-frequency key of its line, and display names."""

    decision: str  # as :func:`diagnose` returns it, e.g. 'outer_race'
    key: str  # fault-frequency / metrics key of its line, e.g. 'bpfo' ('2bsf': a ball strikes at 2 BSF)
    line_name: str  # display name of the line, e.g. 'BPFO'
    display: str  # display name of the fault, e.g. 'outer race'


#: The one table of fault kinds (decision name -> line key -> display names), in the order of the decisions.
FAULT_KINDS: tuple[FaultKind, ...] = (
    FaultKind("outer_race", "bpfo", "BPFO", "outer race"),
    FaultKind("inner_race", "bpfi", "BPFI", "inner race"),
    FaultKind("ball", "2bsf", "2xBSF", "ball"),
    FaultKind("cage", "ftf", "FTF", "cage"),
)
#: A fault whose modulation lines are another candidate's family: the ball, carried round the load zone by the
#: cage, shows the FTF lines of a cage fault besides its own 2xBSF +- FTF family.
_MODULATION_OF = {"2bsf": "ftf"}
_BY_DECISION = {k.decision: k for k in FAULT_KINDS}
_BY_KEY = {k.key: k for k in FAULT_KINDS}


def fault_kind(decision: str) -> FaultKind | None:
    """The :class:`FaultKind` of a decision name; None for 'none' (or anything not in :data:`FAULT_KINDS`)."""
    return _BY_DECISION.get(decision)


@dataclass(frozen=True)
class Sideband:
    """A sideband of a harmonic: nominal ``offset_hz`` from the harmonic, measured ``frequency_hz`` (Hz) and
    ``amplitude`` of its tallest bin (SES units, (m/s^2)^2 for an acceleration)."""

    offset_hz: float
    frequency_hz: float
    amplitude: float


@dataclass(frozen=True)
class Harmonic:
    """One harmonic of a fault line in the squared envelope spectrum.

    order : harmonic order (1 = fundamental).  expected_hz : ``order * f_fault`` (Hz).
    frequency_hz : frequency of the tallest bin in the search band (parabola-refined, Hz).
    amplitude : its SES amplitude ((m/s^2)^2).  floor : median SES around it (same unit).
    snr_db : ``20 log10(amplitude / floor)`` (dB).  evidence : ``-log10`` false-alarm probability.
    n_bins : bins in the search band.  sidebands : measured sidebands (:class:`Sideband`).
    """

    order: int
    expected_hz: float
    frequency_hz: float
    amplitude: float
    floor: float
    snr_db: float
    evidence: float
    n_bins: int
    sidebands: tuple[Sideband, ...] = ()


@dataclass(frozen=True)
class FaultMetrics:
    """Fault-band metrics of one fault line.

    fundamental_hz : nominal fault frequency (Hz).  harmonics : orders 1.. below the spectrum's end.
    band_power : sum over the harmonic search bands of ``ses**2 / 2`` (SES units squared).
    snr_db : ``10 log10(sum amplitude^2 / sum floor^2)`` over the harmonics (dB).
    """

    fundamental_hz: float
    harmonics: tuple[Harmonic, ...] = field(default=())
    band_power: float = 0.0
    snr_db: float = -math.inf

    @property
    def first(self) -> Harmonic | None:
        """The fundamental (order 1), None when the spectrum does not reach it."""
        return self.harmonics[0] if self.harmonics else None

    def to_jsonable(self) -> dict[str, Any]:
        """Plain dicts and lists, the field names as keys (the ``metrics`` entries of ``analyze --json``)."""
        return asdict(self)


class _Decision(NamedTuple):
    decision: str
    confidence: float
    scores: dict[str, float]


class Diagnosis(_Decision):
    """The fault decision of :func:`diagnose`, a 3-tuple ``(decision, confidence, scores)``:
    ``decision`` ('none', 'unclear' or a :attr:`FaultKind.decision`), ``confidence`` (0..1) and ``scores`` (line
    key -> score, dB above the detection threshold). Attributes beside the tuple: ``candidate`` (the best-scoring
    kind's decision, also when the answer is 'unclear'; 'none' when nothing scored) and ``reasons`` (why the
    candidate was not named: one short text per failed check, empty otherwise)."""

    candidate: str
    reasons: tuple[str, ...]

    def __new__(
        cls,
        decision: str,
        confidence: float,
        scores: dict[str, float],
        candidate: str = NONE,
        reasons: tuple[str, ...] = (),
    ) -> Diagnosis:
        self = super().__new__(cls, decision, confidence, scores)
        self.candidate = candidate
        self.reasons = tuple(reasons)
        return self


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
) -> dict[str, FaultMetrics]:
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
    ``{fault name: FaultMetrics}`` for ``bpfo``, ``bpfi``, ``bsf``, ``2bsf``, ``ftf`` (:data:`FAULT_NAMES`):
    the nominal fundamental, the :class:`Harmonic` lines (with their :class:`Sideband` s), the band power and
    the line SNR over the harmonics (see :class:`FaultMetrics`).
    """
    f = np.asarray(f, dtype=float)
    s = np.asarray(ses, dtype=float)
    if f.shape != s.shape or f.ndim != 1 or f.size < 8:
        raise ValueError("fault_band_metrics: f and ses must be 1-D arrays of equal length >= 8")
    df = float(f[1] - f[0])
    out: dict[str, FaultMetrics] = {}
    for name, (base, spacing) in _base_and_sideband(ff).items():
        harmonics: list[Harmonic] = []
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
            sbs: list[Sideband] = []
            for j in range(1, n_sidebands + 1):
                for sign in (-1.0, 1.0):
                    cs = c + sign * j * spacing
                    if cs - half <= f[1] or cs + half >= f[-1]:
                        continue
                    sf, sa, _ = _peak(f, s, cs - half, cs + half)
                    sbs.append(Sideband(sign * j * spacing, sf, sa))
            if 0 < ratio < float("inf"):
                snr = 20.0 * math.log10(ratio)
            else:
                snr = float("inf") if amp > 0 else -float("inf")
            harmonics.append(
                Harmonic(
                    order=k,
                    expected_hz=c,
                    frequency_hz=freq,
                    amplitude=amp,
                    floor=fl,
                    snr_db=snr,
                    evidence=_evidence(ratio, nb),
                    n_bins=nb,
                    sidebands=tuple(sbs),
                )
            )
            num += amp * amp
            den += fl * fl
        snr_total = 10.0 * math.log10(num / den) if den > 0 and num > 0 else -float("inf")
        out[name] = FaultMetrics(fundamental_hz=base, harmonics=tuple(harmonics), band_power=bp, snr_db=snr_total)
    return out


def detection_threshold_db(n_bins: int, min_evidence: float = 3.0) -> float:
    """SNR (dB, amplitude over local median) that the tallest of ``n_bins`` noise bins exceeds
    with probability ``10**-min_evidence`` (exponential model of squared SES amplitudes)."""
    n_bins = max(int(n_bins), 1)
    p1 = -math.expm1(math.log1p(-(10.0**-min_evidence)) / n_bins)  # single-bin exceedance
    r2 = -math.log(p1) / LN2
    return 10.0 * math.log10(r2)


def diagnose(
    metrics: dict[str, FaultMetrics],
    ff: FaultFrequencies | None = None,
    f: np.ndarray | None = None,
    ses: np.ndarray | None = None,
    min_evidence: float = 3.0,
    min_score_db: float = 6.0,
    tolerance: float = 0.02,
    n_sidebands: int = 2,
    band_kurtosis: float | None = None,
    min_kurtosis: float = 0.5,
) -> Diagnosis:
    """Fault decision from :func:`fault_band_metrics` output (the rule in the module docstring).

    Parameters
    ----------
    metrics : ``{line key: FaultMetrics}`` of :func:`fault_band_metrics` (sidebands measured there are the ones
        the family-signature check reads).
    ff, f, ses : fault frequencies and the squared envelope spectrum (Hz, SES units); needed for the shaft-rate
        masking and the sideband spacings of the explained lines (without them no harmonic is masked).
    min_evidence : detection threshold, ``-log10`` false-alarm probability.  min_score_db : score (dB) a fault
        needs over no fault, and the margin (dB) the winner needs over its rival.
    tolerance : relative half-width used for the shaft-rate masking.  n_sidebands : sideband orders marked as
        explained by a chosen fault.
    band_kurtosis : spectral kurtosis of the demodulated band (dimensionless, 0 for Gaussian noise; see
        :func:`~bearing_sim_ros.analysis.envelope.band_kurtosis`); None skips the impulsive-band check.
    min_kurtosis : the impulsive-band threshold.

    Returns a :class:`Diagnosis` ``(decision, confidence, scores)`` with ``candidate`` and ``reasons``;
    ``scores`` maps line key to its score (dB).
    """
    cands = [k.key for k in FAULT_KINDS if k.key in metrics and metrics[k.key].harmonics]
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

    spacing = {
        "bpfo": ff.shaft_hz if ff else 0.0,
        "bpfi": ff.shaft_hz if ff else 0.0,
        "2bsf": ff.ftf if ff else 0.0,
        "ftf": 0.0,
    }
    explained: list[tuple[float, float]] = []

    def is_explained(freq: float) -> bool:
        return any(abs(freq - c) <= w for c, w in explained)

    def excess(h: Harmonic) -> float:
        if h.evidence < min_evidence or is_explained(h.frequency_hz):
            return 0.0
        if shaft_masked(h.frequency_hz, h.amplitude):
            return 0.0
        return max(0.0, h.snr_db - detection_threshold_db(h.n_bins, min_evidence))

    def score(n: str) -> float:
        h = metrics[n].harmonics
        if excess(h[0]) <= 0.0:
            return 0.0
        return float(sum(excess(hk) for hk in h))

    remaining = list(cands)
    scores: dict[str, float] = {}
    chosen: list[str] = []
    counted: list[Harmonic] = []  # the first chosen fault's counted harmonics (for its signature check)
    while remaining:
        cur = {n: score(n) for n in remaining}
        best = max(remaining, key=lambda n: cur[n])
        for fault, modulation in _MODULATION_OF.items():  # the ball's FTF lines are its own, not a cage fault
            if best == modulation and ff is not None and fault in remaining and cur[fault] >= min_score_db:
                own = [h for h in metrics[fault].harmonics if excess(h) > 0.0]
                if not _signature_missing(_BY_KEY[fault], own, metrics, min_evidence):
                    best = fault
        if not chosen:
            counted = [h for h in metrics[best].harmonics if excess(h) > 0.0]
        scores[best] = cur[best]
        remaining.remove(best)
        chosen.append(best)
        f1 = metrics[best].harmonics[0].frequency_hz
        if cur[best] <= 0 or not np.isfinite(f1):
            for n in remaining:
                scores[n] = cur[n]
            break
        fmax_ = float(f[-1]) if f is not None else 10.0 * f1 * len(metrics[best].harmonics)
        for k in range(0, int(fmax_ / f1) + 1):  # k = 0: the modulation's own lines (shaft rate, FTF)
            for j in range(-n_sidebands, n_sidebands + 1):
                c = k * f1 + j * spacing[best]
                if c > 0:
                    explained.append((c, max(0.005 * c, 2.0 * df)))
    s1 = scores[chosen[0]] if chosen else 0.0
    s2 = scores[chosen[1]] if len(chosen) > 1 else 0.0
    if s1 < min_score_db:
        return Diagnosis(NONE, float(np.clip(1.0 - s1 / min_score_db, 0.0, 1.0)), scores)
    conf = float(np.clip((s1 - s2) / (s1 + min_score_db), 0.0, 1.0))
    kind = _BY_KEY[chosen[0]]
    reasons: list[str] = []
    if s1 - s2 < min_score_db:
        rival = _BY_KEY[chosen[1]]
        reasons.append(f"{rival.display} close: score {s2:.1f} dB against {s1:.1f} dB (margin < {min_score_db:g} dB)")
    if band_kurtosis is not None and not band_kurtosis >= min_kurtosis:
        reasons.append(f"band not impulsive: spectral kurtosis {band_kurtosis:.2f} < {min_kurtosis:g}")
    if kind.key in ("bpfi", "2bsf"):
        missing = _signature_missing(kind, counted, metrics, min_evidence)
        if missing:
            reasons.append(missing)
    if reasons:
        return Diagnosis(UNCLEAR, conf, scores, kind.decision, tuple(reasons))
    return Diagnosis(kind.decision, conf, scores, kind.decision)


def sideband_evidence(h: Harmonic, sb: Sideband) -> float:
    """Evidence (``-log10`` false-alarm probability) of sideband ``sb`` of harmonic ``h``: its amplitude against
    the harmonic's local floor, over the harmonic's number of search bins."""
    if not h.floor > 0:
        return 0.0
    return _evidence(sb.amplitude / h.floor, h.n_bins)


def _signature_missing(
    kind: FaultKind, counted: list[Harmonic], metrics: dict[str, FaultMetrics], min_evidence: float
) -> str:
    """'' when the inner-race / ball family signature (module docstring, step 5) is there, else the reason. The
    sidebands are the first-order ones :func:`fault_band_metrics` measured (at +- shaft rate, +- FTF for the ball)."""
    name = "shaft-speed" if kind.key == "bpfi" else "FTF"
    for h in counted:
        first = min((abs(sb.offset_hz) for sb in h.sidebands), default=0.0)
        for sb in h.sidebands:
            if abs(sb.offset_hz) <= first * (1 + 1e-9) and sideband_evidence(h, sb) >= min_evidence:
                return ""
    if kind.key == "2bsf":
        bsf = metrics.get("bsf")
        if bsf is not None and bsf.first is not None and bsf.first.evidence >= min_evidence:
            return ""
        return f"no +-{name} sideband of {kind.line_name} and no BSF line"
    return f"no +-{name} sideband of {kind.line_name}"
