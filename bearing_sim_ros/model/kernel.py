"""The compiled hot loop: right-hand side of the bearing's equations of motion, fixed-step RK4 and the
exponential RK4 schemes.

Everything here is numba-compiled (``cache=True``) and allocation-free per step. The simulator
(:mod:`bearing_sim_ros.model.simulator`) packs parameters into a float64 vector ``p`` (indices below),
owns the state, and calls :func:`integrate` (``solver.scheme = rk4``, the reference) or
:func:`integrate_exp` (the exponential schemes, below) once per chunk of output samples.

State ``y`` (float64, length ``2 * nq``, ``nq = 5 + Z``): positions then velocities of
``x_i, y_i`` (inner ring + shaft centre), ``x_o, y_o`` (outer ring + housing centre), ``rho_1..rho_Z``
(ball radial coordinates) and ``y_s`` (sprung sensor mass, the housing-resonance effect; integrated always,
read only when that effect is on). Units: m, m/s; y is vertical, up.

Both integrators run ONE step loop (:func:`_make_integrator`, compiled once per scheme family). The RK4
reference loop is bit-for-bit the kernel the discrepancy results were made with; the exponential loop inlines
its own compile of :func:`rhs` (:func:`_make_rhs`: same equations, rounding-level differences) and spares the
cage angle's cosine and sine at a step's start (the previous step's end, rotated; exact once per output
sample), see docs/kernel.md.

Trigonometry is hoisted out of the RK4 stages: the cage angle's cosine and sine are taken once per step
and rotated to the mid and end points; each ball's angle is the cage angle plus a fixed offset whose
cosine and sine are precomputed, so a stage costs no trigonometric call unless the defect or waviness
needs one for a ball near it. The inner-race and ball defects need none: their angles follow from the shaft
and cage angles by a floor-based wrap.
"""

from __future__ import annotations

import functools
import math
from typing import Literal

import numpy as np
from numba import njit, prange

# Parameter vector layout: ONE ordered table of slots; the P_* indices below are generated from it (module
# constants, so that numba compiles them in) and the simulator packs the vector by a loop over it.
#: The parameter vector's slots in order: (name, meaning and unit). ``P_<NAME>`` is the index of slot ``name``.
PARAM_SLOTS: tuple[tuple[str, str], ...] = (
    ("ki", "inner contact stiffness (N/m^1.5)"),
    ("ko", "outer contact stiffness (N/m^1.5)"),
    ("ri", "inner raceway radius (m)"),
    ("ro", "outer raceway radius (m)"),
    ("rb", "ball radius (m)"),
    ("mb", "ball mass (kg)"),
    ("min", "inner ring + shaft mass (kg)"),
    ("mout", "outer ring + housing mass (kg)"),
    ("ks", "shaft stiffness (N/m)"),
    ("cs", "shaft damping (N s/m)"),
    ("cb", "ball-raceway damping (N s/m)"),
    ("fl", "applied load, downward on the housing (N)"),
    ("g", "gravity (m/s^2)"),
    ("kh", "housing vertical support stiffness (N/m)"),
    ("ch", "housing vertical support damping (N s/m)"),
    ("damp_always", "1: grease damping acts always; 0: only in contact"),
    ("def_on", "defect present (0/1)"),
    ("def_cos", "cos of the defect angle"),
    ("def_sin", "sin of the defect angle"),
    ("def_half", "half-width of the defect along the raceway (m)"),
    ("def_depth", "depth limit of the drop (m)"),
    ("bcoef", "contact semi-axis b = P_BCOEF * sqrt(delta) at the outer raceway (m / m^0.5)"),
    ("unb", "unbalance m e (kg m)"),
    ("wav_amp", "inner-raceway waviness amplitude (m)"),
    ("wav_order", "waviness order (lobes)"),
    ("res_w", "sensor-resonance natural angular frequency (rad/s)"),
    ("res_z", "sensor-resonance damping ratio"),
    ("wc", "cage angular speed (rad/s)"),
    ("ws", "shaft angular speed (rad/s)"),
    ("def_coslim", "cos of the angle beyond which a ball is far from the defect"),
    ("slip_std", "slip: std of the ball-position offset (rad); 0 = off"),
    ("slip_angle", "slip: angle where offsets are redrawn (rad)"),
    ("res_on", "1: output is the sprung sensor mass"),
    # Inner-race and ball defects (issue 13); the outer-race defect is the def_* slots above.
    ("din_on", "inner-race defect present (0/1)"),
    ("din_angle", "inner-race defect angle at t = 0 in the shaft frame (rad); inertial angle = this + phi_s"),
    ("din_half", "inner-race defect half-width along the inner raceway (m)"),
    ("din_depth", "inner-race defect: depth limit of the drop (m)"),
    ("din_reach", "angle (rad) beyond which a ball is far from the inner-race defect"),
    ("bcoef_in", "contact semi-axis b = P_BCOEF_IN * sqrt(delta) at the inner raceway (m / m^0.5)"),
    ("dball_on", "ball defect present (0/1)"),
    ("dball_index", "index of the ball carrying the defect"),
    ("dball_angle", "ball defect spin phase at t = 0 (rad, from the ball's outward radial direction)"),
    ("dball_half", "ball defect half-width along the ball's circumference (m)"),
    ("dball_depth", "ball defect: depth limit of the drop (m)"),
    ("dball_reach", "spin angle (rad) beyond which the ball defect is far from a contact"),
    ("spin_ratio", "ball spin angle rate (relative to the cage) per unit of (phi_s - phi_c), signed"),
    # Rough outer-race defect edges (effects.defect_edge): the width a ball sees varies from pass to pass.
    ("edge_cv", "defect edge: coefficient of variation of the width a ball sees per pass; 0 = off"),
    ("edge_seed", "defect edge: seed of the per-pass widths"),
)
#: Slot name -> index into the parameter vector.
SLOT: dict[str, int] = {name: i for i, (name, _) in enumerate(PARAM_SLOTS)}
P_KI = SLOT["ki"]
P_KO = SLOT["ko"]
P_RI = SLOT["ri"]
P_RO = SLOT["ro"]
P_RB = SLOT["rb"]
P_MB = SLOT["mb"]
P_MIN = SLOT["min"]
P_MOUT = SLOT["mout"]
P_KS = SLOT["ks"]
P_CS = SLOT["cs"]
P_CB = SLOT["cb"]
P_FL = SLOT["fl"]
P_G = SLOT["g"]
P_KH = SLOT["kh"]
P_CH = SLOT["ch"]
P_DAMP_ALWAYS = SLOT["damp_always"]
P_DEF_ON = SLOT["def_on"]
P_DEF_COS = SLOT["def_cos"]
P_DEF_SIN = SLOT["def_sin"]
P_DEF_HALF = SLOT["def_half"]
P_DEF_DEPTH = SLOT["def_depth"]
P_BCOEF = SLOT["bcoef"]
P_UNB = SLOT["unb"]
P_WAV_AMP = SLOT["wav_amp"]
P_WAV_ORDER = SLOT["wav_order"]
P_RES_W = SLOT["res_w"]
P_RES_Z = SLOT["res_z"]
P_WC = SLOT["wc"]
P_WS = SLOT["ws"]
P_DEF_COSLIM = SLOT["def_coslim"]
P_SLIP_STD = SLOT["slip_std"]
P_SLIP_ANGLE = SLOT["slip_angle"]
P_RES_ON = SLOT["res_on"]
P_DIN_ON = SLOT["din_on"]
P_DIN_ANGLE = SLOT["din_angle"]
P_DIN_HALF = SLOT["din_half"]
P_DIN_DEPTH = SLOT["din_depth"]
P_DIN_REACH = SLOT["din_reach"]
P_BCOEF_IN = SLOT["bcoef_in"]
P_DBALL_ON = SLOT["dball_on"]
P_DBALL_INDEX = SLOT["dball_index"]
P_DBALL_ANGLE = SLOT["dball_angle"]
P_DBALL_HALF = SLOT["dball_half"]
P_DBALL_DEPTH = SLOT["dball_depth"]
P_DBALL_REACH = SLOT["dball_reach"]
P_SPIN_RATIO = SLOT["spin_ratio"]
P_EDGE_CV = SLOT["edge_cv"]
P_EDGE_SEED = SLOT["edge_seed"]
N_PARAMS = len(PARAM_SLOTS)

# State layout: positions x_i, y_i, x_o, y_o, rho_1..rho_Z, y_s, then their velocities in the same order.
#: Ring coordinates at the start of the positions (x_i, y_i, x_o, y_o).
RING_DOFS = 4
#: Index of ball 1's radial coordinate rho_1 (the balls follow the rings).
BALL_DOF0 = RING_DOFS
#: Sensor coordinates after the balls (y_s, the housing-resonance effect's sprung mass).
SENSOR_DOFS = 1


def n_positions(nb: int) -> int:
    """Number of position coordinates ``nq`` for ``nb`` balls (the state has ``2 nq`` entries: positions
    then velocities)."""
    return RING_DOFS + nb + SENSOR_DOFS


def ball_slice(nb: int) -> slice:
    """Slice of the balls' radial coordinates rho_1..rho_Z (m) in the positions (add ``n_positions(nb)``
    for their velocities)."""
    return slice(BALL_DOF0, BALL_DOF0 + nb)


def sensor_index(nb: int) -> int:
    """Index of the sensor mass's position y_s (m) in the state."""
    return BALL_DOF0 + nb


# Indices into the integer bookkeeping vector.
I_FIR_POS = 0
I_STEP_MOD = 1
I_REC_N = 2
#: exp: how many steps were redone as sub-steps at a defect crossing (cumulative).
I_REFINED = 3
N_ISTATE = 4
#: exp: sub-steps of a step in which a ball crosses a defect's edge or centre (outer race, inner race, ball).
EXP_EVENT_SUBSTEPS = 8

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


_TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def _slot_contact(arc, rate, half, depth, r_b, r_race, curv, bcoef, d, dd):
    # One contact passing a slot of half-width ``half`` (m) -- in the raceway (inner-race defect) or in the
    # ball's surface (ball defect). ``arc`` (m) is the contact's signed distance from the slot centre along the
    # rolling direction, ``rate`` = d(arc)/dt (m/s); ``d``, ``dd``: the contact's deformation (m) and its rate.
    # Returns the deformation and rate less the drop, and the share of the Hertz load the contact keeps (eq. 7).
    #
    # Over the slot the contact rests on the nearer edge, a distance x = half - |arc| away. The gap there
    # between the intact ball and the raceway is the ball's sagitta plus or minus the raceway's:
    #     drop(x) = (r_b - sqrt(r_b^2 - x^2)) + curv (R - sqrt(R^2 - x^2)),
    # curv = -1 for the concave outer raceway (it curves towards the ball: the gap is the difference, as in
    # the outer-race pass above) and curv = +1 for the convex inner raceway (it curves away from the ball:
    # the gap is the sum, so an inner-race slot drops the ball further than an outer-race slot of the same
    # width). The same holds with the slot in the ball: the edges are then on the ball's surface.
    abs_arc = abs(arc)
    if abs_arc < half:
        x = half - abs_arc
        root_b = math.sqrt(r_b * r_b - x * x)
        root_r = math.sqrt(r_race * r_race - x * x)
        drop = (r_b - root_b) + curv * (r_race - root_r)
        if drop < depth:
            # d(drop)/dt = d(drop)/dx * dx/dt, dx/dt = -sign(arc) * rate
            sign = 1.0 if arc > 0.0 else -1.0
            dd += (x / root_b + curv * x / root_r) * sign * rate
        else:
            drop = depth
        d -= drop
        centre = -half if arc < 0.0 else half
    else:
        centre = arc
    # Equation 7: only the part of the contact ellipse (semi-axis b from this contact's Hertz constants) on
    # intact surface carries pressure.
    share = 1.0
    if d > 0.0:
        b = bcoef * math.sqrt(d)
        if b > 1e-12:
            share = 1.0 - (_strip_load((half - centre) / b) - _strip_load((-half - centre) / b))
        else:
            share = 1.0 if abs_arc >= half else 0.5
    return d, dd, share


@njit(cache=True, inline="always")
def _load_share_to_deformation(share):
    # The inner contact's Hertz force is k_i d^1.5 in pass 3, with no share factor of its own (so that the
    # defect-free arithmetic stays as it was): a share s of it is k_i (s^(2/3) d)^1.5, so the inner-contact
    # defects scale the deformation by s^(2/3) instead. Its viscous term is kept, as the outer contact's is,
    # except for s = 0 with damping_mode = contact (d = 0 then gates it off).
    if share <= 0.0:
        return 0.0
    return share ** (2.0 / 3.0)


_MASK53 = (1 << 53) - 1


@njit(cache=True, inline="always")
def _mix64(z):
    # splitmix64's finaliser in int64 arithmetic (numba's products wrap as uint64's do); the shifts are the
    # unsigned (logical) ones: an int64 shifts arithmetically, so the sign bits are masked off after it.
    z = (z ^ ((z >> 30) & 0x3FFFFFFFF)) * -4658895280553007687  # 0xBF58476D1CE4E5B9 as int64
    z = (z ^ ((z >> 27) & 0x1FFFFFFFFF)) * -7723592293110705685  # 0x94D049BB133111EB as int64
    return z ^ ((z >> 31) & 0x1FFFFFFFF)


@njit(cache=True, inline="always")
def edge_width_factor(cv, seed, ball, rev):
    """The factor on the outer-race defect's width that ball ``ball`` sees on its pass number ``rev`` (a pass
    runs from one passage of the point opposite the defect to the next): ``1 + cv * n`` for a standard normal
    ``n`` drawn from a hash of (seed, ball, rev), clipped to [0.2, 3]. Stateless, so it is the same whatever
    the output is chunked into, in every integrator and in a fleet."""
    key = (int(seed) * 1000003 + ball) * 2147483647 + (rev + (1 << 40))
    a = _mix64(key)
    b = _mix64(key ^ 6364136223846793005)
    u1 = ((a >> 11) & _MASK53) * (1.0 / 9007199254740992.0) + 0.5 / 9007199254740992.0
    u2 = ((b >> 11) & _MASK53) * (1.0 / 9007199254740992.0)
    n = math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)
    return min(3.0, max(0.2, 1.0 + cv * n))


@njit(cache=True, inline="always")
def rough_half_width(p, ball, ball_angle):
    """The outer-race defect's half-width (m) that ball ``ball``, at angle ``ball_angle`` (rad: the cage angle
    plus its place in the cage), sees on its current pass with rough edges (``P_EDGE_CV`` > 0): the nominal
    half-width times :func:`edge_width_factor`, at most 0.95 ball radii. The pass counter is the slip's: it
    steps where the ball passes the point opposite the defect. The rhs and the exponential loop's event
    refinement both take the edge from here."""
    rev = math.floor((ball_angle - p[P_SLIP_ANGLE]) / (2.0 * math.pi))
    return min(0.95 * p[P_RB], p[P_DEF_HALF] * edge_width_factor(p[P_EDGE_CV], p[P_EDGE_SEED], ball, int(rev)))


def _make_rhs(local_units: bool, inline: Literal["never", "always"]):
    """:func:`rhs` compiled for its use: ``local_units`` False is the reference (called by the RK4 loop and
    by the library); True, with ``inline='always'``, the copy numba inlines into the exponential loop (same
    equations; pass 1 keeps the unit vectors in locals, which changes the rounding, not the model)."""

    @njit(cache=True, fastmath=True, error_model="numpy", inline=inline)
    def rhs(y, dy, cth, sth, th_base, phi_c, phi_s, p, nb, forces, work):
        """Time derivative ``dy`` of state ``y`` for ball angles with cosines ``cth`` and sines ``sth``.

        ``forces[0, j]`` and ``forces[1, j]`` receive ball j's inner and outer total normal force (N).
        ``work`` is scratch space of shape (12, Z). The per-ball loops are branch-free so that they vectorise;
        the defects, which concern at most one or two balls at a time, are handled in scalar passes between them
        (pass 2: outer race; 2b: inner race, turning with ``phi_s``; 2c: one ball's surface, its spin phase from
        ``phi_s - phi_c``).
        """
        nq = RING_DOFS + nb + SENSOR_DOFS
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
            rho = y[BALL_DOF0 + j]
            drho = y[nq + BALL_DOF0 + j]
            bx = rho * c
            by = rho * s
            bvx = drho * c - rho * w_c * s
            bvy = drho * s + rho * w_c * c
            dx = bx - xi
            dyy = by - yi
            inv = 1.0 / math.sqrt(dx * dx + dyy * dyy)
            ex = bx - xo
            ey = by - yo
            inv_o = 1.0 / math.sqrt(ex * ex + ey * ey)
            if local_units:
                # The unit vectors kept in locals: the same arithmetic, which LLVM reassociates differently
                # (rounding only) and, inlined in the exponential loop, vectorises without reloads.
                ux = dx * inv
                uy = dyy * inv
                vx = ex * inv_o
                vy = ey * inv_o
                uix[j] = ux
                uiy[j] = uy
                uox[j] = vx
                uoy[j] = vy
                d_in[j] = r_i + r_b - (dx * dx + dyy * dyy) * inv
                d_out[j] = (ex * ex + ey * ey) * inv_o + r_b - r_o
                dd_in[j] = -(ux * (bvx - vxi) + uy * (bvy - vyi))
                dd_out[j] = vx * (bvx - vxo) + vy * (bvy - vyo)
            else:  # the reference: this order of operations, bit-for-bit the kernel of the discrepancy results
                uix[j] = dx * inv
                uiy[j] = dyy * inv
                d_in[j] = r_i + r_b - (dx * dx + dyy * dyy) * inv
                dd_in[j] = -(uix[j] * (bvx - vxi) + uiy[j] * (bvy - vyi))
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
            half_nominal = p[P_DEF_HALF]
            edge_cv = p[P_EDGE_CV]
            for j in range(nb):
                c = cth[j]
                s = sth[j]
                cos_d = c * p[P_DEF_COS] + s * p[P_DEF_SIN]
                if cos_d <= p[P_DEF_COSLIM]:
                    continue
                half = half_nominal if edge_cv <= 0.0 else rough_half_width(p, j, phi_c + th_base[j])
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

        # Pass 2b: the inner-race defect, turning with the shaft (angle P_DIN_ANGLE + phi_s).
        if p[P_DIN_ON] > 0.5:
            half = p[P_DIN_HALF]
            reach = p[P_DIN_REACH]
            # Ball j's angle from the defect centre: th_base[j] + phi_c - (P_DIN_ANGLE + phi_s), wrapped into
            # [-pi, pi) without a trigonometric call; it changes at w_c - w_s (< 0: the defect overtakes the balls).
            base = phi_c - phi_s - p[P_DIN_ANGLE]
            rate = r_i * (w_c - p[P_WS])  # d(arc)/dt (m/s)
            for j in range(nb):
                rel = th_base[j] + base
                rel -= _TWO_PI * math.floor(rel / _TWO_PI + 0.5)
                if abs(rel) >= reach:
                    continue
                d_in[j], dd_in[j], sh = _slot_contact(
                    r_i * rel, rate, half, p[P_DIN_DEPTH], r_b, r_i, 1.0, p[P_BCOEF_IN], d_in[j], dd_in[j]
                )
                if sh < 1.0:
                    d_in[j] *= _load_share_to_deformation(sh)

        # Pass 2c: the ball defect, on ball P_DBALL_INDEX, turning with the ball's spin.
        if p[P_DBALL_ON] > 0.5:
            j = int(p[P_DBALL_INDEX])
            half = p[P_DBALL_HALF]
            reach = p[P_DBALL_REACH]
            # Spin phase psi: the defect's angle from the ball's outward radial direction (which turns with the
            # cage). Rolling without slip on the inner race, seen from the cage: the inner raceway's surface moves
            # at +(w_s - w_c) r_i and the ball's innermost point at -w_b r_b, so w_b = -(w_s - w_c) r_i / r_b: the
            # ball spins against the shaft's sense. P_SPIN_RATIO = -(D_p - d cos a) / d (from the kinematic BSF,
            # |dpsi/dt| = 2 pi BSF exactly), so psi = psi_0 + P_SPIN_RATIO (phi_s - phi_c): no trigonometry.
            psi = p[P_DBALL_ANGLE] + p[P_SPIN_RATIO] * (phi_s - phi_c)
            rate = r_b * p[P_SPIN_RATIO] * (p[P_WS] - w_c)  # d(arc)/dt on the ball's surface (m/s)
            # Facing outward (psi = 0 mod 2 pi) the defect meets the outer race (concave: curvature sign -1) ...
            rel = psi - _TWO_PI * math.floor(psi / _TWO_PI + 0.5)
            if abs(rel) < reach:
                d_out[j], dd_out[j], sh = _slot_contact(
                    r_b * rel, rate, half, p[P_DBALL_DEPTH], r_b, r_o, -1.0, p[P_BCOEF], d_out[j], dd_out[j]
                )
                share[j] *= sh
            # ... and half a spin later, facing inward (psi = pi mod 2 pi), the inner race (convex: +1).
            rel = psi - math.pi
            rel -= _TWO_PI * math.floor(rel / _TWO_PI + 0.5)
            if abs(rel) < reach:
                d_in[j], dd_in[j], sh = _slot_contact(
                    r_b * rel, rate, half, p[P_DBALL_DEPTH], r_b, r_i, 1.0, p[P_BCOEF_IN], d_in[j], dd_in[j]
                )
                if sh < 1.0:
                    d_in[j] *= _load_share_to_deformation(sh)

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
            dy[BALL_DOF0 + j] = y[nq + BALL_DOF0 + j]
            dy[nq + BALL_DOF0 + j] = radial * inv_mb + y[BALL_DOF0 + j] * w_c * w_c - g * s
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
        ys = y[BALL_DOF0 + nb]
        vys = y[nq + BALL_DOF0 + nb]
        dy[BALL_DOF0 + nb] = vys
        dy[nq + BALL_DOF0 + nb] = -2.0 * zeta * w_n * (vys - vyo) - w_n * w_n * (ys - yo)

    return rhs


rhs = _make_rhs(False, "never")
#: rhs() for the exponential loop, inlined there by numba (no call per stage). Never called from Python, so
#: never compiled or cached on its own.
_rhs_exp = _make_rhs(True, "always")


@njit(cache=True)
def seed_kernel_rng(seed):
    """Seed numba's own generator (used by the slip effect)."""
    np.random.seed(seed)


@njit(cache=True, inline="always")
def _slot_crossed(a0, a1, half):
    # Whether an angle going from a0 to a1 (rad, a0 in [-pi, pi), |a1 - a0| small) crosses a slot's centre (0)
    # or one of its edges (+- half).
    return (a0 > 0.0) != (a1 > 0.0) or (a0 > half) != (a1 > half) or (a0 > -half) != (a1 > -half)


def _make_integrator(exp: bool, fastmath, f):
    """The ONE step loop of both integrators, compiled once per scheme family: classical RK4 (``exp`` False)
    or the exponential RK4 step of each ball's (rho, rho') pair (``exp`` True, coefficient table ``coef``).
    ``exp`` is a closure constant, so each compiled loop holds only its own branches (no per-step test) and
    its own floating-point flags (``fastmath``): RK4's loop stays bit-for-bit the reference kernel.

    What the exponential loop spares per step (rounding-level changes only, docs/kernel.md): the cage angle's
    cos/sin at a step's start is the previous step's end, rotated (exact cos/sin again at each output
    sample's first step); each ball's coefficients of its level are copied into contiguous rows ``cw`` only
    when its level changes (no per-stage gather from the level table), and the zero lower-left entry of
    every coefficient (the block is upper triangular) is not multiplied.

    exp, each defect: a step in which a ball crosses the defect's edge or its centre (where the drop's
    slope, so the contact's deformation rate, changes sign: a jump of the viscous force) is redone from its start
    as :data:`EXP_EVENT_SUBSTEPS` sub-steps of ``h / EXP_EVENT_SUBSTEPS`` (coefficients ``coef[3:6]``). The
    crossings follow from the balls' angles alone (kinematics), so they are known before the step."""

    @njit(cache=True, nogil=True, fastmath=fastmath, error_model="numpy")
    def substeps(y, m, h, phi_c, phi_s, cb, sb, p, nb, th_base, coef, forces, work, k1, k2, k3, k4, tmp, c0, s0,
                 cm, sm, c1, s1, lv, ld):  # fmt: skip
        # m exponential RK4 sub-steps of h / m from (y, phi_c, phi_s), the balls' coefficients gathered from the
        # level table coef[3 + n] (the step h / m) per sub-step: rare, so plainly written.
        n = y.shape[0]
        nq = RING_DOFS + nb + SENSOR_DOFS
        r0 = BALL_DOF0
        v0 = nq + BALL_DOF0
        hf = h / m
        w_c = p[P_WC]
        w_s = p[P_WS]
        chf = math.cos(0.5 * hf * w_c)
        shf = math.sin(0.5 * hf * w_c)
        rate = p[P_CB] / p[P_MB]
        half_h = 0.5 * hf
        sixth_h = hf / 6.0
        for k in range(m):
            pc = phi_c + k * hf * w_c
            ps = phi_s + k * hf * w_s
            cp = math.cos(pc)
            sp = math.sin(pc)
            cpm = cp * chf - sp * shf
            spm = sp * chf + cp * shf
            cp1 = cpm * chf - spm * shf
            sp1 = spm * chf + cpm * shf
            for j in range(nb):
                c0[j] = cp * cb[j] - sp * sb[j]
                s0[j] = sp * cb[j] + cp * sb[j]
                cm[j] = cpm * cb[j] - spm * sb[j]
                sm[j] = spm * cb[j] + cpm * sb[j]
                c1[j] = cp1 * cb[j] - sp1 * sb[j]
                s1[j] = sp1 * cb[j] + cp1 * sb[j]
            f(y, k1, c0, s0, th_base, pc, ps, p, nb, forces, work)
            for j in range(nb):
                nd = (1 if forces[0, j] > 0.0 else 0) + (1 if forces[1, j] > 0.0 else 0)
                lv[j] = 3 + nd
                ld[j] = nd * rate
            for i in range(n):
                tmp[i] = y[i] + half_h * k1[i]
            for j in range(nb):
                q = coef[lv[j]]
                tmp[r0 + j] = y[r0 + j] + q[C_A, E_RR] * k1[r0 + j] + q[C_A, E_RV] * k1[v0 + j]
                tmp[v0 + j] = y[v0 + j] + q[C_A, E_VV] * k1[v0 + j]
            f(tmp, k2, cm, sm, th_base, pc + half_h * w_c, ps + half_h * w_s, p, nb, forces, work)
            for j in range(nb):
                dv = tmp[v0 + j] - y[v0 + j]
                k2[r0 + j] -= dv
                k2[v0 + j] += ld[j] * dv
            for i in range(n):
                tmp[i] = y[i] + half_h * k2[i]
            for j in range(nb):
                q = coef[lv[j]]
                tmp[r0 + j] = (
                    y[r0 + j]
                    + q[C_B1, E_RR] * k1[r0 + j]
                    + q[C_B1, E_RV] * k1[v0 + j]
                    + q[C_B, E_RR] * k2[r0 + j]
                    + q[C_B, E_RV] * k2[v0 + j]
                )
                tmp[v0 + j] = y[v0 + j] + q[C_B1, E_VV] * k1[v0 + j] + q[C_B, E_VV] * k2[v0 + j]
            f(tmp, k3, cm, sm, th_base, pc + half_h * w_c, ps + half_h * w_s, p, nb, forces, work)
            for j in range(nb):
                dv = tmp[v0 + j] - y[v0 + j]
                k3[r0 + j] -= dv
                k3[v0 + j] += ld[j] * dv
            for i in range(n):
                tmp[i] = y[i] + hf * k3[i]
            for j in range(nb):
                q = coef[lv[j]]
                tmp[r0 + j] = (
                    y[r0 + j]
                    + q[C_C1, E_RR] * k1[r0 + j]
                    + q[C_C1, E_RV] * k1[v0 + j]
                    + q[C_C3, E_RR] * k3[r0 + j]
                    + q[C_C3, E_RV] * k3[v0 + j]
                )
                tmp[v0 + j] = y[v0 + j] + q[C_C1, E_VV] * k1[v0 + j] + q[C_C3, E_VV] * k3[v0 + j]
            f(tmp, k4, c1, s1, th_base, pc + hf * w_c, ps + hf * w_s, p, nb, forces, work)
            for j in range(nb):
                dv = tmp[v0 + j] - y[v0 + j]
                k4[r0 + j] -= dv
                k4[v0 + j] += ld[j] * dv
            for j in range(nb):
                q = coef[lv[j]]
                tmp[r0 + j] = y[r0 + j] + (
                    q[C_W1, E_RR] * k1[r0 + j]
                    + q[C_W1, E_RV] * k1[v0 + j]
                    + q[C_W2, E_RR] * k2[r0 + j]
                    + q[C_W2, E_RV] * k2[v0 + j]
                    + q[C_W3, E_RR] * k3[r0 + j]
                    + q[C_W3, E_RV] * k3[v0 + j]
                    + q[C_W4, E_RR] * k4[r0 + j]
                    + q[C_W4, E_RV] * k4[v0 + j]
                )
                tmp[v0 + j] = y[v0 + j] + (
                    q[C_W1, E_VV] * k1[v0 + j]
                    + q[C_W2, E_VV] * k2[v0 + j]
                    + q[C_W3, E_VV] * k3[v0 + j]
                    + q[C_W4, E_VV] * k4[v0 + j]
                )
            for i in range(n):
                y[i] += sixth_h * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            for j in range(nb):
                y[r0 + j] = tmp[r0 + j]
                y[v0 + j] = tmp[v0 + j]

    @njit(cache=True, nogil=True, fastmath=fastmath, error_model="numpy")
    def run(
        y,
        phase,
        n_out,
        steps_per_out,
        h,
        p,
        nb,
        th_base,
        last_rev,
        fir,
        fir_buf,
        istate,
        out,
        rec_stride,
        rec_q,
        rec_f,
        coef,
    ):
        n = y.shape[0]
        nq = RING_DOFS + nb + SENSOR_DOFS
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
        ld = np.empty(nb)  # exp: n_j c_b / m_b of the step (1/s)
        lvl = np.full(nb, -1, dtype=np.int64)  # exp: the damping level n_j of the step
        # exp: each ball's coefficients of its level, cw[3 c + e, j] for the entries e = rr, rv, vv (the block
        # is upper triangular, so every coefficient's vr entry is zero), copied only when the level changes.
        cw = np.empty((3 * N_COEF, nb))
        rate = p[P_CB] / p[P_MB]
        # exp: the defects' crossings, each step redone as EXP_EVENT_SUBSTEPS sub-steps. Outer race: edge where
        # the cosine of the ball's angle from its centre is cos_in, centre where the sine changes sign. Inner
        # race and ball: the angle from the slot's centre (the inner defect turns with the shaft; the ball
        # defect's spin phase, facing out and in) crosses 0 or +- its half-width.
        can_refine = exp and coef.shape[0] > 3
        refine_def = can_refine and p[P_DEF_ON] > 0.5
        refine_din = can_refine and p[P_DIN_ON] > 0.5
        refine_dball = can_refine and p[P_DBALL_ON] > 0.5
        cos_in = math.cos(p[P_DEF_HALF] / p[P_RO])
        edge_cv = p[P_EDGE_CV]
        half_in = p[P_DIN_HALF] / p[P_RI]  # rad
        half_ball = p[P_DBALL_HALF] / p[P_RB]  # rad of spin
        y_start = np.empty(n)
        lv_f = np.empty(nb, dtype=np.int64)
        ld_f = np.empty(nb)
        r0 = BALL_DOF0
        v0 = nq + BALL_DOF0
        for j in range(nb):
            cb[j] = math.cos(th_base[j])
            sb[j] = math.sin(th_base[j])
        n_fir = fir.shape[0]
        w_c = p[P_WC]
        w_s = p[P_WS]
        ch = math.cos(0.5 * h * w_c)
        sh = math.sin(0.5 * h * w_c)
        res_on = p[P_RES_ON] > 0.5
        acc_index = nq + BALL_DOF0 + nb if res_on else nq + 3
        slip_std = p[P_SLIP_STD]
        two_pi = 2.0 * math.pi
        half_h = 0.5 * h
        sixth_h = h / 6.0
        total_steps = n_out * steps_per_out
        out_i = 0
        cp_next = 1.0
        sp_next = 0.0
        rotated = False
        for _ in range(total_steps):
            phi_c = phase[0]
            phi_s = phase[1]
            # Ball angles' cos/sin at the start, middle and end: the cage angle rotated by half a step's turn.
            if exp and rotated and istate[I_STEP_MOD] != 0:
                # exp: the previous step's end, rotated from the exact cos/sin taken at each output sample's
                # first step (so the rounding of the rotations cannot build up over more than one sample).
                cp = cp_next
                sp = sp_next
            else:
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
            cp_next = cp1
            sp_next = sp1
            rotated = True
            event = False
            if refine_def:
                dc = p[P_DEF_COS]
                ds = p[P_DEF_SIN]
                lim = p[P_DEF_COSLIM]
                for j in range(nb):
                    ca = c0[j] * dc + s0[j] * ds
                    ce = c1[j] * dc + s1[j] * ds
                    if ca > lim or ce > lim:
                        sa = s0[j] * dc - c0[j] * ds
                        se = s1[j] * dc - c1[j] * ds
                        # rough edges: this pass's own edge, as the rhs draws it
                        cos_edge = (
                            cos_in if edge_cv <= 0.0 else math.cos(rough_half_width(p, j, phi_c + th_base[j]) / p[P_RO])
                        )
                        if (ca > cos_edge) != (ce > cos_edge) or (sa > 0.0) != (se > 0.0):
                            event = True
            if refine_din:
                base = phi_c - phi_s - p[P_DIN_ANGLE]
                turn = h * (w_c - w_s)
                for j in range(nb):
                    rel = th_base[j] + base
                    rel -= two_pi * math.floor(rel / two_pi + 0.5)
                    if _slot_crossed(rel, rel + turn, half_in):
                        event = True
            if refine_dball:
                psi = p[P_DBALL_ANGLE] + p[P_SPIN_RATIO] * (phi_s - phi_c)
                turn = p[P_SPIN_RATIO] * h * (w_s - w_c)
                rel = psi - two_pi * math.floor(psi / two_pi + 0.5)  # facing out
                if _slot_crossed(rel, rel + turn, half_ball):
                    event = True
                rel = psi - math.pi
                rel -= two_pi * math.floor(rel / two_pi + 0.5)  # facing in
                if _slot_crossed(rel, rel + turn, half_ball):
                    event = True
            if event:
                for i in range(n):
                    y_start[i] = y[i]
            half_c = phi_c + 0.5 * h * w_c
            half_s = phi_s + 0.5 * h * w_s
            f(y, k1, c0, s0, th_base, phi_c, phi_s, p, nb, forces, work)

            if exp:
                # exp: the anti-alias filter takes the step's mean acceleration at the step's end (below).
                v_start = y[acc_index]
            else:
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

            if exp:
                # L of this step, per ball, from its contact forces at the step's start.
                for j in range(nb):
                    nd = (1 if forces[0, j] > 0.0 else 0) + (1 if forces[1, j] > 0.0 else 0)
                    if nd != lvl[j]:
                        lvl[j] = nd
                        ld[j] = nd * rate
                        for c in range(N_COEF):
                            cw[3 * c, j] = coef[nd, c, E_RR]
                            cw[3 * c + 1, j] = coef[nd, c, E_RV]
                            cw[3 * c + 2, j] = coef[nd, c, E_VV]
            # Stage 2: U2 = y + h/2 k1 (exp, balls: y + A G1)
            for i in range(n):
                tmp[i] = y[i] + half_h * k1[i]
            if exp:
                for j in range(nb):
                    tmp[r0 + j] = y[r0 + j] + cw[3 * C_A, j] * k1[r0 + j] + cw[3 * C_A + 1, j] * k1[v0 + j]
                    tmp[v0 + j] = y[v0 + j] + cw[3 * C_A + 2, j] * k1[v0 + j]
            f(tmp, k2, cm, sm, th_base, half_c, half_s, p, nb, forces, work)
            if exp:
                for j in range(nb):  # G = f(U) - L (U - y)
                    dv = tmp[v0 + j] - y[v0 + j]
                    k2[r0 + j] -= dv
                    k2[v0 + j] += ld[j] * dv
            # Stage 3: U3 = y + h/2 k2 (exp, balls: y + B1 G1 + B G2)
            for i in range(n):
                tmp[i] = y[i] + half_h * k2[i]
            if exp:
                for j in range(nb):
                    ar = k1[r0 + j]
                    av = k1[v0 + j]
                    gr = k2[r0 + j]
                    gv = k2[v0 + j]
                    tmp[r0 + j] = (
                        y[r0 + j]
                        + cw[3 * C_B1, j] * ar
                        + cw[3 * C_B1 + 1, j] * av
                        + cw[3 * C_B, j] * gr
                        + cw[3 * C_B + 1, j] * gv
                    )
                    tmp[v0 + j] = y[v0 + j] + cw[3 * C_B1 + 2, j] * av + cw[3 * C_B + 2, j] * gv
            f(tmp, k3, cm, sm, th_base, half_c, half_s, p, nb, forces, work)
            if exp:
                for j in range(nb):
                    dv = tmp[v0 + j] - y[v0 + j]
                    k3[r0 + j] -= dv
                    k3[v0 + j] += ld[j] * dv
            # Stage 4: U4 = y + h k3 (exp, balls: y + C1 G1 + C3 G3)
            for i in range(n):
                tmp[i] = y[i] + h * k3[i]
            if exp:
                for j in range(nb):
                    ar = k1[r0 + j]
                    av = k1[v0 + j]
                    cr = k3[r0 + j]
                    cv = k3[v0 + j]
                    tmp[r0 + j] = (
                        y[r0 + j]
                        + cw[3 * C_C1, j] * ar
                        + cw[3 * C_C1 + 1, j] * av
                        + cw[3 * C_C3, j] * cr
                        + cw[3 * C_C3 + 1, j] * cv
                    )
                    tmp[v0 + j] = y[v0 + j] + cw[3 * C_C1 + 2, j] * av + cw[3 * C_C3 + 2, j] * cv
            f(tmp, k4, c1, s1, th_base, phi_c + h * w_c, phi_s + h * w_s, p, nb, forces, work)
            if exp:
                for j in range(nb):
                    dv = tmp[v0 + j] - y[v0 + j]
                    k4[r0 + j] -= dv
                    k4[v0 + j] += ld[j] * dv
                # y+ = y + W1 G1 + W2 G2 + W3 G3 + W4 G4 for the balls, into tmp first
                for j in range(nb):
                    q1r = k1[r0 + j]
                    q1v = k1[v0 + j]
                    q2r = k2[r0 + j]
                    q2v = k2[v0 + j]
                    q3r = k3[r0 + j]
                    q3v = k3[v0 + j]
                    q4r = k4[r0 + j]
                    q4v = k4[v0 + j]
                    tmp[r0 + j] = y[r0 + j] + (
                        cw[3 * C_W1, j] * q1r
                        + cw[3 * C_W1 + 1, j] * q1v
                        + cw[3 * C_W2, j] * q2r
                        + cw[3 * C_W2 + 1, j] * q2v
                        + cw[3 * C_W3, j] * q3r
                        + cw[3 * C_W3 + 1, j] * q3v
                        + cw[3 * C_W4, j] * q4r
                        + cw[3 * C_W4 + 1, j] * q4v
                    )
                    tmp[v0 + j] = y[v0 + j] + (
                        cw[3 * C_W1 + 2, j] * q1v
                        + cw[3 * C_W2 + 2, j] * q2v
                        + cw[3 * C_W3 + 2, j] * q3v
                        + cw[3 * C_W4 + 2, j] * q4v
                    )
            for i in range(n):
                y[i] += sixth_h * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            if exp:
                for j in range(nb):
                    y[r0 + j] = tmp[r0 + j]
                    y[v0 + j] = tmp[v0 + j]
                if event:  # a defect crossing in the step: redo it as EXP_EVENT_SUBSTEPS sub-steps
                    for i in range(n):
                        y[i] = y_start[i]
                    substeps(y, EXP_EVENT_SUBSTEPS, h, phi_c, phi_s, cb, sb, p, nb, th_base, coef, forces, work, k1,
                             k2, k3, k4, tmp, c0, s0, cm, sm, c1, s1, lv_f, ld_f)  # fmt: skip
                    istate[I_REFINED] += 1
                # exp: the step's mean acceleration, its velocity change / h (the rings and the sensor mass take
                # the classical RK4 arithmetic: (k1 + 2 k2 + 2 k3 + k4) / 6), feeds the anti-alias filter: the
                # acceleration through a box of one step before it is sampled, not its value at one instant, so
                # that the non-smooth forces' content near multiples of the internal rate does not alias into
                # the band (the simulator's filter undoes the box's droop and half-step advance; docs/kernel.md).
                pos = istate[I_FIR_POS]
                acc = (y[acc_index] - v_start) / h
                fir_buf[pos] = acc
                fir_buf[pos + n_fir] = acc
                pos += 1
                if pos == n_fir:
                    pos = 0
                istate[I_FIR_POS] = pos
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

    return run


# ---------------------------------------------------------------------------------------------------------
# Exponential RK4 for the stiff ball mode (solver.scheme = krogstad_rk4 | etd_rk4 | lawson_rk4)
# ---------------------------------------------------------------------------------------------------------
#
# What bounds the RK4 step is each ball's radial mode: its own viscous damping at its two contacts (rate
# 2 c_b / m_b, up to 4.6e5 1/s) between its stiff Hertz springs. The kernel integrates exactly, per ball,
# the linear block on the pair (rho_j, rho_j'), frozen over one step:
#     L_j = [[0, 1], [0, -n_j c_b / m_b]]
# the ball's free radial kinematics and its own viscous damping at the n_j (0, 1, 2) contacts whose total
# normal force is non-zero at the step's start (there the damping term acts: each contact adds
# -c_b rho' / m_b, its normal being the ball's radial direction to within the rings' micrometre offsets;
# a contact whose force is clipped to zero, or gated off by damping_mode=contact, adds nothing). With
# u = y - y_n (u(0) = 0) the ball's equations are u' = L_j u + N(u), N(u) = f(y_n + u) - L_j u: N holds
# everything else -- the Hertz springs, centrifugal force, gravity, the ring-velocity part of the
# deformation rates and any change of contact state within the step. The rings and the sensor mass have
# no L and take the classical RK4 arithmetic unchanged. (Putting the linearised Hertz spring into L_j as
# well was tried: it made the results worse at the light-load, thick-grease corner; docs/kernel.md.)
#
# The three schemes have the nodes 0, 1/2, 1/2, 1 of classical RK4. Per ball (2-vectors, 2x2 coefficients):
#   U2 = y + A G1,  U3 = y + B1 G1 + B G2,  U4 = y + C1 G1 + C3 G3,
#   y+ = y + W1 G1 + W2 G2 + W3 G3 + W4 G4,        G_k = f(U_k) - L (U_k - y)
# with, as functions of M = hL (each g(M) from its Cauchy integral, the trapezoidal rule on a circle
# enclosing both eigenvalues: exact to rounding, no cancellation at small M; computed once per parameter
# change, never per step), phi1 = (e^M - 1)/M, phi2 = (e^M - 1 - M)/M^2, phi3 = (e^M - 1 - M - M^2/2)/M^3:
#   krogstad_rk4 (Krogstad 2005, J. Comput. Phys. 203, 72; the recommended scheme):
#       A = h phi1(M/2) / 2,  B1 = h (phi1(M/2) / 2 - phi2(M/2)),  B = h phi2(M/2),
#       C1 = h (phi1 - 2 phi2),  C3 = 2 h phi2,
#       W1 = h (phi1 - 3 phi2 + 4 phi3),  W2 = W3 = h (2 phi2 - 4 phi3),  W4 = h (4 phi3 - phi2);
#   etd_rk4 (Cox & Matthews 2002, J. Comput. Phys. 176, 430): B1 = 0,
#       A = B = h (e^{M/2} - 1) / M,  C1 = A (e^{M/2} - 1),  C3 = 2 A,
#       W1 = h f1(M), W2 = W3 = 2 h f2(M), W4 = h f3(M), with
#       f1 = (-4 - M + e^M (4 - 3M + M^2)) / M^3, f2 = (2 + M + e^M (M - 2)) / M^3,
#       f3 = (-4 - 3M - M^2 + e^M (4 - M)) / M^3;
#   lawson_rk4 (Lawson 1967, integrating factor: classical RK4 on v = e^{-tL} u): B1 = 0,
#       A = h e^{M/2} / 2, B = h / 2, C1 = 0, C3 = h e^{M/2}, W1 = h e^M / 6, W2 = W3 = h e^{M/2} / 3,
#       W4 = h / 6.
# krogstad_rk4 and etd_rk4 are exact for a linear f with constant forcing, Lawson is not (its quasi-static
# ball velocity under a slowly varying force is off at large |hL|). At the same step krogstad_rk4 is the
# most accurate of the three at the stiff corner (LGEV2, 23 N, 1200 r/min): the convergence study is in
# docs/kernel.md.

# Coefficient table ``coef[n, c, e]``: n damping level (0..2), c the coefficient, e the 2x2 entry.
C_A = 0
C_B = 1
C_C1 = 2
C_C3 = 3
C_W1 = 4
C_W2 = 5
C_W3 = 6
C_W4 = 7
C_B1 = 8
N_COEF = 9
E_RR = 0
E_RV = 1
E_VR = 2
E_VV = 3

EXP_SCHEMES = ("etd_rk4", "krogstad_rk4", "lawson_rk4")


def _em1h(w):
    return np.expm1(0.5 * w)


_ETD_FUNS = (
    lambda w: _em1h(w) / w,
    lambda w: _em1h(w) / w,
    lambda w: _em1h(w) ** 2 / w,
    lambda w: 2.0 * _em1h(w) / w,
    lambda w: (-4.0 - w + np.exp(w) * (4.0 - 3.0 * w + w * w)) / w**3,
    lambda w: 2.0 * (2.0 + w + np.exp(w) * (w - 2.0)) / w**3,
    lambda w: 2.0 * (2.0 + w + np.exp(w) * (w - 2.0)) / w**3,
    lambda w: (-4.0 - 3.0 * w - w * w + np.exp(w) * (4.0 - w)) / w**3,
    lambda w: 0.0 * w,
)


def _phi1(w):
    return np.expm1(w) / w


def _phi2(w):
    return (np.expm1(w) - w) / w**2


def _phi3(w):
    return (np.expm1(w) - w - 0.5 * w * w) / w**3


_KROGSTAD_FUNS = (
    lambda w: 0.5 * _phi1(0.5 * w),
    lambda w: _phi2(0.5 * w),
    lambda w: _phi1(w) - 2.0 * _phi2(w),
    lambda w: 2.0 * _phi2(w),
    lambda w: _phi1(w) - 3.0 * _phi2(w) + 4.0 * _phi3(w),
    lambda w: 2.0 * _phi2(w) - 4.0 * _phi3(w),
    lambda w: 2.0 * _phi2(w) - 4.0 * _phi3(w),
    lambda w: 4.0 * _phi3(w) - _phi2(w),
    lambda w: 0.5 * _phi1(0.5 * w) - _phi2(0.5 * w),
)
_LAWSON_FUNS = (
    lambda w: 0.5 * np.exp(0.5 * w),
    lambda w: 0.5 + 0.0 * w,
    lambda w: 0.0 * w,
    lambda w: np.exp(0.5 * w),
    lambda w: np.exp(w) / 6.0,
    lambda w: np.exp(0.5 * w) / 3.0,
    lambda w: np.exp(0.5 * w) / 3.0,
    lambda w: 1.0 / 6.0 + 0.0 * w,
    lambda w: 0.0 * w,
)
_SCHEME_FUNS = {"etd_rk4": _ETD_FUNS, "krogstad_rk4": _KROGSTAD_FUNS, "lawson_rk4": _LAWSON_FUNS}


def matrix_functions(mats: np.ndarray, funs, m: int = 128) -> np.ndarray:
    """``g(M)`` for each 2x2 real matrix ``mats[i]`` (shape (n, 2, 2)) and each entire function ``g`` in
    ``funs`` (numpy ufunc-like, complex argument): shape (n, len(funs), 4), entries (00, 01, 10, 11).

    Cauchy integral ``(1 / 2 pi i) contour g(w) (w I - M)^-1 dw`` by the trapezoidal rule on a circle about
    the eigenvalues' mean, of radius ``r + max(1, r)`` (r: the eigenvalues' distance from it), so that no
    cancellation occurs near M = 0 and the error falls as 2^-m."""
    mats = np.asarray(mats, dtype=float)
    tr = mats[:, 0, 0] + mats[:, 1, 1]
    det = mats[:, 0, 0] * mats[:, 1, 1] - mats[:, 0, 1] * mats[:, 1, 0]
    centre = 0.5 * tr
    r = np.sqrt(np.abs(centre * centre - det))
    radius = r + np.maximum(1.0, r)
    theta = np.pi * (np.arange(1, m + 1) - 0.5) / m
    w = centre[:, None] + radius[:, None] * np.exp(1j * theta)[None, :]  # (n, m)
    dw = w - centre[:, None]
    d = (w - mats[:, 0, 0, None]) * (w - mats[:, 1, 1, None]) - mats[:, 0, 1, None] * mats[:, 1, 0, None]
    # (w I - M)^-1 = [[w - m11, m01], [m10, w - m00]] / d
    res = (
        np.stack(
            [
                (w - mats[:, 1, 1, None]),
                mats[:, 0, 1, None] + 0 * w,
                mats[:, 1, 0, None] + 0 * w,
                (w - mats[:, 0, 0, None]),
            ],
            axis=-1,
        )
        / d[..., None]
    )  # (n, m, 4)
    out = np.empty((mats.shape[0], len(funs), 4))
    for c, fun in enumerate(funs):
        out[:, c, :] = np.real(np.mean((fun(w) * dw)[..., None] * res, axis=1))
    return out


def exp_coefficients(c_b: float, m_b: float, h: float, scheme: str) -> np.ndarray:
    """Coefficient table ``coef[n, c, e]`` (shape (3, N_COEF, 4)) of ``scheme`` for the ball blocks
    ``[[0, 1], [0, -n c_b / m_b]]``, n = 0, 1, 2 (c_b in N s/m, m_b in kg), and the step ``h`` (s)."""
    if scheme not in EXP_SCHEMES:
        raise ValueError(f"exp_coefficients: unknown scheme {scheme!r}; allowed: {', '.join(EXP_SCHEMES)}")
    funs = _SCHEME_FUNS[scheme]
    mats = np.zeros((3, 2, 2))
    mats[:, 0, 1] = h
    mats[:, 1, 1] = -h * c_b / m_b * np.arange(3.0)
    return matrix_functions(mats, funs) * h


def exp_step_matrix(w_ball: float, decay: float, h: float, scheme: str) -> np.ndarray:
    """The 2x2 matrix of one step of ``scheme`` on the linearised loaded ball ``x'' = -w_ball^2 x - decay x'``
    (w_ball in rad/s, decay in 1/s, h in s), with the kinematics and damping in L and the spring in N, as in
    the kernel."""
    mats = np.array([[[0.0, h], [0.0, -decay * h]]])
    funs = _SCHEME_FUNS[scheme]
    cf = (matrix_functions(mats, funs) * h)[0].reshape(N_COEF, 2, 2)
    lin = np.array([[0.0, 1.0], [0.0, -decay]])
    jac = np.array([[0.0, 1.0], [-w_ball * w_ball, -decay]])
    cols = []
    for y in np.eye(2):

        def g(u: np.ndarray) -> np.ndarray:  # G = f(U) - L (U - y)
            return jac @ u - lin @ (u - y)  # noqa: B023 (called within this iteration only)

        g1 = g(y)
        g2 = g(y + cf[C_A] @ g1)
        g3 = g(y + cf[C_B1] @ g1 + cf[C_B] @ g2)
        g4 = g(y + cf[C_C1] @ g1 + cf[C_C3] @ g3)
        cols.append(y + cf[C_W1] @ g1 + cf[C_W2] @ g2 + cf[C_W3] @ g3 + cf[C_W4] @ g4)
    return np.array(cols).T


def exp_stability_limit(
    decay: float,
    w_ball: float,
    w_other: float = 0.0,
    scheme: str = "etd_rk4",
    h_max: float = 1e-3,
    margin: float = 0.9,
) -> float:
    """Largest step (s) for which ``scheme`` is stable on the linearised loaded ball (see
    :func:`exp_step_matrix`; w_ball in rad/s, decay = 2 c_b / m_b in 1/s) and plain RK4 on any other undamped
    mode ``w_other`` (rad/s, e.g. the sensor resonance: |w h| <= 2.5), times ``margin``: the first step
    from below at which the step matrix's spectral radius exceeds 1 (scan, then bisection). The simulator
    adds the bound of contacts that switch within a step (``simulator.max_stable_step_s``)."""
    limit = margin * _spectral_step_limit(float(decay), float(w_ball), scheme, float(h_max))
    if w_other > 0.0:
        limit = min(limit, 2.5 / w_other)
    return limit


@functools.lru_cache(maxsize=4096)
def _spectral_step_limit(decay: float, w_ball: float, scheme: str, h_max: float) -> float:
    """The scan and bisection of :func:`exp_stability_limit` (a pure function of its arguments, cached: a
    search builds hundreds of simulators that differ only in parameters that do not move it)."""

    def unstable(h: float) -> bool:
        return float(np.max(np.abs(np.linalg.eigvals(exp_step_matrix(w_ball, decay, h, scheme))))) > 1.0 + 1e-9

    grid = np.geomspace(1e-8, h_max, 120)
    bad = next((i for i, h in enumerate(grid) if unstable(h)), None)
    if bad is None:
        return h_max
    lo, hi = (grid[bad - 1] if bad else 0.0), grid[bad]
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        if unstable(mid):
            hi = mid
        else:
            lo = mid
    return float(lo)


_rk4_loop = _make_integrator(False, False, rhs)
_exp_loop = _make_integrator(True, {"nsz", "arcp", "contract", "afn", "reassoc"}, _rhs_exp)
_NO_COEF = np.zeros((3, N_COEF, 4))


@njit(cache=True, nogil=True, error_model="numpy")
def integrate(
    y, phase, n_out, steps_per_out, h, p, nb, th_base, last_rev, fir, fir_buf, istate, out, rec_stride, rec_q, rec_f
):
    """Advance by ``n_out`` output samples (``n_out * steps_per_out`` RK4 steps of ``h`` seconds).

    ``phase = [phi_c, phi_s]`` (cage and shaft angles, rad) is advanced in place. The housing's vertical
    acceleration at each step feeds the anti-alias FIR ``fir`` (ring buffer ``fir_buf`` of twice its
    length); every ``steps_per_out`` steps one filtered sample goes to ``out``. With ``rec_stride > 0``
    the ring centres and ball forces are written every ``rec_stride`` steps to ``rec_q`` / ``rec_f``.
    ``th_base`` holds each ball's angle offset (changed in place by the slip effect). Returns a status.
    """
    return _rk4_loop(
        y,
        phase,
        n_out,
        steps_per_out,
        h,
        p,
        nb,
        th_base,
        last_rev,
        fir,
        fir_buf,
        istate,
        out,
        rec_stride,
        rec_q,
        rec_f,
        _NO_COEF,
    )


@njit(cache=True, nogil=True, error_model="numpy")
def integrate_exp(
    y,
    phase,
    n_out,
    steps_per_out,
    h,
    p,
    nb,
    th_base,
    last_rev,
    fir,
    fir_buf,
    istate,
    out,
    rec_stride,
    rec_q,
    rec_f,
    coef,
):
    """As :func:`integrate`, with an exponential RK4 step for each ball's (rho, rho') pair.

    ``coef`` (:func:`exp_coefficients`) holds the step coefficients of the damping levels n = 0, 1, 2 (rows
    0-2) and, below them, those of the sub-step ``h / EXP_EVENT_SUBSTEPS`` (rows 3-5) for the steps redone at a
    defect crossing (a 3-row table: no sub-steps). Each step, each ball takes the level n of its contacts
    carrying force at the step's start. The rings and the sensor mass take the classical RK4 arithmetic; the
    filter ``fir`` takes each step's mean acceleration (``simulator.antialias_fir(..., mean_feed=True)``).
    Returns a status."""
    return _exp_loop(
        y,
        phase,
        n_out,
        steps_per_out,
        h,
        p,
        nb,
        th_base,
        last_rev,
        fir,
        fir_buf,
        istate,
        out,
        rec_stride,
        rec_q,
        rec_f,
        coef,
    )


# ---------------------------------------------------------------------- fleet drivers (model/fleet.py)
#: Scheme codes of the fleet drivers :func:`advance_all` (``solver.scheme`` rk4 -> 0, an exponential scheme -> 1).
SCHEME_RK4 = 0
SCHEME_EXP = 1


@njit(cache=True, nogil=True)
def advance_all(
    n_out, ys, phases, steps, hs, ps, nbs, th_bases, last_revs, firs, fir_bufs, istates, outs, schemes, coefs,
    rec_q, rec_fs, status,
):  # fmt: skip
    """Advance every bearing ``i`` of the fleet by ``n_out`` output samples, in place: one call for all.

    Per bearing (typed lists / arrays indexed by ``i``): state ``ys[i]``, angles ``phases[i]``, internal steps
    per sample ``steps[i]`` and step ``hs[i]`` (s), parameter vector ``ps[i]``, balls ``nbs[i]``, the kernel's
    ball angles / revolution counters / FIR / FIR ring buffer / integer state, the output ``outs[i]``
    (``n_out`` samples, m/s^2 before gain and noise), the scheme (``schemes[i]``: :data:`SCHEME_RK4` or
    :data:`SCHEME_EXP` with coefficients ``coefs[i]``) and no trace (``rec_q`` / ``rec_fs[i]`` are unused
    placeholders). Writes each bearing's kernel status to ``status[i]`` and returns how many are not OK.
    A bearing that fails does not stop the others (its status tells)."""
    bad = 0
    for i in range(len(ys)):
        if schemes[i] == SCHEME_RK4:
            s = integrate(
                ys[i], phases[i], n_out, steps[i], hs[i], ps[i], nbs[i], th_bases[i], last_revs[i], firs[i],
                fir_bufs[i], istates[i], outs[i], 0, rec_q, rec_fs[i],
            )  # fmt: skip
        else:
            s = integrate_exp(
                ys[i], phases[i], n_out, steps[i], hs[i], ps[i], nbs[i], th_bases[i], last_revs[i], firs[i],
                fir_bufs[i], istates[i], outs[i], 0, rec_q, rec_fs[i], coefs[i],
            )  # fmt: skip
        status[i] = s
        if s != STATUS_OK:
            bad += 1
    return bad


@njit(cache=True, nogil=True, parallel=True)
def advance_all_parallel(
    n_out, ys, phases, steps, hs, ps, nbs, th_bases, last_revs, firs, fir_bufs, istates, outs, schemes, coefs,
    rec_q, rec_fs, status,
):  # fmt: skip
    """:func:`advance_all` with the bearings spread over numba's threads (``prange``; ``NUMBA_NUM_THREADS``,
    default one per core). Each bearing is still advanced by one thread on its own arrays: the outputs are the
    same as :func:`advance_all`'s, bit for bit (the slip effect aside: numba's generator is per thread)."""
    bad = 0
    for j in prange(len(ys)):
        i = np.int64(j)  # prange's index is unsigned; the typed lists take a signed one
        if schemes[i] == SCHEME_RK4:
            s = integrate(
                ys[i], phases[i], n_out, steps[i], hs[i], ps[i], nbs[i], th_bases[i], last_revs[i], firs[i],
                fir_bufs[i], istates[i], outs[i], 0, rec_q, rec_fs[i],
            )  # fmt: skip
        else:
            s = integrate_exp(
                ys[i], phases[i], n_out, steps[i], hs[i], ps[i], nbs[i], th_bases[i], last_revs[i], firs[i],
                fir_bufs[i], istates[i], outs[i], 0, rec_q, rec_fs[i], coefs[i],
            )  # fmt: skip
        status[i] = s
        if s != STATUS_OK:
            bad += 1
    return bad
