"""Benchmark of the streaming simulator (the RK4 hot loop).

Prints:
- real-time factor (simulated s per wall s, one core) of ``BearingSimulator.advance`` at the defaults;
- the same model written plainly (numpy right-hand side, ``scipy.integrate.solve_ivp``), measured in
  the same run, and the ratio of the two;
- time to first sample of a fresh process with the compiled kernels cached.

Run: ``python bench/bench_simulator.py [--seconds 5]``.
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

from bearing_sim_ros.model import kernel as K
from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.model.simulator import BearingSimulator


def plain_rhs_factory(sim: BearingSimulator):
    """The same equations of motion written plainly with numpy (what a user would write first)."""
    p = sim._p.copy()
    nb = sim.n_balls
    nq = 5 + nb
    base = 2 * np.pi * np.arange(nb) / nb
    d = sim.derived

    def rhs(t, y):
        theta = base + p[K.P_WC] * t
        c, s = np.cos(theta), np.sin(theta)
        q, v = y[:nq], y[nq:]
        rho, drho = q[4:4 + nb], v[4:4 + nb]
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
                rate_o[j] += (x / math.sqrt(rb * rb - x * x) - x / math.sqrt(ro * ro - x * x)) * np.sign(arc[j]) * ro * p[K.P_WC]
                delta_o[j] -= drop
                centre = math.copysign(half, arc[j])
            if delta_o[j] > 0:
                b = p[K.P_BCOEF] * math.sqrt(delta_o[j])
                g = lambda u: 0.75 * (np.clip(u, -1, 1) - np.clip(u, -1, 1) ** 3 / 3)
                share[j] = 1 - (g((half - centre) / b) - g((-half - centre) / b))
        f_in = np.maximum(p[K.P_KI] * np.clip(delta_i, 0, None) ** 1.5 + p[K.P_CB] * rate_i, 0)
        f_out = np.maximum(share * p[K.P_KO] * np.clip(delta_o, 0, None) ** 1.5 + p[K.P_CB] * rate_o, 0)
        dy = np.empty_like(y)
        dy[:nq] = v
        radial = f_in * (uix * c + uiy * s) - f_out * (uox * c + uoy * s)
        dy[nq + 4:nq + 4 + nb] = radial / p[K.P_MB] + rho * p[K.P_WC] ** 2 - p[K.P_G] * s
        dy[nq + 0] = (-np.sum(f_in * uix) - p[K.P_KS] * q[0] - p[K.P_CS] * v[0]) / p[K.P_MIN]
        dy[nq + 1] = (-np.sum(f_in * uiy) - p[K.P_KS] * q[1] - p[K.P_CS] * v[1] - p[K.P_MIN] * p[K.P_G]) / p[K.P_MIN]
        dy[nq + 2] = np.sum(f_out * uox) / p[K.P_MOUT]
        dy[nq + 3] = (np.sum(f_out * uoy) - p[K.P_FL] - p[K.P_MOUT] * p[K.P_G]) / p[K.P_MOUT]
        dy[nq + 4 + nb] = 0.0
        return dy

    return rhs


def time_to_first_sample() -> float:
    code = ("import time; t0 = time.perf_counter(); "
            "from bearing_sim_ros.model.simulator import BearingSimulator; "
            "s = BearingSimulator(); s.advance(1); print(time.perf_counter() - t0)")
    env = dict(os.environ)
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, env=env)  # fills the cache
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True, env=env)
    return float(out.stdout.strip())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0, help="simulated seconds for the RTF")
    parser.add_argument("--ivp-seconds", type=float, default=0.01, help="simulated seconds for solve_ivp")
    args = parser.parse_args()

    config = SimConfig()
    sim = BearingSimulator(config)
    sim.advance(200)  # warm
    fs = sim.sample_rate_hz
    chunk = int(0.1 * fs)
    n_chunks = int(round(args.seconds / 0.1))
    t0 = time.perf_counter()
    for _ in range(n_chunks):
        sim.advance(chunk)
    wall = time.perf_counter() - t0
    rtf = n_chunks * chunk / fs / wall
    print(f"streaming simulator: {n_chunks * chunk / fs:.1f} s simulated in {wall:.2f} s -> real-time factor "
          f"{rtf:.2f} (step {sim.step_s * 1e6:.3f} us, {sim.steps_per_sample} steps per sample at {fs:g} Hz)")

    # The plain model from the same state.
    ref = BearingSimulator(config)
    rhs = plain_rhs_factory(ref)
    y0 = ref._y.copy()
    # The plain model's ball angles start at theta = 2 pi j / Z + w_c t; shift time to match the phase.
    t_start = ref._phase[0] / ref._p[K.P_WC]
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (t_start, t_start + args.ivp_seconds), y0, method="RK45", rtol=1e-6, atol=1e-12,
                    max_step=ref.step_s)
    wall_ivp = time.perf_counter() - t0
    rtf_ivp = args.ivp_seconds / wall_ivp
    print(f"plain numpy + solve_ivp(RK45, rtol 1e-6): {args.ivp_seconds:g} s simulated in {wall_ivp:.2f} s "
          f"-> real-time factor {rtf_ivp:.4f} ({sol.nfev} right-hand-side calls)")
    # Same physics: outer-ring vertical displacement after the interval agrees.
    acc_ref = BearingSimulator(config)
    acc_ref.advance(int(round(args.ivp_seconds * fs)))
    print(f"check: outer-ring y after {args.ivp_seconds:g} s: compiled {acc_ref._y[3] * 1e6:.5f} um, "
          f"solve_ivp {sol.y[3, -1] * 1e6:.5f} um")
    print(f"speed-up of the compiled streaming simulator over solve_ivp: {rtf / rtf_ivp:.0f}x")
    print(f"time to first sample of a fresh process (kernels cached): {time_to_first_sample():.2f} s")


if __name__ == "__main__":
    main()
