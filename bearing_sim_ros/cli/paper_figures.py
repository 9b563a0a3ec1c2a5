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

import numpy as np

from ..workflows.paper_study import GREASE_PAIR, ORBIT_POINTS, amplitude_spectrum, paper_trends
from .common import add_config_args, add_force_arg, check_output_dir, config_from_args, float_range
from .errors import UserError

#: The files ``paper-figures`` writes into ``--out``.
OUTPUT_FILES = (
    "fig10_contact_forces.png",
    "fig11_contact_force_greases.png",
    "fig12_spectra.png",
    "fig13_orbits.png",
    "trends.json",
)


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "paper-figures",
        help="the paper's figures 10-13 from the model, with trends",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    parser.add_argument(
        "--duration",
        type=float_range(0.2, 20.0, "s"),
        default=1.0,
        metavar="S",
        help="simulated seconds per working point (default 1.0, 0.2 to 20; spectra resolution 1/S)",
    )
    add_config_args(parser)
    add_force_arg(parser)
    parser.set_defaults(func=run)


# ---------------------------------------------------------------------------------------------- plots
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
    for j, col in zip((1, 2, 3), ("tab:green", "tab:orange", "tab:purple"), strict=True):
        ax.plot((c.t[a:b] - c.t[k3]) * 1e3, c.outer_force[a:b, j], color=col, label=f"ball {j + 1}")
    ax.set_xlabel("time from ball 3 at the defect (ms)")
    ax.set_ylabel("ball-outer raceway contact force (N)")
    ax.set_title("Fig. 10 (model): outer contact forces of balls 2-4, 42.6 N, 1800 r/min, LGHP 2")
    ax.legend()
    ax.grid(alpha=0.3)
    ins = ax.inset_axes([0.03, 0.45, 0.25, 0.35])
    for j, col in zip((1, 2, 3), ("tab:green", "tab:orange", "tab:purple"), strict=True):
        ins.plot((c.t[a:b] - c.t[k3]) * 1e3, c.outer_force[a:b, j], color=col)
    ins.set_ylim(0, 0.5)
    ins.set_title("unloaded: ~0.2 N", fontsize=8)
    ins.tick_params(labelsize=7)
    files.append(_save(fig, out, "fig10_contact_forces.png"))

    # Fig 11: one ball, two greases, both loads (one cage revolution centred on the defect passage).
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=False)
    for ax, load in zip(axes, (42.6, 23.0), strict=True):
        for g in GREASE_PAIR:
            c = cases[(g, load, 1800.0)]
            dt = c.t[1] - c.t[0]
            cage_T = 8.0 / c.bpfo
            first = c.outer_force[: int(1.05 * cage_T / dt), 2]
            k = int(np.argmax(first))
            a = max(0, k - int(0.5 * cage_T / dt))
            b = min(c.t.size, a + int(cage_T / dt))
            ang = (c.t[a:b] - c.t[k]) / cage_T * 360.0
            ax.plot(
                ang, c.outer_force[a:b, 2], color=colors[g], lw=1.0, label=f"{g} (c_b = {c.damping_ns_per_m:.0f} N s/m)"
            )
        ax.set_xlabel("cage angle from the defect (deg)")
        ax.set_ylabel("ball 3 outer contact force (N)")
        ax.set_title(f"({'a' if load > 30 else 'b'}) {load:g} N, 1800 r/min")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Fig. 11 (model): contact force of one ball with two greases")
    files.append(_save(fig, out, "fig11_contact_force_greases.png"))

    # Fig 12: spectra.
    fig, axes = plt.subplots(2, 1, figsize=(9, 6.5), sharex=True)
    for ax, load in zip(axes, (42.6, 23.0), strict=True):
        for g in GREASE_PAIR:
            c = cases[(g, load, 1800.0)]
            f, s = amplitude_spectrum(c.accel, c.fs)
            m = f <= 600.0
            ax.plot(f[m], s[m], color=colors[g], lw=0.9, label=g, alpha=0.85)
        for k in range(1, 7):
            ax.axvline(k * c.bpfo, color="0.6", ls=":", lw=0.8)
        ax.set_ylabel("amplitude (m/s^2)")
        ax.set_title(
            f"({'a' if load > 30 else 'b'}) {load:g} N, 1800 r/min; dotted: BPFO = {c.bpfo:.2f} Hz and harmonics",
            fontsize=10,
        )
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
                ax.plot(
                    xy[:, 0] - xy[:, 0].mean(), xy[:, 1] - xy[:, 1].mean(), color=colors[g], lw=0.5, label=g, alpha=0.8
                )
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
    print(
        f"{report['summary']['passed']} passed, {report['summary']['failed']} failed; wrote "
        + ", ".join(os.path.basename(f) for f in files)
        + f" to {args.out}"
    )
    print("fig 14 (measured spectra): " + report["fig14"])
    return 0
