"""Operating conditions and input checks for the discrepancy workflow.

The fault kind of the measured record: ``fault: outer | inner | ball`` in the conditions file (or a ``fault``
entry in the conditions given to :func:`baseline_config`) selects the model's defect (:data:`FAULT_DEFECTS`:
the outer-race defect ``defect.*``, the inner-race ``defect.inner.*`` or the ball ``defect.ball.*``, the others
off) and so the fault line the workflow checks and compares (:func:`fault_of`: BPFO, BPFI, 2xBSF). Default: the
outer race (the model's default defect). Explicit ``defect.*`` conditions given beside ``fault`` win over it; on
the command line ``--set defect.enabled=false --set defect.inner.enabled=true`` does the same as ``fault: inner``.
"""

from __future__ import annotations

import math

import numpy as np

from bearing_sim_ros.analysis.envelope import squared_envelope_spectrum
from bearing_sim_ros.analysis.faults import fault_band_metrics
from bearing_sim_ros.analysis.kurtogram import fast_kurtogram
from bearing_sim_ros.model.config import (
    ConfigError,
    SimConfig,
    check_values,
    clip,
    describe_yaml,
    flatten,
    load_config,
    param_specs,
    read_yaml_file,
)
from bearing_sim_ros.model.geometry import fault_frequencies, get_bearing

__all__ = [
    "InputError",
    "FAULT_DEFECTS",
    "FAULT_LINES",
    "read_conditions",
    "fault_conditions",
    "fault_of",
    "baseline_config",
    "check_signal",
    "check_fault_line",
]

#: The model's defect switches of each fault kind (``fault:`` in the conditions).
FAULT_DEFECTS: dict[str, dict[str, bool]] = {
    "outer": {"defect.enabled": True, "defect.inner.enabled": False, "defect.ball.enabled": False},
    "inner": {"defect.enabled": False, "defect.inner.enabled": True, "defect.ball.enabled": False},
    "ball": {"defect.enabled": False, "defect.inner.enabled": False, "defect.ball.enabled": True},
}
#: Each fault kind's line: (fault-frequency key of analysis.faults, display name).
FAULT_LINES: dict[str, tuple[str, str]] = {
    "outer": ("bpfo", "outer-race line (BPFO)"),
    "inner": ("bpfi", "inner-race line (BPFI)"),
    "ball": ("2bsf", "ball line (2xBSF)"),
}

MIN_SECONDS = 0.5
MIN_SEGMENT = 1024


class InputError(ValueError):
    """Bad input for the workflow (one-line message)."""


def read_conditions(path: str | None) -> dict:
    """The operating conditions of ``--conditions FILE`` as flat, checked model parameters (``{}`` without a
    file); a missing, huge, binary or malformed file, an alias bomb, a top level that is not a mapping or an
    unknown name raises :class:`InputError` with one line ``FILE: what is wrong``."""
    if path is None:
        return {}
    try:
        data = read_yaml_file(path, "--conditions")
        if data is None:
            return {}
        if not isinstance(data, dict):
            raise InputError(
                f"{clip(path, 120)}: expected a mapping of parameter names at the top level "
                f"(speed_rpm, load_n, sample_rate_hz, bearing, ...), found {describe_yaml(data)}"
            )
        flat = flatten(data)
        fault = flat.pop("fault", None)
        tolerance = flat.pop(LOAD_TOLERANCE_KEY, None)
        unknown = [k for k in flat if k not in param_specs()]
        if unknown:
            raise InputError(
                f"{clip(path, 120)}: unknown parameter {clip(repr(unknown[0]), 80)} (use the "
                "model's names: speed_rpm, load_n, sample_rate_hz, bearing, ...)"
            )
        checked = check_values({k: v for k, v in flat.items() if v is not None}, clip(path, 120))
        out = {k: checked.get(k) for k in flat}
        if fault is not None:
            out = {**fault_conditions(fault, clip(path, 120)), **out}
        if tolerance is not None:
            out[LOAD_TOLERANCE_KEY] = tolerance
            load_range_of(out, clip(path, 120))  # checked here: one line naming the file
        return out
    except ConfigError as exc:
        raise InputError(str(exc)) from None


#: The conditions' key of the rig's radial-load tolerance (N): with ``load_n`` it makes the load a nuisance
#: fitted inside ``load_n +- load_tolerance_n`` (the rig's real radial load, known roughly).
LOAD_TOLERANCE_KEY = "load_tolerance_n"


def load_range_of(conditions: dict, where: str = "conditions") -> tuple[float, float] | None:
    """The radial load's range (N) ``(load_n - tol, load_n + tol)`` when the conditions give ``load_n`` and
    ``load_tolerance_n`` (tol >= 0 and below ``load_n``; a zero tolerance is the load given exactly: ``None``);
    ``None`` without a tolerance. Bad values raise :class:`InputError` with one line ``WHERE: what is wrong``."""
    tol = conditions.get(LOAD_TOLERANCE_KEY)
    if tol is None:
        return None
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not math.isfinite(float(tol)) or tol < 0:
        raise InputError(f"{where}: {LOAD_TOLERANCE_KEY}: expected a number of newtons >= 0, got {clip(repr(tol), 60)}")
    load = conditions.get("load_n")
    if load is None:
        raise InputError(f"{where}: {LOAD_TOLERANCE_KEY} needs load_n (the rig's radial load it is a tolerance of)")
    load, tol = float(load), float(tol)
    if tol >= load:
        raise InputError(
            f"{where}: {LOAD_TOLERANCE_KEY} {tol:g} N must be below load_n {load:g} N (the load stays positive)"
        )
    if tol == 0.0:
        return None
    return (load - tol, load + tol)


def fault_conditions(fault: object, where: str = "fault") -> dict[str, bool]:
    """The defect switches (:data:`FAULT_DEFECTS`) of a fault kind ``'outer'``, ``'inner'`` or ``'ball'``
    (case-insensitive); anything else raises :class:`InputError` with one line ``WHERE: fault: ...``."""
    kind = str(fault).strip().lower() if isinstance(fault, str) else None
    if kind not in FAULT_DEFECTS:
        raise InputError(f"{where}: fault: expected one of {', '.join(FAULT_DEFECTS)}, got {clip(repr(fault), 60)}")
    return dict(FAULT_DEFECTS[kind])


def fault_of(config: SimConfig) -> str:
    """The fault kind whose line the workflow compares: ``'outer'``, ``'inner'`` or ``'ball'`` -- the one defect
    switched on in ``config``; with several on, the first of outer, inner, ball; with none, ``'outer'``."""
    for kind, switches in FAULT_DEFECTS.items():
        on = next(k for k, v in switches.items() if v)
        if bool(config[on]):
            return kind
    return "outer"


def baseline_config(baseline_yaml: str | None, conditions: dict) -> SimConfig:
    """Baseline model (``--baseline-config``, default: the schema defaults) at the given conditions (a ``fault``
    entry is replaced by its defect switches, :func:`fault_conditions`)."""
    conditions = {k: v for k, v in conditions.items() if k != LOAD_TOLERANCE_KEY}  # a range, not a parameter
    if "fault" in conditions:  # explicit defect.* conditions win
        conditions = {**fault_conditions(conditions.pop("fault")), **conditions}
    try:
        base = load_config(baseline_yaml, option="--baseline-config")
        return base.replace({k: v for k, v in conditions.items() if v is not None})
    except ConfigError as exc:
        raise InputError(str(exc)) from None


def check_signal(x: np.ndarray, fs: float, n_segments: int = 8) -> list:
    """Raise :class:`InputError` for unusable data; return warnings for usable but suspicious data."""
    warnings: list = []
    x = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(x)):
        bad = np.flatnonzero(~np.isfinite(x))
        raise InputError(f"the measured signal has {bad.size} NaN/inf samples (first at index {bad[0]})")
    if x.size < max(MIN_SECONDS * fs, n_segments * MIN_SEGMENT):
        raise InputError(
            f"the measured signal is too short: {x.size} samples ({x.size / fs:.3g} s at {fs:g} Hz); "
            f"need at least {max(MIN_SECONDS, n_segments * MIN_SEGMENT / fs):.3g} s"
        )
    if float(np.std(x)) == 0.0:
        raise InputError("the measured signal is constant")
    peak = float(np.max(np.abs(x - np.median(x))))
    at_peak = np.abs(np.abs(x - np.median(x)) - peak) <= 1e-3 * peak
    # clipping: many samples sitting at the extreme value (a saturated acquisition)
    frac = float(np.mean(at_peak))
    if frac > 0.01:
        raise InputError(
            f"the measured signal looks clipped: {100 * frac:.2f} % of the samples sit at the extreme value {peak:.4g}"
        )
    if int(at_peak.sum()) >= 5 and frac > 2e-4:
        warnings.append(f"possible clipping: {int(at_peak.sum())} samples at the extreme value {peak:.4g}")
    return warnings


def check_fault_line(x: np.ndarray, config: SimConfig) -> tuple[list, dict]:
    """Compare the data's own fault line with the line the conditions predict: BPFO, BPFI or 2xBSF for the fault
    kind of ``config`` (:func:`fault_of`).

    Raises :class:`InputError` when the data show a clear line 3-30 % away from the predicted one and none
    at it (wrong speed, wrong sampling rate, or wrong bearing); returns warnings and what was found
    (``fault``, ``line``, ``expected_hz``, ``line_hz``, ``evidence``, ``ses_band_hz``; for the outer race also
    the former names ``expected_bpfo_hz``)."""
    fs = float(config["sample_rate_hz"])
    kind = fault_of(config)
    key, name = FAULT_LINES[kind]
    ff = fault_frequencies(get_bearing(config["bearing"]), config["speed_rpm"] / 60.0)
    f0 = {"bpfo": ff.bpfo, "bpfi": ff.bpfi, "2bsf": 2.0 * ff.bsf}[key]
    if max(ff.bpfo, f0) * 6 > 0.5 * fs:
        raise InputError(f"sampling rate {fs:g} Hz is too low for the fault line ({f0:.1f} Hz)")
    try:
        kg = fast_kurtogram(
            x,
            fs,
            nlevel=min(6, max(1, int(math.log2(x.size / 49)) - 2)),
            min_bandwidth_hz=min(4.0 * ff.bpfi, 0.1 * fs),
            fmin_hz=300.0,
            fmax_hz=0.45 * fs,
        )
        band = kg.band_hz
    except ValueError:
        band = (0.1 * fs, 0.4 * fs)
    f, s = squared_envelope_spectrum(x, fs, band, fmax=3.0 * max(f0, ff.bpfo))
    m = fault_band_metrics(f, s, ff, n_harmonics=1, tolerance=0.02)[key].harmonics[0]
    info = {
        "fault": kind,
        "line": key,
        "expected_hz": f0,
        "line_hz": m.frequency_hz,
        "evidence": m.evidence,
        "ses_band_hz": list(band),
    }
    if kind == "outer":
        info["expected_bpfo_hz"] = ff.bpfo
    warnings: list = []
    if m.evidence >= 3.0:
        return warnings, info
    sel = (f > 0.7 * f0) & (f < 1.3 * f0)
    j = np.flatnonzero(sel)[int(np.argmax(s[sel]))]
    med = float(np.median(s[sel]))
    ratio = float(s[j]) / med if med > 0 else 0.0
    info["strongest_line_hz"] = float(f[j])
    if ratio > 6.0 and abs(f[j] / f0 - 1.0) > 0.03:
        implied = config["speed_rpm"] * f[j] / f0
        raise InputError(
            f"the conditions contradict the data: speed {config['speed_rpm']:g} r/min and bearing "
            f"{config['bearing']} at fs {fs:g} Hz predict the {name} at {f0:.1f} Hz, but the "
            f"data's envelope spectrum shows its line at {f[j]:.1f} Hz (that would be {implied:.0f} r/min, "
            f"or a sampling rate of {fs * f0 / f[j]:.0f} Hz)"
        )
    warnings.append(
        f"no clear {name} at the predicted {f0:.1f} Hz (evidence {m.evidence:.1f}); "
        "the fault features carry little information"
    )
    return warnings, info
