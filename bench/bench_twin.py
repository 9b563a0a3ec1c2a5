"""A virtual CWRU rig (issue 14): fit the twin on CWRU 130, hold it out on 132, 197 and 144.

    python bench/bench_twin.py [--duration 2] [--write-profile config/profiles/cwru_12k_de.yaml] [--json OUT]

Fits :func:`bearing_sim_ros.discrepancy.twin.fit_twin` (transfer path with the number of modes chosen by BIC,
machine background, acquisition; load and defect width as nuisances, gain inside its bounds) on the first
``--duration`` s of CWRU 130 (drive end, 12 kHz), optionally writes the fitted model as a profile, then for
each record (130 fitted; 132 other load and speed, 197 0.014 in defect, 144 defect at 3 o'clock: held out,
only the record's own conditions changed) prints:

- the discrepancy workflow's gap (``discrepancy.search.Problem``: the same ~33 gain-invariant features) of the
  baseline (load and broadband level fitted as nuisances, as ``bearing-sim discrepancy`` does) and of the twin;
- the fraction of Welch-PSD bins (1024 points) in 100 Hz - 0.45 fs where the twin is within 6 dB of the record;
- the monitor's figures (analysis.streaming.analyze_window: BPFO envelope SNR, kurtosis, crest factor, damping
  ratio; and the spectral centroid) on both;
- with ``--contributions N``: each record's N largest per-feature shares of gap^2 (``r_i^2 / n``), before and
  after, with the features' measured, baseline and twin values (docs/realism.md's table).

The twin's gap is evaluated with its own sensor noise after its chain (``twin.evaluate_twin``).
``--profile P`` evaluates a stored profile without fitting; ``--refine-from P --refine-evals N`` runs only the
fit's stage 2 (``twin.refine_on_features``, on 130's features) from a profile; ``--preload 187.5`` adds the
motor bearing's axial spring preload to every record's conditions (baseline and twin).

Targets (issue 14): gap after <= 40 % of gap before on every held-out record; PSD within 6 dB on >= 80 %.
Times: CPU (process_time) and wall; the machine may be shared.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from scipy.io import loadmat
from scipy.signal import welch

from bearing_sim_ros.analysis.streaming import analyze_window
from bearing_sim_ros.discrepancy.search import Problem, fit_load
from bearing_sim_ros.discrepancy.twin import evaluate_twin, fit_twin, psd_within_db, refine_on_features
from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.model.geometry import get_bearing
from bearing_sim_ros.model.simulator import BearingSimulator
from bearing_sim_ros.workflows.fault_kinds import CWRU_MOTOR_PRELOAD_N

REPO = Path(__file__).resolve().parents[1]
DATA = Path(os.environ.get("BEARING_DATA_DIR") or REPO.parent / "shared" / "data")
G = 9.80665
IN_MM = 25.4

#: The README's conditions (CWRU 12 kHz drive end): 6205, defect in our (top) load zone, cut-off 0.47 fs
#: (``--preload`` adds the motor bearing's axial spring preload).
CONDITIONS: dict[str, Any] = {
    "bearing": "6205",
    "sample_rate_hz": 12000.0,
    "defect.width_mm": 0.178,
    "defect.depth_mm": 0.279,
    "defect.angle_deg": 90.0,
    "solver.antialias_cutoff": 0.47,
}
#: label -> (file, channel, own conditions)
RECORDS: dict[str, tuple[str, str, dict[str, Any]]] = {
    "130": ("cwru/12k_Drive_End_OR007@6_0_130.mat", "X130_DE_time", {"speed_rpm": 1796.0}),
    "132": ("cwru/12k_Drive_End_OR007@6_2_132.mat", "X132_DE_time", {"speed_rpm": 1750.0}),
    "197": (
        "cwru/12k_Drive_End_OR014@6_0_197.mat",
        "X197_DE_time",
        {"speed_rpm": 1796.0, "defect.width_mm": 0.014 * IN_MM},
    ),
    "144": ("cwru/12k_Drive_End_OR007@3_0_144.mat", "X144_DE_time", {"speed_rpm": 1797.0, "defect.angle_deg": 0.0}),
}
ROLES = {
    "130": "fitted",
    "132": "held out (load 2 hp, 1750 r/min)",
    "197": "held out (0.014 in)",
    "144": "held out (3 o'clock)",
}


def load_record(label: str, duration_s: float) -> tuple[np.ndarray, SimConfig]:
    """The record (m/s^2, read as g) and the baseline configuration at its own conditions."""
    path, key, own = RECORDS[label]
    x = np.asarray(loadmat(DATA / path, squeeze_me=True)[key], float) * G
    base = SimConfig({**CONDITIONS, **own})
    return x[: int(duration_s * base["sample_rate_hz"])], base


def twin_config(profile: dict[str, Any], base: SimConfig) -> SimConfig:
    """The twin at another record's conditions: the fitted chain, background, load and gain kept; the defect
    width nuisance kept as the same factor on the record's nominal width."""
    changes = {k: v for k, v in profile.items() if k not in CONDITIONS and k != "speed_rpm"}
    if profile.get("effects.defect_size.enabled"):
        factor = profile["effects.defect_size.width_mm"] / profile["defect.width_mm"]
        changes["effects.defect_size.width_mm"] = factor * base["defect.width_mm"]
    return base.replace(changes)


def monitor_figures(x: np.ndarray, config: SimConfig) -> dict[str, float]:
    """The monitor's figures on a record: BPFO envelope SNR (dB), kurtosis, crest factor, damping ratio of the
    ring-downs (the monitor's fit), spectral centroid (Hz, of the Welch PSD up to 0.45 fs)."""
    fs = float(config["sample_rate_hz"])
    r = analyze_window(x, fs, get_bearing(config["bearing"]), config["speed_rpm"] / 60.0, damping=True)
    f, p = welch(x - x.mean(), fs, nperseg=1024)
    sel = f <= 0.45 * fs
    zeta = r.damping.zeta if r.damping is not None else float("nan")
    return {
        "snr_db": float(r.metrics["bpfo"].snr_db),
        "kurtosis": float(r.kurtosis),
        "crest": float(r.crest_factor),
        "centroid_hz": float(np.sum(f[sel] * p[sel]) / np.sum(p[sel])),
        "zeta": float(zeta),
    }


def twin_params(base: SimConfig, twin: SimConfig) -> dict[str, Any]:
    """The twin's parameters that differ from the baseline ``base`` (and every effect's), seed excepted."""
    params = {k: twin[k] for k in twin.to_dict() if twin[k] != base[k] or k.startswith("effects.")}
    return {k: v for k, v in params.items() if k != "seed"}


def evaluations(x: np.ndarray, base: SimConfig, twin: SimConfig, keep_signal: bool = False) -> tuple[Any, Any, Any]:
    """The discrepancy workflow on the record ``x``: (problem, baseline evaluation with the load and broadband
    nuisances fitted as ``bearing-sim discrepancy`` does, twin evaluation with the twin's own sensor noise after
    its chain: :func:`~bearing_sim_ros.discrepancy.twin.evaluate_twin`). ``keep_signal``: the evaluations keep
    their simulated signals (the baseline's at gain 1: scale it by its ``.gain``; the twin's at its own level)."""
    problem = Problem.build(x, base)
    load, before = fit_load(problem)
    if keep_signal:
        before = problem.evaluate(before.params, keep_signal=True)
    after = evaluate_twin(problem, twin_params(base, twin), keep_signal=keep_signal)
    return problem, before, after


def gaps(x: np.ndarray, base: SimConfig, twin: SimConfig) -> tuple[float, float]:
    """The discrepancy workflow's gap of the baseline (load and broadband nuisances fitted) and of the twin."""
    _, before, after = evaluations(x, base, twin)
    return float(before.gap), float(after.gap)


def contributions(problem: Any, ev: Any) -> dict[str, float]:
    """Each feature's share of an evaluation's gap squared: ``r_i^2 / n`` (they sum to ``gap^2``), by name."""
    n = max(problem.n_features, 1)
    return {name: float(r * r / n) for name, r in zip(problem.meas.names, ev.residuals, strict=True)}


def write_profile(
    path: str, params: dict[str, Any], base: SimConfig, fit: Any, notes: tuple[str, ...] = (), command: str = ""
) -> None:
    """Write the twin ``params`` fitted at the conditions ``base`` as a ROS parameter file (a profile); ``fit`` is
    the :class:`~bearing_sim_ros.discrepancy.twin.TwinFit` (None: the parameters were refined from a profile),
    ``notes`` further header lines and ``command`` the command that wrote it. The profile sets ``realism:
    clean``: its chain is the whole measurement chain, so the sensor's realistic defaults must not add theirs."""
    flat = {
        "realism": "clean",
        **{k: base[k] for k in ("bearing", "sample_rate_hz", "speed_rpm")},
        **CONDITIONS,
        **params,
    }
    if command:
        notes = (*notes, f"Written by: {command}")
    flat = {k: (float(v) if isinstance(v, np.floating) else v) for k, v in flat.items()}
    if fit is None:
        head = (
            "# A virtual CWRU rig (issue 14): the bearing model with the measurement chain and machine background\n"
            "# fitted to CWRU 12 kHz drive-end record 130 (0.007 in outer-race fault at 6 o'clock, 0 hp, 1796 r/min)\n"
            "# by bench/bench_twin.py (discrepancy/twin.py). Output in m/s^2 (the record read as g).\n"
            + "".join(f"# {n}\n" for n in notes)
            + "# Use: bearing-sim simulate --config config/profiles/cwru_12k_de.yaml ...\n"
            "#      ros2 run bearing_sim_ros bearing_sensor --ros-args --params-file config/profiles/cwru_12k_de.yaml\n"
        )
        body = yaml.safe_dump({"/**": {"ros__parameters": flat}}, sort_keys=False, default_flow_style=False)
        Path(path).write_text(head + body)
        return
    head = (
        "# A virtual CWRU rig (issue 14): the bearing model with the measurement chain and machine background fitted\n"
        "# to CWRU 12 kHz drive-end record 130 (0.007 in outer-race fault at 6 o'clock, 0 hp, 1796 r/min) by\n"
        "# bench/bench_twin.py (discrepancy/twin.py: log-PSD fit, number of modes by BIC). Output in m/s^2 (the\n"
        "# record read as g). Nuisances: load and defect width from candidate grids, gain inside its bounds.\n"
        f"# Fit: {fit.n_modes} modes (BIC by modes {', '.join(f'{n}: {b:.0f}' for n, b in fit.bic_by_modes.items())}),"
        f" log-PSD residual {fit.rms_db:.1f} dB RMS, {100 * fit.within_6db:.0f} % of the bins within 6 dB.\n"
        + "".join(f"# note: {n}\n" for n in fit.notes)
        + "".join(f"# {n}\n" for n in notes)
        + "# Use: bearing-sim simulate --config config/profiles/cwru_12k_de.yaml ...\n"
        "#      ros2 run bearing_sim_ros bearing_sensor --ros-args --params-file config/profiles/cwru_12k_de.yaml\n"
    )
    body = yaml.safe_dump({"/**": {"ros__parameters": flat}}, sort_keys=False, default_flow_style=False)
    Path(path).write_text(head + body)


def _command(argv: list[str] | None) -> str:
    """This run's command line (relative to the repository), for the profile's header."""
    return " ".join(["python bench/bench_twin.py", *(sys.argv[1:] if argv is None else argv)])


def read_profile(path: str) -> dict[str, Any]:
    data = yaml.safe_load(Path(path).read_text())
    return dict(data["/**"]["ros__parameters"])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=2.0, help="seconds of each record (default 2)")
    ap.add_argument("--profile", help="use this profile instead of fitting")
    ap.add_argument("--write-profile", help="write the fitted model here")
    ap.add_argument("--records", default="130,132,197,144")
    ap.add_argument(
        "--refine-evals", type=int, default=40, help="stage-2 simulations on the features (0: PSD fit only)"
    )
    ap.add_argument("--loads", default="50,100,200", help="candidate loads of the nuisance (N)")
    ap.add_argument("--widths", default="1,0.5", help="candidate factors on the nominal defect width")
    ap.add_argument(
        "--housing-masses", default="none", help="candidate outer ring + housing masses (kg; none = the model's)"
    )
    ap.add_argument(
        "--preload",
        type=float,
        default=0.0,
        help=f"axial spring preload of the motor bearing (N; SKF's rule: {CWRU_MOTOR_PRELOAD_N:g}; default 0, "
        "the stored profile's model)",
    )
    ap.add_argument(
        "--contributions",
        type=int,
        default=0,
        metavar="N",
        help="also print each record's N largest per-feature shares of gap^2, before and after (0: none)",
    )
    ap.add_argument(
        "--refine-from",
        metavar="PROFILE",
        help="instead of the PSD fit: start from this profile's chain and run only stage 2 (--refine-evals) on 130",
    )
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    if args.preload:
        CONDITIONS["axial_preload_n"] = args.preload
    t0, c0 = time.perf_counter(), time.process_time()
    x130, base130 = load_record("130", args.duration)
    if args.profile:
        profile = read_profile(args.profile)
    elif args.refine_from:
        start = read_profile(args.refine_from)
        params = {k: v for k, v in start.items() if k not in CONDITIONS and k not in ("bearing", "speed_rpm")}
        params = {k: v for k, v in params.items() if k != "sample_rate_hz"}
        params, (chi_a, chi_b) = refine_on_features(x130, base130, params, args.refine_evals)
        profile = {**CONDITIONS, "speed_rpm": base130["speed_rpm"], **params}
        note = (
            f"stage 2 only, from {Path(args.refine_from).name}: {args.refine_evals} evaluations on 130's features, "
            f"chi2 {chi_a:.0f} -> {chi_b:.0f}"
        )
        print(note)
        if args.write_profile:
            write_profile(args.write_profile, params, base130, None, (note,), command=_command(argv))
    else:
        fit = fit_twin(
            x130,
            base130,
            loads=tuple(float(v) for v in args.loads.split(",")),
            widths=tuple(float(v) for v in args.widths.split(",")),
            refine_evals=args.refine_evals,
            housing_masses=tuple(None if v == "none" else float(v) for v in args.housing_masses.split(",")),
        )
        profile = {**CONDITIONS, "speed_rpm": base130["speed_rpm"], **fit.params}
        print(
            f"fit on 130: {fit.n_modes} modes, load {fit.load_n:g} N, gain {fit.gain:.3g}, "
            f"log-PSD residual {fit.rms_db:.1f} dB, {100 * fit.within_6db:.0f} % within 6 dB; BIC {fit.bic_by_modes}"
        )
        for n in fit.notes:
            print("note:", n)
        if args.write_profile:
            write_profile(args.write_profile, fit.params, base130, fit, command=_command(argv))
    print(f"fit: {time.process_time() - c0:.0f} s CPU, {time.perf_counter() - t0:.0f} s wall")
    rows = {}
    head = f"{'record':6s} {'role':34s} {'gap before':>10s} {'gap after':>9s} {'ratio':>6s} {'PSD<=6dB':>8s}"
    print(head)
    for label in args.records.split(","):
        x, base = load_record(label, args.duration)
        twin = twin_config(profile, base)
        y = BearingSimulator(twin).advance(x.size)
        problem, ev_before, ev_after = evaluations(x, base, twin)
        before, after = float(ev_before.gap), float(ev_after.gap)
        within = psd_within_db(y, x, float(base["sample_rate_hz"]))
        mf_real, mf_twin = monitor_figures(x, base), monitor_figures(y, twin)
        rows[label] = {
            "role": ROLES[label],
            "gap_before": before,
            "gap_after": after,
            "ratio": after / before,
            "psd_within_6db": within,
            "monitor_real": mf_real,
            "monitor_twin": mf_twin,
            "contrib_before": contributions(problem, ev_before),
            "contrib_after": contributions(problem, ev_after),
            "features": {
                name: {"measured": float(m), "before": float(b), "after": float(a)}
                for name, m, b, a in zip(
                    problem.meas.names,
                    problem.meas.values,
                    ev_before.features.values,
                    ev_after.features.values,
                    strict=True,
                )
            },
        }
        print(f"{label:6s} {ROLES[label]:34s} {before:10.2f} {after:9.2f} {after / before:6.2f} {100 * within:7.0f}%")
    print(f"\n{'record':6s} {'figure':12s} {'real':>9s} {'twin':>9s}")
    for label, row in rows.items():
        for k in row["monitor_real"]:
            print(f"{label:6s} {k:12s} {row['monitor_real'][k]:9.4g} {row['monitor_twin'][k]:9.4g}")
    if args.contributions:
        print(f"\nper-feature share of gap^2 (r^2 / n; sum = gap^2), the {args.contributions} largest before or after")
        for label, row in rows.items():
            cb, ca, feats = row["contrib_before"], row["contrib_after"], row["features"]
            top = sorted(cb, key=lambda k: -max(cb[k], ca[k]))[: args.contributions]
            print(f"{label}: gap^2 {sum(cb.values()):.1f} -> {sum(ca.values()):.1f}")
            print(f"  {'feature':16s} {'before':>7s} {'after':>7s} {'measured':>9s} {'baseline':>9s} {'twin':>9s}")
            for k in top:
                v = feats[k]
                print(f"  {k:16s} {cb[k]:7.2f} {ca[k]:7.2f} {v['measured']:9.3g} {v['before']:9.3g} {v['after']:9.3g}")
    print(f"total: {time.process_time() - c0:.0f} s CPU, {time.perf_counter() - t0:.0f} s wall (machine shared)")
    if args.json:
        Path(args.json).write_text(json.dumps({"profile": profile, "rows": rows}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
