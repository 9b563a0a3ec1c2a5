"""The paper's damping calibration loop (its figure 7) and the table behind its figure 9.

Calibration: given a target damping ratio ``zeta*`` (or a measured recording, from which ``zeta*`` is
estimated), find the ball-raceway damping coefficient ``c_b`` for which the model's damping ratio,
estimated from the *simulated signal* by the *same estimator*, equals ``zeta*``:

    g(u) = zeta_model(c_b = exp(u)) - zeta*,   u = ln c_b

``zeta_model`` is deterministic (the simulation has no noise unless asked) and increases with ``c_b``; the
root is bracketed by expanding geometrically from a starting value (the grease model's ``c_b``) and then
found by Brent's method (:func:`scipy.optimize.brentq`) on ``ln c_b``. Each evaluation is one simulation
(``duration_s`` of signal after the settling time) and one estimate.

Figure-9 table: the paper's figure 9 gives ``c_b`` per grease at four working points, obtained by
calibrating against damping ratios measured on its rig. We have no such measurements, so
:func:`figure9_table` takes ``c_b`` from this package's grease model
(:func:`bearing_sim_ros.model.grease.ball_raceway_damping`), whose exponents were *chosen* to give the
paper's trends. The table therefore shows those trends by construction; what it adds is a check of each
entry: the model is simulated with that ``c_b`` and the damping ratio estimated from the signal, so the
table also reports the damping ratio each grease gives at each working point.

Parallel (``executor``, a :mod:`bearing_sim_ros.batch` executor; ``None``: serial): the figure-9 rows are
independent (one task each). The calibration loop is a sequential root search; with more than one worker the
geometric bracketing evaluates its next ``n_workers`` points at once (speculatively: the points beyond the sign
change are dropped unused, so the history, the iterations and the result are those of the serial loop); Brent's
iterations stay sequential.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from scipy import optimize

from bearing_sim_ros.analysis.damping import DampingEstimate, estimate_damping, ring_band
from bearing_sim_ros.model.config import GREASES, SimConfig
from bearing_sim_ros.model.constants import PAPER_WORKING_POINTS
from bearing_sim_ros.model.simulator import BearingSimulator, derive, stable_step_config

__all__ = [
    "CalibrationResult",
    "ModelDamping",
    "ring_band",
    "model_damping",
    "calibrate_damping",
    "measured_damping",
    "figure9_table",
    "stable_config",
    "WORKING_POINTS",
    "FIG9_GREASES",
]

#: The paper's working points: (load N, speed r/min).
WORKING_POINTS: tuple[tuple[float, float], ...] = PAPER_WORKING_POINTS
#: The greases of the paper's figure 9 (all of the grease model's).
FIG9_GREASES: tuple[str, ...] = GREASES


@dataclass
class ModelDamping:
    """The damping ratio estimated from one simulation."""

    damping_ns_per_m: float
    zeta: float
    zeta_std: float
    ringing_hz: float
    n_events: int
    band_hz: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["band_hz"] = list(self.band_hz)
        return d


@dataclass
class CalibrationResult:
    """Outcome of :func:`calibrate_damping`.

    damping_ns_per_m : the coefficient found; zeta_reached : the model's estimated ratio with it;
    target_zeta : the ratio asked for; relative_error : (reached - target) / target;
    iterations : simulations run (bracketing + root finding); history : every (c_b, zeta) evaluated;
    converged : the root finder met its tolerance and the ratio is within ``rtol`` of the target.
    """

    target_zeta: float
    damping_ns_per_m: float
    zeta_reached: float
    zeta_std: float
    ringing_hz: float
    relative_error: float
    iterations: int
    converged: bool
    method: str
    band_hz: tuple[float, float]
    history: list[tuple[float, float]] = field(default_factory=list)
    config: dict[str, Any] = field(default_factory=dict)
    message: str = ""

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["band_hz"] = list(self.band_hz)
        d["history"] = [{"damping_ns_per_m": c, "zeta": z} for c, z in self.history]
        return d


def model_ring_band(config: SimConfig) -> tuple[float, float] | None:
    """Estimation band (Hz) for the model's signal: 0.55 to 1.65 times the damped frequency of its housing mode
    (from the linearised model at a small c_b, where the equilibrium solver is safe; the frequency hardly
    depends on c_b), clipped below Nyquist. ``None`` if the linearisation fails (the callers then fall back
    to the PSD peak, :func:`ring_band`)."""
    from bearing_sim_ros.model.linearize import linearize

    fs = config["sample_rate_hz"]
    try:
        f0 = linearize(config.replace({"damping_ns_per_m": 1.0})).housing_mode.damped_hz
    except (RuntimeError, ValueError):
        return None
    return (0.55 * f0, min(1.65 * f0, 0.45 * fs))


def stable_config(config: SimConfig, c_b: float) -> SimConfig:
    """``config`` with ``damping_ns_per_m = c_b`` (N s/m) and a step inside the active scheme's stability limit.

    Large ``c_b`` makes the ball's radial mode stiff (decay rate 2 c_b / m_b); the simulator refuses a
    step beyond the limit, so the active scheme's step parameter is reduced here to 0.9 times the limit
    (:func:`bearing_sim_ros.model.simulator.stable_step_config`: the simulator's own formula)."""
    return stable_step_config(config.replace({"damping_ns_per_m": float(c_b)}))


def model_damping(
    config: SimConfig | Mapping[str, Any] | None,
    damping_ns_per_m: float | None = None,
    duration_s: float = 0.5,
    method: str = "fit",
    band_hz: tuple[float, float] | None = None,
) -> ModelDamping:
    """Simulate ``duration_s`` of housing acceleration with ``c_b = damping_ns_per_m`` (None: the
    config's own value, i.e. the grease model unless overridden) and estimate its damping ratio.

    ``method``: ``'fit'`` (robust damped-sinusoid fit) or ``'log_decrement'`` (the paper's).
    ``band_hz``: estimation band; default :func:`model_ring_band` (around the housing mode)."""
    cfg = config if isinstance(config, SimConfig) else SimConfig(dict(config or {}))
    if damping_ns_per_m is None:
        damping_ns_per_m = derive(cfg).ball_damping
    cfg = stable_config(cfg, damping_ns_per_m)
    sim = BearingSimulator(cfg)
    fs = sim.sample_rate_hz
    x = sim.advance(int(round(duration_s * fs)))
    band = band_hz if band_hz is not None else (model_ring_band(cfg) or ring_band(x, fs))
    period = 1.0 / sim.fault_frequencies().bpfo
    est = estimate_damping(x, fs, band_hz=band, period_s=period, method=method)
    return ModelDamping(
        float(sim.ball_raceway_damping),
        float(est.zeta),
        float(est.zeta_std),
        float(est.ringing_hz),
        int(est.n_events),
        (float(band[0]), float(band[1])),
    )


def _model_damping_task(task: tuple) -> ModelDamping | ValueError:
    """Worker side of the speculative bracketing: :func:`model_damping` on ``(config, c_b, duration_s,
    method, band_hz)``; an estimator failure is returned (raised only if the loop reaches that point)."""
    try:
        return model_damping(*task)
    except ValueError as exc:
        return exc


def calibrate_damping(
    target_zeta: float,
    config: SimConfig | Mapping[str, Any] | None = None,
    method: str = "fit",
    duration_s: float = 0.5,
    start_ns_per_m: float | None = None,
    bounds_ns_per_m: tuple[float, float] = (1.0, 3000.0),
    rtol: float = 0.01,
    max_iter: int = 30,
    band_hz: tuple[float, float] | None = None,
    executor: Any = None,
) -> CalibrationResult:
    """Find ``c_b`` (N s/m) whose simulated, estimated damping ratio equals ``target_zeta``.

    Bracketing by factors of 2 from ``start_ns_per_m`` (default: the grease model's value for
    ``config``), then Brent's method on ``ln c_b`` until the ratio is within ``rtol`` (relative) of the
    target. Raises ``ValueError`` if the target is outside what ``bounds_ns_per_m`` can reach.
    ``executor``: a :mod:`bearing_sim_ros.batch` executor for the bracketing (module docstring); the
    result does not depend on it."""
    if not (isinstance(target_zeta, (int, float)) and math.isfinite(target_zeta) and 0.0 < target_zeta < 1.0):
        raise ValueError(f"target zeta {target_zeta!r}: expected a damping ratio in (0, 1)")
    cfg = config if isinstance(config, SimConfig) else SimConfig(dict(config or {}))
    lo_b, hi_b = bounds_ns_per_m
    c0 = start_ns_per_m if start_ns_per_m else derive(cfg.replace({"damping_ns_per_m": 0.0})).ball_damping
    c0 = min(max(c0, lo_b), hi_b)
    history: list[tuple[float, float]] = []
    cache: dict[float, ModelDamping] = {}
    if band_hz is None:  # one band for the whole loop: the same estimator at every evaluation
        band_hz = model_ring_band(cfg)

    ahead: dict[float, ModelDamping | ValueError] = {}  # speculative evaluations, not yet in the history

    def evaluate(u: float) -> float:
        c = float(math.exp(u))
        if c not in cache:
            got = ahead.pop(c, None)
            if isinstance(got, ValueError):
                raise got
            cache[c] = got if got is not None else model_damping(cfg, c, duration_s, method, band_hz)
            history.append((c, cache[c].zeta))
        return cache[c].zeta - target_zeta

    def clamp(u: float) -> float:
        return min(max(u, math.log(lo_b)), math.log(hi_b))

    n_ahead = int(getattr(executor, "n_workers", 1)) if executor is not None else 1
    u0 = math.log(c0)
    g0 = evaluate(u0)
    # Expand geometrically towards the root until the sign changes.
    step = math.log(2.0) * (1.0 if g0 < 0 else -1.0)
    u_a, g_a = u0, g0
    u_b, g_b = u0, g0
    while g_a * g_b > 0.0:
        u_next = u_b + step
        u_next = clamp(u_next)
        if n_ahead > 1 and float(math.exp(u_next)) not in ahead:
            _speculate(
                executor,
                ahead,
                cache,
                _path(u_b, step, n_ahead, clamp),
                cfg,
                duration_s,
                method,
                band_hz,
            )
        if u_next == u_b or len(history) >= max_iter:
            lo_z = min(z for _, z in history)
            hi_z = max(z for _, z in history)
            raise ValueError(
                f"target zeta {target_zeta:g} is out of reach: the model gives zeta {lo_z:.4g}..{hi_z:.4g} for "
                f"c_b in {min(c for c, _ in history):.3g}..{max(c for c, _ in history):.3g} N s/m "
                f"(limits {lo_b:g}..{hi_b:g} N s/m)"
            )
        u_a, g_a = u_b, g_b
        u_b = u_next
        g_b = evaluate(u_b)
    if abs(g_b) <= rtol * target_zeta:
        u_best = u_b
    elif abs(g_a) <= rtol * target_zeta:
        u_best = u_a
    else:
        lo_u, hi_u = sorted((u_a, u_b))
        # xtol on ln c_b: 0.1 rtol is far finer than zeta's sensitivity (zeta ~ c_b^(<=1)).
        try:
            u_best = optimize.brentq(
                evaluate, lo_u, hi_u, xtol=0.1 * rtol, rtol=1e-12, maxiter=max(1, max_iter - len(history))
            )
        except RuntimeError:
            u_best = min(cache, key=lambda c: abs(cache[c].zeta - target_zeta))
            u_best = math.log(u_best)
    c_best = float(math.exp(u_best))
    evaluate(u_best)
    # the closest point evaluated (brentq's final point need not be the closest)
    c_best = min(cache, key=lambda c: abs(cache[c].zeta - target_zeta))
    best = cache[c_best]
    rel = (best.zeta - target_zeta) / target_zeta
    converged = abs(rel) <= rtol
    return CalibrationResult(
        target_zeta=float(target_zeta),
        damping_ns_per_m=c_best,
        zeta_reached=best.zeta,
        zeta_std=best.zeta_std,
        ringing_hz=best.ringing_hz,
        relative_error=float(rel),
        iterations=len(history),
        converged=converged,
        method=method,
        band_hz=best.band_hz,
        history=history,
        config=cfg.changed_from_default(),
        message="" if converged else f"closest ratio {best.zeta:.4g} is {100 * rel:+.1f} % from the target",
    )


def _path(u: float, step: float, n: int, clamp: Callable[[float], float]) -> list[float]:
    """The bracketing's next ``n`` points from ``u``, computed as the loop computes them (step by step)."""
    out = []
    for _ in range(n):
        u = clamp(u + step)
        out.append(u)
    return out


def _speculate(
    executor: Any,
    ahead: dict,
    cache: dict,
    us: list[float],
    cfg: SimConfig,
    duration_s: float,
    method: str,
    band_hz: tuple[float, float] | None,
) -> None:
    """Evaluate the points ``us`` (ln c_b) not known yet as one batch into ``ahead``."""
    cs = list(dict.fromkeys(float(math.exp(u)) for u in us))
    cs = [c for c in cs if c not in cache and c not in ahead]
    if cs:
        tasks = [(cfg, c, duration_s, method, band_hz) for c in cs]
        ahead.update(zip(cs, executor.map(_model_damping_task, tasks), strict=True))


def _figure9_row(task: tuple) -> dict[str, Any]:
    """One row of :func:`figure9_table`: ``(config, grease, load N, speed r/min, verify, duration_s, method)``."""
    base, grease, load, speed, verify, duration_s, method = task
    cfg = base.replace({"grease": grease, "load_n": load, "speed_rpm": speed})
    c_b = derive(cfg).ball_damping
    row: dict[str, Any] = {"grease": grease, "load_n": load, "speed_rpm": speed, "damping_ns_per_m": c_b}
    if verify:
        try:
            md, used = model_damping(cfg, c_b, duration_s, method), method
        except ValueError:
            # The joint fit needs ring-downs that stay above the noise floor for a few cycles; at
            # zeta above about 0.1 (20 kHz) it finds none: fall back to the paper's log decrement.
            md, used = model_damping(cfg, c_b, duration_s, "log_decrement"), "log_decrement"
        row.update(zeta=md.zeta, zeta_std=md.zeta_std, ringing_hz=md.ringing_hz, estimator=used)
    return row


def measured_damping(
    signal: np.ndarray,
    fs: float,
    fault_hz: float | None = None,
    band_hz: tuple[float, float] | None = None,
    method: str = "fit",
) -> tuple[DampingEstimate, tuple[float, float]]:
    """Damping ratio of a measured recording with the estimator the calibration uses on the model.

    ``fault_hz``: expected impact rate (e.g. BPFO) for the impact spacing; ``band_hz`` default
    :func:`ring_band`. Returns ``(estimate, band)``."""
    x = np.asarray(signal, dtype=float)
    band = band_hz if band_hz is not None else ring_band(x, fs)
    est = estimate_damping(x, fs, band_hz=band, period_s=1.0 / fault_hz if fault_hz else None, method=method)
    return est, band


def figure9_table(
    config: SimConfig | Mapping[str, Any] | None = None,
    greases: tuple[str, ...] = FIG9_GREASES,
    working_points: tuple[tuple[float, float], ...] = WORKING_POINTS,
    verify: bool = True,
    duration_s: float = 0.3,
    method: str = "fit",
    executor: Any = None,
) -> dict[str, Any]:
    """The table behind the paper's figure 9, from the grease model, each entry verified by simulation.

    Returns ``{"source", "rows": [{grease, load_n, speed_rpm, damping_ns_per_m, zeta, zeta_std,
    ringing_hz}], "trends": {...}}``; the trends are checked on ``c_b`` (and reported on ``zeta``).
    ``executor``: a :mod:`bearing_sim_ros.batch` executor, one row per task (``None``: serial)."""
    base = config if isinstance(config, SimConfig) else SimConfig(dict(config or {}))
    base = base.replace({"damping_ns_per_m": 0.0})
    tasks = [(base, g, load, speed, verify, duration_s, method) for g in greases for load, speed in working_points]
    run: Callable[..., list] = executor.map if executor is not None else (lambda fn, ts: [fn(t) for t in ts])
    rows = run(_figure9_row, tasks)
    return {
        "source": (
            "grease model (bearing_sim_ros.model.grease), not calibration against measurements: the "
            "paper's figure 9 came from measured damping ratios that we do not have; its trends are "
            "built into the grease model's exponents. zeta: estimated from the simulated signal with "
            f"that c_b ({method} estimator, {duration_s:g} s)."
        ),
        "rows": rows,
        "trends": table_trends(rows),
    }


def _lookup(rows, grease, load, speed, key):
    for r in rows:
        if r["grease"] == grease and r["load_n"] == load and r["speed_rpm"] == speed:
            return r.get(key)
    return None


def table_trends(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The paper's three figure-9 trends, checked on ``c_b`` at every comparable pair of entries
    (and reported on ``zeta`` where the rows have it)."""
    greases = list(dict.fromkeys(r["grease"] for r in rows))
    loads = sorted({r["load_n"] for r in rows})
    speeds = sorted({r["speed_rpm"] for r in rows})
    out: dict[str, Any] = {}
    for key in ("damping_ns_per_m", "zeta"):
        if any(key not in r for r in rows):
            continue
        visc = [
            all(
                _lookup(rows, greases[i], load, s, key) < _lookup(rows, greases[i + 1], load, s, key)
                for i in range(len(greases) - 1)
            )
            for load in loads
            for s in speeds
        ]
        speed = (
            [
                _lookup(rows, g, load, speeds[-1], key) < _lookup(rows, g, load, speeds[0], key)
                for g in greases
                for load in loads
            ]
            if len(speeds) > 1
            else []
        )
        load = (
            [_lookup(rows, g, loads[-1], s, key) < _lookup(rows, g, loads[0], s, key) for g in greases for s in speeds]
            if len(loads) > 1
            else []
        )
        out[key] = {
            "rises_with_viscosity": bool(all(visc)),
            "falls_with_speed": bool(all(speed)),
            "falls_with_load": bool(all(load)),
            "pairs_checked": {"viscosity": len(visc), "speed": len(speed), "load": len(load)},
        }
    return out
