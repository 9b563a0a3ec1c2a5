"""Gain-invariant vibration features with bootstrap uncertainties.

Every feature is a ratio (dB), a frequency, a damping ratio or a shape statistic, so that an unknown
transmission gain does not move it. The record is cut into ``n_segments`` equal segments, each
feature is computed on every segment and its value is the mean over segments; its uncertainty is the
bootstrap standard error of that mean (segments resampled with replacement).

Feature groups (names in brackets):

* spectrum: band-power fractions ``band[lo-hi]`` (dB of the total power below 0.4 fs), the spectral
  centroid ``centroid_khz`` and the resonance peak ``peak_khz`` (power-weighted frequency around the
  tallest smoothed PSD peak above 500 Hz);
* lines (raw spectrum, dB re RMS): ``line_1x``, ``line_2x``, ``line_bpfo``, ``line_bpfi`` and the
  ``line@F`` at the most prominent low-frequency lines of the *reference* (measured) record;
* time domain: ``log_kurtosis`` (log10 of the kurtosis) and ``crest_db``;
* impulse location: ``kurtogram_khz`` (centre of the fast-kurtogram band);
* envelope (squared envelope spectrum in the kurtogram band, the fault kind's line family: BPFO for the outer
  race, BPFI for the inner race, 2xBSF for the ball, :attr:`FeatureSpec.fault`): ``ses_snr_db`` (fundamental
  over its local floor), ``ses_h2_db`` .. ``ses_h4_db`` (roll-off re the fundamental), ``ses_sb_db`` (first
  sidebands re the fundamental: shaft rate, FTF for the ball), ``ses_depth_db`` (fundamental re the mean squared
  envelope), ``ses_width`` (line-width: share of the search-band power outside the peak +-1 bin);
* ring-down: ``ring_khz`` and ``log_zeta`` from the joint damped-sinusoid fit (``analysis.damping``), the impacts
  spaced by the fault line's period.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import signal as ss

from bearing_sim_ros.analysis.damping import estimate_damping
from bearing_sim_ros.analysis.envelope import squared_envelope, squared_envelope_spectrum
from bearing_sim_ros.analysis.faults import fault_band_metrics
from bearing_sim_ros.analysis.kurtogram import fast_kurtogram
from bearing_sim_ros.model.geometry import FaultFrequencies

__all__ = [
    "FeatureSet",
    "FeatureSpec",
    "compute_features",
    "estimate_noise_fraction",
    "line_frequencies",
    "default_band_edges",
    "floor_of",
    "FLOORS",
    "FAULT_LINE_KEYS",
]

EPS = 1e-30
#: The fault kinds of the workflow and the fault-frequency key of each one's line.
FAULT_LINE_KEYS = {"outer": "bpfo", "inner": "bpfi", "ball": "2bsf"}


@dataclass
class FeatureSpec:
    """What to compute: fixed by the measured record so that every simulation gets the same features."""

    fs: float
    ff: FaultFrequencies
    n_segments: int = 8
    band_edges_hz: tuple = ()
    extra_lines_hz: tuple = ()
    ses_band_hz: tuple | None = None  # None: each record's own kurtogram band
    ring: bool = True
    cutoff: float = 0.4  # the acquisition's anti-alias cut-off, fraction of fs (solver.antialias_cutoff)
    line_floors: tuple | None = None  # coherent noise floor at each line re RMS (None: from the record itself)
    fault: str = "outer"  # whose line family the envelope features follow: 'outer', 'inner' or 'ball'

    @property
    def fault_key(self) -> str:
        """The fault-frequency key of :attr:`fault`'s line ('bpfo', 'bpfi', '2bsf')."""
        try:
            return FAULT_LINE_KEYS[self.fault]
        except KeyError:
            raise ValueError(f"fault: expected one of {', '.join(FAULT_LINE_KEYS)}, got {self.fault!r}") from None

    @property
    def fault_hz(self) -> float:
        """The nominal fundamental of :attr:`fault`'s line (Hz)."""
        ff = self.ff
        return {"bpfo": ff.bpfo, "bpfi": ff.bpfi, "2bsf": 2.0 * ff.bsf}[self.fault_key]

    @property
    def line_freqs(self) -> list:
        ff = self.ff
        out = [("line_1x", ff.shaft_hz), ("line_2x", 2 * ff.shaft_hz), ("line_bpfo", ff.bpfo), ("line_bpfi", ff.bpfi)]
        return out + [(f"line@{f0:.0f}", f0) for f0 in self.extra_lines_hz]


@dataclass
class FeatureSet:
    names: list
    values: np.ndarray
    std: np.ndarray
    per_segment: np.ndarray = field(repr=False, default=None)
    extras: dict = field(default_factory=dict)

    def as_dict(self) -> dict:
        return {
            n: {"value": float(v), "std": float(s)} for n, v, s in zip(self.names, self.values, self.std, strict=False)
        }


def default_band_edges(fs: float, cutoff: float = 0.4) -> tuple:
    top = cutoff * fs
    edges = [10.0, 100.0, 250.0, 500.0, 1000.0]
    f = 1500.0
    while f < top - 250.0:
        edges.append(f)
        f += 500.0
    edges.append(top)
    return tuple(edges)


def _line_db(f: np.ndarray, amp: np.ndarray, f0: float, rms: float, half_bins: int = 1) -> float:
    if not (0 < f0 < f[-1]):
        return float("nan")
    j = int(round(f0 / (f[1] - f[0])))
    a = float(np.max(amp[max(j - half_bins, 1) : j + half_bins + 1]))
    return 20.0 * math.log10(max(a, EPS) / max(rms, EPS))


def line_frequencies(
    x: np.ndarray,
    fs: float,
    ff: FaultFrequencies,
    n_lines: int = 3,
    fmin: float = 15.0,
    fmax: float = 1000.0,
    min_prominence_db: float = 10.0,
    exclude_harmonics: bool = True,
) -> tuple:
    """The most prominent tonal lines of ``x`` in ``[fmin, fmax]`` Hz (prominence: line over the local median,
    dB), excluding what the feature set measures anyway or what the defect makes in any model (1x, 2x,
    BPFO, BPFI; with ``exclude_harmonics`` also shaft harmonics and BPFO harmonics with their shaft-rate
    sidebands)."""
    n = x.size
    w = np.hanning(n)
    amp = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2.0 / w.sum()
    f = np.fft.rfftfreq(n, 1.0 / fs)
    df = f[1] - f[0]
    med = ss.medfilt(amp, 2 * max(3, int(20.0 / df)) + 1)
    prom = 20 * np.log10(np.maximum(amp, EPS) / np.maximum(med, EPS))
    sel = (f >= fmin) & (f <= fmax)
    tol = max(3 * df, 1.0)
    for k0 in (ff.shaft_hz, 2 * ff.shaft_hz, ff.bpfo, ff.bpfi):
        sel &= np.abs(f - k0) > max(tol, 0.01 * k0)
    if exclude_harmonics:
        for base in (ff.shaft_hz,):
            k = np.round(f / base)
            sel &= np.abs(f - k * base) > tol
        for j in (-1, 0, 1):
            g = f - j * ff.shaft_hz
            k = np.maximum(np.round(g / ff.bpfo), 1)
            sel &= np.abs(g - k * ff.bpfo) > tol
    pk, _ = ss.find_peaks(np.where(sel, prom, -np.inf), distance=max(1, int(5.0 / df)))
    pk = pk[prom[pk] >= min_prominence_db]
    pk = pk[np.argsort(prom[pk])[::-1][:n_lines]]
    return tuple(sorted(float(f[j]) for j in pk))


def estimate_noise_fraction(x: np.ndarray, fs: float, cutoff: float = 0.4) -> float:
    """White-noise standard deviation as a fraction of the RMS, from the PSD floor between
    ``min(cutoff + 0.05, 0.485)`` and 0.495 fs (above the acquisition's anti-alias cut-off, where only
    broadband sensor noise remains; with a cut-off close to Nyquist this band is narrow and may still hold
    some roll-off, so the estimate is then an upper bound)."""
    f, p = ss.welch(x - x.mean(), fs, nperseg=min(1024, x.size))
    sel = (f >= min(cutoff + 0.05, 0.485) * fs) & (f <= 0.495 * fs)
    if not sel.any():
        return 0.0
    var = float(np.median(p[sel])) * 0.5 * fs
    return float(min(math.sqrt(var) / max(float(np.std(x)), EPS), 0.7))


def _segment_features(x: np.ndarray, spec: FeatureSpec) -> tuple[list, list, dict]:
    fs, ff = spec.fs, spec.ff
    x = x - x.mean()
    n = x.size
    names: list = []
    vals: list = []
    info: dict = {}
    w = np.hanning(n)
    X = np.fft.rfft(x * w)
    f = np.fft.rfftfreq(n, 1.0 / fs)
    power = np.abs(X) ** 2
    rms = float(np.std(x))
    edges = spec.band_edges_hz
    top = edges[-1]
    total = float(power[(f >= edges[0]) & (f < top)].sum()) + EPS
    for lo, hi in zip(edges[:-1], edges[1:], strict=False):
        pb = float(power[(f >= lo) & (f < hi)].sum())
        names.append(f"band[{lo:.0f}-{hi:.0f}]")
        vals.append(10 * math.log10(pb / total + 1e-12))
    hi_sel = (f >= 500.0) & (f < top)
    ph = power[hi_sel]
    fh = f[hi_sel]
    names.append("centroid_khz")
    vals.append(float((fh * ph).sum() / (ph.sum() + EPS)) / 1e3)
    df = f[1] - f[0]
    k = max(1, int(round(100.0 / df)))
    sm = np.convolve(ph, np.ones(k) / k, mode="same")
    jp = int(np.argmax(sm))
    fp = fh[jp]
    near = np.abs(fh - fp) <= 0.2 * fp
    names.append("peak_khz")
    vals.append(float((fh[near] * ph[near]).sum() / (ph[near].sum() + EPS)) / 1e3)
    for nm, _f0 in spec.line_freqs:  # filled in by compute_features (coherent least-squares line fit)
        names.append(nm)
        vals.append(float("nan"))
    kurt = float(np.mean(x**4) / (np.mean(x**2) ** 2 + EPS))
    names.append("log_kurtosis")
    vals.append(math.log10(max(kurt, 1e-6)))
    names.append("crest_db")
    vals.append(20 * math.log10(float(np.max(np.abs(x))) / max(rms, EPS)))
    # impulse location
    try:
        kg = fast_kurtogram(
            x, fs, nlevel=4, min_bandwidth_hz=min(4.0 * ff.bpfi, 0.1 * fs), fmin_hz=300.0, fmax_hz=spec.cutoff * fs
        )
        band = kg.band_hz
    except ValueError:
        band = (max(fp * 0.7, 300.0), min(fp * 1.3, (spec.cutoff + 0.05) * fs, 0.49 * fs))
    names.append("kurtogram_khz")
    vals.append(0.5 * (band[0] + band[1]) / 1e3)
    ses_band = spec.ses_band_hz or band
    info["ses_band"] = ses_band
    f_line = spec.fault_hz
    fe, ses = squared_envelope_spectrum(x, fs, ses_band, fmax=min(6.0 * max(ff.bpfo, f_line), 0.5 * fs))
    m = fault_band_metrics(fe, ses, ff, n_harmonics=4, tolerance=0.02, n_sidebands=1)[spec.fault_key]
    hs = m.harmonics
    a1 = max(hs[0].amplitude, EPS)
    names.append("ses_snr_db")
    vals.append(20 * math.log10(a1 / max(hs[0].floor, EPS)))
    for order in (2, 3, 4):
        names.append(f"ses_h{order}_db")
        a = hs[order - 1].amplitude if len(hs) >= order else float("nan")
        vals.append(20 * math.log10(max(a, EPS) / a1))
    sb = [s.amplitude for s in hs[0].sidebands]
    names.append("ses_sb_db")
    vals.append(20 * math.log10(max(float(np.mean(sb)) if sb else EPS, EPS) / a1))
    env = squared_envelope(x, fs, ses_band)
    names.append("ses_depth_db")
    vals.append(20 * math.log10(a1 / max(float(env.mean()), EPS)))
    c, tol = f_line, max(0.02 * f_line, 2 * (fe[1] - fe[0]))
    sel = (fe >= c - tol) & (fe <= c + tol)
    js = np.flatnonzero(sel)
    jpk = js[int(np.argmax(ses[js]))]
    pk_pow = float(np.sum(ses[max(jpk - 1, 0) : jpk + 2] ** 2))
    names.append("ses_width")
    vals.append(1.0 - pk_pow / (float(np.sum(ses[sel] ** 2)) + EPS))
    info["peak_hz"] = float(fp)
    return names, vals, info


#: Model-error floor added (in quadrature) to each feature's uncertainty, by name prefix.
FLOORS = {
    "band": 0.3,
    "centroid_khz": 0.01,
    "peak_khz": 0.01,
    "line": 0.5,
    "log_kurtosis": 0.005,
    "crest_db": 0.2,
    "kurtogram_khz": 0.05,
    "ses_": 0.5,
    "ses_width": 0.01,
    "ring_khz": 0.01,
    "log_zeta": 0.01,
}


def floor_of(name: str) -> float:
    best = 0.0
    best_len = -1
    for key, val in FLOORS.items():
        if name.startswith(key) and len(key) > best_len:
            best, best_len = val, len(key)
    return best


def line_phasors(
    x: np.ndarray, fs: float, freqs, nseg: int, rel_search: float = 0.003, n_search: int = 13
) -> tuple[np.ndarray, np.ndarray]:
    """Coherent line amplitudes: for each nominal frequency ``f0`` the frequency within ``+-rel_search f0``
    that maximises the whole-record least-squares sinusoid amplitude (a zoomed periodogram: absorbs a small
    error in the nominal speed; at most a fraction of the whole-record bin), then, at that frequency and with
    the record's own time origin, the least-squares complex amplitude (cos + sin + offset) of every segment.

    The mean of these phase-coherent segment phasors is the whole-record line amplitude, with the frequency
    resolution of the whole record rather than of one segment (a 0.125 s segment's 8 Hz bins smear a
    30 Hz line into the broadband floor); bootstrapping the segments gives its uncertainty. Returns
    ``(phasors[nseg, n_lines], f_used[n_lines])``."""
    x = np.asarray(x, float)
    L = x.size // nseg
    n = L * nseg
    x = x[:n] - x[:n].mean()
    t = np.arange(n) / fs
    out = np.full((nseg, len(freqs)), np.nan + 0j)
    fused = np.full(len(freqs), np.nan)
    for j, f0 in enumerate(freqs):
        if not (0 < f0 < 0.5 * fs):
            continue
        cand = f0 * (1.0 + np.linspace(-rel_search, rel_search, n_search))
        # the zoomed periodogram sum_n x[n] exp(-2 pi i fc n / fs) at the n_search candidates, by the chirp-z
        # transform (scipy.signal.zoom_fft: one FFT convolution instead of a complex exponential per candidate)
        if n_search > 1:
            amps = np.abs(ss.zoom_fft(x, [cand[0], cand[-1]], m=n_search, fs=fs, endpoint=True))
            fc = float(cand[int(np.argmax(amps))])
        else:
            fc = float(cand[0])
        ph = 2 * np.pi * fc * t
        c, s_ = np.cos(ph), np.sin(ph)
        for i in range(nseg):
            sl = slice(i * L, (i + 1) * L)
            A = np.column_stack([c[sl], s_[sl], np.ones(L)])
            coef, *_ = np.linalg.lstsq(A, x[sl], rcond=None)
            out[i, j] = coef[0] - 1j * coef[1]
        fused[j] = fc
    return out, fused


def line_floors(x: np.ndarray, fs: float, freqs, nseg: int) -> tuple:
    """The coherent (whole-record) amplitude floor next to each line, re RMS: median amplitude of the
    least-squares sinusoid at ``f0 +- (2.5, 3.5, 4.5) / T`` (T the record length), i.e. what broadband content
    alone gives at the line's resolution."""
    T = x.size / fs
    out = []
    for f0 in freqs:
        offs = [f0 + s * k / T for k in (2.5, 3.5, 4.5) for s in (-1, 1)]
        offs = [f for f in offs if 0 < f < 0.5 * fs]
        C, _ = line_phasors(x, fs, offs, nseg, rel_search=0.0, n_search=1)
        out.append(float(np.median(np.abs(C.mean(axis=0)))) / max(float(np.std(x)), EPS))
    return tuple(out)


def compute_features(x: np.ndarray, spec: FeatureSpec, n_boot: int = 200, seed: int = 0) -> FeatureSet:
    """Features of ``x`` (segment means) with bootstrap standard errors over segments.

    Line features (``line_*``) are whole-record coherent amplitudes (:func:`line_phasors`) on a generalised
    log scale, dB re the RMS: ``20 log10(|mean_i c_i| / mean_i rms_i + a0)``, bootstrapped over the same
    segment resamples. ``a0`` is the coherent noise floor next to the line (:func:`line_floors`, fixed by the
    measured record in ``spec.line_floors`` so that every simulation uses the same transform): far above the
    floor this is the line's dB level; a line buried in the noise reads as the floor with a small, honest
    spread instead of the wild dB scatter of a Rayleigh-distributed amplitude near zero."""
    x = np.asarray(x, dtype=float)
    nseg = spec.n_segments
    L = x.size // nseg
    if L < 1024:
        raise ValueError(f"record too short: {x.size} samples give segments of {L} < 1024 samples")
    rows = []
    rms = []
    names = None
    for i in range(nseg):
        seg = x[i * L : (i + 1) * L]
        nm, v, info = _segment_features(seg, spec)
        names = nm
        rows.append(v)
        rms.append(float(np.std(seg)))
    per = np.asarray(rows, dtype=float)
    rms = np.asarray(rms)
    import warnings

    rng = np.random.default_rng(seed)
    idx = rng.integers(0, nseg, size=(n_boot, nseg))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        vals = np.nanmean(per, axis=0)
        boots = np.nanmean(per[idx], axis=1)
        std = np.nanstd(boots, axis=0, ddof=1)
        lf = spec.line_freqs
        if lf:
            C, _fu = line_phasors(x, spec.fs, [f0 for _, f0 in lf], nseg)
            cols = [names.index(nm) for nm, _ in lf]
            a0 = np.asarray(
                spec.line_floors
                if spec.line_floors is not None
                else line_floors(x, spec.fs, [f0 for _, f0 in lf], nseg),
                float,
            )

            def ldb(cm, rm):
                return 20 * np.log10(np.abs(cm) / np.maximum(rm, EPS) + a0 + EPS)

            lv = ldb(C.mean(axis=0), rms.mean())
            lb = ldb(C[idx].mean(axis=1), rms[idx].mean(axis=1)[:, None])
            for k, col in enumerate(cols):
                vals[col] = lv[k]
                std[col] = float(np.nanstd(lb[:, k], ddof=1))
                per[:, col] = 20 * np.log10(np.abs(C[:, k]) / np.maximum(rms, EPS) + a0[k] + EPS)
    names = list(names)
    if spec.ring:
        # ring-down: one joint fit over all impacts of the record (its own jackknife error)
        fp = float(np.median([r[names.index("peak_khz")] for r in rows])) * 1e3
        rb = (max(300.0, fp * 0.6), min(min(spec.cutoff + 0.05, 0.49) * spec.fs, fp * 1.4))
        try:
            est = estimate_damping(x - x.mean(), spec.fs, rb, period_s=1.0 / spec.fault_hz, method="fit")
            zeta, zstd, rhz = est.zeta, est.zeta_std, est.ringing_hz
        except (ValueError, np.linalg.LinAlgError, RuntimeError):
            zeta, zstd, rhz = float("nan"), float("nan"), float("nan")
        ok = np.isfinite(zeta) and zeta > 0 and np.isfinite(rhz)
        names += ["ring_khz", "log_zeta"]
        vals = np.append(vals, [rhz / 1e3 if ok else np.nan, math.log10(zeta) if ok else np.nan])
        zs = zstd / (zeta * math.log(10.0)) if ok and np.isfinite(zstd) else 0.05
        std = np.append(std, [0.0, zs])
    return FeatureSet(names, vals, std, per, {"ses_band": info.get("ses_band")})
