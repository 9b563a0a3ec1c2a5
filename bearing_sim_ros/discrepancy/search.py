"""Simulation-in-the-loop fit of candidate effects and evidence-based forward selection.

Nuisances handled in every evaluation:

* transmission gain: all features are gain-invariant; the gain reported (and written to the model) is
  the analytic least-squares value ``rms_measured * sqrt(1 - nf^2) / rms_simulated``;
* sensor noise: its level relative to the RMS (``nf``) is estimated once from the measured PSD floor
  above the anti-alias cut-off and the same relative white noise (a fixed draw: common random numbers)
  is added to every simulation;
* optionally the load (when the conditions do not give it): a grid fitted on the baseline, then refitted
  jointly with each candidate effect in its refine (``fit_candidate(free_load=True)``);
* when the record has no clean band above its anti-alias cut-off (``solver.antialias_cutoff`` close to
  Nyquist) the broadband noise level is fitted with the load on the baseline instead of read off the PSD.

Residuals ``r_i = (m_i - s_i) / sqrt(sm_i^2 + ss_i^2 + floor_i^2)`` (measured and simulated bootstrap
errors plus a small model-error floor), softened as ``c asinh(r / c)`` (``c = 10``) so that a single wild
feature cannot swamp the rest. ``chi2 = sum r^2``; the gap is ``sqrt(chi2 / n)`` (1 = agreement within
the uncertainty). Each candidate is fitted by a coarse grid in normalised (log where the catalogue says so)
parameter space followed by a bounded Nelder-Mead refine (and one smaller restart); it is scored by the
quasi-likelihood ``QBIC = chi2 / c + k ln n`` and passes only when it lowers it by at least ``min_delta_bic``
(10: "very strong" evidence on the Kass-Raftery scale). The first step keeps a beam of up to two passing
candidates, each branch adds a second effect greedily, a pair is refitted jointly, and the branch with the
lowest QBIC (one common dispersion) wins (``select_effects``).

Parallel evaluation (``Problem.executor``, a :mod:`bearing_sim_ros.batch` executor; ``None``: serial): every
simulation is a pure function of the problem and the parameters (seeds fixed: ``CRN_SEED``, the fixed noise
draw), so points known in advance are evaluated as one batch on the workers and the sequential code then
finds them in the cache; the results are those of the serial run, evaluation for evaluation. Batched: the
load/noise grid (``fit_load``), the coarse grids of all candidates of a screening at once, the refine grids of
the best candidates, every Nelder-Mead's initial simplex; the refines of the ``refine_top`` candidates run
side by side, one per worker. Sequential: each Nelder-Mead's iterations, the waviness amplitude search, the
joint refit's iterations.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from bearing_sim_ros.model.config import ConfigError, SimConfig
from bearing_sim_ros.model.effects import EFFECTS_BY_NAME
from bearing_sim_ros.model.geometry import fault_frequencies, get_bearing
from bearing_sim_ros.model.measurement_chain import CHAIN_EFFECTS, MeasurementChain
from bearing_sim_ros.model.simulator import BearingSimulator, SimulationDiverged, StepTooLarge

from .candidates import CANDIDATES, MACHINE_CANDIDATES, PHYSICS_CANDIDATES  # noqa: F401 (the search's names)
from .conditions import fault_of
from .features import (
    FeatureSet,
    FeatureSpec,
    compute_features,
    default_band_edges,
    estimate_noise_fraction,
    floor_of,
    line_floors,
    line_frequencies,
)

SOFT = 10.0
CRN_SEED = 12345
#: Most structural modes of the transfer path (the catalogue's ``n_modes`` bound); one mode per step.
MAX_MODES = 4
#: The background's parameters the search fits (the coloured broadband part) and the ones it holds: a
#: Butterworth order 2 on each edge and no discrete lines (a shaft line is the unbalance's signature; the mains
#: lines are the step ``machine_lines``).
BACKGROUND_SEARCHED = ("broadband_rms", "low_hz", "high_hz")
BACKGROUND_HELD = {
    "effects.background.order": 2,
    "effects.background.shaft_amplitude": 0.0,
    "effects.background.mains_amplitude": 0.0,
}
#: The machine's discrete lines, the candidate ``machine_lines``: a second step of the catalogue's
#: ``background`` (its line parameters; the step is reported as ``background``, like a transfer path's second
#: mode), screened on its own so that the lines need no broadband part and the broadband part no lines. It fits
#: the mains family only: the induction motor's line at 2x line frequency (``mains_amplitude``) and the other
#: harmonics up to :data:`MAINS_HARMONICS` x line frequency re that line (``mains_rolloff``), at the conditions'
#: ``effects.background.mains_hz`` (60 Hz default), judged on the ``line@F`` features at those frequencies
#: (:func:`mains_line_frequencies`); screened only where the measured record shows such a line. It holds the
#: shaft lines at 0 and may explain no line the bearing physics makes: the 1x line (and its modulation) is the
#: unbalance's signature, the other shaft harmonics and the fault family are never mains features.
LINES_SEARCHED = ("mains_amplitude", "mains_rolloff")
#: The mains harmonics modelled and looked for (the catalogue's most: 1x-6x line frequency; CWRU 130 shows
#: 120, 240 and 360 Hz lines, the 360 Hz one the strongest).
MAINS_HARMONICS = 6
LINES_HELD = {
    "effects.background.broadband_rms": 0.0,
    "effects.background.shaft_amplitude": 0.0,
    "effects.background.mains_harmonics": MAINS_HARMONICS,
}
#: Search candidates that are a step of another catalogue effect (their parameters are that effect's).
CATALOGUE_OF = {"machine_lines": "background"}
#: A mains harmonic is a feature when the measured record shows a line there at least this prominent (dB over
#: the local median, the rule of :func:`~.features.line_frequencies`) and it is at least ``MAINS_MIN_BINS``
#: whole-record bins away from every shaft harmonic and the fault lines (with their shaft-rate sidebands): outside
#: the Hann window's main lobe (+-2 bins), where such a line leaks 31 dB down or less.
MAINS_MIN_PROMINENCE_DB = 10.0
MAINS_MIN_BINS = 2.5
#: The acquisition's fitted corners (sensor high-pass, anti-alias low-pass) and held orders (a 2nd-order
#: high-pass, an 8th-order Butterworth anti-alias, the twin fit's); screened only where the measured roll-off
#: shows them (:func:`acquisition_plausible`).
ACQUISITION_SEARCHED = ("highpass_hz", "antialias_fraction")
ACQUISITION_HELD = {"effects.acquisition.highpass_order": 2, "effects.acquisition.antialias_order": 8}
#: Search bounds that differ from the catalogue's (value range, log scale): the broadband RMS in m/s^2 at the
#: housing (the simulation's own scale, gain 1), from far below to above the bearing's own 5-50 m/s^2.
_SEARCH_OVERRIDES: dict = {
    ("background", "broadband_rms"): (0.1, 100.0, True),
    ("background", "low_hz"): (10.0, 1000.0, True),
    ("background", "high_hz"): (300.0, 9500.0, True),
    ("acquisition", "highpass_hz"): (3.0, 100.0, True),
    # the 2x line-frequency line (m/s^2 at gain 1): -80 dB to 0 dB of the bearing's own 10 m/s^2
    ("background", "mains_amplitude"): (1e-3, 10.0, True),
    ("background", "mains_rolloff"): (0.01, 1.0, True),
}


def catalogue_of(effect: str) -> str:
    """The catalogue effect whose parameters the search candidate ``effect`` fits (itself but for
    :data:`CATALOGUE_OF`)."""
    return CATALOGUE_OF.get(effect, effect)


def _broadband_fitted(fixed: dict) -> bool:
    return float(fixed.get("effects.background.broadband_rms", 0.0)) > 0.0


def _lines_fitted(fixed: dict) -> bool:
    return float(fixed.get("effects.background.mains_amplitude", 0.0)) > 0.0


def is_chain_param(key: str) -> bool:
    """True for a parameter of an output-side effect (:data:`CHAIN_EFFECTS`: a filter or an addition on the
    simulated housing acceleration, no new bearing simulation needed)."""
    return any(key.startswith(f"effects.{e}.") for e in CHAIN_EFFECTS)


def searched_params(effect: str, fixed: dict) -> list:
    """The parameter names a new step of ``effect`` fits, given the parameters ``fixed`` so far: the transfer
    path adds one mode (``mode{m+1}_hz/_zeta/_gain`` after ``m`` modes), the background its broadband part,
    every other effect all its parameters."""
    if effect == "transfer_path":
        m = int(fixed.get("effects.transfer_path.n_modes", 0))
        return [f"mode{m + 1}_hz", f"mode{m + 1}_zeta", f"mode{m + 1}_gain"]
    if effect == "background":
        return list(BACKGROUND_SEARCHED)
    if effect == "machine_lines":
        return list(LINES_SEARCHED)
    if effect == "acquisition":
        return list(ACQUISITION_SEARCHED)
    return [p.name for p in EFFECTS_BY_NAME[effect].params]


def held_params(effect: str, fixed: dict) -> dict:
    """The values a new step of ``effect`` sets without fitting them (the transfer path's mode count, the
    background's held shape; the lines step and the broadband step leave each other's fitted values alone)."""
    if effect == "transfer_path":
        return {"effects.transfer_path.n_modes": int(fixed.get("effects.transfer_path.n_modes", 0)) + 1}
    if effect == "background":
        return {k: v for k, v in BACKGROUND_HELD.items() if not (k in fixed and _lines_fitted(fixed))}
    if effect == "machine_lines":
        return {k: v for k, v in LINES_HELD.items() if not (k in fixed and _broadband_fitted(fixed))}
    if effect == "acquisition":
        return dict(ACQUISITION_HELD)
    return {}


def fitted_params_of(effect: str, fixed: dict) -> list:
    """The continuous parameter names of ``effect`` already fitted in ``fixed`` (all modes of the transfer path
    so far; the background's broadband part and its lines, those of its steps taken)."""
    if effect == "transfer_path":
        m = int(fixed.get("effects.transfer_path.n_modes", 0))
        return [f"mode{k}_{q}" for k in range(1, m + 1) for q in ("hz", "zeta", "gain")]
    if effect == "background":
        return list(BACKGROUND_SEARCHED) * _broadband_fitted(fixed) + list(LINES_SEARCHED) * _lines_fitted(fixed)
    if effect == "acquisition":
        return list(ACQUISITION_SEARCHED)
    return [p.name for p in EFFECTS_BY_NAME[effect].params if not p.integer]


def candidate_available(effect: str, effects_so_far: list, fixed: dict) -> bool:
    """An effect is added once, except the transfer path, which adds one more mode per step up to
    :data:`MAX_MODES`, and the background, whose broadband part (``background``) and lines (``machine_lines``)
    are a step each."""
    if effect == "transfer_path":
        return int(fixed.get("effects.transfer_path.n_modes", 0)) < MAX_MODES
    if effect == "background":
        return not _broadband_fitted(fixed)
    if effect == "machine_lines":
        return not _lines_fitted(fixed)
    return effect not in effects_so_far


def soft(r: np.ndarray) -> np.ndarray:
    return SOFT * np.arcsinh(np.asarray(r) / SOFT)


def search_bounds(effect: str, pname: str, fs: float, cutoff: float = 0.4) -> tuple[float, float]:
    """Catalogue bounds, restricted to what the sampling rate can show (a resonance must lie below the
    acquisition's anti-alias cut-off ``cutoff`` x fs, ``solver.antialias_cutoff``: searched up to
    ``(cutoff - 0.01) fs``)."""
    p = next(q for q in EFFECTS_BY_NAME[effect].params if q.name == pname)
    lo, hi = p.low, p.high
    if (effect, pname) in _SEARCH_OVERRIDES:
        lo, hi, _ = _SEARCH_OVERRIDES[(effect, pname)]
    if effect == "housing_resonance" and pname == "natural_frequency_hz":
        hi = min(hi, (cutoff - 0.01) * fs)
    if effect == "transfer_path" and pname.endswith("_hz"):
        # a mode the features can see: above the lowest band edge's octave, below the anti-alias cut-off
        lo, hi = max(lo, 200.0), min(hi, (cutoff - 0.01) * fs)
    if effect == "background" and pname == "high_hz":
        hi = min(hi, 0.48 * fs)
    if effect == "acquisition" and pname == "antialias_fraction":
        # a corner the band features can see: from 0.12 fs below the cut-off up to the catalogue's 0.49
        lo = max(lo, cutoff - 0.12)
    return lo, hi


def _log_scale(effect: str, pname: str) -> bool:
    if (effect, pname) in _SEARCH_OVERRIDES:
        return bool(_SEARCH_OVERRIDES[(effect, pname)][2])
    return next(q for q in EFFECTS_BY_NAME[effect].params if q.name == pname).log_scale


def to_unit(effect: str, pname: str, value: float, fs: float, cutoff: float = 0.4) -> float:
    lo, hi = search_bounds(effect, pname, fs, cutoff)
    if _log_scale(effect, pname):
        return (math.log(value) - math.log(lo)) / (math.log(hi) - math.log(lo))
    return (value - lo) / (hi - lo)


def from_unit(effect: str, pname: str, u: float, fs: float, cutoff: float = 0.4) -> float:
    p = next(q for q in EFFECTS_BY_NAME[effect].params if q.name == pname)
    lo, hi = search_bounds(effect, pname, fs, cutoff)
    u = min(max(float(u), 0.0), 1.0)
    if _log_scale(effect, pname):
        v = math.exp(math.log(lo) + u * (math.log(hi) - math.log(lo)))
    else:
        v = lo + u * (hi - lo)
    v = min(max(v, lo), hi)  # exp(log(lo)) can round below lo
    return int(round(v)) if p.integer else v


def mains_line_frequencies(
    x: np.ndarray,
    fs: float,
    ff: Any,
    mains_hz: float = 60.0,
    n_harmonics: int = MAINS_HARMONICS,
    fmax: float = 1000.0,
    min_prominence_db: float = MAINS_MIN_PROMINENCE_DB,
    min_bins: float = MAINS_MIN_BINS,
) -> tuple:
    """The harmonics ``k mains_hz`` (Hz; ``k = 1..n_harmonics``, below ``fmax`` Hz) at which the record ``x``
    (sampled at ``fs`` Hz; ``ff`` its :class:`~bearing_sim_ros.model.geometry.FaultFrequencies`) shows a line
    at least ``min_prominence_db`` over the local median of its whole-record amplitude spectrum (at its bin),
    leaving out those closer than ``min_bins`` bins to a shaft harmonic, BPFO (with its shaft-rate sidebands)
    or BPFI harmonic: a line there is not the mains' alone (the bearing physics makes it too)."""
    n = x.size
    w = np.hanning(n)
    amp = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2.0 / w.sum()
    df = fs / n
    tol = min_bins * df
    half = 2 * max(3, int(20.0 / df)) + 1
    out = []
    for k in range(1, int(n_harmonics) + 1):
        f0 = k * float(mains_hz)
        if f0 > fmax or f0 >= 0.5 * fs:
            continue
        near = [ff.shaft_hz * max(round(f0 / ff.shaft_hz), 1)]
        near += [ff.bpfi * max(round(f0 / ff.bpfi), 1)]
        near += [j * ff.shaft_hz + ff.bpfo * max(round((f0 - j * ff.shaft_hz) / ff.bpfo), 1) for j in (-1, 0, 1)]
        if any(abs(f0 - g) <= tol for g in near):
            continue
        j0 = int(round(f0 / df))
        lo, hi = max(j0 - half // 2, 1), min(j0 + half // 2 + 1, amp.size)
        floor = float(np.median(amp[lo:hi]))
        peak = float(amp[j0])  # the line's own bin: a neighbour's main lobe stays out
        if 20.0 * math.log10(max(peak, 1e-30) / max(floor, 1e-30)) >= min_prominence_db:
            out.append(f0)
    return tuple(out)


def run_simulation(config: SimConfig, n_samples: int) -> np.ndarray:
    """Simulate ``n_samples``; when the configuration needs a smaller stable step (e.g. a large damping
    factor) reduces the active scheme's step parameter (:class:`StepTooLarge` names it and the limit)."""
    for _ in range(4):
        try:
            return BearingSimulator(config).advance(n_samples)
        except StepTooLarge as exc:
            config = config.replace({exc.parameter: 0.9 * exc.max_step_s})
    return BearingSimulator(config).advance(n_samples)


@dataclass
class Evaluation:
    params: dict
    chi2: float
    gap: float
    residuals: np.ndarray
    features: FeatureSet
    gain: float
    signal: np.ndarray = field(repr=False, default=None)


@dataclass
class Problem:
    """The measured record, its features, and a baseline configuration at its operating conditions."""

    base: SimConfig
    x: np.ndarray
    spec: FeatureSpec
    meas: FeatureSet
    noise_fraction: float
    n_samples: int
    progress: Callable | None = None
    noise_observable: bool = True  # a clean band above the anti-alias cut-off shows the sensor noise
    n_evals: int = 0
    sim_time_s: float = 0.0
    _noise: np.ndarray = field(default=None, repr=False)
    _cache: dict = field(default=None, repr=False)
    executor: Any = field(default=None, repr=False)  # a bearing_sim_ros.batch Executor; None: serial
    # simulations run in parallel batches / inside the refines run side by side (the rest: sequential)
    n_batched: int = 0
    n_side_by_side: int = 0
    # the bearing simulations' raw output (before the output-side effects), by kernel parameters: a candidate
    # whose parameters only act on the output (transfer path, background, acquisition) reuses it
    _raw: dict = field(default=None, repr=False)
    n_raw_reused: int = 0
    #: the radial load's range when it is a nuisance (N): the conditions' load +- tolerance, or LOAD_RANGE_N
    load_range: tuple = (30.0, 4900.0)
    #: the mains harmonics the measured record shows as lines (Hz; features ``line@F``, :func:`mains_line_frequencies`)
    mains_lines_hz: tuple = ()

    @classmethod
    def build(
        cls,
        x: np.ndarray,
        base: SimConfig,
        n_segments: int = 8,
        reference: Problem | None = None,
        progress: Callable | None = None,
        executor: Any = None,
    ) -> Problem:
        fs = float(base["sample_rate_hz"])
        ff = fault_frequencies(get_bearing(base["bearing"]), base["speed_rpm"] / 60.0)
        cutoff = float(base["solver.antialias_cutoff"])
        lines = line_frequencies(x, fs, ff, n_lines=3, fmax=cutoff * fs, exclude_harmonics=True)
        mains = mains_line_frequencies(x, fs, ff, float(base["effects.background.mains_hz"]), fmax=cutoff * fs)
        tol = MAINS_MIN_BINS * fs / x.size
        lines = tuple(sorted(lines + tuple(f for f in mains if all(abs(f - g) > tol for g in lines))))
        spec = FeatureSpec(
            fs=fs,
            ff=ff,
            n_segments=n_segments,
            band_edges_hz=default_band_edges(fs, cutoff),
            extra_lines_hz=lines,
            cutoff=cutoff,
            fault=fault_of(base),
        )
        spec.line_floors = line_floors(x, fs, [f0 for _, f0 in spec.line_freqs], n_segments)
        meas = compute_features(x, spec, seed=1)
        nf = estimate_noise_fraction(x, fs, cutoff)
        noise = np.random.default_rng(CRN_SEED + 1).standard_normal(x.size)
        return cls(
            base=base,
            x=np.asarray(x, float),
            spec=spec,
            meas=meas,
            noise_fraction=nf,
            n_samples=x.size,
            progress=progress,
            _noise=noise,
            noise_observable=min(cutoff + 0.05, 0.485) >= cutoff + 0.03,
            executor=executor,
            mains_lines_hz=mains,
        )

    def set_noise_fraction(self, nf: float) -> None:
        """Fix the relative sensor-noise level (drops cached evaluations made at another level)."""
        self.noise_fraction = float(nf)
        self._cache = {}

    # ---------------------------------------------------------------- evaluation
    def config_for(self, params: dict) -> SimConfig:
        changes = {"seed": CRN_SEED, "noise_stddev": 0.0, "effects.transmission.enabled": False}
        for name in {k.split(".")[1] for k in params if k.startswith("effects.")}:
            changes[f"effects.{name}.enabled"] = True
        changes.update({k: v for k, v in params.items() if not k.startswith("_")})
        return self.base.replace(changes)

    def feature_sigma(self, sim_std: np.ndarray) -> np.ndarray:
        """Each feature's residual scale: measured and simulated bootstrap errors and the model-error floor."""
        floors = np.array([floor_of(n) for n in self.meas.names])
        return np.sqrt(np.nan_to_num(self.meas.std) ** 2 + np.nan_to_num(sim_std) ** 2 + floors**2)

    def residuals(self, feats: FeatureSet) -> np.ndarray:
        m, s = self.meas.values, feats.values
        r = (m - s) / self.feature_sigma(feats.std)
        # a feature the measurement has but the simulation cannot produce counts as a large residual
        r = np.where(np.isfinite(m) & ~np.isfinite(s), 10.0, r)
        r = np.where(np.isfinite(m), r, 0.0)
        return soft(r)

    @property
    def n_features(self) -> int:
        return int(np.isfinite(self.meas.values).sum())

    @staticmethod
    def cache_key(params: dict) -> tuple:
        """The evaluation cache's key of ``params`` (floats rounded to 10 digits)."""
        return tuple(sorted((k, round(v, 10) if isinstance(v, float) else v) for k, v in params.items()))

    def evaluate(self, params: dict, keep_signal: bool = False) -> Evaluation:
        key = self.cache_key(params)
        if self._cache is None:
            self._cache = {}
        hit = self._cache.get(key)
        if hit is not None and (hit.signal is not None or not keep_signal):
            return hit
        ev = self._evaluate(params, keep_signal)
        self._cache[key] = ev
        return ev

    @property
    def parallel(self) -> bool:
        """True when an executor with more than one worker is attached."""
        return self.executor is not None and int(getattr(self.executor, "n_workers", 1)) > 1

    def worker_copy(self, cache: dict | None = None) -> Problem:
        """A copy to send to a worker: serial (no executor), no progress callback, counters at zero and the
        evaluation cache ``cache`` (signals dropped; default empty)."""
        light = {k: replace(v, signal=None) if v.signal is not None else v for k, v in (cache or {}).items()}
        return replace(
            self,
            progress=None,
            executor=None,
            _cache=light,
            n_evals=0,
            sim_time_s=0.0,
            n_batched=0,
            n_side_by_side=0,
            _raw={},
            n_raw_reused=0,
        )

    def merge(self, entries: dict, n_evals: int, sim_time_s: float) -> None:
        """Take a worker's new cache ``entries`` and counters (:meth:`worker_copy`, ``_fit_task``)."""
        if self._cache is None:
            self._cache = {}
        for k, ev in entries.items():
            self._cache.setdefault(k, ev)
        self.n_evals += int(n_evals)
        self.sim_time_s += float(sim_time_s)
        if self.progress is not None:
            for _ in range(int(n_evals)):
                self.progress()

    def evaluate_many(self, params_list: Sequence[dict], keep_signal: bool = False) -> list[Evaluation]:
        """:meth:`evaluate` on every parameter set; the ones not cached yet run as one batch on the executor
        (serially, in order, without one). The results are those of the serial calls."""
        params_list = list(params_list)
        if self._cache is None:
            self._cache = {}
        if self.parallel:
            todo: dict = {}
            for p in params_list:
                key = self.cache_key(p)
                hit = self._cache.get(key)
                if (hit is None or (keep_signal and hit.signal is None)) and key not in todo:
                    todo[key] = p
            if len(todo) > 1:
                light = self.worker_copy()
                # output-side points: their bearing simulations first (once each, in one batch), then every
                # point is sent with its simulation's raw output
                kernels: dict = {}
                for p in todo.values():
                    kp = _kernel_part(p)
                    if len(kp) < len(p) and self.cache_key(kp) not in (self._raw or {}):
                        kernels.setdefault(self.cache_key(kp), kp)
                if len(kernels) > 1:
                    raws = self.executor.map(_raw_task, [(light, kp) for kp in kernels.values()])
                    for k, raw in zip(kernels, raws, strict=True):
                        self._store_raw(k, raw)
                else:
                    for kp in kernels.values():
                        self.raw_signal(kp)
                tasks = [
                    (light, p, keep_signal, self._raw_for(p) if len(_kernel_part(p)) < len(p) else False)
                    for p in todo.values()
                ]
                for key, (ev, n, dt) in zip(todo, self.executor.map(_evaluate_task, tasks), strict=True):
                    self._cache[key] = ev
                    self.merge({}, n, dt)
                    self.n_batched += n
        return [self.evaluate(p, keep_signal) for p in params_list]

    RAW_CACHE_SIZE = 48

    def _store_raw(self, key: tuple, raw: np.ndarray | None) -> None:
        if self._raw is None:
            self._raw = {}
        if raw is not None:
            while len(self._raw) >= self.RAW_CACHE_SIZE:
                self._raw.pop(next(iter(self._raw)))
        self._raw[key] = raw

    def _raw_for(self, params: dict) -> np.ndarray | None | bool:
        """The cached raw simulation of ``params``' kernel part (``False`` when not cached)."""
        key = self.cache_key(_kernel_part(params))
        return (self._raw or {}).get(key, False)

    def raw_signal(self, kernel_params: dict) -> np.ndarray | None:
        """The bearing simulation (m/s^2, housing acceleration, gain 1, no output-side effect, no noise) of
        ``kernel_params`` (no output-side parameter), cached; ``None`` when it diverges or is refused."""
        key = self.cache_key(kernel_params)
        if self._raw is not None and key in self._raw:
            self.n_raw_reused += 1
            return self._raw[key]
        t0 = time.perf_counter()
        try:
            raw = run_simulation(self.config_for(kernel_params), self.n_samples)
        except (SimulationDiverged, ConfigError):
            raw = None
        self.sim_time_s += time.perf_counter() - t0
        self._store_raw(key, raw)
        return raw

    def _evaluate(self, params: dict, keep_signal: bool = False, raw: Any = False) -> Evaluation:
        t0 = time.perf_counter()
        kernel = _kernel_part(params)
        try:
            cfg = self.config_for(params)
            if len(kernel) == len(params):
                xs = run_simulation(cfg, self.n_samples)  # no output-side effect: one simulation, as before
            else:
                if raw is False:
                    raw = self.raw_signal(kernel)
                else:
                    self.n_raw_reused += 1
                if raw is None:
                    raise SimulationDiverged("the bearing simulation diverged")
                xs = MeasurementChain(cfg).process(raw, float(cfg["speed_rpm"]) / 60.0)
                if not np.all(np.isfinite(xs)):
                    raise SimulationDiverged("the output-side effect is unstable")
        except (SimulationDiverged, ConfigError):
            self.n_evals += 1
            return Evaluation(
                dict(params), float("inf"), float("inf"), np.full(len(self.meas.names), np.inf), self.meas, float("nan")
            )
        nf = float(params.get("_noise_fraction", self.noise_fraction))
        rs = float(np.std(xs)) or 1e-30
        y = xs + (nf / math.sqrt(max(1.0 - nf * nf, 1e-6))) * rs * self._noise[: xs.size]
        feats = compute_features(y, self.spec, seed=2)
        r = self.residuals(feats)
        chi2 = float(np.sum(r**2))
        gain = float(np.std(self.x)) * math.sqrt(max(1.0 - nf * nf, 1e-6)) / rs
        self.n_evals += 1
        self.sim_time_s += time.perf_counter() - t0
        if self.progress is not None:
            self.progress()
        return Evaluation(
            dict(params), chi2, math.sqrt(chi2 / max(self.n_features, 1)), r, feats, gain, y if keep_signal else None
        )


def _kernel_part(params: dict) -> dict:
    """``params`` without the output-side effects' parameters (those of :data:`CHAIN_EFFECTS`)."""
    return {k: v for k, v in params.items() if not is_chain_param(k)}


def _evaluate_task(task: tuple) -> tuple[Evaluation, int, float]:
    """Worker side of :meth:`Problem.evaluate_many`: ``(problem copy, params, keep_signal, raw)`` ->
    ``(evaluation, simulations run, simulation seconds)`` (``raw``: the bearing simulation of an output-side
    point, ``False`` when there is none to reuse)."""
    problem, params, keep_signal, raw = task
    problem.n_evals, problem.sim_time_s = 0, 0.0
    ev = problem._evaluate(params, keep_signal, raw)
    return ev, problem.n_evals, problem.sim_time_s


def _raw_task(task: tuple) -> np.ndarray | None:
    """Worker side of the output-side points' bearing simulations (:meth:`Problem.evaluate_many`)."""
    problem, kernel_params = task
    return problem.raw_signal(kernel_params)


# -------------------------------------------------------------------- fitting one candidate
@dataclass
class Fit:
    effect: str
    params: dict
    evaluation: Evaluation
    k: int
    bic: float
    uncertainty: dict = field(default_factory=dict)
    n_evals: int = 0
    nuisance: dict = field(default_factory=dict)  # nuisances refitted jointly (load_n)
    prior: dict = field(default_factory=dict)  # parameters of earlier effects refitted jointly
    prior_uncertainty: dict = field(default_factory=dict)


def _params_of(effect: str, u: np.ndarray, names: list, fs: float, fixed: dict, cutoff: float = 0.4) -> dict:
    out = dict(fixed)
    for name, ui in zip(names, u, strict=False):
        out[f"effects.{effect}.{name}"] = from_unit(effect, name, ui, fs, cutoff)
    return out


def grid_for(effect: str) -> list:
    """The coarse screening grid of ``effect`` in the unit box of :func:`searched_params` (output-side effects:
    each point is a filter on one cached simulation, about half a simulated point's cost)."""
    if effect == "housing_resonance":
        return [(a, b) for a in np.linspace(0.04, 0.96, 9) for b in (0.2, 0.5, 0.8)]
    if effect == "waviness":
        return []  # handled by fit_waviness
    if effect == "transfer_path":  # one mode: frequency x damping ratio x modal gain
        return [(a, b, c) for a in np.linspace(0.04, 0.96, 8) for b in (0.2, 0.5, 0.8) for c in (0.3, 0.5, 0.7)]
    if effect == "acquisition":  # high-pass corner x anti-alias corner
        return [(a, b) for a in (0.15, 0.5, 0.85) for b in (0.2, 0.6, 0.95)]
    if effect == "background":  # broadband RMS x (lower, upper corner)
        return [(a, b, c) for a in (0.2, 0.4, 0.6, 0.8) for b, c in ((0.15, 0.9), (0.6, 0.9), (0.15, 0.45))]
    if effect == "machine_lines":  # 2x line-frequency amplitude (-80 to 0 dB) x the other harmonics re it
        return [(a, b) for a in np.linspace(0.04, 0.96, 7) for b in (0.25, 0.5, 0.75, 1.0)]
    return [(a,) for a in np.linspace(0.04, 0.96, 7)]


LOAD_RANGE_N = (30.0, 4900.0)


def _load_to_unit(L: float, load_range: tuple = LOAD_RANGE_N) -> float:
    a, b = (math.log(v) for v in load_range)
    return (math.log(L) - a) / (b - a)


def _load_from_unit(u: float, load_range: tuple = LOAD_RANGE_N) -> float:
    a, b = (math.log(v) for v in load_range)
    return float(math.exp(a + min(max(float(u), 0.0), 1.0) * (b - a)))


def fit_candidate(
    problem: Problem, effect: str, fixed: dict, refine_evals: int = 14, free_load: bool = False, free_prior: tuple = ()
) -> Fit:
    """Fit ``effect``'s parameters (others in ``fixed`` held) by grid + bounded Nelder-Mead in unit space.

    ``free_load``: the load is a fitted nuisance (unknown for the measured record); the grid is screened at
    the load in ``fixed`` and the Nelder-Mead refine moves the (log) load jointly with the effect's
    parameters, so that an effect which only fits at another load (e.g. a resonance whose band the
    baseline's load-fitted housing mode was covering) is not blocked by a load frozen on the baseline.
    ``free_prior``: ``(effect, parameter)`` pairs of effects accepted before (their values in ``fixed``), moved
    by the refine in the same way: a first effect fitted alone has absorbed part of what the second one does
    (a resonance fitted 290 Hz high and too lightly damped where the grease damping is 4.5 x nominal), and
    held there it can hide the second effect's evidence. Their refitted values are returned in
    ``Fit.prior``."""
    fs, cutoff = problem.spec.fs, problem.spec.cutoff
    if effect == "waviness":
        return fit_waviness(problem, fixed, refine_evals)
    names, prior, free_load, params, grid = _candidate_space(
        problem, effect, fixed, refine_evals, free_load, free_prior
    )
    nd = len(names)
    npr = len(prior)

    f, cache = _unit_objective(problem, params)

    problem.evaluate_many([params(_unit_point(g)) for g in grid])
    vals = [f(np.array(g)) for g in grid]
    u0 = np.array(grid[int(np.argmin(vals))], float)
    step = 0.5 / (len(np.unique([g[0] for g in grid])) - 1)
    steps = np.full(len(u0), step)
    steps[nd : nd + npr] = 0.05  # the prior effect is close to its fit: a small step
    if free_load:
        steps[-1] = 0.15
    simplex = [u0] + [
        np.clip(u0 + np.where(u0 > 0.5, -st, st) * e, 0, 1) if i >= nd else np.clip(u0 + st * e, 0, 1)
        for i, (st, e) in enumerate(zip(steps, np.eye(len(u0)), strict=False))
    ]
    extra = (12 if free_load else 0) + 12 * npr
    if refine_evals > 0:
        _prefetch_simplex(problem, params, simplex, refine_evals * nd + extra)
        minimize(
            f,
            u0,
            method="Nelder-Mead",
            bounds=[(0, 1)] * len(u0),
            options={
                "maxfev": refine_evals * nd + extra,
                "initial_simplex": np.array(simplex),
                "xatol": 1e-3,
                "fatol": 0.5,
            },
        )
        # one restart from the best point with a simplex a quarter the size: the chi2 valley of a sharp
        # resonance is narrow in frequency and a first simplex collapses on its wall (measured: 3032 Hz,
        # zeta 0.055, chi2 69 against 8 at the truth 3027 Hz, 0.045)
        u1 = np.array(min(cache, key=lambda k: cache[k].chi2), float)
        simplex = [u1] + [
            np.clip(u1 + np.where(u1 > 0.5, -0.25, 0.25) * st * e, 0, 1)
            for st, e in zip(steps, np.eye(len(u1)), strict=False)
        ]
        _prefetch_simplex(problem, params, simplex, refine_evals // 2 * nd + extra // 2)
        minimize(
            f,
            u1,
            method="Nelder-Mead",
            bounds=[(0, 1)] * len(u1),
            options={
                "maxfev": refine_evals // 2 * nd + extra // 2,
                "initial_simplex": np.array(simplex),
                "xatol": 1e-4,
                "fatol": 0.5,
            },
        )
    best_key = min(cache, key=lambda k: cache[k].chi2)
    ev = cache[best_key]
    disp = max(1.0, ev.chi2 / max(problem.n_features - nd, 1))
    cat = catalogue_of(effect)
    unc = _uncertainty([(cat, name) for name in names] + prior, cache, ev, fs, cutoff, delta=disp)
    nuis = {"load_n": ev.params["load_n"]} if free_load else {}
    prior_values = {f"effects.{e}.{q}": ev.params[f"effects.{e}.{q}"] for e, q in prior}
    own = {f"effects.{cat}.{q}" for q in names} | set(held_params(effect, fixed))
    return Fit(
        cat,
        {k: v for k, v in ev.params.items() if k in own},
        ev,
        len(names),
        0.0,
        {k: v for k, v in unc.items() if k in own},
        len(cache),
        nuis,
        prior_values,
        {k: unc[k] for k in prior_values},
    )


def _candidate_space(
    problem: Problem, effect: str, fixed: dict, refine_evals: int, free_load: bool, free_prior: tuple
) -> tuple[list, list, bool, Callable[[np.ndarray], dict], list]:
    """The unit-box search space of :func:`fit_candidate` (not waviness): ``(names, prior, free_load,
    params_of(u), coarse grid)``; the grid points carry the current prior effects' and load's coordinates."""
    fs, cutoff = problem.spec.fs, problem.spec.cutoff
    names = searched_params(effect, fixed)
    held = held_params(effect, fixed)
    free_load = free_load and "load_n" in fixed
    nd = len(names)
    prior = [(e, q) for e, q in free_prior if f"effects.{e}.{q}" in fixed] if refine_evals > 0 else []
    npr = len(prior)
    lr = problem.load_range

    def params(u):
        out = _params_of(catalogue_of(effect), u[:nd], names, fs, {**fixed, **held}, cutoff)
        for (e, q), ui in zip(prior, u[nd : nd + npr], strict=False):
            out[f"effects.{e}.{q}"] = from_unit(e, q, ui, fs, cutoff)
        if free_load and len(u) > nd + npr:
            out["load_n"] = _load_from_unit(u[nd + npr], lr)
        return out

    tail = tuple(to_unit(e, q, float(fixed[f"effects.{e}.{q}"]), fs, cutoff) for e, q in prior)
    if free_load:
        tail += (_load_to_unit(float(fixed["load_n"]), lr),)
    grid = [tuple(g) + tail for g in grid_for(effect)]
    return names, prior, free_load, params, grid


def _unit_point(u) -> np.ndarray:
    """A point of the unit box as :func:`_unit_objective` sees it (clipped)."""
    return np.clip(np.asarray(u, float), 0.0, 1.0)


def _prefetch_simplex(problem: Problem, params_of: Callable[[np.ndarray], dict], simplex, maxfev: int) -> None:
    """Evaluate a Nelder-Mead's initial simplex as one batch (its first ``maxfev`` vertices: those the
    optimizer evaluates first, in any case, before it moves)."""
    if problem.parallel:
        problem.evaluate_many([params_of(_unit_point(v)) for v in list(simplex)[: max(int(maxfev), 0)]])


def screening_points(problem: Problem, effect: str, fixed: dict) -> list:
    """The parameter sets a screening of ``effect`` (``fit_candidate(refine_evals=0)``) evaluates first, all
    known in advance: the coarse grid (waviness: every order at the two screening amplitudes)."""
    if effect == "waviness":
        orders = _waviness_orders()
        return [_waviness_params(fixed, o, ua, problem.spec.fs) for o in orders for ua in WAVINESS_SCREEN_U]
    _, _, _, params, grid = _candidate_space(problem, effect, fixed, 0, False, ())
    return [params(_unit_point(g)) for g in grid]


def _fit_task(task: tuple) -> tuple[Fit, dict, int, float]:
    """Worker side of the parallel refines: ``(problem copy, effect, fixed, keyword arguments)`` ->
    ``(fit, new cache entries, simulations run, simulation seconds)``."""
    problem, effect, fixed, kwargs = task
    before = set(problem._cache)
    fit = fit_candidate(problem, effect, fixed, **kwargs)
    new = {k: v for k, v in problem._cache.items() if k not in before}
    return fit, new, problem.n_evals, problem.sim_time_s


def _cache_of(problem: Problem, effect: str) -> dict:
    """The cached evaluations with ``effect``'s parameters set (those a refine of ``effect`` can reuse)."""
    tag = f"effects.{catalogue_of(effect)}."
    return {k: v for k, v in (problem._cache or {}).items() if any(str(n).startswith(tag) for n, _ in k)}


def _unit_objective(problem: Problem, params_of: Callable[[np.ndarray], dict]):
    """chi2 as a function of a point ``u`` of the unit box (clipped to it), each point simulated once.
    Returns ``(f, visited)``, ``visited`` mapping the rounded points to their evaluations."""
    visited: dict = {}

    def f(u):
        u = np.clip(np.asarray(u, float), 0.0, 1.0)
        key = tuple(np.round(u, 6))
        if key not in visited:
            visited[key] = problem.evaluate(params_of(u))
        return visited[key].chi2

    return f, visited


def _uncertainty(
    params: list, visited: dict, best: Evaluation, fs: float, cutoff: float = 0.4, delta: float = 1.0
) -> dict:
    """Range of each ``(effect, parameter)`` in ``params`` (the first coordinates of the unit-box points in
    ``visited``, in that order) over the visited points with chi2 <= min + delta, widened to hold the estimate
    in ``best`` (1 sigma profile, from the points the search visited; a coarse but honest bracket). ``delta`` is
    the dispersion ``max(1, chi2_min / (n - k))``: when the residual is larger than its stated uncertainty (a
    model that does not fit exactly, as on real data) the chi2 scale is inflated accordingly (quasi-likelihood)."""
    out = {}
    ok = [k for k, e in visited.items() if e.chi2 <= best.chi2 + delta]
    for i, (effect, name) in enumerate(params):
        key = f"effects.{effect}.{name}"
        lo = from_unit(effect, name, min(k[i] for k in ok), fs, cutoff)
        hi = from_unit(effect, name, max(k[i] for k in ok), fs, cutoff)
        out[key] = [min(lo, best.params[key]), max(hi, best.params[key])]
    return out


WAVINESS_SCREEN_U = (0.25, 0.75)  # the two unit amplitudes every waviness order is screened at


def _waviness_orders() -> list:
    order_p = next(p for p in EFFECTS_BY_NAME["waviness"].params if p.name == "order")
    return list(range(int(order_p.low), int(order_p.high) + 1))


def _waviness_params(fixed: dict, order: int, ua: float, fs: float) -> dict:
    """``fixed`` plus waviness of ``order`` at unit amplitude ``ua`` (rounded to 4 digits, clipped)."""
    params = dict(fixed)
    params["effects.waviness.order"] = order
    u = round(float(np.clip(ua, 0, 1)), 4)
    params["effects.waviness.amplitude_um"] = from_unit("waviness", "amplitude_um", u, fs)
    return params


def fit_waviness(problem: Problem, fixed: dict, refine_evals: int) -> Fit:
    """Fit the waviness order (integer) and amplitude.

    The order is identified by the lines: inner-race waviness of order ``n`` puts lines at
    ``|q Z f_c - n f_shaft|`` (``q`` integer: ``q Z`` times the inner race's speed relative to the cage, with
    shaft-rate sidebands), so an order either has lines at the measured ``line@`` frequencies or it has not,
    whatever its amplitude. The line levels grow smoothly with the amplitude while the ring-down features jump
    with it (chi2 3.8 at the truth, 976 at 10 % less amplitude, measured), so every order is screened at two
    amplitudes, each order's line-only chi2 is profiled over the amplitude (line levels interpolated linearly
    in log amplitude between the two), and the best orders' amplitudes are first set by the line-only chi2
    (bounded Brent) before the whole chi2 decides. The best orders by the whole chi2 at the screening
    amplitudes stay candidates too (a weak waviness whose lines are near the floor)."""
    fs = problem.spec.fs
    orders = _waviness_orders()
    cache: dict = {}
    lines = _line_indices(problem)

    def evaluation(order, ua):
        key = (order, round(float(np.clip(ua, 0, 1)), 4))
        if key not in cache:
            cache[key] = problem.evaluate(_waviness_params(fixed, order, ua, fs))
        return cache[key]

    def ev(order, ua):
        return evaluation(order, ua).chi2

    def line_chi2(order, ua):
        return float(np.sum(evaluation(order, ua).residuals[lines] ** 2))

    # every order at a weak and a strong amplitude: at one amplitude only, a weak waviness of order n can
    # lose to a lower order whose overshooting lines happen to sit closer (order 3 for 6)
    u_lo, u_hi = WAVINESS_SCREEN_U
    problem.evaluate_many([_waviness_params(fixed, o, ua, fs) for o in orders for ua in (u_lo, u_hi)])
    scores = {o: min(ev(o, u_lo), ev(o, u_hi)) for o in orders}
    best_orders = sorted(scores, key=scores.get)[:2]
    problem.evaluate_many([_waviness_params(fixed, o, ua, fs) for o in best_orders for ua in (0.05, 0.5, 0.95)])
    for o in best_orders:
        for ua in (0.05, 0.5, 0.95):
            ev(o, ua)
    if lines.size:
        profiled = {
            o: _profiled_line_chi2(problem, lines, evaluation(o, u_lo), evaluation(o, u_hi), u_lo, u_hi) for o in orders
        }
        for o in sorted(profiled, key=lambda o: profiled[o][0])[:2]:
            u_star = profiled[o][1]
            minimize_scalar(
                lambda u: line_chi2(o, u),  # noqa: B023 (called here, within this iteration)
                bounds=(max(0.0, u_star - 0.2), min(1.0, u_star + 0.2)),
                method="bounded",
                options={"maxiter": 6, "xatol": 0.01},
            )
    o_best, ua_best = min(cache, key=lambda k: cache[k].chi2)
    if refine_evals > 0:
        minimize(
            lambda u: ev(o_best, u[0]),
            [ua_best],
            method="Nelder-Mead",
            bounds=[(0, 1)],
            options={
                "maxfev": max(4, refine_evals // 2),
                "initial_simplex": np.array([[ua_best], [min(ua_best + 0.1, 1.0)]]),
                "xatol": 1e-3,
            },
        )
    key = min(cache, key=lambda k: cache[k].chi2)
    e = cache[key]
    ok = [k for k in cache if k[0] == key[0] and cache[k].chi2 <= e.chi2 + 1.0]
    unc = {
        "effects.waviness.order": [key[0], key[0]],
        "effects.waviness.amplitude_um": [
            from_unit("waviness", "amplitude_um", min(k[1] for k in ok), fs),
            from_unit("waviness", "amplitude_um", max(k[1] for k in ok), fs),
        ],
    }
    return Fit(
        "waviness", {k: v for k, v in e.params.items() if k.startswith("effects.waviness.")}, e, 2, 0.0, unc, len(cache)
    )


def _line_indices(problem: Problem) -> np.ndarray:
    """Indices of the line features (``line_*``, ``line@F``) the measured record has."""
    return np.array(
        [i for i, n in enumerate(problem.meas.names) if n.startswith("line") and np.isfinite(problem.meas.values[i])],
        int,
    )


def _profiled_line_chi2(
    problem: Problem, lines: np.ndarray, ev_a: Evaluation, ev_b: Evaluation, u_a: float, u_b: float, n_grid: int = 41
) -> tuple[float, float]:
    """Lowest line-only chi2 over the unit amplitude ``u`` in [0, 1], and where, with the simulated line
    levels (dB) interpolated linearly in ``u`` (log amplitude) between the evaluations at ``u_a`` and ``u_b``."""
    m = problem.meas.values[lines]
    a, b = ev_a.features.values[lines], ev_b.features.values[lines]
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
        return float("inf"), 0.5
    sim_var = 0.5 * (np.nan_to_num(ev_a.features.std) ** 2 + np.nan_to_num(ev_b.features.std) ** 2)
    sd = problem.feature_sigma(np.sqrt(sim_var))[lines]
    us = np.linspace(0.0, 1.0, n_grid)
    s = a + (b - a) * ((us - u_a) / (u_b - u_a))[:, None]
    chi2 = np.sum(soft((m - s) / sd) ** 2, axis=1)
    j = int(np.argmin(chi2))
    return float(chi2[j]), float(us[j])


def acquisition_plausible(problem: Problem, baseline: Evaluation) -> bool:
    """The acquisition's filters leave a roll-off: only worth screening when the measurement has clearly less
    power than the model in the lowest band (a sensor high-pass) or in the top band below the cut-off (an
    anti-alias corner lower than the conditions' ``solver.antialias_cutoff``): residual below -3."""
    bands = [i for i, n in enumerate(problem.meas.names) if n.startswith("band[")]
    if not bands:
        return False
    ends = [bands[0], bands[-1]]
    r = baseline.residuals[ends]
    return bool(np.any(np.isfinite(r) & (r < -3.0)))


def waviness_plausible(problem: Problem, baseline: Evaluation) -> bool:
    """Waviness leaves deterministic lines: only worth screening when a measured line is unexplained."""
    idx = [i for i, n in enumerate(problem.meas.names) if n.startswith("line@")]
    return bool(idx) and float(np.max(np.abs(baseline.residuals[idx]))) > 3.0


# -------------------------------------------------------------------- forward selection
@dataclass
class Step:
    fit: Fit
    before: Evaluation
    delta_bic: float
    runner_up: str | None
    runner_up_delta_bic: float | None
    candidates: dict
    jointly_refitted: bool = False  # parameters refitted together with the later effects


@dataclass
class Path:
    """One sequence of accepted effects (a branch of the beam search)."""

    fixed: dict
    steps: list
    k: int
    current: Evaluation
    table: dict = field(default_factory=dict)  # the screening that ended it (or accepted its last effect)
    done: bool = False
    qbic: float = float("nan")
    refitted: int = 0  # the number of steps at the last joint refit (0: none)

    @property
    def effects(self) -> list:
        return [s.fit.effect for s in self.steps]


def _own(fit: Fit) -> Fit:
    """A copy of ``fit`` whose parameter dictionaries can be changed without touching the original."""
    return replace(
        fit,
        params=dict(fit.params),
        uncertainty={k: list(v) for k, v in fit.uncertainty.items()},
        nuisance=dict(fit.nuisance),
        prior=dict(fit.prior),
        prior_uncertainty={k: list(v) for k, v in fit.prior_uncertainty.items()},
    )


def continuous_params(effects, fixed: dict | None = None) -> list:
    """``(effect, parameter)`` of every fitted non-integer parameter of ``effects`` (the waviness order stays
    put; the transfer path's modes so far and the background's broadband part, by ``fixed``), each once."""
    out: list = []
    for e in effects:
        for q in fitted_params_of(e, fixed or {}):
            if (e, q) not in out:
                out.append((e, q))
    return out


def screen_candidates(
    problem: Problem,
    path: Path,
    candidates,
    refine_top: int,
    refine_evals: int,
    free_load: bool,
    log: Callable[[str], None],
) -> dict:
    """1) screen every candidate not yet in ``path`` on its coarse grid; 2) refine the ``refine_top`` best;
    3) score with the quasi-likelihood BIC: chi2 divided by the dispersion c = max(1, chi2_fit / (n - k)) of
    the larger model, so that a residual the model cannot explain does not pass for evidence."""
    n = problem.n_features
    pen = math.log(n)
    table: dict = {}
    screened = {}
    todo = []
    for eff in candidates:
        if not candidate_available(eff, path.effects, path.fixed):
            continue
        if eff == "waviness" and not waviness_plausible(problem, path.current):
            table[eff] = {"skipped": "no unexplained tonal line in the measurement"}
            continue
        if eff == "acquisition" and not acquisition_plausible(problem, path.current):
            table[eff] = {"skipped": "no roll-off at the band edges in the measurement"}
            continue
        if eff == "machine_lines" and not problem.mains_lines_hz:
            table[eff] = {"skipped": "no line at the mains harmonics in the measurement"}
            continue
        todo.append(eff)
    # every candidate's coarse grid in one batch (parallel with an executor), then the screenings find them
    problem.evaluate_many([p for eff in todo for p in screening_points(problem, eff, path.fixed)])
    for eff in todo:
        screened[eff] = fit_candidate(problem, eff, path.fixed, refine_evals=0)
    top = sorted(screened, key=lambda e: screened[e].evaluation.chi2)[:refine_top]
    kwargs = {
        "refine_evals": refine_evals,
        "free_load": free_load,
        "free_prior": continuous_params(path.effects, path.fixed),
    }
    if problem.parallel and len(top) > 1:
        # the refine grids (the coarse grid at the prior effects' and the load's current values) in one
        # batch, then one refine per worker, each with the evaluations of its effect found so far
        grids = []
        for eff in top:
            if eff != "waviness":
                _, _, _, params, grid = _candidate_space(problem, eff, path.fixed, **kwargs)
                grids += [params(_unit_point(g)) for g in grid]
        problem.evaluate_many(grids)
        tasks = [(problem.worker_copy(_cache_of(problem, eff)), eff, path.fixed, kwargs) for eff in top]
        for eff, (fit, new, n_ev, dt) in zip(top, problem.executor.map(_fit_task, tasks), strict=True):
            problem.merge(new, n_ev, dt)
            problem.n_side_by_side += n_ev
            screened[eff] = fit
    else:
        for eff in top:
            screened[eff] = fit_candidate(problem, eff, path.fixed, **kwargs)
    for eff, fit in screened.items():
        k_new = path.k + fit.k
        c_hat = max(1.0, fit.evaluation.chi2 / max(n - k_new, 1))
        fit.bic = fit.evaluation.chi2 / c_hat + k_new * pen
        d = (path.current.chi2 / c_hat + path.k * pen) - fit.bic
        table[eff] = {
            "delta_bic": d,
            "dispersion": c_hat,
            "gap_after": fit.evaluation.gap,
            "parameters": fit.params,
            "uncertainty": fit.uncertainty,
            "n_evals": fit.n_evals,
            "refined": eff in top,
            "fit": fit,
        }
        log(f"  {eff:18s} dQBIC={d:10.1f} c={c_hat:6.2f} gap={fit.evaluation.gap:8.2f} {fmt_params(fit.params)}")
    return table


def refit_jointly(problem: Problem, path: Path, free_load: bool, max_evals: int = 20) -> None:
    """Refit every continuous parameter of the accepted effects (and the load, when it is a nuisance) together,
    by a bounded Nelder-Mead from the greedy solution: a last polish of the whole set with a small simplex (the
    refine that added the last effect started from its coarse grid with a budget of its own). Integer
    parameters (waviness order) stay. Updates the steps' parameters, uncertainty ranges and final evaluation."""
    fs, cutoff = problem.spec.fs, problem.spec.cutoff
    names = continuous_params(path.effects, path.fixed)
    use_load = free_load and "load_n" in path.fixed
    lr = problem.load_range
    u0 = [to_unit(e, q, float(path.fixed[f"effects.{e}.{q}"]), fs, cutoff) for e, q in names]
    if use_load:
        u0.append(_load_to_unit(float(path.fixed["load_n"]), lr))
    u0 = np.clip(np.array(u0, float), 0.0, 1.0)

    def params(u):
        out = dict(path.fixed)
        for (e, q), ui in zip(names, u, strict=False):
            out[f"effects.{e}.{q}"] = from_unit(e, q, ui, fs, cutoff)
        if use_load:
            out["load_n"] = _load_from_unit(u[-1], lr)
        return out

    f, visited = _unit_objective(problem, params)
    f(u0)
    # a small simplex: the greedy solution is close; steps towards the interior of the unit box
    simplex = [u0] + [np.clip(u0 + np.where(u0 > 0.5, -0.06, 0.06) * e, 0, 1) for e in np.eye(len(u0))]
    _prefetch_simplex(problem, params, simplex, max_evals)
    minimize(
        f,
        u0,
        method="Nelder-Mead",
        bounds=[(0, 1)] * len(u0),
        options={"maxfev": max_evals, "initial_simplex": np.array(simplex), "xatol": 1e-3, "fatol": 0.5},
    )
    best = min(visited, key=lambda k: visited[k].chi2)
    if visited[best].chi2 >= path.current.chi2:
        return
    ev = problem.evaluate(params(np.array(best)), keep_signal=True)
    disp = max(1.0, ev.chi2 / max(problem.n_features - path.k, 1))
    unc = _uncertainty(names, visited, ev, fs, cutoff, delta=disp)
    new = ev.params
    for s in path.steps:
        for key in unc:
            if key in s.fit.params:
                s.fit.params[key] = new[key]
                s.fit.uncertainty[key] = unc[key]
        s.jointly_refitted = True
    if use_load:
        path.steps[-1].fit.nuisance["load_n"] = new["load_n"]
    path.fixed = new
    path.steps[-1].fit.evaluation = ev
    path.current = ev


def select_effects(
    problem: Problem,
    fixed: dict | None = None,
    max_effects: int = 2,
    min_delta_bic: float = 10.0,
    candidates=CANDIDATES,
    refine_top: int = 2,
    refine_evals: int = 24,
    log: Callable[[str], None] | None = None,
    free_load: bool = False,
    beam: int = 2,
    beam_ratio: float = 0.5,
    joint_evals: int = 20,
) -> tuple[Evaluation, list, dict, list]:
    """Forward selection with a small beam: at the first step every candidate that passes the evidence
    threshold with at least ``beam_ratio`` of the best one's evidence (at most ``beam``) starts a branch, so
    that an effect which explains the baseline's residual slightly better on its own (a waviness mimicking a
    clearance's lines) does not block the pair that explains it together. Later steps are greedy, with the
    earlier effects' continuous parameters free in the new candidate's refine (``fit_candidate(free_prior=)``).
    A branch with two or more effects ends with a joint refit of all of them (``refit_jointly``). The branches
    are compared by the quasi-likelihood BIC with one dispersion, that of the best-fitting branch, and the
    lowest wins.

    Returns (baseline evaluation, accepted steps of the winner, its last screening table, every branch as
    ``{"effects", "gap", "qbic", "chosen"}``, best first)."""
    log = log or (lambda s: None)
    n = problem.n_features
    pen = math.log(n)
    base_ev = problem.evaluate(dict(fixed or {}), keep_signal=True)
    paths = [Path(dict(fixed or {}), [], 0, base_ev)]
    for depth in range(max_effects):
        grown = []
        for path in paths:
            if path.done:
                grown.append(path)
                continue
            if len(path.steps) >= 2 and joint_evals > 0 and path.refitted != len(path.steps):
                # a third effect is judged against the pair refitted jointly, not against the greedy pair (whose
                # second effect, fitted with the first nearly held, can leave a residual a third one mops up)
                before = path.current.gap
                n_par = len(continuous_params(path.effects, path.fixed)) + int(free_load)
                for _ in range(3):  # restarted from its own result while it still gains (a narrow valley)
                    chi2_0 = path.current.chi2
                    refit_jointly(problem, path, free_load, max(joint_evals, 25 * n_par))
                    if path.current.chi2 > 0.9 * chi2_0:
                        break
                path.refitted = len(path.steps)
                log(f"joint refit of {' + '.join(path.effects)}: gap {before:.2f} -> {path.current.gap:.2f}")
            if path.steps:
                log(f"after {' + '.join(path.effects)}:")
            table = screen_candidates(problem, path, candidates, refine_top, refine_evals, free_load, log)
            scored = {e: t for e, t in table.items() if "delta_bic" in t}
            order = sorted(scored, key=lambda e: -scored[e]["delta_bic"])
            passing = [e for e in order if scored[e]["delta_bic"] >= min_delta_bic]
            if not passing:
                path.table, path.done = table, True
                grown.append(path)
                continue
            width = beam if depth == 0 else 1
            best_d = scored[passing[0]]["delta_bic"]
            branches = [e for e in passing[:width] if scored[e]["delta_bic"] >= beam_ratio * best_d]
            for eff in branches:
                fit = _own(scored[eff]["fit"])  # branches share nothing mutable
                fixed_new = {**path.fixed, **fit.prior, **fit.params, **fit.nuisance}
                ev = problem.evaluate(fixed_new, keep_signal=True)
                fit.evaluation = ev
                others = [e for e in order if e != eff]
                runner = others[0] if others else None
                step = Step(
                    fit,
                    path.current,
                    scored[eff]["delta_bic"],
                    runner,
                    scored[runner]["delta_bic"] if runner else None,
                    {e: {k: v for k, v in t.items() if k != "fit"} for e, t in table.items()},
                )
                steps = [replace(s, fit=_own(s.fit)) for s in path.steps] + [step]
                for s in steps[:-1]:  # earlier effects moved in this step's refine
                    moved = {k: v for k, v in fit.prior.items() if k in s.fit.params}
                    if moved:
                        s.fit.params.update(moved)
                        s.fit.uncertainty.update({k: fit.prior_uncertainty[k] for k in moved})
                        s.jointly_refitted = True
                grown.append(Path(fixed_new, steps, path.k + fit.k, ev, table))
                log(
                    f"accepted {eff} (dQBIC {scored[eff]['delta_bic']:.1f}); gap {path.current.gap:.2f} -> "
                    f"{ev.gap:.2f}" + (" [branch]" if len(branches) > 1 else "")
                )
        paths = grown
        if all(p.done for p in paths):
            break
    # the same set of effects reached in two orders: keep the better fit
    unique: dict = {}
    for p in paths:
        key = tuple(sorted(step_name(s.fit) for s in p.steps))
        if key not in unique or p.current.chi2 < unique[key].current.chi2:
            unique[key] = p
    paths = list(unique.values())
    for p in paths:
        if len(p.steps) >= 2 and joint_evals > 0 and p.refitted != len(p.steps):
            before = p.current.gap
            refit_jointly(problem, p, free_load, joint_evals)
            log(f"joint refit of {' + '.join(p.effects)}: gap {before:.2f} -> {p.current.gap:.2f}")
    ref = min(paths, key=lambda p: p.current.chi2)
    c = max(1.0, ref.current.chi2 / max(n - ref.k, 1))
    for p in paths:
        p.qbic = p.current.chi2 / c + p.k * pen
    paths.sort(key=lambda p: p.qbic)
    winner = paths[0]
    if len(paths) > 1:
        log(
            "branches: "
            + "; ".join(f"{' + '.join(p.effects) or 'none'} QBIC {p.qbic:.1f} gap {p.current.gap:.2f}" for p in paths)
        )
    branches = [{"effects": p.effects, "gap": p.current.gap, "qbic": p.qbic, "chosen": p is winner} for p in paths]
    return base_ev, winner.steps, winner.table, branches


def step_name(fit: Fit) -> str:
    """The search candidate that made ``fit``: its effect, or ``machine_lines`` for the background's lines."""
    if fit.effect == "background" and "effects.background.mains_amplitude" in fit.uncertainty:
        return "machine_lines"
    return fit.effect


def fmt_params(params: dict) -> str:
    return ", ".join(f"{k.split('.')[-1]}={v:.4g}" for k, v in params.items())


NOISE_GRID = (0.0, 0.1, 0.2, 0.35, 0.5)


def fit_load(
    problem: Problem, loads=(50.0, 150.0, 400.0, 1000.0, 2500.0), fixed: dict | None = None
) -> tuple[float, Evaluation]:
    """Load as a nuisance (unknown for the measured record): the best of a log grid, refined by a parabola.

    When the record has no clean band above its anti-alias cut-off (``problem.noise_observable`` false: a
    cut-off close to Nyquist, as in CWRU's acquisition) the broadband noise level (sensor noise plus
    whatever broadband background the bearing model does not simulate, as a fraction of the RMS) cannot
    be read off the spectrum; it is then fitted jointly with the load on the grid ``NOISE_GRID`` and fixed
    in ``problem`` (``problem.noise_fraction``) for the rest of the run.

    With a load range of the rig's own (``problem.load_range`` other than :data:`LOAD_RANGE_N`: the conditions'
    ``load_n`` +- ``load_tolerance_n``) the grid is 5 loads evenly spaced in log over that range instead."""
    fixed = dict(fixed or {})
    if tuple(problem.load_range) != LOAD_RANGE_N:
        loads = tuple(float(v) for v in np.geomspace(problem.load_range[0], problem.load_range[1], 5))
    if not problem.noise_observable:
        problem.evaluate_many([{**fixed, "load_n": L, "_noise_fraction": nf} for L in loads for nf in NOISE_GRID])
        evs = {
            (L, nf): problem.evaluate({**fixed, "load_n": L, "_noise_fraction": nf}) for L in loads for nf in NOISE_GRID
        }
        (_, nf_best) = min(evs, key=lambda k: evs[k].chi2)
        # refine the noise level by a parabola in nf at the best load
        L_b = min(evs, key=lambda k: evs[k].chi2)[0]
        j = NOISE_GRID.index(nf_best)
        if 0 < j < len(NOISE_GRID) - 1:
            xs_ = NOISE_GRID[j - 1 : j + 2]
            ys_ = [evs[(L_b, v)].chi2 for v in xs_]
            cpoly = np.polyfit(xs_, ys_, 2)
            if cpoly[0] > 0:
                cand = float(np.clip(-cpoly[1] / (2 * cpoly[0]), xs_[0], xs_[2]))
                if problem.evaluate({**fixed, "load_n": L_b, "_noise_fraction": cand}).chi2 < evs[(L_b, nf_best)].chi2:
                    nf_best = cand
        problem.set_noise_fraction(nf_best)
    problem.evaluate_many([{**fixed, "load_n": L} for L in loads])
    evs = {L: problem.evaluate({**fixed, "load_n": L}) for L in loads}
    best = min(evs, key=lambda L: evs[L].chi2)
    i = list(loads).index(best)
    if 0 < i < len(loads) - 1:
        a, b, c = (evs[loads[j]].chi2 for j in (i - 1, i, i + 1))
        den = a - 2 * b + c
        if den > 0:
            lx = math.log(loads[i]) + 0.5 * (a - c) / den * (math.log(loads[i + 1]) - math.log(loads[i]))
            L = float(math.exp(lx))
            e = problem.evaluate({**fixed, "load_n": L})
            if e.chi2 < evs[best].chi2:
                return L, e
    return best, evs[best]
