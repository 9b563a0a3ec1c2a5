"""A twin of a real machine (issue 14): the measurement chain and machine background fitted to a recording.

The bearing model is simulated once at the recording's conditions (housing acceleration ``a``, PSD ``S``); the
measured PSD ``M`` is then explained, bin by bin in log power over ``f_lo``-0.45 fs, by the linear chain of
:mod:`bearing_sim_ros.model.measurement_chain` acting on the bearing and the machine's background::

    P(f) = |A(f)|^2 |T(f)|^2 (G^2 S(f) + b^2 B(f)) + N

with ``T = 1 + sum_k g_k B_k`` the transfer path (n modes), ``B(f)`` the background's band-pass shape (unit
variance, RMS ``b``), ``A`` the acquisition (sensor high-pass; anti-alias from the conditions' cut-off), ``G``
the transmission gain and ``N`` the white sensor noise. The number of modes is chosen by the evidence (BIC of
the log-PSD residual, a mode kept only when it lowers the BIC by >= 10). The discrete lines (mains 60/120/180 Hz,
shaft 1x-3x) are then read off the record as least-squares sinusoid amplitudes and referred back through
``|A T|``. The load is a nuisance held to a physical range: the candidates :data:`LOADS_N` are tried and the
one with the best PSD fit whose gain lies inside the transmission gain's bounds is kept.

The result is a flat mapping of model parameters (a profile) that :class:`BearingSimulator` runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import butter, find_peaks, sosfilt, sosfreqz, welch

from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.model.effects import EFFECTS_BY_NAME
from bearing_sim_ros.model.measurement_chain import MeasurementChain, mode_sos
from bearing_sim_ros.model.simulator import BearingSimulator

__all__ = [
    "TwinFit",
    "fit_twin",
    "psd_within_db",
    "welch_psd",
    "psd_band",
    "LOADS_N",
    "MAX_MODES",
    "PSD_BAND_LOW_HZ",
    "PSD_BAND_HIGH_FRACTION",
]

#: Candidate radial loads (N) of the nuisance: near a small rig's own weight-and-belt radial load.
LOADS_N = (50.0, 100.0, 200.0)
#: Candidate factors on the nominal defect width (the ``defect_size`` nuisance; 1 = nominal).
WIDTH_FACTORS = (1.0, 0.5)
MAX_MODES = 4
NPERSEG = 1024
#: The anti-alias Butterworth order of the acquisition (its corner comes from the conditions' cut-off).
ANTIALIAS_ORDER = 8
BIC_THRESHOLD = 10.0


@dataclass
class TwinFit:
    params: dict[str, Any]
    load_n: float
    gain: float
    n_modes: int
    bic_by_modes: dict[int, float]
    rms_db: float  # RMS of the log-PSD residual over the fitted band (dB)
    within_6db: float  # fraction of the fitted band's bins within 6 dB
    notes: list[str] = field(default_factory=list)


def _bounds(effect: str, name: str) -> tuple[float, float]:
    p = next(q for q in EFFECTS_BY_NAME[effect].params if q.name == name)
    return p.low, p.high


#: The cross-validation's PSD band: ``PSD_BAND_LOW_HZ`` (Hz) to ``PSD_BAND_HIGH_FRACTION`` x fs (issue 14).
PSD_BAND_LOW_HZ = 100.0
PSD_BAND_HIGH_FRACTION = 0.45


def welch_psd(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Welch PSD of ``x`` (mean removed; ``NPERSEG``-point Hann segments): frequencies (Hz) and one-sided PSD
    (units of ``x`` squared per Hz, (m/s^2)^2/Hz for an acceleration)."""
    return welch(np.asarray(x, float) - np.mean(x), fs, nperseg=NPERSEG)


def psd_band(f: np.ndarray, fs: float) -> np.ndarray:
    """Mask of the cross-validation's PSD band, ``PSD_BAND_LOW_HZ`` to ``PSD_BAND_HIGH_FRACTION`` fs."""
    return (f >= PSD_BAND_LOW_HZ) & (f <= PSD_BAND_HIGH_FRACTION * fs)


def _bandpass_shape(f: np.ndarray, lo: float, hi: float, order: int, fs: float) -> np.ndarray:
    """|H|^2 of the background band-pass, normalised to unit variance (sum over the one-sided PSD x df = 1)."""
    sos = butter(order, [lo, hi], "bandpass", fs=fs, output="sos")
    fine = np.linspace(0.0, 0.5 * fs, 8193)
    _, hf = sosfreqz(sos, worN=fine, fs=fs)
    var = np.trapezoid(np.abs(hf) ** 2, fine)
    _, h = sosfreqz(sos, worN=f, fs=fs)
    return np.abs(h) ** 2 / var


def _transfer(f: np.ndarray, modes: list[tuple[float, float, float]], fs: float) -> np.ndarray:
    t = np.ones(f.size, complex)
    for fk, zk, gk in modes:
        _, h = sosfreqz(mode_sos(fk, zk, gk, fs), worN=f, fs=fs)
        t += h
    return np.abs(t) ** 2


def _acquisition(f: np.ndarray, hp_hz: float, cutoff: float, fs: float) -> np.ndarray:
    hp = butter(1, hp_hz, "highpass", fs=fs, output="sos")
    lp = butter(ANTIALIAS_ORDER, cutoff * fs, "lowpass", fs=fs, output="sos")
    _, h = sosfreqz(np.vstack([hp, lp]), worN=f, fs=fs)
    return np.abs(h) ** 2


def _line_amp(x: np.ndarray, fs: float, f0: float) -> float:
    t = np.arange(x.size) / fs
    return float(2.0 * np.abs(np.mean((x - x.mean()) * np.exp(-2j * np.pi * f0 * t))))


class _Model:
    """The log-PSD model of one bearing simulation, as a function of the unit parameter vector."""

    def __init__(
        self, f: np.ndarray, s: np.ndarray, fs: float, cutoff: float, n_modes: int, gain_bounds: tuple[float, float]
    ):
        self.f, self.s, self.fs, self.cutoff, self.n = f, s, fs, cutoff, n_modes
        self.lo = np.array(
            [math.log(gain_bounds[0]), *([math.log(200.0), math.log(0.005), math.log(0.1)] * n_modes)]
            + [math.log(1e-3), math.log(20.0), math.log(400.0), math.log(1e-6), math.log(1.0)]
        )
        f_hi = 0.48 * fs
        self.hi = np.array(
            [math.log(gain_bounds[1]), *([math.log(f_hi), math.log(0.3), math.log(100.0)] * n_modes)]
            + [math.log(100.0), math.log(2000.0), math.log(f_hi), math.log(10.0), math.log(200.0)]
        )

    def unpack(self, th: np.ndarray) -> dict[str, Any]:
        e = np.exp(th)
        modes = [(e[1 + 3 * k], e[2 + 3 * k], e[3 + 3 * k]) for k in range(self.n)]
        j = 1 + 3 * self.n
        return {
            "gain": e[0],
            "modes": sorted(modes),
            "bb_rms": e[j],
            "low_hz": e[j + 1],
            "high_hz": max(e[j + 2], e[j + 1] * 1.2),
            "noise": e[j + 3],
            "hp_hz": e[j + 4],
        }

    def psd(self, th: np.ndarray) -> np.ndarray:
        q = self.unpack(th)
        bg = q["bb_rms"] ** 2 * _bandpass_shape(self.f, q["low_hz"], q["high_hz"], 2, self.fs)
        chain = _transfer(self.f, q["modes"], self.fs) * _acquisition(self.f, q["hp_hz"], self.cutoff, self.fs)
        return chain * (q["gain"] ** 2 * self.s + bg) + q["noise"] ** 2 / (0.5 * self.fs)


def _chain_sos(modes: list[tuple[float, float, float]], hp_hz: float, cutoff: float, fs: float) -> tuple:
    acq = np.vstack(
        [
            butter(1, hp_hz, "highpass", fs=fs, output="sos"),
            butter(ANTIALIAS_ORDER, cutoff * fs, "lowpass", fs=fs, output="sos"),
        ]
    )
    return [mode_sos(fk, zk, gk, fs) for fk, zk, gk in modes], acq


def _kurtosis_of_mix(model: _Model, th: np.ndarray, a: np.ndarray, df: float) -> float:
    """Kurtosis of bearing signal (through the chain, in time) plus the Gaussian background and noise (their
    variance from the PSD model): ``3 + (K_a - 3) V_a^2 / (V_a + V_b)^2``."""
    q = model.unpack(th)
    mode_sos_list, acq = _chain_sos(q["modes"], q["hp_hz"], model.cutoff, model.fs)
    y = a.copy()
    for sos in mode_sos_list:
        y += sosfilt(sos, a)
    y = q["gain"] * sosfilt(acq, y)
    y = y[y.size // 10 :]
    va = float(np.var(y))
    ka = float(np.mean((y - y.mean()) ** 4) / va**2)
    bg = q["bb_rms"] ** 2 * _bandpass_shape(model.f, q["low_hz"], q["high_hz"], 2, model.fs)
    chain = _transfer(model.f, q["modes"], model.fs) * _acquisition(model.f, q["hp_hz"], model.cutoff, model.fs)
    vb = float(np.sum(chain * bg + q["noise"] ** 2 / (0.5 * model.fs)) * df)
    return 3.0 + (ka - 3.0) * va**2 / (va + vb) ** 2


#: Weight of the kurtosis term in the PSD fit (as if this many PSD bins were 1 dB off per 10 % kurtosis error).
KURTOSIS_WEIGHT_BINS = 60.0


def _fit_modes(
    f: np.ndarray,
    m: np.ndarray,
    s: np.ndarray,
    a: np.ndarray,
    kurt_meas: float,
    fs: float,
    cutoff: float,
    sel: np.ndarray,
    gain_bounds: tuple[float, float],
) -> tuple[dict[int, tuple[np.ndarray, float, _Model]], dict[int, float]]:
    """Least-squares fits with 1..MAX_MODES modes; (results by n, BIC by n)."""
    g0 = math.sqrt(np.median(m[sel]) / max(np.median(s[sel]), 1e-30)) * 0.3
    ratio = np.convolve(np.log(m / np.maximum(g0**2 * s, 1e-30)), np.ones(5) / 5, mode="same")
    band = (f > 300.0) & (f < 0.46 * fs)
    idx, props = find_peaks(np.where(band, ratio, -np.inf), prominence=0.5)
    order = np.argsort(props["prominences"])[::-1]
    peak_f = [float(f[idx[i]]) for i in order[:MAX_MODES]]
    while len(peak_f) < MAX_MODES:
        peak_f.append(1000.0 * (len(peak_f) + 1))
    results: dict[int, tuple[np.ndarray, float, _Model]] = {}
    bics: dict[int, float] = {}
    logm = np.log10(m[sel])
    # weight so that every octave counts alike up to 1 kHz (the features' bands are log-spaced below it)
    weight = np.sqrt(np.clip(1000.0 / f[sel], 1.0, 30.0))
    n_bins = int(sel.sum())
    df = float(f[1] - f[0])
    prev: np.ndarray | None = None
    for n in range(1, MAX_MODES + 1):
        model = _Model(f[sel], s[sel], fs, cutoff, n, gain_bounds)
        starts = []
        for zeta0 in (0.03, 0.1):  # fresh starts on the ratio's peaks, narrow and broad modes
            th0 = [math.log(float(np.clip(g0, *gain_bounds)))]
            for k in range(n):
                th0 += [math.log(peak_f[k]), math.log(zeta0), math.log(3.0)]
            th0 += [math.log(0.1 * math.sqrt(np.sum(m) * (f[1] - f[0]))), math.log(100.0), math.log(3000.0)]
            th0 += [math.log(1e-3), math.log(10.0)]
            starts.append(th0)
        if prev is not None:  # nested: the n-1 modes' solution plus one fresh mode
            k_new = n - 1
            starts.append(
                [*prev[: 1 + 3 * k_new], math.log(peak_f[k_new]), math.log(0.05), math.log(3.0), *prev[1 + 3 * k_new :]]
            )

        def resid(th: np.ndarray, model: _Model = model) -> np.ndarray:
            r = weight * 10.0 * (np.log10(model.psd(th)) - logm)
            k = _kurtosis_of_mix(model, th, a, df)
            # the whole record's kurtosis: what splits the power between impacts and Gaussian background
            rk = math.sqrt(KURTOSIS_WEIGHT_BINS) * 10.0 * math.log(k / kurt_meas)
            return np.append(r, rk)

        sol = None
        for th0 in starts:
            th0c = np.clip(np.array(th0, float), model.lo + 1e-6, model.hi - 1e-6)
            cand = least_squares(resid, th0c, bounds=(model.lo, model.hi), x_scale=1.0, max_nfev=400)
            if sol is None or cand.cost < sol.cost:
                sol = cand
        assert sol is not None
        th0 = starts[0]
        rss = float(np.sum(sol.fun**2))
        k = len(th0)
        bics[n] = n_bins * math.log(rss / n_bins) + k * math.log(n_bins)
        results[n] = (sol.x, rss, model)
        prev = sol.x
    return results, bics


#: Stage 2's free parameters (log scale, catalogue bounds).
_REFINE = (
    ("background", "broadband_rms"),
    ("background", "low_hz"),
    ("acquisition", "highpass_hz"),
)


#: Stage 2's bounds on the white sensor noise (m/s^2 RMS).
NOISE_BOUNDS = (1e-3, 10.0)


def refine_on_features(
    x: np.ndarray, base: SimConfig, params: dict[str, Any], max_evals: int
) -> tuple[dict[str, Any], tuple[float, float]]:
    """Stage 2 of :func:`fit_twin`: a bounded Nelder-Mead (log scale, ``max_evals`` evaluations) on the
    discrepancy workflow's chi2 of the record ``x`` (m/s^2) at the conditions ``base`` over the background's
    level and lower corner, the sensor high-pass corner, the strongest mode (frequency, damping, gain) and the
    white sensor noise (m/s^2 RMS) of the twin ``params``; every evaluation reuses the one bearing simulation
    (all of these act on the output) and puts the noise after the chain (:func:`evaluate_twin`). Returns the
    refined parameters (the start when nothing lowers chi2) and (chi2 at the start, chi2 at the end)."""
    from scipy.optimize import minimize

    from .search import Problem

    problem = Problem.build(x, base)
    n = int(params["effects.transfer_path.n_modes"])
    strongest = max(range(1, n + 1), key=lambda k: params[f"effects.transfer_path.mode{k}_gain"])
    names = [f"effects.{e}.{q}" for e, q in _REFINE] + [
        f"effects.transfer_path.mode{strongest}_{q}" for q in ("hz", "zeta", "gain")
    ]
    lo = np.log([max(_bounds(k.split(".")[1], k.split(".")[2])[0], 1e-3) for k in names])
    hi = np.log([_bounds(k.split(".")[1], k.split(".")[2])[1] for k in names])
    # and the white sensor noise (m/s^2 RMS, added after the chain): the PSD fit sees the floor only in line-free
    # bins (from 140 Hz on CWRU 130, between its shaft and mains lines); the features' lowest band starts at 10 Hz
    names.append("noise_stddev")
    lo, hi = np.append(lo, math.log(NOISE_BOUNDS[0])), np.append(hi, math.log(NOISE_BOUNDS[1]))
    hi[names.index(f"effects.transfer_path.mode{strongest}_hz")] = math.log(0.48 * float(base["sample_rate_hz"]))
    u0 = np.clip(np.log([max(float(params[k]), 1e-3) for k in names]), lo, hi)

    def with_u(u: np.ndarray) -> dict[str, Any]:
        out = dict(params)
        out.update({k: float(math.exp(v)) for k, v in zip(names, np.clip(u, lo, hi), strict=True)})
        return out

    def chi2(u: np.ndarray) -> float:
        return float(evaluate_twin(problem, with_u(u)).chi2)

    c0 = chi2(u0)
    step = 0.15 * np.ones(len(names))
    simplex = np.vstack([u0] + [u0 + np.diag(step)[i] for i in range(len(names))])
    sol = minimize(
        chi2, u0, method="Nelder-Mead", options={"maxfev": max_evals, "initial_simplex": simplex, "xatol": 1e-3}
    )
    best = sol.x if sol.fun < c0 else u0
    return with_u(best), (c0, float(min(sol.fun, c0)))


def evaluate_twin(problem: Any, params: dict[str, Any], keep_signal: bool = False) -> Any:
    """The discrepancy workflow's evaluation (:class:`~.search.Evaluation`) of a twin's ``params`` on
    ``problem`` (a :class:`~.search.Problem`), with the twin's own white sensor noise where the simulator puts it:
    after the measurement chain.

    ``Problem`` simulates the bearing once and applies the output-side effects (transfer path, background,
    acquisition) to that raw output; a ``noise_stddev`` among the parameters would be added by that raw
    simulation, i.e. *before* the chain, and pass through the transfer path's modes (with CWRU's fitted modal
    gains of 10-60 the impacts drown: kurtosis 3.2 instead of the twin's 5.3). So the noise is taken out of the
    parameters and given to the problem as its relative added-noise level ``_noise_fraction``, chosen so that
    the added white noise has the twin's RMS ``noise_stddev`` (m/s^2) exactly: ``nf / sqrt(1 - nf^2) = sigma_n /
    rs`` with ``rs`` the RMS of the noise-free twin output."""
    from .search import is_chain_param

    params = dict(params)
    noise = float(params.pop("noise_stddev", 0.0))
    raw = problem.raw_signal({k: v for k, v in params.items() if not is_chain_param(k)}) if noise > 0.0 else None
    if raw is None:  # no noise, or the bearing simulation diverged (the evaluation says so)
        return problem.evaluate({**params, "_noise_fraction": 0.0}, keep_signal=keep_signal)
    cfg = problem.config_for(params)
    clean = MeasurementChain(cfg).process(raw, float(cfg["speed_rpm"]) / 60.0)  # what the problem adds noise to
    ratio = noise / max(float(np.std(clean)), 1e-30)
    nf = ratio / math.sqrt(1.0 + ratio * ratio)
    return problem.evaluate({**params, "_noise_fraction": nf}, keep_signal=keep_signal)


def psd_within_db(x_model: np.ndarray, x_meas: np.ndarray, fs: float, tol_db: float = 6.0) -> float:
    """Fraction of the Welch PSD bins in 100 Hz - 0.45 fs where the two records agree within ``tol_db``."""
    f, pm = welch_psd(x_model, fs)
    _, px = welch_psd(x_meas, fs)
    sel = psd_band(f, fs)
    return float(np.mean(np.abs(10 * np.log10(pm[sel] / px[sel])) <= tol_db))


def fit_twin(
    x: np.ndarray,
    base: SimConfig,
    f_lo: float = 20.0,
    loads: tuple[float, ...] = LOADS_N,
    widths: tuple[float, ...] = WIDTH_FACTORS,
    refine_evals: int = 0,
    housing_masses: tuple[float | None, ...] = (None,),
) -> TwinFit:
    """Fit the chain and background of the recording ``x`` (m/s^2) at the conditions ``base`` (a
    :class:`SimConfig` with the recording's bearing, speed, sampling rate, defect and anti-alias cut-off);
    the load (``loads``, N), the defect width (``widths``, factors on the nominal) and the outer ring +
    housing mass (``housing_masses``, kg; None = the baseline's: a motor end bell is heavier than the model's
    1 kg default) are nuisances.
    ``refine_evals > 0``: then a bounded Nelder-Mead on the discrepancy workflow's chi2 (its features: what
    the PSD cannot see, e.g. kurtosis and the ring-down) over the background level and corner, the strongest
    mode and the high-pass corner, ``refine_evals`` simulations."""
    fs = float(base["sample_rate_hz"])
    cutoff = float(base["solver.antialias_cutoff"])
    f, m = welch_psd(x, fs)
    shaft = base["speed_rpm"] / 60.0
    line_f = [60.0, 120.0, 180.0, shaft, 2 * shaft, 3 * shaft]
    sel = (f >= f_lo) & (f <= 0.45 * fs)
    for fl in line_f:
        sel &= np.abs(f - fl) > 1.5 * (f[1] - f[0])
    g_lo, g_hi = _bounds("transmission", "gain")
    xc = np.asarray(x, float) - np.mean(x)
    kurt_meas = float(np.mean(xc**4) / np.var(xc) ** 2)
    best: tuple | None = None
    notes: list[str] = []
    nominal_w = float(base["defect.width_mm"])
    for load, w_factor, mass in [(L, w, mk) for L in loads for w in widths for mk in housing_masses]:
        changes: dict[str, Any] = {"load_n": load, "noise_stddev": 0.0}
        if mass is not None:
            changes["structure.outer_mass_kg"] = mass
        if w_factor != 1.0:
            changes.update({"effects.defect_size.enabled": True, "effects.defect_size.width_mm": w_factor * nominal_w})
        cfg = base.replace(changes)
        a = BearingSimulator(cfg).advance(x.size)
        _, s = welch_psd(a, fs)
        results, bics = _fit_modes(f, m, s, a, kurt_meas, fs, cutoff, sel, (g_lo, g_hi))
        n_best = 1
        for n in range(2, MAX_MODES + 1):
            if bics[n] <= bics[n_best] - BIC_THRESHOLD:
                n_best = n
        th, rss, model = results[n_best]
        if best is None or bics[n_best] < best[0]:
            best = (bics[n_best], changes, th, model, bics, n_best, a)
    assert best is not None
    _, changes, th, model, bics, n_best, a = best
    load = float(changes["load_n"])
    gain = float(np.exp(th[0]))
    if gain <= g_lo * 1.001 or gain >= g_hi * 0.999:
        notes.append(
            f"the transmission gain sits at its bound ({gain:.3g}; bounds {g_lo:g}-{g_hi:g}): the model's "
            "bearing signal is too strong (or weak) for the recording at every load and size tried"
        )
    q = model.unpack(th)
    params: dict[str, Any] = {
        **changes,
        "noise_stddev": float(q["noise"]),
        "effects.transmission.enabled": True,
        "effects.transmission.gain": gain,
        "effects.transfer_path.enabled": True,
        "effects.transfer_path.n_modes": n_best,
        "effects.background.enabled": True,
        "effects.background.broadband_rms": float(q["bb_rms"]),
        "effects.background.low_hz": float(q["low_hz"]),
        "effects.background.high_hz": float(min(q["high_hz"], 0.485 * fs)),
        "effects.background.order": 2,
        "effects.acquisition.enabled": True,
        "effects.acquisition.highpass_hz": float(q["hp_hz"]),
        "effects.acquisition.highpass_order": 1,
        "effects.acquisition.antialias_fraction": cutoff,
        "effects.acquisition.antialias_order": ANTIALIAS_ORDER,
    }
    for k, (fk, zk, gk) in enumerate(q["modes"], start=1):
        params[f"effects.transfer_path.mode{k}_hz"] = float(fk)
        params[f"effects.transfer_path.mode{k}_zeta"] = float(zk)
        params[f"effects.transfer_path.mode{k}_gain"] = float(gk)
    # discrete lines, referred back through |A T| at their frequencies
    resp = np.sqrt(_transfer(np.array(line_f), q["modes"], fs) * _acquisition(np.array(line_f), q["hp_hz"], cutoff, fs))
    amps = [_line_amp(x, fs, fl) / r for fl, r in zip(line_f, resp, strict=True)]
    bearing_amps = [_line_amp(a * q["gain"], fs, fl) for fl in line_f]
    amps = [max(am - ba, 0.0) for am, ba in zip(amps, bearing_amps, strict=True)]
    a60, a120, a180, s1, s2, _s3 = amps
    params["effects.background.mains_hz"] = 60.0
    params["effects.background.mains_amplitude"] = float(a120)
    params["effects.background.mains_harmonics"] = 3
    params["effects.background.mains_rolloff"] = float(np.clip(0.5 * (a60 + a180) / max(a120, 1e-12), 0.0, 1.0))
    params["effects.background.shaft_amplitude"] = float(s1)
    params["effects.background.shaft_harmonics"] = 3
    params["effects.background.shaft_rolloff"] = float(np.clip(s2 / max(s1, 1e-12), 0.05, 1.0))
    if refine_evals > 0:
        params, chi2_path = refine_on_features(x, base, params, refine_evals)
        notes.append(f"refined on the discrepancy features: chi2 {chi2_path[0]:.0f} -> {chi2_path[1]:.0f}")
    resid = 10.0 * (np.log10(model.psd(th)) - np.log10(m[sel]))
    return TwinFit(
        params=params,
        load_n=load,
        gain=gain,
        n_modes=n_best,
        bic_by_modes=bics,
        rms_db=float(np.sqrt(np.mean(resid**2))),
        within_6db=float(np.mean(np.abs(resid) <= 6.0)),
        notes=notes,
    )
