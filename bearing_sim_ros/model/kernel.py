"""The compiled hot loop: right-hand side of the bearing's equations of motion and fixed-step RK4.

Everything here is numba-compiled (``cache=True``) and allocation-free per step. The simulator
(:mod:`bearing_sim_ros.model.simulator`) packs parameters into a float64 vector ``p`` (indices below),
owns the state, and calls :func:`integrate` once per chunk of output samples.

State ``y`` (float64, length ``2 * nq``, ``nq = 5 + Z``): positions then velocities of
``x_i, y_i`` (inner ring + shaft centre), ``x_o, y_o`` (outer ring + housing centre), ``rho_1..rho_Z``
(ball radial coordinates) and ``y_s`` (sprung sensor mass, the housing-resonance effect; integrated always,
read only when that effect is on). Units: m, m/s; y is vertical, up.

Trigonometry is hoisted out of the RK4 stages: the cage angle's cosine and sine are taken once per step
and rotated to the mid and end points; each ball's angle is the cage angle plus a fixed offset whose
cosine and sine are precomputed, so a stage costs no trigonometric call unless the defect or waviness
needs one for a ball near it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# Parameter vector layout.
P_KI = 0          # inner contact stiffness (N/m^1.5)
P_KO = 1          # outer contact stiffness (N/m^1.5)
P_RI = 2          # inner raceway radius (m)
P_RO = 3          # outer raceway radius (m)
P_RB = 4          # ball radius (m)
P_MB = 5          # ball mass (kg)
P_MIN = 6         # inner ring + shaft mass (kg)
P_MOUT = 7        # outer ring + housing mass (kg)
P_KS = 8          # shaft stiffness (N/m)
P_CS = 9          # shaft damping (N s/m)
P_CB = 10         # ball-raceway damping (N s/m)
P_FL = 11         # applied load, downward on the housing (N)
P_G = 12          # gravity (m/s^2)
P_KH = 13         # housing vertical support stiffness (N/m)
P_CH = 14         # housing vertical support damping (N s/m)
P_DAMP_ALWAYS = 15  # 1: grease damping acts always; 0: only in contact
P_DEF_ON = 16     # defect present (0/1)
P_DEF_COS = 17    # cos of the defect angle
P_DEF_SIN = 18    # sin of the defect angle
P_DEF_HALF = 19   # half-width of the defect along the raceway (m)
P_DEF_DEPTH = 20  # depth limit of the drop (m)
P_BCOEF = 21      # contact semi-axis b = P_BCOEF * sqrt(delta) at the outer raceway (m / m^0.5)
P_UNB = 22        # unbalance m e (kg m)
P_WAV_AMP = 23    # inner-raceway waviness amplitude (m)
P_WAV_ORDER = 24  # waviness order (lobes)
P_RES_W = 25      # sensor-resonance natural angular frequency (rad/s)
P_RES_Z = 26      # sensor-resonance damping ratio
P_WC = 27         # cage angular speed (rad/s)
P_WS = 28         # shaft angular speed (rad/s)
P_DEF_COSLIM = 29  # cos of the angle beyond which a ball is far from the defect
P_SLIP_STD = 30   # slip: std of the ball-position offset (rad); 0 = off
P_SLIP_ANGLE = 31  # slip: angle where offsets are redrawn (rad)
P_RES_ON = 32     # 1: output is the sprung sensor mass
N_PARAMS = 33

# Indices into the integer bookkeeping vector.
I_FIR_POS = 0
I_STEP_MOD = 1
I_REC_N = 2
N_ISTATE = 3

STATUS_OK = 0
STATUS_DIVERGED = 1


@njit(cache=True, inline="always")
def _strip_load(u: float) -> float:
    # G(u) = (3/4)(u - u^3/3): share of a Hertz contact's load on the strip x < u b (u clipped to [-1, 1]).
    if u > 1.0:
        u = 1.0
    elif u < -1.0:
        u = -1.0
    return 0.75 * (u - u * u * u / 3.0)


@njit(cache=True, fastmath=True, error_model="numpy")
def rhs(y, dy, cth, sth, th_base, phi_c, phi_s, p, nb, forces, work):
    """Time derivative ``dy`` of state ``y`` for ball angles with cosines ``cth`` and sines ``sth``.

    ``forces[0, j]`` and ``forces[1, j]`` receive ball j's inner and outer total normal force (N).
    ``work`` is scratch space of shape (12, Z). The per-ball loops are branch-free so that they vectorise;
    the defect, which concerns at most one or two balls at a time, is handled in a scalar pass between them.
    """
    nq = 5 + nb
    xi = y[0]
    yi = y[1]
    xo = y[2]
    yo = y[3]
    vxi = y[nq]
    vyi = y[nq + 1]
    vxo = y[nq + 2]
    vyo = y[nq + 3]
    r_i = p[P_RI]
    r_o = p[P_RO]
    r_b = p[P_RB]
    w_c = p[P_WC]
    uix = work[0]
    uiy = work[1]
    d_in = work[2]
    dd_in = work[3]
    uox = work[4]
    uoy = work[5]
    d_out = work[6]
    dd_out = work[7]
    share = work[8]

    # Pass 1: geometry and deformation rates of both contacts of every ball.
    for j in range(nb):
        c = cth[j]
        s = sth[j]
        rho = y[4 + j]
        drho = y[nq + 4 + j]
        bx = rho * c
        by = rho * s
        bvx = drho * c - rho * w_c * s
        bvy = drho * s + rho * w_c * c
        dx = bx - xi
        dyy = by - yi
        inv = 1.0 / math.sqrt(dx * dx + dyy * dyy)
        uix[j] = dx * inv
        uiy[j] = dyy * inv
        d_in[j] = r_i + r_b - (dx * dx + dyy * dyy) * inv
        dd_in[j] = -(uix[j] * (bvx - vxi) + uiy[j] * (bvy - vyi))
        ex = bx - xo
        ey = by - yo
        inv_o = 1.0 / math.sqrt(ex * ex + ey * ey)
        uox[j] = ex * inv_o
        uoy[j] = ey * inv_o
        d_out[j] = (ex * ex + ey * ey) * inv_o + r_b - r_o
        dd_out[j] = uox[j] * (bvx - vxo) + uoy[j] * (bvy - vyo)
        share[j] = 1.0

    wav_amp = p[P_WAV_AMP]
    if wav_amp != 0.0:
        order = p[P_WAV_ORDER]
        rate = wav_amp * order * (w_c - p[P_WS])
        for j in range(nb):
            arg = order * (th_base[j] + phi_c - phi_s)
            d_in[j] += wav_amp * math.cos(arg)
            dd_in[j] -= rate * math.sin(arg)

    # Pass 2: the defect, for the balls near it.
    if p[P_DEF_ON] > 0.5:
        half = p[P_DEF_HALF]
        for j in range(nb):
            c = cth[j]
            s = sth[j]
            cos_d = c * p[P_DEF_COS] + s * p[P_DEF_SIN]
            if cos_d <= p[P_DEF_COSLIM]:
                continue
            # Arc position of the ball from the defect centre along the rolling direction (m).
            sin_d = s * p[P_DEF_COS] - c * p[P_DEF_SIN]
            arc = r_o * math.atan2(sin_d, cos_d)
            abs_arc = abs(arc)
            if abs_arc < half:
                # Ball centre over the slot: it rests on the nearer edge, dropped by the difference of the
                # ball's and the raceway's sagittas over x, its distance to that edge.
                x = half - abs_arc
                root_b = math.sqrt(r_b * r_b - x * x)
                root_r = math.sqrt(r_o * r_o - x * x)
                drop = (r_b - root_b) - (r_o - root_r)
                if drop < p[P_DEF_DEPTH]:
                    # d(drop)/dt = d(drop)/dx * dx/dt with dx/dt = -sign(arc) r_o w_c
                    sign = 1.0 if arc > 0.0 else -1.0
                    dd_out[j] += (x / root_b - x / root_r) * sign * r_o * w_c
                else:
                    drop = p[P_DEF_DEPTH]
                d_out[j] -= drop
                centre = -half if arc < 0.0 else half
            else:
                centre = arc
            # Equation 7: only the part of the contact ellipse on intact raceway carries pressure.
            if d_out[j] > 0.0:
                b = p[P_BCOEF] * math.sqrt(d_out[j])
                if b > 1e-12:
                    share[j] = 1.0 - (_strip_load((half - centre) / b) - _strip_load((-half - centre) / b))
                else:
                    share[j] = 1.0 if abs_arc >= half else 0.5

    # Pass 3: Hertz + viscous forces, ball equations, sums on the rings.
    k_i = p[P_KI]
    k_o = p[P_KO]
    c_b = p[P_CB]
    inv_mb = 1.0 / p[P_MB]
    g = p[P_G]
    always = 1.0 if p[P_DAMP_ALWAYS] > 0.5 else 0.0
    fxi = 0.0
    fyi = 0.0
    fxo = 0.0
    fyo = 0.0
    for j in range(nb):
        di = max(d_in[j], 0.0)
        do = max(d_out[j], 0.0)
        gate_i = max(always, 1.0 if d_in[j] > 0.0 else 0.0)
        gate_o = max(always, 1.0 if d_out[j] > 0.0 else 0.0)
        f_in = max(k_i * di * math.sqrt(di) + gate_i * c_b * dd_in[j], 0.0)
        f_out = max(share[j] * k_o * do * math.sqrt(do) + gate_o * c_b * dd_out[j], 0.0)
        forces[0, j] = f_in
        forces[1, j] = f_out
        c = cth[j]
        s = sth[j]
        radial = f_in * (uix[j] * c + uiy[j] * s) - f_out * (uox[j] * c + uoy[j] * s)
        dy[4 + j] = y[nq + 4 + j]
        dy[nq + 4 + j] = radial * inv_mb + y[4 + j] * w_c * w_c - g * s
        fxi -= f_in * uix[j]
        fyi -= f_in * uiy[j]
        fxo += f_out * uox[j]
        fyo += f_out * uoy[j]

    m_in = p[P_MIN]
    m_out = p[P_MOUT]
    unb = p[P_UNB] * p[P_WS] * p[P_WS]
    if unb != 0.0:
        fxi += unb * math.cos(phi_s)
        fyi += unb * math.sin(phi_s)
    fxi += -p[P_KS] * xi - p[P_CS] * vxi
    fyi += -p[P_KS] * yi - p[P_CS] * vyi - m_in * g
    fyo += -p[P_FL] - m_out * g - p[P_KH] * yo - p[P_CH] * vyo
    dy[0] = vxi
    dy[1] = vyi
    dy[2] = vxo
    dy[3] = vyo
    dy[nq] = fxi / m_in
    dy[nq + 1] = fyi / m_in
    dy[nq + 2] = fxo / m_out
    dy[nq + 3] = fyo / m_out
    # Sprung sensor mass driven by the housing's vertical motion (base excitation).
    w_n = p[P_RES_W]
    zeta = p[P_RES_Z]
    ys = y[4 + nb]
    vys = y[nq + 4 + nb]
    dy[4 + nb] = vys
    dy[nq + 4 + nb] = -2.0 * zeta * w_n * (vys - vyo) - w_n * w_n * (ys - yo)


@njit(cache=True)
def seed_kernel_rng(seed):
    """Seed numba's own generator (used by the slip effect)."""
    np.random.seed(seed)


@njit(cache=True, error_model="numpy")
def integrate(y, phase, n_out, steps_per_out, h, p, nb, th_base, last_rev, fir, fir_buf, istate,
              out, rec_stride, rec_q, rec_f):
    """Advance by ``n_out`` output samples (``n_out * steps_per_out`` RK4 steps of ``h`` seconds).

    ``phase = [phi_c, phi_s]`` (cage and shaft angles, rad) is advanced in place. The housing's vertical
    acceleration at each step feeds the anti-alias FIR ``fir`` (ring buffer ``fir_buf`` of twice its
    length); every ``steps_per_out`` steps one filtered sample goes to ``out``. With ``rec_stride > 0``
    the ring centres and ball forces are written every ``rec_stride`` steps to ``rec_q`` / ``rec_f``.
    ``th_base`` holds each ball's angle offset (changed in place by the slip effect). Returns a status.
    """
    n = y.shape[0]
    nq = 5 + nb
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    tmp = np.empty(n)
    c0 = np.empty(nb)
    s0 = np.empty(nb)
    cm = np.empty(nb)
    sm = np.empty(nb)
    c1 = np.empty(nb)
    s1 = np.empty(nb)
    cb = np.empty(nb)
    sb = np.empty(nb)
    forces = np.zeros((2, nb))
    work = np.zeros((12, nb))
    for j in range(nb):
        cb[j] = math.cos(th_base[j])
        sb[j] = math.sin(th_base[j])
    n_fir = fir.shape[0]
    w_c = p[P_WC]
    w_s = p[P_WS]
    ch = math.cos(0.5 * h * w_c)
    sh = math.sin(0.5 * h * w_c)
    res_on = p[P_RES_ON] > 0.5
    acc_index = nq + 4 + nb if res_on else nq + 3
    slip_std = p[P_SLIP_STD]
    two_pi = 2.0 * math.pi
    total_steps = n_out * steps_per_out
    out_i = 0
    for _ in range(total_steps):
        phi_c = phase[0]
        phi_s = phase[1]
        cp = math.cos(phi_c)
        sp = math.sin(phi_c)
        cpm = cp * ch - sp * sh
        spm = sp * ch + cp * sh
        cp1 = cpm * ch - spm * sh
        sp1 = spm * ch + cpm * sh
        for j in range(nb):
            c0[j] = cp * cb[j] - sp * sb[j]
            s0[j] = sp * cb[j] + cp * sb[j]
            cm[j] = cpm * cb[j] - spm * sb[j]
            sm[j] = spm * cb[j] + cpm * sb[j]
            c1[j] = cp1 * cb[j] - sp1 * sb[j]
            s1[j] = sp1 * cb[j] + cp1 * sb[j]
        half_c = phi_c + 0.5 * h * w_c
        half_s = phi_s + 0.5 * h * w_s
        rhs(y, k1, c0, s0, th_base, phi_c, phi_s, p, nb, forces, work)

        # The acceleration at the step's start feeds the anti-alias filter.
        pos = istate[I_FIR_POS]
        acc = k1[acc_index]
        fir_buf[pos] = acc
        fir_buf[pos + n_fir] = acc
        pos += 1
        if pos == n_fir:
            pos = 0
        istate[I_FIR_POS] = pos
        if rec_stride > 0 and istate[I_STEP_MOD] % rec_stride == 0:
            r = istate[I_REC_N]
            if r < rec_q.shape[0]:
                rec_q[r, 0] = y[0]
                rec_q[r, 1] = y[1]
                rec_q[r, 2] = y[2]
                rec_q[r, 3] = y[3]
                for j in range(nb):
                    rec_f[r, j] = forces[0, j]
                    rec_f[r, nb + j] = forces[1, j]
                istate[I_REC_N] = r + 1

        for i in range(n):
            tmp[i] = y[i] + 0.5 * h * k1[i]
        rhs(tmp, k2, cm, sm, th_base, half_c, half_s, p, nb, forces, work)
        for i in range(n):
            tmp[i] = y[i] + 0.5 * h * k2[i]
        rhs(tmp, k3, cm, sm, th_base, half_c, half_s, p, nb, forces, work)
        for i in range(n):
            tmp[i] = y[i] + h * k3[i]
        rhs(tmp, k4, c1, s1, th_base, phi_c + h * w_c, phi_s + h * w_s, p, nb, forces, work)
        for i in range(n):
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        phase[0] = phi_c + h * w_c
        phase[1] = phi_s + h * w_s

        if slip_std > 0.0:
            # Redraw a ball's position offset each time it passes the (unloaded) redraw angle.
            for j in range(nb):
                rev = math.floor((phase[0] + th_base[j] - p[P_SLIP_ANGLE]) / two_pi)
                if rev != last_rev[j]:
                    last_rev[j] = rev
                    nominal = two_pi * j / nb
                    th_base[j] = nominal + slip_std * np.random.standard_normal()
                    cb[j] = math.cos(th_base[j])
                    sb[j] = math.sin(th_base[j])

        step_mod = istate[I_STEP_MOD] + 1
        if step_mod >= steps_per_out:
            step_mod = 0
            acc_out = 0.0
            for k in range(n_fir):
                acc_out += fir[k] * fir_buf[pos + k]
            if not math.isfinite(acc_out) or not math.isfinite(y[3]):
                return STATUS_DIVERGED
            out[out_i] = acc_out
            out_i += 1
        istate[I_STEP_MOD] = step_mod
    return STATUS_OK
