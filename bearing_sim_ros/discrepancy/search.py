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
parameter space followed by a bounded Nelder-Mead refine; it is scored by
``BIC = chi2 + k ln n`` and kept only when it lowers the BIC by at least ``min_delta_bic`` (10: "very
strong" evidence on the Kass-Raftery scale) and is the clear winner.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from scipy.optimize import minimize

from bearing_sim_ros.model.config import ConfigError, SimConfig
from bearing_sim_ros.model.effects import EFFECTS_BY_NAME
from bearing_sim_ros.model.geometry import fault_frequencies, get_bearing
from bearing_sim_ros.model.simulator import BearingSimulator, SimulationDiverged

from .features import (FeatureSet, FeatureSpec, compute_features, default_band_edges, estimate_noise_fraction,
                       floor_of, line_floors, line_frequencies)

CANDIDATES = ("housing_resonance", "slip", "unbalance", "clearance", "damping", "waviness")
SOFT = 10.0
CRN_SEED = 12345


def soft(r: np.ndarray) -> np.ndarray:
    return SOFT * np.arcsinh(np.asarray(r) / SOFT)


def search_bounds(effect: str, pname: str, fs: float, cutoff: float = 0.4) -> tuple[float, float]:
    """Catalogue bounds, restricted to what the sampling rate can show (a resonance must lie below the
    acquisition's anti-alias cut-off ``cutoff`` x fs, ``solver.antialias_cutoff``: searched up to
    ``(cutoff - 0.01) fs``)."""
    p = next(q for q in EFFECTS_BY_NAME[effect].params if q.name == pname)
    lo, hi = p.low, p.high
    if effect == "housing_resonance" and pname == "natural_frequency_hz":
        hi = min(hi, (cutoff - 0.01) * fs)
    return lo, hi


def to_unit(effect: str, pname: str, value: float, fs: float, cutoff: float = 0.4) -> float:
    p = next(q for q in EFFECTS_BY_NAME[effect].params if q.name == pname)
    lo, hi = search_bounds(effect, pname, fs, cutoff)
    if p.log_scale:
        return (math.log(value) - math.log(lo)) / (math.log(hi) - math.log(lo))
    return (value - lo) / (hi - lo)


def from_unit(effect: str, pname: str, u: float, fs: float, cutoff: float = 0.4) -> float:
    p = next(q for q in EFFECTS_BY_NAME[effect].params if q.name == pname)
    lo, hi = search_bounds(effect, pname, fs, cutoff)
    u = min(max(float(u), 0.0), 1.0)
    if p.log_scale:
        v = math.exp(math.log(lo) + u * (math.log(hi) - math.log(lo)))
    else:
        v = lo + u * (hi - lo)
    v = min(max(v, lo), hi)  # exp(log(lo)) can round below lo
    return int(round(v)) if p.integer else v


_STEP_RE = re.compile(r"allowed up to ([0-9.eE+-]+) s")


def run_simulation(config: SimConfig, n_samples: int) -> np.ndarray:
    """Simulate ``n_samples``; reduces ``solver.step_s`` when the configuration needs a smaller stable step
    (e.g. a large damping factor)."""
    for _ in range(4):
        try:
            return BearingSimulator(config).advance(n_samples)
        except ConfigError as exc:
            m = _STEP_RE.search(str(exc))
            if not m:
                raise
            config = config.replace({"solver.step_s": 0.9 * float(m.group(1))})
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

    @classmethod
    def build(cls, x: np.ndarray, base: SimConfig, n_segments: int = 8, reference: "Problem | None" = None,
              progress: Callable | None = None) -> "Problem":
        fs = float(base["sample_rate_hz"])
        ff = fault_frequencies(get_bearing(base["bearing"]), base["speed_rpm"] / 60.0)
        cutoff = float(base["solver.antialias_cutoff"])
        lines = line_frequencies(x, fs, ff, n_lines=3, fmax=cutoff * fs, exclude_harmonics=True)
        spec = FeatureSpec(fs=fs, ff=ff, n_segments=n_segments, band_edges_hz=default_band_edges(fs, cutoff),
                           extra_lines_hz=lines, cutoff=cutoff)
        spec.line_floors = line_floors(x, fs, [f0 for _, f0 in spec.line_freqs], n_segments)
        meas = compute_features(x, spec, seed=1)
        nf = estimate_noise_fraction(x, fs, cutoff)
        noise = np.random.default_rng(CRN_SEED + 1).standard_normal(x.size)
        return cls(base=base, x=np.asarray(x, float), spec=spec, meas=meas, noise_fraction=nf,
                   n_samples=x.size, progress=progress, _noise=noise,
                   noise_observable=min(cutoff + 0.05, 0.485) >= cutoff + 0.03)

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

    def residuals(self, feats: FeatureSet) -> np.ndarray:
        m, s = self.meas.values, feats.values
        floors = np.array([floor_of(n) for n in self.meas.names])
        sig = np.sqrt(np.nan_to_num(self.meas.std) ** 2 + np.nan_to_num(feats.std) ** 2 + floors**2)
        r = (m - s) / sig
        # a feature the measurement has but the simulation cannot produce counts as a large residual
        r = np.where(np.isfinite(m) & ~np.isfinite(s), 10.0, r)
        r = np.where(np.isfinite(m), r, 0.0)
        return soft(r)

    @property
    def n_features(self) -> int:
        return int(np.isfinite(self.meas.values).sum())

    def evaluate(self, params: dict, keep_signal: bool = False) -> Evaluation:
        key = tuple(sorted((k, round(v, 10) if isinstance(v, float) else v) for k, v in params.items()))
        if self._cache is None:
            self._cache = {}
        hit = self._cache.get(key)
        if hit is not None and (hit.signal is not None or not keep_signal):
            return hit
        ev = self._evaluate(params, keep_signal)
        self._cache[key] = ev
        return ev

    def _evaluate(self, params: dict, keep_signal: bool = False) -> Evaluation:
        t0 = time.perf_counter()
        cfg = self.config_for(params)
        try:
            xs = run_simulation(cfg, self.n_samples)
        except (SimulationDiverged, ConfigError):
            self.n_evals += 1
            return Evaluation(dict(params), float("inf"), float("inf"), np.full(len(self.meas.names), np.inf),
                              self.meas, float("nan"))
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
        return Evaluation(dict(params), chi2, math.sqrt(chi2 / max(self.n_features, 1)), r, feats, gain,
                          y if keep_signal else None)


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


def _params_of(effect: str, u: np.ndarray, names: list, fs: float, fixed: dict, cutoff: float = 0.4) -> dict:
    out = dict(fixed)
    for name, ui in zip(names, u):
        out[f"effects.{effect}.{name}"] = from_unit(effect, name, ui, fs, cutoff)
    return out


def grid_for(effect: str) -> list:
    if effect == "housing_resonance":
        return [(a, b) for a in np.linspace(0.04, 0.96, 9) for b in (0.2, 0.5, 0.8)]
    if effect == "waviness":
        return []  # handled by fit_waviness
    return [(a,) for a in np.linspace(0.04, 0.96, 7)]


LOAD_RANGE_N = (30.0, 4900.0)


def _load_to_unit(L: float) -> float:
    a, b = (math.log(v) for v in LOAD_RANGE_N)
    return (math.log(L) - a) / (b - a)


def _load_from_unit(u: float) -> float:
    a, b = (math.log(v) for v in LOAD_RANGE_N)
    return float(math.exp(a + min(max(float(u), 0.0), 1.0) * (b - a)))


def fit_candidate(problem: Problem, effect: str, fixed: dict, refine_evals: int = 14,
                  free_load: bool = False) -> Fit:
    """Fit ``effect``'s parameters (others in ``fixed`` held) by grid + bounded Nelder-Mead in unit space.

    ``free_load``: the load is a fitted nuisance (unknown for the measured record); the grid is screened at
    the load in ``fixed`` and the Nelder-Mead refine moves the (log) load jointly with the effect's
    parameters, so that an effect which only fits at another load (e.g. a resonance whose band the
    baseline's load-fitted housing mode was covering) is not blocked by a load frozen on the baseline."""
    fs = problem.spec.fs
    if effect == "waviness":
        return fit_waviness(problem, fixed, refine_evals)
    names = [p.name for p in EFFECTS_BY_NAME[effect].params]
    free_load = free_load and "load_n" in fixed
    cache: dict = {}
    nd = len(names)

    def params(u):
        out = _params_of(effect, u[:nd], names, fs, fixed, problem.spec.cutoff)
        if free_load and len(u) > nd:
            out["load_n"] = _load_from_unit(u[nd])
        return out

    def f(u):
        u = np.clip(np.asarray(u, float), 0.0, 1.0)
        key = tuple(np.round(u, 4))
        if key not in cache:
            cache[key] = problem.evaluate(params(u))
        return cache[key].chi2

    grid = grid_for(effect)
    if free_load:
        ul = _load_to_unit(float(fixed["load_n"]))
        grid = [tuple(g) + (ul,) for g in grid]
    vals = [f(np.array(g)) for g in grid]
    u0 = np.array(grid[int(np.argmin(vals))], float)
    step = 0.5 / (len(np.unique([g[0] for g in grid])) - 1)
    steps = np.full(len(u0), step)
    if free_load:
        steps[-1] = 0.15
    simplex = [u0] + [np.clip(u0 + st * e, 0, 1) for st, e in zip(steps, np.eye(len(u0)))]
    if refine_evals > 0:
        minimize(f, u0, method="Nelder-Mead", bounds=[(0, 1)] * len(u0),
                 options={"maxfev": refine_evals + (12 if free_load else 0), "initial_simplex": np.array(simplex),
                          "xatol": 1e-3, "fatol": 0.5})
    best_key = min(cache, key=lambda k: cache[k].chi2)
    ev = cache[best_key]
    disp = max(1.0, ev.chi2 / max(problem.n_features - nd, 1))
    unc = _uncertainty(effect, names, {k[:nd]: v for k, v in cache.items()}, ev.chi2, fs, problem.spec.cutoff,
                       delta=disp)
    nuis = {"load_n": ev.params["load_n"]} if free_load else {}
    return Fit(effect, {k: v for k, v in ev.params.items() if k.startswith(f"effects.{effect}.")}, ev,
               len(names), 0.0, unc, len(cache), nuis)


def _uncertainty(effect: str, names: list, cache: dict, chi2_min: float, fs: float, cutoff: float = 0.4,
                 delta: float = 1.0) -> dict:
    """Range of each parameter over the evaluated points with chi2 <= min + delta (1 sigma profile, from the
    points the search visited; a coarse but honest bracket). ``delta`` is the dispersion
    ``max(1, chi2_min / (n - k))``: when the residual is larger than its stated uncertainty (a model that
    does not fit exactly, as on real data) the chi2 scale is inflated accordingly (quasi-likelihood)."""
    out = {}
    ok = [k for k, e in cache.items() if e.chi2 <= chi2_min + delta]
    for i, name in enumerate(names):
        us = [k[i] for k in ok]
        lo = from_unit(effect, name, min(us), fs, cutoff)
        hi = from_unit(effect, name, max(us), fs, cutoff)
        out[f"effects.{effect}.{name}"] = [lo, hi]
    return out


def fit_waviness(problem: Problem, fixed: dict, refine_evals: int) -> Fit:
    fs = problem.spec.fs
    pl = [p for p in EFFECTS_BY_NAME["waviness"].params]
    order_p = next(p for p in pl if p.name == "order")
    orders = list(range(int(order_p.low), int(order_p.high) + 1))
    cache: dict = {}

    def ev(order, ua):
        key = (order, round(float(np.clip(ua, 0, 1)), 4))
        if key not in cache:
            params = dict(fixed)
            params["effects.waviness.order"] = order
            params["effects.waviness.amplitude_um"] = from_unit("waviness", "amplitude_um", key[1], fs)
            cache[key] = problem.evaluate(params)
        return cache[key].chi2

    scores = {o: ev(o, 0.5) for o in orders}
    best_orders = sorted(scores, key=scores.get)[:2]
    for o in best_orders:
        for ua in (0.1, 0.3, 0.7, 0.9):
            ev(o, ua)
    o_best, ua_best = min(cache, key=lambda k: cache[k].chi2)
    if refine_evals > 0:
        minimize(lambda u: ev(o_best, u[0]), [ua_best], method="Nelder-Mead", bounds=[(0, 1)],
             options={"maxfev": max(4, refine_evals // 2),
                      "initial_simplex": np.array([[ua_best], [min(ua_best + 0.1, 1.0)]]), "xatol": 1e-3})
    key = min(cache, key=lambda k: cache[k].chi2)
    e = cache[key]
    ok = [k for k in cache if k[0] == key[0] and cache[k].chi2 <= e.chi2 + 1.0]
    unc = {"effects.waviness.order": [key[0], key[0]],
           "effects.waviness.amplitude_um": [from_unit("waviness", "amplitude_um", min(k[1] for k in ok), fs),
                                             from_unit("waviness", "amplitude_um", max(k[1] for k in ok), fs)]}
    return Fit("waviness", {k: v for k, v in e.params.items() if k.startswith("effects.waviness.")}, e, 2, 0.0,
               unc, len(cache))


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


def select_effects(problem: Problem, fixed: dict | None = None, max_effects: int = 2, min_delta_bic: float = 10.0,
                   candidates=CANDIDATES, refine_top: int = 2, refine_evals: int = 24, log: Callable[[str], None] | None = None,
                   free_load: bool = False) -> tuple[Evaluation, list, dict]:
    """Greedy forward selection. Returns (baseline evaluation, accepted steps, last screening table)."""
    log = log or (lambda s: None)
    fixed = dict(fixed or {})
    n = problem.n_features
    pen = math.log(n)
    base_ev = problem.evaluate(fixed, keep_signal=True)
    current = base_ev
    steps: list = []
    table: dict = {}
    chosen: list = []
    k_total = 0
    for _ in range(max_effects):
        table = {}
        # 1) screen every candidate on its coarse grid; 2) refine the two best; 3) score with the
        # quasi-likelihood BIC: chi2 divided by the dispersion c = max(1, chi2_fit / (n - k)) of the larger
        # model, so that a residual the model cannot explain does not pass for evidence.
        screened = {}
        for eff in candidates:
            if eff in chosen:
                continue
            if eff == "waviness" and not waviness_plausible(problem, current):
                table[eff] = {"skipped": "no unexplained tonal line in the measurement"}
                continue
            screened[eff] = fit_candidate(problem, eff, fixed, refine_evals=0)
        if not screened:
            break
        top = sorted(screened, key=lambda e: screened[e].evaluation.chi2)[:refine_top]
        for eff in top:
            screened[eff] = fit_candidate(problem, eff, fixed, refine_evals=refine_evals, free_load=free_load)
        for eff, fit in screened.items():
            k_new = k_total + fit.k
            c_hat = max(1.0, fit.evaluation.chi2 / max(n - k_new, 1))
            fit.bic = fit.evaluation.chi2 / c_hat + k_new * pen
            d = (current.chi2 / c_hat + k_total * pen) - fit.bic
            table[eff] = {"delta_bic": d, "dispersion": c_hat, "gap_after": fit.evaluation.gap,
                          "parameters": fit.params, "uncertainty": fit.uncertainty, "n_evals": fit.n_evals,
                          "refined": eff in top, "fit": fit}
            log(f"  {eff:18s} dQBIC={d:10.1f} c={c_hat:6.2f} gap={fit.evaluation.gap:8.2f} {fmt_params(fit.params)}")
        scored = {e: t for e, t in table.items() if "delta_bic" in t}
        order = sorted(scored, key=lambda e: -scored[e]["delta_bic"])
        best = order[0]
        d_best = scored[best]["delta_bic"]
        runner = order[1] if len(order) > 1 else None
        d_run = scored[runner]["delta_bic"] if runner else None
        if d_best < min_delta_bic:
            break
        fit = scored[best]["fit"]
        ev = problem.evaluate({**fixed, **fit.nuisance, **fit.params}, keep_signal=True)
        fit.evaluation = ev
        steps.append(Step(fit, current, d_best, runner, d_run,
                          {e: {k: v for k, v in t.items() if k != "fit"} for e, t in table.items()}))
        chosen.append(best)
        fixed.update(fit.params)
        fixed.update(fit.nuisance)
        k_total += fit.k
        current = ev
        log(f"accepted {best} (dQBIC {d_best:.1f}); gap {steps[-1].before.gap:.2f} -> {ev.gap:.2f}")
    return base_ev, steps, table


def fmt_params(params: dict) -> str:
    return ", ".join(f"{k.split('.')[-1]}={v:.4g}" for k, v in params.items())


NOISE_GRID = (0.0, 0.1, 0.2, 0.35, 0.5)


def fit_load(problem: Problem, loads=(50.0, 150.0, 400.0, 1000.0, 2500.0), fixed: dict | None = None) -> tuple[float, Evaluation]:
    """Load as a nuisance (unknown for the measured record): the best of a log grid, refined by a parabola.

    When the record has no clean band above its anti-alias cut-off (``problem.noise_observable`` false: a
    cut-off close to Nyquist, as in CWRU's acquisition) the broadband noise level (sensor noise plus
    whatever broadband background the bearing model does not simulate, as a fraction of the RMS) cannot
    be read off the spectrum; it is then fitted jointly with the load on the grid ``NOISE_GRID`` and fixed
    in ``problem`` (``problem.noise_fraction``) for the rest of the run."""
    fixed = dict(fixed or {})
    if not problem.noise_observable:
        evs = {(L, nf): problem.evaluate({**fixed, "load_n": L, "_noise_fraction": nf}) for L in loads
               for nf in NOISE_GRID}
        (_, nf_best) = min(evs, key=lambda k: evs[k].chi2)
        # refine the noise level by a parabola in nf at the best load
        L_b = min(evs, key=lambda k: evs[k].chi2)[0]
        j = NOISE_GRID.index(nf_best)
        if 0 < j < len(NOISE_GRID) - 1:
            xs_ = NOISE_GRID[j - 1: j + 2]
            ys_ = [evs[(L_b, v)].chi2 for v in xs_]
            cpoly = np.polyfit(xs_, ys_, 2)
            if cpoly[0] > 0:
                cand = float(np.clip(-cpoly[1] / (2 * cpoly[0]), xs_[0], xs_[2]))
                if problem.evaluate({**fixed, "load_n": L_b, "_noise_fraction": cand}).chi2 < evs[(L_b, nf_best)].chi2:
                    nf_best = cand
        problem.set_noise_fraction(nf_best)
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
