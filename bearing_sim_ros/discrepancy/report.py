"""The discrepancy workflow end to end and its outputs (report.json, report.md, figures, model.yaml)."""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from bearing_sim_ros.io.jsonable import to_jsonable
from bearing_sim_ros.model.config import SimConfig, nest
from bearing_sim_ros.model.effects import EFFECTS_BY_NAME

from .conditions import check_fault_line, check_signal
from .search import LOAD_RANGE_N, NOISE_GRID, Evaluation, Problem, fit_load, select_effects

__all__ = ["DiscrepancyResult", "run_discrepancy", "evaluate_holdout", "write_outputs"]


@dataclass
class DiscrepancyResult:
    base: SimConfig
    problem: Problem
    fixed: dict
    baseline: Evaluation
    steps: list
    last_table: dict
    warnings: list
    fault_line: dict
    elapsed_s: float
    holdouts: list = field(default_factory=list)
    load_baseline_n: float | None = None  # the load fitted on the baseline (before any effect)
    branches: list = field(default_factory=list)  # every sequence of effects the search compared

    @property
    def final(self) -> Evaluation:
        return self.steps[-1].fit.evaluation if self.steps else self.baseline

    @property
    def effects(self) -> list:
        return [s.fit.effect for s in self.steps]

    @property
    def conclusion(self):
        return self.effects if self.effects else "none"

    @property
    def effect_params(self) -> dict:
        out: dict = {}
        for s in self.steps:
            out[f"effects.{s.fit.effect}.enabled"] = True
            out.update(s.fit.params)
        return out

    def model_config(self) -> SimConfig:
        """The extended model: baseline + fitted effects + fitted nuisances (load, gain, noise).

        The search simulates at gain 1 and adds the background there; the simulator adds it after the
        transmission gain (:mod:`bearing_sim_ros.model.measurement_chain`), so its amplitudes are written times
        the gain (clipped to their bounds)."""
        ev = self.final
        gain = float(np.clip(ev.gain, GAIN_BOUNDS[0], GAIN_BOUNDS[1])) if np.isfinite(ev.gain) else 1.0
        noise = self.problem.noise_fraction * float(np.std(self.problem.x))
        effects = dict(self.effect_params)
        for q in ("broadband_rms", "shaft_amplitude", "mains_amplitude"):
            key = f"effects.background.{q}"
            if key in effects:
                hi = next(p.high for p in EFFECTS_BY_NAME["background"].params if p.name == q)
                effects[key] = float(min(float(effects[key]) * gain, hi))
        changes = {
            **{k: v for k, v in self.fixed.items() if not k.startswith("_")},
            **effects,
            "effects.transmission.enabled": True,
            "effects.transmission.gain": gain,
            "effects.transmission.noise_stddev": float(min(noise, 100.0)),
        }
        return self.base.replace(changes)

    def implausible_nuisances(self) -> list:
        """One line per nuisance the fit left outside physics: the load at a bound of its range, the transmission
        gain outside the catalogue's bounds, the fitted broadband level at its grid's top."""
        return implausible_nuisances(
            self.fixed.get("load_n"),
            self.problem.load_range if self.load_baseline_n is not None else None,
            self.final.gain,
            None if self.problem.noise_observable else self.problem.noise_fraction,
        )


GAIN_BOUNDS = tuple(next((p.low, p.high) for p in EFFECTS_BY_NAME["transmission"].params if p.name == "gain"))
#: A fitted load within this fraction of its log range of an end counts as "at the bound".
AT_BOUND = 0.02


def implausible_nuisances(
    load_n: float | None, load_range: tuple | None, gain: float, noise_fraction: float | None = None
) -> list:
    """The nuisances a fit needs outside physics, one line each (empty when all are plausible): ``load_n`` (N)
    at a bound of ``load_range`` (N; ``None``: the load was not fitted), ``gain`` outside the transmission gain's
    bounds :data:`GAIN_BOUNDS`, a fitted broadband level ``noise_fraction`` (of the RMS) at the top of
    :data:`~.search.NOISE_GRID`."""
    out = []
    if load_n is not None and load_range is not None:
        lo, hi = (float(v) for v in load_range)
        u = (math.log(float(load_n)) - math.log(lo)) / (math.log(hi) - math.log(lo))
        if u <= AT_BOUND or u >= 1.0 - AT_BOUND:
            side = "lower" if u <= AT_BOUND else "upper"
            out.append(
                f"the fit needs an implausible nuisance: load at the {side} bound ({float(load_n):.0f} N of the "
                f"range {lo:.0f}-{hi:.0f} N)"
            )
    if np.isfinite(gain) and not GAIN_BOUNDS[0] <= gain <= GAIN_BOUNDS[1]:
        out.append(
            f"the fit needs an implausible nuisance: transmission gain {gain:.3g} outside its bounds "
            f"{GAIN_BOUNDS[0]:g}-{GAIN_BOUNDS[1]:g} (model.yaml holds it clipped at the bound)"
        )
    if noise_fraction is not None and noise_fraction >= max(NOISE_GRID) - 1e-9:
        out.append(
            f"the fit needs an implausible nuisance: broadband level {noise_fraction:.2f} of the RMS, at the top "
            "of its grid"
        )
    return out


def run_discrepancy(
    x: np.ndarray,
    base: SimConfig,
    fit_load_nuisance: bool = False,
    n_segments: int = 8,
    max_effects: int = 2,
    min_delta_bic: float = 10.0,
    progress: bool = True,
    log=None,
    executor=None,
    load_range: tuple | None = None,
    candidates: tuple | None = None,
) -> DiscrepancyResult:
    """Steps 1-5 on one measured record ``x`` (m/s^2) at the conditions in ``base``.

    ``load_range``: the radial load's range (N) when it is a nuisance with a tolerance (the conditions'
    ``load_n +- load_tolerance_n``): fitted inside it (default :data:`~.search.LOAD_RANGE_N`).
    ``candidates``: the effects the search may add (default :data:`~.search.CANDIDATES`).

    ``executor``: a :mod:`bearing_sim_ros.batch` executor whose workers run the simulations known in advance
    (``search`` module docstring); ``None``: serial. The result does not depend on it."""
    from tqdm import tqdm

    t0 = time.perf_counter()
    log = log or (lambda s: None)
    fs = float(base["sample_rate_hz"])
    warnings = check_signal(x, fs, n_segments)
    w2, line = check_fault_line(x, base)
    warnings += w2
    bar = tqdm(desc="discrepancy: simulations", unit="sim", disable=not progress, leave=False)
    problem = Problem.build(x, base, n_segments=n_segments, progress=lambda: bar.update(1), executor=executor)
    problem.load_range = tuple(load_range) if load_range is not None else LOAD_RANGE_N
    fixed: dict = {}
    if fit_load_nuisance:
        load, ev = fit_load(problem)
        fixed["load_n"] = load
        log(f"load (nuisance) fitted: {load:.0f} N (gap {ev.gap:.2f})")
    extra = {"candidates": tuple(candidates)} if candidates is not None else {}
    baseline, steps, table, branches = select_effects(
        problem,
        fixed,
        max_effects=max_effects,
        min_delta_bic=min_delta_bic,
        log=log,
        free_load=fit_load_nuisance,
        **extra,
    )
    bar.close()
    problem.executor = None  # the caller's: later evaluations (figures, reports) run here
    load_baseline = fixed.get("load_n")
    if fit_load_nuisance and steps and "load_n" in steps[-1].fit.evaluation.params:
        fixed["load_n"] = float(steps[-1].fit.evaluation.params["load_n"])
        log(f"load refitted jointly with the effects: {fixed['load_n']:.0f} N")
    for line in implausible_nuisances(
        fixed.get("load_n") if fit_load_nuisance else None,
        problem.load_range,
        (steps[-1].fit.evaluation if steps else baseline).gain,
        None if problem.noise_observable else problem.noise_fraction,
    ):
        warnings.append(line)
        log(line)
    if baseline.gap > 3 and not steps:
        warnings.append(
            f"the baseline disagrees (gap {baseline.gap:.1f}) but no candidate effect explains it "
            "with strong evidence; the largest disagreements are listed in the table"
        )
    return DiscrepancyResult(
        base,
        problem,
        fixed,
        baseline,
        steps,
        table,
        warnings,
        line,
        time.perf_counter() - t0,
        load_baseline_n=load_baseline,
        branches=branches,
    )


def evaluate_holdout(
    result: DiscrepancyResult,
    x: np.ndarray,
    base: SimConfig,
    name: str,
    fit_load_nuisance: bool = False,
    executor=None,
    load_range: tuple | None = None,
) -> dict:
    """Gap of the baseline and of the extended model on a held-out record at its own conditions: the effect
    parameters are kept, only the operating conditions (and the nuisances) change (``executor``: as in
    :func:`run_discrepancy`; ``load_range``: the held-out record's load range, N, when its load is a nuisance
    with a tolerance)."""
    warnings = check_signal(x, float(base["sample_rate_hz"]), result.problem.spec.n_segments)
    w2, _ = check_fault_line(x, base)
    p = Problem.build(x, base, n_segments=result.problem.spec.n_segments, executor=executor)
    lr = tuple(load_range) if load_range is not None else LOAD_RANGE_N
    p.load_range = lr
    fixed_b: dict = {}
    fixed_a: dict = dict(result.effect_params)
    if fit_load_nuisance:
        fixed_b["load_n"], _ = fit_load(p)
        nf_b = p.noise_fraction
        p_load = Problem.build(x, base.replace(result.effect_params), n_segments=p.spec.n_segments, executor=executor)
        p_load.load_range = lr
        fixed_a["load_n"], _ = fit_load(p_load)
        fixed_b["_noise_fraction"] = nf_b
        fixed_a["_noise_fraction"] = p_load.noise_fraction
    before, after = p.evaluate_many([fixed_b, fixed_a], keep_signal=True)
    p.executor = None
    implausible = implausible_nuisances(
        fixed_a.get("load_n") if fit_load_nuisance else None,
        lr,
        after.gain,
        None if p.noise_observable else fixed_a.get("_noise_fraction", p.noise_fraction),
    )
    return {
        "name": name,
        "problem": p,
        "before": before,
        "after": after,
        "warnings": warnings + w2 + implausible,
        "implausible_nuisances": implausible,
        "load_n": {"baseline": fixed_b.get("load_n"), "extended": fixed_a.get("load_n")},
        "noise_fraction": {
            "baseline": fixed_b.get("_noise_fraction", p.noise_fraction),
            "extended": fixed_a.get("_noise_fraction", p.noise_fraction),
        },
    }


# ------------------------------------------------------------------------------------------ outputs
def _table(problem: Problem, before: Evaluation, after: Evaluation, n: int = 12) -> list:
    rows = []
    for i, name in enumerate(problem.meas.names):
        if not np.isfinite(problem.meas.values[i]):
            continue
        rows.append(
            {
                "feature": name,
                "measured": float(problem.meas.values[i]),
                "measured_std": float(problem.meas.std[i]),
                "baseline": float(before.features.values[i]),
                "extended": float(after.features.values[i]),
                "residual_before": float(before.residuals[i]),
                "residual_after": float(after.residuals[i]),
            }
        )
    rows.sort(key=lambda r: -abs(r["residual_before"]))
    return rows[:n]


def _moved(problem: Problem, before: Evaluation, after: Evaluation, n: int = 6) -> list:
    d = np.abs(before.residuals) - np.abs(after.residuals)
    idx = np.argsort(-d)[:n]
    return [
        {
            "feature": problem.meas.names[i],
            "residual_before": float(before.residuals[i]),
            "residual_after": float(after.residuals[i]),
        }
        for i in idx
        if d[i] > 0
    ]


def report_dict(result: DiscrepancyResult, source: str = "") -> dict:
    p = result.problem
    steps = []
    for s in result.steps:
        steps.append(
            {
                "effect": s.fit.effect,
                "title": EFFECTS_BY_NAME[s.fit.effect].title,
                "parameters": s.fit.params,
                "parameter_uncertainty": s.fit.uncertainty,
                "gap_before": s.before.gap,
                "gap_after": s.fit.evaluation.gap,
                "jointly_refitted": s.jointly_refitted,
                "evidence": {
                    "criterion": "quasi-likelihood BIC (chi2 / dispersion + k ln n)",
                    "delta_bic": s.delta_bic,
                    "runner_up": s.runner_up,
                    "runner_up_delta_bic": s.runner_up_delta_bic,
                },
                "candidates": s.candidates,
                "features_moved": _moved(p, s.before, s.fit.evaluation),
            }
        )
    final = result.final
    out = {
        "source": source,
        "conditions": {k: result.base[k] for k in ("bearing", "speed_rpm", "load_n", "sample_rate_hz")},
        "nuisances": {
            "load_n_fitted": result.fixed.get("load_n"),
            "load_n_fitted_baseline": result.load_baseline_n,
            "noise_fitted": not p.noise_observable,
            "gain": final.gain,
            "gain_bounds": list(GAIN_BOUNDS),
            "load_range_n": list(p.load_range) if result.load_baseline_n is not None else None,
            "noise_fraction_of_rms": p.noise_fraction,
        },
        "implausible_nuisances": result.implausible_nuisances(),
        "gap_before": result.baseline.gap,
        "gap_after": final.gap,
        "conclusion": result.conclusion,
        "steps": steps,
        "branches_compared": result.branches,
        "last_screening": {e: {k: v for k, v in t.items() if k != "fit"} for e, t in result.last_table.items()},
        "largest_disagreements": _table(p, result.baseline, final),
        "features": p.meas.as_dict(),
        "fault_line": result.fault_line,
        "warnings": result.warnings,
        "n_features": p.n_features,
        "n_simulations": p.n_evals,
        "n_simulations_parallel": {"batched": p.n_batched, "side_by_side_refines": p.n_side_by_side},
        "elapsed_s": result.elapsed_s,
        "holdouts": [
            {
                "name": h["name"],
                "gap_before": h["before"].gap,
                "gap_after": h["after"].gap,
                "load_n": h["load_n"],
                "noise_fraction": h.get("noise_fraction"),
                "implausible_nuisances": h.get("implausible_nuisances", []),
                "warnings": h["warnings"],
                "largest_disagreements": _table(h["problem"], h["before"], h["after"], 8),
            }
            for h in result.holdouts
        ],
    }
    return to_jsonable(out)


def _plots(
    result: DiscrepancyResult,
    out: Path,
    prefix: str,
    problem: Problem,
    before: Evaluation,
    after: Evaluation,
    title: str,
) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy import signal as ss

    from bearing_sim_ros.analysis.envelope import squared_envelope_spectrum

    files = []
    fs = problem.spec.fs
    x = problem.x
    sigs = [
        ("measured", x, 1.0, "k"),
        ("baseline", before.signal, before.gain, "tab:red"),
        ("extended", after.signal, after.gain, "tab:blue"),
    ]
    fig, axes = plt.subplots(2, 1, figsize=(9, 7))
    for lab, s, g, c in sigs:
        if s is None:
            continue
        f, pxx = ss.welch(s * g, fs, nperseg=2048)
        axes[0].semilogy(f, pxx, color=c, lw=0.8, label=lab)
    axes[0].set_xlabel("frequency (Hz)")
    axes[0].set_ylabel("PSD ((m/s$^2$)$^2$/Hz)")
    axes[0].legend()
    axes[0].set_title(f"{title}: spectra (simulations scaled by the fitted gain)")
    band = (
        tuple(result.fault_line.get("ses_band_hz") or (0.1 * fs, 0.4 * fs))
        if problem is result.problem
        else (0.1 * fs, 0.4 * fs)
    )
    bpfo = problem.spec.ff.bpfo
    for lab, s, _gain, c in sigs:
        if s is None:
            continue
        f, ses = squared_envelope_spectrum(s, fs, band, fmax=6 * bpfo)
        axes[1].plot(f, ses / max(ses.max(), 1e-30), color=c, lw=0.8, label=lab)
    for k in range(1, 6):
        axes[1].axvline(k * bpfo, color="0.7", ls=":", lw=0.7)
    axes[1].set_xlabel("frequency (Hz)")
    axes[1].set_ylabel("SES / max")
    axes[1].set_title(f"squared envelope spectra, band {band[0]:.0f}-{band[1]:.0f} Hz (dotted: BPFO harmonics)")
    axes[1].legend()
    fig.tight_layout()
    fn = out / f"{prefix}spectra.png"
    fig.savefig(fn, dpi=110)
    plt.close(fig)
    files.append(fn.name)
    rows = _table(problem, before, after, 16)
    fig, ax = plt.subplots(figsize=(8, 0.32 * len(rows) + 1.2))
    yy = np.arange(len(rows))
    ax.barh(
        yy - 0.2, [r["residual_before"] for r in rows], 0.4, color="tab:red", label=f"baseline (gap {before.gap:.2f})"
    )
    ax.barh(
        yy + 0.2, [r["residual_after"] for r in rows], 0.4, color="tab:blue", label=f"extended (gap {after.gap:.2f})"
    )
    ax.set_yticks(yy)
    ax.set_yticklabels([r["feature"] for r in rows], fontsize=8)
    ax.invert_yaxis()
    ax.axvline(0, color="k", lw=0.6)
    ax.set_xlabel("normalised residual (measured - simulated) / uncertainty, softened")
    ax.set_title(f"{title}: feature gap")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fn = out / f"{prefix}feature_gap.png"
    fig.savefig(fn, dpi=110)
    plt.close(fig)
    files.append(fn.name)
    return files


def _num(value: object, spec: str) -> str:
    """``value`` formatted with ``spec``, or ``n/a`` for a value that could not be computed (None, NaN: e.g. a
    simulated ring-down feature when the fit found no ring-down; report_dict's JSON form turns NaN into None)."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    return format(value, spec)


def _markdown(rep: dict, figures: list) -> str:
    L = [f"# Discrepancy report: {rep['source']}", ""]
    c = rep["conditions"]
    L.append(
        f"Conditions: bearing {c['bearing']}, {c['speed_rpm']:g} r/min, fs {c['sample_rate_hz']:g} Hz, "
        f"load {c['load_n']:g} N"
        + (
            f" (fitted nuisance: {rep['nuisances']['load_n_fitted']:.0f} N"
            + (
                f"; {rep['nuisances']['load_n_fitted_baseline']:.0f} N on the baseline"
                if rep["nuisances"].get("load_n_fitted_baseline")
                else ""
            )
            + ")"
            if rep["nuisances"].get("load_n_fitted")
            else ""
        )
    )
    L.append("")
    concl = rep["conclusion"]
    named = "no effect explains the residual with strong evidence (none)" if concl == "none" else ", ".join(concl)
    L.append(f"**Conclusion:** {named}")
    for line in rep.get("implausible_nuisances", []):
        L.append("")
        L.append(f"**Implausible:** {line}; the conclusion holds only with it.")
    L.append(
        f"**Gap** (RMS normalised residual over {rep['n_features']} features): "
        f"{rep['gap_before']:.2f} -> {rep['gap_after']:.2f}"
    )
    L.append("")
    if len(rep.get("branches_compared", [])) > 1:
        L.append(
            "Sequences of effects compared (quasi-likelihood BIC, lowest wins): "
            + "; ".join(
                f"{' + '.join(b['effects']) or 'none'}: {b['qbic']:.1f} (gap {b['gap']:.2f})"
                + (" **chosen**" if b["chosen"] else "")
                for b in rep["branches_compared"]
            )
        )
        L.append("")
    for i, s in enumerate(rep["steps"], 1):
        L.append(f"## Step {i}: {s['title']} (`{s['effect']}`)")
        L.append("")
        L.append("| parameter | value | 1-sigma range |")
        L.append("|---|---|---|")
        for k, v in s["parameters"].items():
            r = s["parameter_uncertainty"].get(k)
            rng = f"{_num(r[0], '.4g')} - {_num(r[1], '.4g')}" if r else "held (not fitted)"
            L.append(f"| `{k}` | {_num(v, '.4g')} | {rng} |")
        L.append("")
        ev = s["evidence"]
        if s.get("jointly_refitted"):
            L.append(
                "Parameters refitted together with the later effects (the table shows the refitted values; "
                "the final gap is that of the joint fit)."
            )
            L.append("")
        runner_up = ev["runner_up_delta_bic"]
        runner_up = runner_up if runner_up is None else round(runner_up, 1)
        L.append(
            f"Gap {s['gap_before']:.2f} -> {s['gap_after']:.2f}; evidence: delta QBIC {ev['delta_bic']:.1f} "
            f"(runner-up {ev['runner_up']}: {runner_up})."
        )
        L.append("")
        L.append(
            "Features that moved most: "
            + ", ".join(
                f"`{m['feature']}` {m['residual_before']:.1f} -> {m['residual_after']:.1f}" for m in s["features_moved"]
            )
        )
        L.append("")
        L.append("| candidate | delta QBIC | gap after | parameters |")
        L.append("|---|---|---|---|")
        for e, t in s["candidates"].items():
            if "delta_bic" in t:
                L.append(
                    f"| {e} | {t['delta_bic']:.1f} | {t['gap_after']:.2f} | "
                    + ", ".join(f"{k.split('.')[-1]}={v:.4g}" for k, v in t["parameters"].items())
                    + " |"
                )
            else:
                L.append(f"| {e} | skipped | | {t.get('skipped', '')} |")
        L.append("")
    L.append("## Largest disagreements (baseline vs measured)")
    L.append("")
    L.append("| feature | measured | +- | baseline | extended | residual before | after |")
    L.append("|---|---|---|---|---|---|---|")
    for r in rep["largest_disagreements"]:
        L.append(
            f"| {r['feature']} | {_num(r['measured'], '.3f')} | {_num(r['measured_std'], '.3f')} | "
            f"{_num(r['baseline'], '.3f')} | {_num(r['extended'], '.3f')} | {_num(r['residual_before'], '.1f')} | "
            f"{_num(r['residual_after'], '.1f')} |"
        )
    L.append("")
    for h in rep["holdouts"]:
        L.append(f"## Held-out record {h['name']}")
        L.append(
            f"Effect parameters kept, only the operating conditions changed: gap {_num(h['gap_before'], '.2f')} -> "
            f"{_num(h['gap_after'], '.2f')}."
        )
        for line in h.get("implausible_nuisances", []):
            L.append("")
            L.append(f"**Implausible:** {line}.")
        L.append("")
    if rep["warnings"]:
        L.append("## Warnings")
        L += [f"- {w}" for w in rep["warnings"]]
        L.append("")
    L.append("## Figures")
    L += [f"![{f}]({f})" for f in figures]
    L.append("")
    L.append(f"{rep['n_simulations']} simulations, {rep['elapsed_s']:.0f} s.")
    return "\n".join(L) + "\n"


def write_outputs(result: DiscrepancyResult, out_dir: str | Path, source: str = "", figures: bool = True) -> dict:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rep = report_dict(result, source)
    _write_model(result, out)  # first: the fitted model is never lost to a later failure
    figs: list = []
    if figures:
        try:
            figs += _plots(
                result, out, "", result.problem, result.baseline, result.final, Path(source).name or "measured"
            )
            for i, h in enumerate(result.holdouts):
                figs += _plots(result, out, f"holdout{i + 1}_", h["problem"], h["before"], h["after"], h["name"])
        except Exception as exc:  # a figure is not worth the report: say so and go on
            rep.setdefault("warnings", []).append(f"figures incomplete: {type(exc).__name__}: {exc}")
    rep["figures"] = figs
    (out / "report.json").write_text(json.dumps(rep, indent=2))
    (out / "report.md").write_text(_markdown(rep, figs))
    return rep


def _write_model(result: DiscrepancyResult, out: Path) -> None:
    """``out/model.yaml``: the baseline with the effects and nuisances (accepted by simulate --config)."""
    cfg = result.model_config()
    changed = {
        k: v
        for k, v in cfg.to_dict().items()
        if k in cfg.changed_from_default() or k in ("bearing", "speed_rpm", "load_n", "sample_rate_hz")
    }
    flags = "".join(f"# IMPLAUSIBLE: {line}\n" for line in result.implausible_nuisances())
    (out / "model.yaml").write_text(
        "# extended model written by bearing-sim discrepancy\n"
        + flags
        + yaml.safe_dump(nest(to_jsonable(changed)), sort_keys=True)
    )
