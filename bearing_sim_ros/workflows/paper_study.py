"""The paper study: the six working points of the paper's figures 10-13 (two greases, LGHP 2 and LGEV 2, at
23 N / 1800, 42.6 N / 1800 and 42.6 N / 1200 r/min) simulated, their metrics (fault-line amplitudes, envelope
lines, orbit ranges, load-zone force fluctuation) and the paper's trends checked on them.

:func:`paper_trends` returns the cases and the report that ``bearing-sim paper-figures`` writes as
``trends.json`` (the command line in :mod:`bearing_sim_ros.cli.paper_figures` only parses, plots and prints).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.config import SimConfig

GREASE_PAIR = ("LGHP2", "LGEV2")
#: Figure 13's working points (load N, speed r/min).
ORBIT_POINTS = ((23.0, 1800.0), (42.6, 1800.0), (42.6, 1200.0))


@dataclass
class Case:
    """One simulated working point: acceleration (m/s^2) at ``fs`` (Hz), time ``t`` (s), ring-centre orbits (m),
    outer contact forces per ball (N), BPFO (Hz) and the ball-raceway damping (N s/m)."""

    grease: str
    load_n: float
    speed_rpm: float
    fs: float
    accel: np.ndarray
    t: np.ndarray
    inner_xy: np.ndarray
    outer_xy: np.ndarray
    outer_force: np.ndarray
    bpfo: float
    damping_ns_per_m: float

    @property
    def label(self) -> str:
        return f"{self.grease}, {self.load_n:g} N, {self.speed_rpm:g} r/min"


def simulate_case(config: SimConfig, grease: str, load_n: float, speed_rpm: float, duration_s: float) -> Case:
    """One working point: acceleration plus a trace of ring centres and contact forces."""
    from ..model.simulator import BearingSimulator, derive
    from .calibration import stable_config

    cfg = config.replace({"grease": grease, "load_n": load_n, "speed_rpm": speed_rpm})
    cfg = stable_config(cfg, derive(cfg).ball_damping)
    sim = BearingSimulator(cfg)
    n = int(round(duration_s * sim.sample_rate_hz))
    accel, tr = sim.advance(n, trace=True)
    return Case(
        grease,
        load_n,
        speed_rpm,
        sim.sample_rate_hz,
        accel,
        tr.t,
        tr.inner_xy,
        tr.outer_xy,
        tr.outer_force,
        sim.fault_frequencies().bpfo,
        sim.ball_raceway_damping,
    )


def amplitude_spectrum(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum (m/s^2 peak, Hann window, amplitude-corrected)."""
    w = np.hanning(x.size)
    spec = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2.0 / w.sum()
    return np.fft.rfftfreq(x.size, 1.0 / fs), spec


def line_amplitude(x: np.ndarray, fs: float, f0: float, rel_tol: float = 0.02) -> float:
    """Peak of the amplitude spectrum within +-rel_tol of ``f0`` (at least +-1.5 bins) (m/s^2)."""
    f, a = amplitude_spectrum(x, fs)
    half = max(rel_tol * f0, 1.5 * (f[1] - f[0]))  # at least the bins either side at short durations
    m = (f > f0 - half) & (f < f0 + half)
    return float(a[m].max())


def orbit_ranges(xy: np.ndarray) -> dict[str, float]:
    """Peak-to-peak x and y ranges of a ring-centre orbit (um)."""
    return {"x_um": float(np.ptp(xy[:, 0]) * 1e6), "y_um": float(np.ptp(xy[:, 1]) * 1e6)}


def envelope_line(x: np.ndarray, fs: float, f0: float, rel_tol: float = 0.02) -> float:
    """Height of the squared-envelope-spectrum line near ``f0`` ((m/s^2)^2), band 500 Hz to 0.4 fs: the
    fault line as condition monitoring reads it."""
    from ..analysis.envelope import squared_envelope_spectrum

    f, ses = squared_envelope_spectrum(x, fs, (500.0, 0.4 * fs))
    m = np.abs(f - f0) <= max(rel_tol * f0, 1.5 * (f[1] - f[0]))
    return float(ses[m].max())


def case_metrics(c: Case) -> dict[str, Any]:
    """The metrics of one case as ``trends.json`` lists them (amplitudes m/s^2, envelope line (m/s^2)^2,
    orbits um, force std N, damping N s/m)."""
    amps = [line_amplitude(c.accel, c.fs, k * c.bpfo) for k in range(1, 6)]
    return {
        "grease": c.grease,
        "load_n": c.load_n,
        "speed_rpm": c.speed_rpm,
        "damping_ns_per_m": c.damping_ns_per_m,
        "bpfo_hz": c.bpfo,
        "bpfo_amplitude_m_s2": amps[0],
        "harmonics_1_5_m_s2": amps,
        "bpfo_envelope_line_m2_s4": envelope_line(c.accel, c.fs, c.bpfo),
        "inner_orbit": orbit_ranges(c.inner_xy),
        "outer_orbit": orbit_ranges(c.outer_xy),
        "load_zone_force_std_n": load_zone_fluctuation(c),
    }


def load_zone_fluctuation(c: Case) -> float:
    """Std of the outer contact force of the loaded balls away from the defect (the paper: higher
    viscosity fluctuates less), from the high-passed force (above 300 Hz), where the ball carries over
    5 N and is further than 5 deg from the defect."""
    from scipy.signal import butter, sosfiltfilt

    dt = c.t[1] - c.t[0]
    sos = butter(4, 300.0, "highpass", fs=1.0 / dt, output="sos")
    vals = []
    for j in range(c.outer_force.shape[1]):
        f = c.outer_force[:, j]
        hp = sosfiltfilt(sos, f)
        vals.append(hp[f > 5.0])
    allv = np.concatenate(vals) if vals else np.zeros(1)
    return float(np.std(allv))


def _check(name: str, passed: bool, values: dict[str, Any], paper: str) -> dict[str, Any]:
    return {"check": name, "paper": paper, "pass": bool(passed), "values": values}


def _larger(
    name: str, paper: str, key: str, first: tuple[str, dict], second: tuple[str, dict], unit: str
) -> dict[str, Any]:
    """Check that metric ``key`` of the ``first`` case exceeds the ``second``'s (each a (label, metrics) pair)."""
    (label1, m1), (label2, m2) = first, second
    return _check(name, m1[key] > m2[key], {label1: m1[key], label2: m2[key], "unit": unit}, paper)


def _orbit_smaller(
    name: str, paper: str, ring: str, small: tuple[str, dict], large: tuple[str, dict]
) -> dict[str, Any]:
    """Check that both x and y ranges of ``ring`` are smaller in the ``small`` case."""
    (label1, m1), (label2, m2) = small, large
    passed = m1[ring]["x_um"] < m2[ring]["x_um"] and m1[ring]["y_um"] < m2[ring]["y_um"]
    return _check(name, passed, {label1: m1[ring], label2: m2[ring]}, paper)


def trend_checks(metrics: dict[tuple[str, float, float], dict[str, Any]]) -> list[dict[str, Any]]:
    """The paper's trends, evaluated on case metrics keyed by (grease, load, speed)."""
    lo, hi = GREASE_PAIR
    checks = []
    for load, speed in ORBIT_POINTS:
        thin, thick = (lo, metrics[(lo, load, speed)]), (hi, metrics[(hi, load, speed)])
        wp = f"{load:g} N, {speed:g} r/min"
        checks.append(
            _larger(
                f"viscosity -> smaller BPFO amplitude ({wp})",
                "fig 12 / table 3: higher viscosity, smaller fault-line amplitude",
                "bpfo_amplitude_m_s2",
                thin,
                thick,
                "m/s^2",
            )
        )
        checks.append(
            _larger(
                f"viscosity -> smaller envelope fault line ({wp})",
                "fig 12 / table 3 read on the squared envelope spectrum, the fault line of condition monitoring",
                "bpfo_envelope_line_m2_s4",
                thin,
                thick,
                "(m/s^2)^2",
            )
        )
        a, b = thin[1], thick[1]
        checks.append(
            _check(
                f"viscosity -> smaller harmonics 2-5 ({wp})",
                sum(b["harmonics_1_5_m_s2"][1:]) < sum(a["harmonics_1_5_m_s2"][1:]),
                {lo: a["harmonics_1_5_m_s2"][1:], hi: b["harmonics_1_5_m_s2"][1:], "unit": "m/s^2"},
                "fig 12: its harmonics also decrease",
            )
        )
        for ring in ("inner_orbit", "outer_orbit"):
            checks.append(
                _orbit_smaller(
                    f"viscosity -> smaller {ring.replace('_', ' ')} ({wp})",
                    "fig 13: orbits obviously smaller with higher viscosity",
                    ring,
                    thick,
                    thin,
                )
            )
        checks.append(
            _larger(
                f"viscosity -> less load-zone force fluctuation ({wp})",
                "fig 11: LGEV 2 fluctuates less in the load zone",
                "load_zone_force_std_n",
                thin,
                thick,
                "N",
            )
        )
    for g in GREASE_PAIR:
        fast, slow = ("1800", metrics[(g, 42.6, 1800.0)]), ("1200", metrics[(g, 42.6, 1200.0)])
        checks.append(
            _larger(
                f"speed -> larger BPFO amplitude ({g}, 42.6 N)",
                "table 3: amplitude rises with speed",
                "bpfo_amplitude_m_s2",
                fast,
                slow,
                "m/s^2",
            )
        )
        for ring in ("inner_orbit", "outer_orbit"):
            checks.append(
                _check(
                    f"speed -> larger x range of {ring.replace('_', ' ')} ({g}, 42.6 N)",
                    fast[1][ring]["x_um"] > slow[1][ring]["x_um"],
                    {"1800": fast[1][ring]["x_um"], "1200": slow[1][ring]["x_um"], "unit": "um"},
                    "fig 13: higher speed, larger horizontal motion",
                )
            )
        heavy, light = ("42.6", metrics[(g, 42.6, 1800.0)]), ("23.0", metrics[(g, 23.0, 1800.0)])
        checks.append(
            _larger(
                f"load -> larger envelope fault line ({g}, 1800 r/min)",
                "table 3: amplitude rises with load",
                "bpfo_envelope_line_m2_s4",
                heavy,
                light,
                "(m/s^2)^2",
            )
        )
        checks.append(
            _larger(
                f"speed -> larger envelope fault line ({g}, 42.6 N)",
                "table 3: amplitude rises with speed",
                "bpfo_envelope_line_m2_s4",
                fast,
                slow,
                "(m/s^2)^2",
            )
        )
        checks.append(
            _larger(
                f"load -> larger BPFO amplitude ({g}, 1800 r/min)",
                "table 3: amplitude rises with load",
                "bpfo_amplitude_m_s2",
                heavy,
                light,
                "m/s^2",
            )
        )
        for ring in ("inner_orbit", "outer_orbit"):
            checks.append(
                _orbit_smaller(
                    f"load -> smaller {ring.replace('_', ' ')} ({g}, 1800 r/min)",
                    "fig 13: larger load, smaller range of motion",
                    ring,
                    heavy,
                    light,
                )
            )
    return checks


def simulate_all(config: SimConfig, duration_s: float) -> dict[tuple[str, float, float], Case]:
    """The six working points (greases x :data:`ORBIT_POINTS`), ``duration_s`` simulated seconds each."""
    cases = {}
    for g in GREASE_PAIR:
        for load, speed in ORBIT_POINTS:
            cases[(g, load, speed)] = simulate_case(config, g, load, speed, duration_s)
    return cases


def paper_trends(
    config: SimConfig | None = None, duration_s: float = 1.0
) -> tuple[dict[tuple[str, float, float], Case], dict[str, Any]]:
    """Simulate the six cases and evaluate the trends; returns ``(cases, report)``."""
    config = config if config is not None else SimConfig()
    cases = simulate_all(config, duration_s)
    metrics = {k: case_metrics(c) for k, c in cases.items()}
    checks = trend_checks(metrics)
    report = {
        "model": config.changed_from_default(),
        "duration_s": duration_s,
        "cases": list(metrics.values()),
        "checks": checks,
        "summary": {"passed": sum(c["pass"] for c in checks), "failed": sum(not c["pass"] for c in checks)},
        "fig14": (
            "not reproduced: the paper's figure 14 shows measured spectra from its rig, which we do not "
            "have; its working points (23.0 and 42.6 N at 1800 r/min) are shown by the model in fig 12"
        ),
        "notes": (
            "fault-line amplitude: peak of the Hann-windowed amplitude spectrum of the housing acceleration "
            "within +-2 % of BPFO; orbit ranges: peak-to-peak of the ring-centre coordinates over the run "
            "(after the settling time); load-zone fluctuation: std of the >300 Hz part of the outer contact "
            "force where it exceeds 5 N"
        ),
    }
    return cases, report
