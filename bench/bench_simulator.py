"""Benchmark of the streaming simulator (the RK4 hot loop and the exponential RK4 kernel).

Prints, in one run:
- real-time factor of ``BearingSimulator.advance`` at the defaults, one core, as simulated s per wall s AND
  per CPU s of this process (on a shared machine the wall figure is inflated by the other processes; the
  CPU figure much less), with the reference classical RK4 (``solver.scheme = rk4`` at ``solver.step_s``) and
  with the exponential scheme (``--scheme``, default krogstad_rk4) at its default ``solver.exp_step_s`` and
  at each steps-per-sample of ``--rtf-steps`` (default 4: 12.5 us at 20 kHz), side by side;
- the same model written plainly (numpy right-hand side, ``scipy.integrate.solve_ivp``), measured in
  the same run, and the ratios;
- the agreement of both kernels with classical RK4 at a much smaller step (``--ref-steps`` steps per
  sample, default 40: 1.25 us at 20 kHz) at the defaults and at the paper's corner points: relative
  differences of the RMS, the BPFO line of the squared envelope spectrum, the damping ratio and the band
  levels up to 0.45 fs (:mod:`bearing_sim_ros.analysis.scheme_agreement`);
- with ``--convergence 2,3,4,5`` (default 4): the same agreement of the exponential scheme at those steps
  per sample; for each run the worst band (its range and reference level re the strongest band) and the
  largest band difference relative to the whole spectrum;
- the share of the exponential scheme's steps redone as sub-steps at a defect crossing;
- time to first sample of a fresh process with the compiled kernels cached;
- the machine's load average before and after (the CPU may be shared).

Run: ``python bench/bench_simulator.py [--seconds 5] [--scheme krogstad_rk4] [--convergence 3,4,5]``
(about 2 minutes alone on a 2 GHz core).
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

from bearing_sim_ros.analysis.scheme_agreement import agreement, band_edges
from bearing_sim_ros.model import kernel as K
from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.model.simulator import BearingSimulator

#: The defaults and the paper's corner points (grease, load N, speed r/min).
POINTS = {
    "defaults (LGHP2, 42.6 N, 1800 r/min)": {},
    "LGEV2, 23 N, 1200 r/min": {"grease": "LGEV2", "load_n": 23.0, "speed_rpm": 1200.0},
    "LGHP2, 23 N, 1200 r/min": {"grease": "LGHP2", "load_n": 23.0, "speed_rpm": 1200.0},
    "LGEV2, 42.6 N, 1800 r/min": {"grease": "LGEV2", "load_n": 42.6, "speed_rpm": 1800.0},
}


def plain_rhs_factory(sim: BearingSimulator):
    """The same equations of motion written plainly with numpy (what a user would write first)."""
    p = sim.parameter_vector()
    nb = sim.n_balls
    nq = K.n_positions(nb)
    balls = K.ball_slice(nb)
    base = sim.ball_angles(0.0)
    d = sim.derived

    def rhs(t, y):
        theta = base + p[K.P_WC] * t
        c, s = np.cos(theta), np.sin(theta)
        q, v = y[:nq], y[nq:]
        rho, drho = q[balls], v[balls]
        bx, by = rho * c, rho * s
        bvx = drho * c - rho * p[K.P_WC] * s
        bvy = drho * s + rho * p[K.P_WC] * c
        dxi, dyi = bx - q[0], by - q[1]
        di = np.hypot(dxi, dyi)
        uix, uiy = dxi / di, dyi / di
        delta_i = p[K.P_RI] + p[K.P_RB] - di
        rate_i = -(uix * (bvx - v[0]) + uiy * (bvy - v[1]))
        dxo, dyo = bx - q[2], by - q[3]
        do = np.hypot(dxo, dyo)
        uox, uoy = dxo / do, dyo / do
        delta_o = do + p[K.P_RB] - p[K.P_RO]
        rate_o = uox * (bvx - v[2]) + uoy * (bvy - v[3])
        share = np.ones(nb)
        # defect
        ang = np.arctan2(s * p[K.P_DEF_COS] - c * p[K.P_DEF_SIN], c * p[K.P_DEF_COS] + s * p[K.P_DEF_SIN])
        arc = d.outer_race_radius * ang
        half = p[K.P_DEF_HALF]
        near = np.abs(arc) < half + 5 * p[K.P_BCOEF] * math.sqrt(20e-6)
        for j in np.nonzero(near)[0]:
            centre = arc[j]
            if abs(arc[j]) < half:
                x = half - abs(arc[j])
                rb, ro = p[K.P_RB], p[K.P_RO]
                drop = (rb - math.sqrt(rb * rb - x * x)) - (ro - math.sqrt(ro * ro - x * x))
                rate_o[j] += (
                    (x / math.sqrt(rb * rb - x * x) - x / math.sqrt(ro * ro - x * x)) * np.sign(arc[j]) * ro * p[K.P_WC]
                )
                delta_o[j] -= drop
                centre = math.copysign(half, arc[j])
            if delta_o[j] > 0:
                b = p[K.P_BCOEF] * math.sqrt(delta_o[j])

                def g(u):
                    return 0.75 * (np.clip(u, -1, 1) - np.clip(u, -1, 1) ** 3 / 3)

                share[j] = 1 - (g((half - centre) / b) - g((-half - centre) / b))
        f_in = np.maximum(p[K.P_KI] * np.clip(delta_i, 0, None) ** 1.5 + p[K.P_CB] * rate_i, 0)
        f_out = np.maximum(share * p[K.P_KO] * np.clip(delta_o, 0, None) ** 1.5 + p[K.P_CB] * rate_o, 0)
        dy = np.empty_like(y)
        dy[:nq] = v
        radial = f_in * (uix * c + uiy * s) - f_out * (uox * c + uoy * s)
        dy[nq + K.BALL_DOF0 : nq + K.BALL_DOF0 + nb] = radial / p[K.P_MB] + rho * p[K.P_WC] ** 2 - p[K.P_G] * s
        dy[nq + 0] = (-np.sum(f_in * uix) - p[K.P_KS] * q[0] - p[K.P_CS] * v[0]) / p[K.P_MIN]
        dy[nq + 1] = (-np.sum(f_in * uiy) - p[K.P_KS] * q[1] - p[K.P_CS] * v[1] - p[K.P_MIN] * p[K.P_G]) / p[K.P_MIN]
        dy[nq + 2] = np.sum(f_out * uox) / p[K.P_MOUT]
        dy[nq + 3] = (np.sum(f_out * uoy) - p[K.P_FL] - p[K.P_MOUT] * p[K.P_G]) / p[K.P_MOUT]
        dy[nq + K.sensor_index(nb)] = 0.0
        return dy

    return rhs


def time_to_first_sample() -> float:
    code = (
        "import time; t0 = time.perf_counter(); "
        "from bearing_sim_ros.model.simulator import BearingSimulator; "
        "s = BearingSimulator(); s.advance(1); print(time.perf_counter() - t0)"
    )
    env = dict(os.environ)
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, env=env)  # fills the cache
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env)
    return float(out.stdout.strip())


def real_time_factor(config: SimConfig, seconds: float) -> tuple[float, float, BearingSimulator]:
    """Simulated seconds per wall second and per CPU second (this process) of ``advance`` in 0.1 s chunks,
    each the best of three thirds of ``seconds``."""
    sim = BearingSimulator(config)
    sim.advance(200)  # warm
    fs = sim.sample_rate_hz
    chunk = int(0.1 * fs)
    n_chunks = max(1, int(round(seconds / 0.3)))
    best_wall = best_cpu = 0.0
    for _ in range(3):
        t0 = time.perf_counter()
        c0 = time.process_time()
        for _ in range(n_chunks):
            sim.advance(chunk)
        simulated = n_chunks * chunk / fs
        best_cpu = max(best_cpu, simulated / max(time.process_time() - c0, 1e-9))
        best_wall = max(best_wall, simulated / (time.perf_counter() - t0))
    return best_wall, best_cpu, sim


def agreement_table(scheme: str, seconds: float, ref_steps: int, convergence: list[int]) -> None:
    """Agreement of RK4 (default step) and ``scheme`` (default step, and each steps-per-sample in
    ``convergence``) with RK4 at ``ref_steps`` steps per sample, at each of :data:`POINTS`."""
    print(
        f"\nagreement with classical RK4 at {ref_steps} steps per sample, {seconds:g} s of signal "
        "(relative differences; band: max over 18 bands to 0.45 fs / within 20 dB of the strongest / "
        "energy-weighted):"
    )
    for name, over in POINTS.items():
        base = SimConfig({**over, "solver.scheme": "rk4"})
        fs = float(base["sample_rate_hz"])
        ref = BearingSimulator(base.replace({"solver.step_s": 1.0 / (fs * ref_steps)}))
        n = int(round(seconds * fs))
        x_ref = ref.advance(n)
        bpfo = ref.fault_frequencies().bpfo
        runs = [("rk4", base)]
        runs.append((scheme, base.replace({"solver.scheme": scheme})))
        for m in convergence:
            runs.append(
                (f"{scheme} M={m}", base.replace({"solver.scheme": scheme, "solver.exp_step_s": 1.0 / (fs * m)}))
            )
        print(f"  {name}:")
        for label, cfg in runs:
            try:
                sim = BearingSimulator(cfg)
            except Exception as exc:  # a step the stability check refuses
                print(f"    {label:22s} refused: {str(exc)[:150]}")
                continue
            a = agreement(sim.advance(n), x_ref, fs, bpfo)
            worst = int(np.argmax(a.band_levels))
            edges = band_edges(fs)
            print(
                f"    {label:22s} step {sim.step_s * 1e6:6.2f} us: rms {a.rms:8.2e}  bpfo line {a.bpfo_line:8.2e}  "
                f"zeta {a.zeta:8.2e} (ref {a.zeta_ref:.4f})  band {a.band_max:8.2e} / {a.band_top:8.2e} / "
                f"{a.band_weighted:8.2e}  {'PASS' if a.worst() <= 0.01 and a.band_top <= 0.01 else 'FAIL'} 1 % "
                f"(every band: {'PASS' if a.band_max <= 0.01 else 'FAIL'}; worst band {edges[worst] / 1e3:.1f}-"
                f"{edges[worst + 1] / 1e3:.1f} kHz at {a.band_ref_db[worst]:.0f} dB; of total {a.band_of_total:7.1e})"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds for the RTF")
    parser.add_argument("--ivp-seconds", type=float, default=0.01, help="simulated seconds for solve_ivp")
    parser.add_argument("--scheme", default="krogstad_rk4", choices=K.EXP_SCHEMES, help="exponential scheme")
    parser.add_argument("--check-seconds", type=float, default=0.5, help="signal length of the agreement checks")
    parser.add_argument("--ref-steps", type=int, default=40, help="steps per sample of the reference RK4")
    parser.add_argument("--convergence", default="4", help="steps per sample of the scheme to tabulate, e.g. 3,4,5")
    parser.add_argument("--rtf-steps", default="4", help="steps per sample of the scheme to time as well, e.g. 4")
    args = parser.parse_args()
    print(
        f"load average before: {os.getloadavg()[0]:.2f} (1 min) on {os.cpu_count()} CPUs; real-time factors are "
        "simulated s per wall s / per CPU s of this process (one core; wall is inflated on a shared machine)"
    )

    config = SimConfig({"solver.scheme": "rk4"})
    rtf, rtf_cpu, sim = real_time_factor(config, args.seconds)
    fs = sim.sample_rate_hz
    print(
        f"reference RK4:        real-time factor {rtf:6.2f} wall / {rtf_cpu:6.2f} CPU (step {sim.step_s * 1e6:.3f} us, "
        f"{sim.steps_per_sample} steps per sample at {fs:g} Hz)"
    )
    exp_cfgs = [config.replace({"solver.scheme": args.scheme})]
    for m in (int(v) for v in args.rtf_steps.split(",") if v.strip()):
        exp_cfgs.append(config.replace({"solver.scheme": args.scheme, "solver.exp_step_s": 1.0 / (fs * m)}))
    rtf_exp = 0.0
    for i, cfg in enumerate(exp_cfgs):
        w, c, s_exp = real_time_factor(cfg, args.seconds)
        rtf_exp = w if i == 0 else rtf_exp
        print(
            f"{args.scheme + (' (default)' if i == 0 else ''):21s} real-time factor {w:6.2f} wall / {c:6.2f} CPU "
            f"(step {s_exp.step_s * 1e6:.3f} us, {s_exp.steps_per_sample} steps per sample; "
            f"{s_exp.refined_steps / s_exp.steps_taken:.2%} of the steps redone as sub-steps at a defect crossing) -> "
            f"{w / rtf:.2f}x wall, {c / rtf_cpu:.2f}x CPU the reference"
        )

    # The plain model from the same state.
    ref = BearingSimulator(config)
    rhs = plain_rhs_factory(ref)
    y0 = ref.state
    # The plain model's ball angles start at theta = 2 pi j / Z + w_c t; shift time to match the phase.
    t_start = ref.cage_angle_rad / ref.parameter_vector()[K.P_WC]
    t0 = time.perf_counter()
    c0 = time.process_time()
    sol = solve_ivp(
        rhs, (t_start, t_start + args.ivp_seconds), y0, method="RK45", rtol=1e-6, atol=1e-12, max_step=ref.step_s
    )
    wall_ivp = time.perf_counter() - t0
    cpu_ivp = time.process_time() - c0
    rtf_ivp = args.ivp_seconds / wall_ivp
    print(
        f"plain numpy + solve_ivp(RK45, rtol 1e-6): {args.ivp_seconds:g} s simulated in {wall_ivp:.2f} s wall, "
        f"{cpu_ivp:.2f} s CPU -> real-time factor {rtf_ivp:.4f} wall / {args.ivp_seconds / cpu_ivp:.4f} CPU "
        f"({sol.nfev} right-hand-side calls)"
    )
    # Same physics: outer-ring vertical displacement after the interval agrees.
    acc_ref = BearingSimulator(config)
    acc_ref.advance(int(round(args.ivp_seconds * fs)))
    print(
        f"check: outer-ring y after {args.ivp_seconds:g} s: compiled {acc_ref.state[3] * 1e6:.5f} um, "
        f"solve_ivp {sol.y[3, -1] * 1e6:.5f} um"
    )
    print(f"speed-up over solve_ivp (wall): reference RK4 {rtf / rtf_ivp:.0f}x, {args.scheme} {rtf_exp / rtf_ivp:.0f}x")
    conv = [int(v) for v in args.convergence.split(",") if v.strip()]
    agreement_table(args.scheme, args.check_seconds, args.ref_steps, conv)
    print(f"\ntime to first sample of a fresh process (kernels cached): {time_to_first_sample():.2f} s")
    print(f"load average after: {os.getloadavg()[0]:.2f} (1 min)")


if __name__ == "__main__":
    main()
