"""``bearing-sim paper-figures --out DIR``: the paper's figures 10-13 from our model, and their trends.

Writes ``fig10_contact_forces.png`` (outer contact forces of balls 2-4 through the load zone),
``fig11_contact_force_greases.png`` (one ball's outer contact force, LGHP 2 vs LGEV 2, 42.6 N and 23 N),
``fig12_spectra.png`` (acceleration spectra, LGHP 2 vs LGEV 2, both loads), ``fig13_orbits.png``
(inner and outer ring orbits at 23 N / 1800, 42.6 N / 1800 and 42.6 N / 1200 r/min) and ``trends.json``
with the trend checks these figures show, each with its numbers and an honest pass/fail.

Figure 14 of the paper shows *measured* spectra from its rig; we have no such recordings, so it is not
reproduced (its working points are those of figure 12, which shows the model there).
"""

from __future__ import annotations

import argparse
import json
import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from .common import add_config_args, add_force_arg, check_output_dir, config_from_args, float_range
from .errors import UserError

GREASE_PAIR = ("LGHP2", "LGEV2")
#: The files ``paper-figures`` writes into ``--out``.
OUTPUT_FILES = ("fig10_contact_forces.png", "fig11_contact_force_greases.png", "fig12_spectra.png",
                "fig13_orbits.png", "trends.json")
#: Figure 13's working points (load N, speed r/min).
ORBIT_POINTS = ((23.0, 1800.0), (42.6, 1800.0), (42.6, 1200.0))


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("paper-figures", help="the paper's figures 10-13 from the model, with trends",
                                   description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    parser.add_argument("--duration", type=float_range(0.2, 20.0, "s"), default=1.0, metavar="S",
                        help="simulated seconds per working point (default 1.0, 0.2 to 20; spectra resolution 1/S)")
    add_config_args(parser)
    add_force_arg(parser)
    parser.set_defaults(func=run)


@dataclass
class Case:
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


def simulate_case(config, grease: str, load_n: float, speed_rpm: float, duration_s: float) -> Case:
    """One working point: acceleration plus a trace of ring centres and contact forces."""
    from ..analysis.calibration import _stable_config
    from ..model.simulator import BearingSimulator, derive

    cfg = config.replace({"grease": grease, "load_n": load_n, "speed_rpm": speed_rpm})
    cfg = _stable_config(cfg, derive(cfg).ball_damping)
    sim = BearingSimulator(cfg)
    n = int(round(duration_s * sim.sample_rate_hz))
    accel, tr = sim.advance(n, trace=True)
    return Case(grease, load_n, speed_rpm, sim.sample_rate_hz, accel, tr.t, tr.inner_xy, tr.outer_xy,
                tr.outer_force, sim.fault_frequencies().bpfo, sim.ball_raceway_damping)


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
    amps = [line_amplitude(c.accel, c.fs, k * c.bpfo) for k in range(1, 6)]
    return {"grease": c.grease, "load_n": c.load_n, "speed_rpm": c.speed_rpm,
            "damping_ns_per_m": c.damping_ns_per_m, "bpfo_hz": c.bpfo,
            "bpfo_amplitude_m_s2": amps[0], "harmonics_1_5_m_s2": amps,
            "bpfo_envelope_line_m2_s4": envelope_line(c.accel, c.fs, c.bpfo),
            "inner_orbit": orbit_ranges(c.inner_xy), "outer_orbit": orbit_ranges(c.outer_xy),
            "load_zone_force_std_n": load_zone_fluctuation(c)}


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


def _larger(name: str, paper: str, key: str, first: tuple[str, dict], second: tuple[str, dict],
            unit: str) -> dict[str, Any]:
    """Check that metric ``key`` of the ``first`` case exceeds the ``second``'s (each a (label, metrics) pair)."""
    (label1, m1), (label2, m2) = first, second
    return _check(name, m1[key] > m2[key], {label1: m1[key], label2: m2[key], "unit": unit}, paper)


def _orbit_smaller(name: str, paper: str, ring: str, small: tuple[str, dict], large: tuple[str, dict]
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
        checks.append(_larger(f"viscosity -> smaller BPFO amplitude ({wp})",
                              "fig 12 / table 3: higher viscosity, smaller fault-line amplitude",
                              "bpfo_amplitude_m_s2", thin, thick, "m/s^2"))
        checks.append(_larger(f"viscosity -> smaller envelope fault line ({wp})",
                              "fig 12 / table 3 read on the squared envelope spectrum, the fault line of condition "
                              "monitoring", "bpfo_envelope_line_m2_s4", thin, thick, "(m/s^2)^2"))
        a, b = thin[1], thick[1]
        checks.append(_check(
            f"viscosity -> smaller harmonics 2-5 ({wp})",
            sum(b["harmonics_1_5_m_s2"][1:]) < sum(a["harmonics_1_5_m_s2"][1:]),
            {lo: a["harmonics_1_5_m_s2"][1:], hi: b["harmonics_1_5_m_s2"][1:], "unit": "m/s^2"},
            "fig 12: its harmonics also decrease"))
        for ring in ("inner_orbit", "outer_orbit"):
            checks.append(_orbit_smaller(f"viscosity -> smaller {ring.replace('_', ' ')} ({wp})",
                                         "fig 13: orbits obviously smaller with higher viscosity", ring, thick, thin))
        checks.append(_larger(f"viscosity -> less load-zone force fluctuation ({wp})",
                              "fig 11: LGEV 2 fluctuates less in the load zone", "load_zone_force_std_n", thin, thick,
                              "N"))
    for g in GREASE_PAIR:
        fast, slow = ("1800", metrics[(g, 42.6, 1800.0)]), ("1200", metrics[(g, 42.6, 1200.0)])
        checks.append(_larger(f"speed -> larger BPFO amplitude ({g}, 42.6 N)", "table 3: amplitude rises with speed",
                              "bpfo_amplitude_m_s2", fast, slow, "m/s^2"))
        for ring in ("inner_orbit", "outer_orbit"):
            checks.append(_check(
                f"speed -> larger x range of {ring.replace('_', ' ')} ({g}, 42.6 N)",
                fast[1][ring]["x_um"] > slow[1][ring]["x_um"],
                {"1800": fast[1][ring]["x_um"], "1200": slow[1][ring]["x_um"], "unit": "um"},
                "fig 13: higher speed, larger horizontal motion"))
        heavy, light = ("42.6", metrics[(g, 42.6, 1800.0)]), ("23.0", metrics[(g, 23.0, 1800.0)])
        checks.append(_larger(f"load -> larger envelope fault line ({g}, 1800 r/min)",
                              "table 3: amplitude rises with load", "bpfo_envelope_line_m2_s4", heavy, light,
                              "(m/s^2)^2"))
        checks.append(_larger(f"speed -> larger envelope fault line ({g}, 42.6 N)",
                              "table 3: amplitude rises with speed", "bpfo_envelope_line_m2_s4", fast, slow,
                              "(m/s^2)^2"))
        checks.append(_larger(f"load -> larger BPFO amplitude ({g}, 1800 r/min)", "table 3: amplitude rises with load",
                              "bpfo_amplitude_m_s2", heavy, light, "m/s^2"))
        for ring in ("inner_orbit", "outer_orbit"):
            checks.append(_orbit_smaller(f"load -> smaller {ring.replace('_', ' ')} ({g}, 1800 r/min)",
                                         "fig 13: larger load, smaller range of motion", ring, heavy, light))
    return checks


def simulate_all(config, duration_s: float) -> dict[tuple[str, float, float], Case]:
    cases = {}
    for g in GREASE_PAIR:
        for load, speed in ORBIT_POINTS:
            cases[(g, load, speed)] = simulate_case(config, g, load, speed, duration_s)
    return cases


def paper_trends(config=None, duration_s: float = 1.0) -> tuple[dict, dict]:
    """Simulate the six cases and evaluate the trends; returns ``(cases, report)``."""
    from ..model.config import SimConfig

    config = config if config is not None else SimConfig()
    cases = simulate_all(config, duration_s)
    metrics = {k: case_metrics(c) for k, c in cases.items()}
    checks = trend_checks(metrics)
    report = {
        "model": config.changed_from_default(), "duration_s": duration_s,
        "cases": list(metrics.values()),
        "checks": checks,
        "summary": {"passed": sum(c["pass"] for c in checks), "failed": sum(not c["pass"] for c in checks)},
        "fig14": ("not reproduced: the paper's figure 14 shows measured spectra from its rig, which we do not "
                  "have; its working points (23.0 and 42.6 N at 1800 r/min) are shown by the model in fig 12"),
        "notes": ("fault-line amplitude: peak of the Hann-windowed amplitude spectrum of the housing acceleration "
                  "within +-2 % of BPFO; orbit ranges: peak-to-peak of the ring-centre coordinates over the run "
                  "(after the settling time); load-zone fluctuation: std of the >300 Hz part of the outer contact "
                  "force where it exceeds 5 N"),
    }
    return cases, report


# ---------------------------------------------------------------------------------------------- plots
def _one_pass(c: Case, ball: int) -> tuple[np.ndarray, np.ndarray]:
    """Time window of one cage revolution centred on ``ball``'s passage over the defect (ms, index)."""
    f = c.outer_force[:, ball]
    k = int(np.argmax(f[: f.size // 2 + 1] if f.size > 2 else f))
    # the ball is at the top when its force is largest; the cage period
    period = 1.0 / (c.bpfo / 8.0)
    dt = c.t[1] - c.t[0]
    half = int(0.5 * period / dt)
    a = max(0, k - half) if k - half >= 0 else k
    b = min(f.size, a + 2 * half)
    return a, b


def plot_all(cases: dict, report: dict, out: str) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    lo, hi = GREASE_PAIR
    colors = {lo: "tab:blue", hi: "tab:red"}

    # Fig 10: balls 2, 3, 4 through the load zone (42.6 N, 1800 r/min, LGHP 2).
    c = cases[(lo, 42.6, 1800.0)]
    dt = c.t[1] - c.t[0]
    period_ball = 1.0 / c.bpfo
    k3 = int(np.argmax(c.outer_force[: int(1.2 / (c.bpfo / 8.0) / dt), 2]))
    a = max(0, k3 - int(1.6 * period_ball / dt))
    b = min(c.t.size, k3 + int(1.6 * period_ball / dt))
    fig, ax = plt.subplots(figsize=(8, 4.2))
    for j, col in zip((1, 2, 3), ("tab:green", "tab:orange", "tab:purple")):
        ax.plot((c.t[a:b] - c.t[k3]) * 1e3, c.outer_force[a:b, j], color=col, label=f"ball {j + 1}")
    ax.set_xlabel("time from ball 3 at the defect (ms)")
    ax.set_ylabel("ball-outer raceway contact force (N)")
    ax.set_title("Fig. 10 (model): outer contact forces of balls 2-4, 42.6 N, 1800 r/min, LGHP 2")
    ax.legend()
    ax.grid(alpha=0.3)
    ins = ax.inset_axes([0.03, 0.45, 0.25, 0.35])
    for j, col in zip((1, 2, 3), ("tab:green", "tab:orange", "tab:purple")):
        ins.plot((c.t[a:b] - c.t[k3]) * 1e3, c.outer_force[a:b, j], color=col)
    ins.set_ylim(0, 0.5)
    ins.set_title("unloaded: ~0.2 N", fontsize=8)
    ins.tick_params(labelsize=7)
    files.append(_save(fig, out, "fig10_contact_forces.png"))

    # Fig 11: one ball, two greases, both loads (one cage revolution centred on the defect passage).
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=False)
    for ax, load in zip(axes, (42.6, 23.0)):
        for g in GREASE_PAIR:
            c = cases[(g, load, 1800.0)]
            dt = c.t[1] - c.t[0]
            cage_T = 8.0 / c.bpfo
            first = c.outer_force[: int(1.05 * cage_T / dt), 2]
            k = int(np.argmax(first))
            a = max(0, k - int(0.5 * cage_T / dt))
            b = min(c.t.size, a + int(cage_T / dt))
            ang = (c.t[a:b] - c.t[k]) / cage_T * 360.0
            ax.plot(ang, c.outer_force[a:b, 2], color=colors[g], lw=1.0,
                    label=f"{g} (c_b = {c.damping_ns_per_m:.0f} N s/m)")
        ax.set_xlabel("cage angle from the defect (deg)")
        ax.set_ylabel("ball 3 outer contact force (N)")
        ax.set_title(f"({'a' if load > 30 else 'b'}) {load:g} N, 1800 r/min")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Fig. 11 (model): contact force of one ball with two greases")
    files.append(_save(fig, out, "fig11_contact_force_greases.png"))

    # Fig 12: spectra.
    fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for ax, load in zip(axes, (42.6, 23.0)):
        for g in GREASE_PAIR:
            c = cases[(g, load, 1800.0)]
            f, s = amplitude_spectrum(c.accel, c.fs)
            m = f <= 600.0
            ax.plot(f[m], s[m], color=colors[g], lw=0.9, label=g, alpha=0.85)
        for k in range(1, 7):
            ax.axvline(k * c.bpfo, color="0.6", ls=":", lw=0.8)
        ax.set_ylabel("amplitude (m/s^2)")
        ax.set_title(f"({'a' if load > 30 else 'b'}) {load:g} N, 1800 r/min; dotted: BPFO = {c.bpfo:.2f} Hz "
                     "and harmonics", fontsize=10)
        ax.legend()
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("frequency (Hz)")
    fig.suptitle("Fig. 12 (model): housing acceleration spectra with two greases")
    files.append(_save(fig, out, "fig12_spectra.png"))

    # Fig 13: orbits.
    fig, axes = plt.subplots(2, 3, figsize=(13, 8))
    for col, (load, speed) in enumerate(ORBIT_POINTS):
        for row, (name, attr) in enumerate((("inner ring", "inner_xy"), ("outer ring", "outer_xy"))):
            ax = axes[row, col]
            for g in GREASE_PAIR:
                c = cases[(g, load, speed)]
                xy = getattr(c, attr) * 1e6
                ax.plot(xy[:, 0] - xy[:, 0].mean(), xy[:, 1] - xy[:, 1].mean(), color=colors[g], lw=0.5,
                        label=g, alpha=0.8)
            ax.set_title(f"({'abcdef'[2 * col + row]}) {name}, {load:g} N, {speed:g} r/min", fontsize=10)
            ax.set_xlabel("x - mean (um)")
            ax.set_ylabel("y - mean (um)")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    fig.suptitle("Fig. 13 (model): ring-centre orbits (relative to their mean position)")
    fig.tight_layout()
    files.append(_save(fig, out, "fig13_orbits.png"))
    return files


def _save(fig, out: str, name: str) -> str:
    path = os.path.join(out, name)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def run(args) -> int:
    config = config_from_args(args)
    if not (math.isfinite(args.duration) and 0.2 <= args.duration <= 20.0):
        raise UserError("--duration: expected 0.2 to 20 seconds")
    check_output_dir(args.out, "--out", args.force, OUTPUT_FILES)
    try:
        os.makedirs(args.out, exist_ok=True)
    except OSError as exc:
        raise UserError(f"--out {args.out}: {exc.strerror}") from None
    cases, report = paper_trends(config, args.duration)
    files = plot_all(cases, report, args.out)
    path = os.path.join(args.out, "trends.json")
    with open(path, "w") as fh:
        json.dump(report, fh, indent=2, default=float)
    files.append(path)
    for chk in report["checks"]:
        print(f"{'PASS' if chk['pass'] else 'FAIL'}  {chk['check']}")
    print(f"{report['summary']['passed']} passed, {report['summary']['failed']} failed; wrote "
          + ", ".join(os.path.basename(f) for f in files) + f" to {args.out}")
    print("fig 14 (measured spectra): " + report["fig14"])
    return 0
