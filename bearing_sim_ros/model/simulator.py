"""The streaming bearing simulator: state, run-time changes, anti-alias decimation.

>>> sim = BearingSimulator(SimConfig())          # the paper's 6204 at 1800 r/min, 42.6 N, LGHP 2
>>> accel = sim.advance(20000)                    # next second of housing acceleration (m/s^2)
>>> sim.update({"speed_rpm": 1200.0})             # takes effect at the next sample, state continuous

Output is the housing's (outer ring's) vertical acceleration in m/s^2, gravity not included, as a real
acquisition chain gives it: the model is integrated with fixed-step RK4 at ``sample_rate_hz * M`` and the
acceleration passes a linear-phase Kaiser FIR low-pass (cut-off ``solver.antialias_cutoff`` x sample_rate_hz,
default 0.4) before keeping every
M-th value. The filter delays the output by ``(taps - 1) / 2`` internal steps (``output_delay_s``). The
exponential schemes feed it each step's mean acceleration instead of its value at the step's start (less alias
of the non-smooth forces; :func:`antialias_fir`, docs/kernel.md), with the same delay.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import firwin
from scipy.special import i0

from . import kernel as K
from . import measurement_chain
from .config import ConfigError, SimConfig, param_specs
from .constants import GRAVITY
from .defect import OuterRaceDefect
from .geometry import BearingGeometry, FaultFrequencies, fault_frequencies, get_bearing
from .grease import ball_raceway_damping, reference_load_n
from .hertz import raceway_contacts, series_stiffness
from .preload import thrust_contact
from .statics import static_approach

FIR_TAPS_PER_PHASE = 48  # Kaiser (beta 8) transition about 0.04 fs wide
FIR_KAISER_BETA = 8.0


def antialias_fir(sample_rate_hz: float, steps: int, cutoff: float, mean_feed: bool = False) -> np.ndarray:
    """Taps of the anti-alias low-pass at the internal rate ``sample_rate_hz * steps`` (Hz), cut-off ``cutoff``
    x sample_rate_hz, unity gain at DC, symmetric.

    ``mean_feed`` False (classical RK4): a Kaiser-windowed sinc (beta 8) of ``48 steps + 1`` taps
    (``scipy.signal.firwin``), fed with the acceleration at each step's start. True (the exponential schemes):
    fed with each step's mean acceleration, which is the signal through a box of one step (gain
    ``sinc(f h)``, centred half a step later). The same windowed sinc is then sampled half a step off and
    passed through a 5-tap correction of the box's droop (``1 / sinc`` to fourth order in ``f h``): ``48 steps
    + 2`` taps, whose delay is half a step longer than the point-fed filter's, so that the output's timing is
    the same. With the box, its gain is within 3e-4 of the point-fed filter's up to 0.425 fs for 3 or more
    steps per sample (4e-5 at 5), within 4e-3 up to 0.45 fs (docs/kernel.md)."""
    fs_internal = sample_rate_hz * steps
    if not mean_feed:
        return firwin(
            FIR_TAPS_PER_PHASE * steps + 1, cutoff * sample_rate_hz, window=("kaiser", FIR_KAISER_BETA), fs=fs_internal
        )
    half_width = 0.5 * FIR_TAPS_PER_PHASE * steps  # the Kaiser window's half-width (steps), as firwin's above
    # Half-step offsets about the centre; the correction adds 2 steps of delay, so the window's outermost
    # sample on each side (weight < 1e-4 of the centre's) is left out.
    t = np.arange(FIR_TAPS_PER_PHASE * steps - 2) + 0.5 - (half_width - 1.0)
    fc = cutoff * sample_rate_hz / fs_internal  # cycles per step
    window = i0(FIR_KAISER_BETA * np.sqrt(np.clip(1.0 - (t / half_width) ** 2, 0.0, None))) / i0(FIR_KAISER_BETA)
    proto = 2.0 * fc * np.sinc(2.0 * fc * t) * window
    proto /= np.sum(proto)
    # Symmetric [c2, c1, c0, c1, c2], sum 1, gain 1 + w^2 / 24 + 7 w^4 / 5760 = 1 / sinc to O(w^6) (w = 2 pi f h).
    c1, c2 = np.linalg.solve(np.array([[1.0, 4.0], [1.0 / 12.0, 16.0 / 12.0]]), [-1.0 / 24.0, 7.0 / 5760.0])
    return np.convolve(proto, [c2, c1, 1.0 - 2.0 * (c1 + c2), c1, c2])


class SimulationDiverged(RuntimeError):
    """The integration left the physical range (NaN, inf, or a ball outside its raceways)."""


@dataclass(frozen=True)
class DerivedModel:
    """Quantities derived from a configuration (SI units)."""

    geometry: BearingGeometry
    k_inner: float
    k_outer: float
    k_series: float
    inner_race_radius: float
    outer_race_radius: float
    ball_radius: float
    ball_mass: float
    clearance: float
    shaft_damping: float
    ball_damping: float
    radial_load: float
    defect: OuterRaceDefect
    max_drop: float
    b_coefficient: float
    b_coefficient_inner: float = 0.0  # as b_coefficient, at the inner raceway (m / m^0.5)


@dataclass
class Trace:
    """States kept during :meth:`BearingSimulator.advance` with ``trace=True`` (sampled every stride)."""

    t: np.ndarray  # s, time of each trace sample
    inner_xy: np.ndarray  # (n, 2) m, inner-ring centre
    outer_xy: np.ndarray  # (n, 2) m, outer-ring centre
    inner_force: np.ndarray  # (n, Z) N, ball-inner raceway normal force per ball
    outer_force: np.ndarray  # (n, Z) N, ball-outer raceway normal force per ball


def derive(config: SimConfig) -> DerivedModel:
    """Compute contact constants, radii, masses and damping from a configuration."""
    geom = get_bearing(config["bearing"])
    e_mod = config["material.youngs_modulus_pa"]
    nu = config["material.poisson_ratio"]
    inner, outer = raceway_contacts(geom, e_mod, nu)
    r_b = 0.5 * geom.ball_diameter_m
    clearance = (
        config["effects.clearance.clearance_um"] if config["effects.clearance.enabled"] else config["clearance_um"]
    ) * 1e-6
    k_series = series_stiffness(inner.stiffness, outer.stiffness)
    if config["axial_preload_n"] > 0.0:
        # the planar model's stand-in for an axial preload: the radial interference that loads each ball
        # as the preload does (model/preload.py)
        clearance = -thrust_contact(geom, config["axial_preload_n"], clearance, k_series).normal_approach_m
    r_i = 0.5 * geom.pitch_diameter_m - r_b - 0.5 * clearance
    r_o = 0.5 * geom.pitch_diameter_m + r_b + 0.5 * clearance
    m_b = config["material.density_kg_per_m3"] * math.pi / 6.0 * geom.ball_diameter_m**3
    m_in = config["structure.inner_mass_kg"]
    m_out = config["structure.outer_mass_kg"]
    k_s = config["structure.shaft_stiffness_n_per_m"]
    radial_load = config["load_n"] + m_out * GRAVITY
    c_b = config["damping_ns_per_m"] or ball_raceway_damping(
        config["grease"], config["speed_rpm"], radial_load, config["temperature_c"], reference_load_n(m_out)
    )
    if config["effects.damping.enabled"]:
        c_b *= config["effects.damping.factor"]
    length = config["defect.length_mm"] * 1e-3 or geom.width_m
    defect = OuterRaceDefect(
        math.radians(config["defect.angle_deg"]),
        (config["effects.defect_size.width_mm"] if config["effects.defect_size.enabled"] else config["defect.width_mm"])
        * 1e-3,
        length,
        config["defect.depth_mm"] * 1e-3,
    )
    return DerivedModel(
        geometry=geom,
        k_inner=inner.stiffness,
        k_outer=outer.stiffness,
        k_series=k_series,
        inner_race_radius=r_i,
        outer_race_radius=r_o,
        ball_radius=r_b,
        ball_mass=m_b,
        clearance=clearance,
        shaft_damping=config["structure.shaft_loss_factor"] * math.sqrt(k_s * m_in),
        ball_damping=c_b,
        radial_load=radial_load,
        defect=defect,
        max_drop=defect.max_drop(r_b, r_o),
        # b = b_coef * Q^(1/3) and Q = K delta^1.5, so b = b_coef * K^(1/3) * sqrt(delta).
        b_coefficient=outer.b_coefficient * outer.stiffness ** (1.0 / 3.0),
        b_coefficient_inner=inner.b_coefficient * inner.stiffness ** (1.0 / 3.0),
    )


def _shaft_speed(c: SimConfig) -> float:
    """Shaft angular speed (rad/s)."""
    return c["speed_rpm"] * 2.0 * math.pi / 60.0


def _defect_coslim(c: SimConfig, d: DerivedModel) -> float:
    # Balls further than (half-width + a generous contact half-length) from the defect skip its maths; with
    # rough edges the widest width a pass can draw (kernel.edge_width_factor: 1 + cv n, |n| < 8.7 from
    # Box-Muller on 53-bit uniforms, clipped at 3).
    half = 0.5 * d.defect.width_m
    if c["effects.defect_edge.enabled"]:
        half *= min(3.0, 1.0 + 8.7e-2 * c["effects.defect_edge.width_cv_percent"])
    reach = half + 5.0 * d.b_coefficient * math.sqrt(20e-6)
    return math.cos(min(reach / d.outer_race_radius, math.pi))


#: Deformation (m) whose contact half-width sets how far from a defect its maths is done (generous).
_REACH_DEFORMATION_M = 20e-6


def _inner_defect_reach(c: SimConfig, d: DerivedModel) -> float:
    # Angle (rad) beyond which a ball is far from the inner-race defect: half-width + 5 contact half-lengths.
    reach = 0.5e-3 * c["defect.inner.width_mm"] + 5.0 * d.b_coefficient_inner * math.sqrt(_REACH_DEFORMATION_M)
    return min(reach / d.inner_race_radius, math.pi)


def _ball_defect_reach(c: SimConfig, d: DerivedModel) -> float:
    # Spin angle (rad) beyond which the ball defect is far from either contact of its ball.
    b = max(d.b_coefficient, d.b_coefficient_inner) * math.sqrt(_REACH_DEFORMATION_M)
    return min((0.5e-3 * c["defect.ball.width_mm"] + 5.0 * b) / d.ball_radius, 0.5 * math.pi)


def ball_spin_ratio(geometry: BearingGeometry) -> float:
    """The ball's spin angle rate relative to the cage per unit rate of (shaft angle - cage angle), signed
    (negative: the ball spins against the shaft's sense): ``-(D_p - d cos a) / d``, taken from the kinematic
    fault frequencies so that the spin rate is exactly 2 pi BSF."""
    ff = fault_frequencies(geometry, 1.0)
    return -ff.bsf / (ff.shaft_hz - ff.ftf)


def _on(flag: bool) -> float:
    return 1.0 if flag else 0.0


#: How each slot of the kernel's parameter vector (:data:`kernel.PARAM_SLOTS`) is computed from a
#: configuration and its derived model: the packing is a loop over this table.
SLOT_VALUES: dict[str, Callable[[SimConfig, DerivedModel], float]] = {
    "ki": lambda c, d: d.k_inner,
    "ko": lambda c, d: d.k_outer,
    "ri": lambda c, d: d.inner_race_radius,
    "ro": lambda c, d: d.outer_race_radius,
    "rb": lambda c, d: d.ball_radius,
    "mb": lambda c, d: d.ball_mass,
    "min": lambda c, d: c["structure.inner_mass_kg"],
    "mout": lambda c, d: c["structure.outer_mass_kg"],
    "ks": lambda c, d: c["structure.shaft_stiffness_n_per_m"],
    "cs": lambda c, d: d.shaft_damping,
    "cb": lambda c, d: d.ball_damping,
    "fl": lambda c, d: c["load_n"],
    "g": lambda c, d: GRAVITY,
    "kh": lambda c, d: c["structure.housing_stiffness_n_per_m"],
    "ch": lambda c, d: c["structure.housing_damping_ns_per_m"],
    "damp_always": lambda c, d: _on(c["solver.damping_mode"] == "always"),
    "def_on": lambda c, d: _on(c["defect.enabled"]),
    "def_cos": lambda c, d: math.cos(d.defect.angle_rad),
    "def_sin": lambda c, d: math.sin(d.defect.angle_rad),
    "def_half": lambda c, d: 0.5 * d.defect.width_m,
    "def_depth": lambda c, d: d.defect.depth_m,
    "bcoef": lambda c, d: d.b_coefficient,
    "unb": lambda c, d: c["effects.unbalance.mass_eccentricity_kg_m"] if c["effects.unbalance.enabled"] else 0.0,
    "wav_amp": lambda c, d: c["effects.waviness.amplitude_um"] * 1e-6 if c["effects.waviness.enabled"] else 0.0,
    "wav_order": lambda c, d: c["effects.waviness.order"] if c["effects.waviness.enabled"] else 0.0,
    "res_w": lambda c, d: 2.0 * math.pi * c["effects.housing_resonance.natural_frequency_hz"],
    "res_z": lambda c, d: c["effects.housing_resonance.damping_ratio"],
    "wc": lambda c, d: 0.5 * _shaft_speed(c) * (1.0 - d.geometry.gamma),
    "ws": lambda c, d: _shaft_speed(c),
    "def_coslim": _defect_coslim,
    "slip_std": lambda c, d: (
        (c["effects.slip.jitter_percent"] if c["effects.slip.enabled"] else 0.0)
        / 100.0
        * 2.0
        * math.pi
        / d.geometry.n_balls
    ),
    "slip_angle": lambda c, d: d.defect.angle_rad + math.pi,
    "res_on": lambda c, d: _on(c["effects.housing_resonance.enabled"]),
    "din_on": lambda c, d: _on(c["defect.inner.enabled"]),
    "din_angle": lambda c, d: math.radians(c["defect.inner.angle_deg"]),
    "din_half": lambda c, d: 0.5e-3 * c["defect.inner.width_mm"],
    "din_depth": lambda c, d: 1e-3 * c["defect.inner.depth_mm"],
    "din_reach": _inner_defect_reach,
    "bcoef_in": lambda c, d: d.b_coefficient_inner,
    "dball_on": lambda c, d: _on(c["defect.ball.enabled"]),
    "dball_index": lambda c, d: float(c["defect.ball.index"]),
    "dball_angle": lambda c, d: math.radians(c["defect.ball.angle_deg"]),
    "dball_half": lambda c, d: 0.5e-3 * c["defect.ball.width_mm"],
    "dball_depth": lambda c, d: 1e-3 * c["defect.ball.depth_mm"],
    "dball_reach": _ball_defect_reach,
    "spin_ratio": lambda c, d: ball_spin_ratio(d.geometry),
    "edge_cv": lambda c, d: (
        c["effects.defect_edge.width_cv_percent"] / 100.0 if c["effects.defect_edge.enabled"] else 0.0
    ),
    "edge_seed": lambda c, d: float(c["seed"]),
}
if list(SLOT_VALUES) != list(K.SLOT):
    raise ImportError("simulator.SLOT_VALUES does not cover kernel.PARAM_SLOTS in order")


def parameter_vector(config: SimConfig, derived: DerivedModel | None = None) -> np.ndarray:
    """The kernel's float64 parameter vector (:data:`kernel.PARAM_SLOTS` order, SI units) for ``config``."""
    d = derive(config) if derived is None else derived
    return np.array([SLOT_VALUES[name](config, d) for name in K.SLOT], dtype=float)


def step_parameter(config: Mapping[str, Any]) -> str:
    """The parameter that sets the active scheme's largest step: ``solver.step_s`` for ``rk4``,
    ``solver.exp_step_s`` for the exponential schemes."""
    return "solver.step_s" if config["solver.scheme"] == "rk4" else "solver.exp_step_s"


def steps_per_sample(config: SimConfig) -> int:
    """Internal RK4 steps per output sample: the smallest M with 1 / (fs M) <= solver.step_s
    (solver.exp_step_s for the exponential schemes)."""
    step = config[step_parameter(config)]
    return max(1, math.ceil(1.0 / (config["sample_rate_hz"] * step) - 1e-9))


def step_in_use(config: SimConfig) -> float:
    """The internal step the simulator integrates with (s): ``1 / (sample_rate_hz * steps_per_sample)``."""
    return 1.0 / (float(config["sample_rate_hz"]) * steps_per_sample(config))


class StepTooLarge(ConfigError):
    """The active scheme's step is beyond its stability limit.

    ``parameter``: the step parameter to reduce (:func:`step_parameter`); ``max_step_s``: the largest stable
    step (s), from :func:`max_stable_step_s`; ``step_s``: the step in use (s)."""

    def __init__(self, message: str, parameter: str, max_step_s: float, step_s: float):
        super().__init__(message)
        self.parameter = parameter
        self.max_step_s = max_step_s
        self.step_s = step_s


def _stability_modes(config: SimConfig, d: DerivedModel) -> tuple[float, float, float]:
    """The fastest modes the step must resolve: the loaded ball's radial angular frequency ``w_ball``
    (rad/s), the unloaded ball's decay rate ``2 c_b / m_b`` (1/s), the sensor resonance (rad/s, 0 if off)."""
    q_ref = max(5.0 * d.radial_load, 50.0)  # impact loads run to a few times the static load
    k_lin = 1.5 * d.k_series ** (2.0 / 3.0) * q_ref ** (1.0 / 3.0) * 2.0
    w_ball = math.sqrt(k_lin / d.ball_mass)
    decay = 2.0 * d.ball_damping / d.ball_mass
    w_other = (
        2.0 * math.pi * config["effects.housing_resonance.natural_frequency_hz"]
        if config["effects.housing_resonance.enabled"]
        else 0.0
    )
    return w_ball, decay, w_other


#: Largest ``decay * h`` (decay = 2 c_b / m_b) at which each exponential scheme stays stable where contacts
#: switch within a step, by ``solver.damping_mode``: about 0.85 of the smallest value measured by bisection on
#: the simulator (6204 and 6205, c_b 200-5000 N s/m, 0-5000 N, docs/kernel.md "Stability"). The linearised ball
#: alone (:func:`kernel.exp_stability_limit`) does not see it: the damping in L is that of the contacts loaded
#: at the step's start, so a contact that opens or closes inside the step leaves a term of size ``decay`` in the
#: explicit part (c_b = 5000 N s/m diverged at 10 us where the linearised bound said 13.9 us).
EXP_SWITCHING_DECAY_STEP: dict[tuple[str, str], float] = {
    ("krogstad_rk4", "always"): 28.0,
    ("krogstad_rk4", "contact"): 7.0,
    ("etd_rk4", "always"): 28.0,
    ("etd_rk4", "contact"): 7.0,
    ("lawson_rk4", "always"): 9.0,
    ("lawson_rk4", "contact"): 2.6,
}
#: Margin on the linearised ball's spectral bound. Measured (c_b = 200 N s/m, 0-25 N): stable up to 0.87-0.92
#: of it under load and 0.83 unloaded, so 0.9 was not enough; unloaded with the damping only in contact (the
#: shaft rattles in the clearance, nothing damps it between contacts) only 0.55
#: (:data:`EXP_SPECTRAL_MARGIN_RATTLING`). docs/kernel.md "Stability".
EXP_SPECTRAL_MARGIN = 0.75
EXP_SPECTRAL_MARGIN_RATTLING = 0.45


def max_stable_step_s(config: SimConfig, derived: DerivedModel | None = None) -> float:
    """The largest stable step (s) of the active scheme (``solver.scheme``) for ``config``: the ONE formula
    the simulator's check, the calibration and the discrepancy search use.

    ``rk4``: RK4 is stable for ``|lambda h|`` up to about 2.8 on the imaginary axis and 2.78 on the real one;
    the ball's radial mode is underdamped when loaded (``|lambda| ~ w_ball``), an unloaded ball sits in the
    grease film alone (a real eigenvalue near ``-2 c_b / m_b``): ``min(2.5 / w_ball, 2.7 / decay)``.
    Exponential schemes: the ball's damping is integrated exactly, so it sets no bound alone; the contact
    spring still does, less so the more the exact damping damps it, and so does the sensor resonance
    (:func:`kernel.exp_stability_limit`, with margin :data:`EXP_SPECTRAL_MARGIN`); and contacts that switch
    within a step bound ``decay * h`` (:data:`EXP_SWITCHING_DECAY_STEP`, measured)."""
    d = derive(config) if derived is None else derived
    w_ball, decay, w_other = _stability_modes(config, d)
    scheme = config["solver.scheme"]
    if scheme == "rk4":
        return min(2.5 / w_ball, 2.7 / decay)
    rattling = config["load_n"] == 0.0 and config["solver.damping_mode"] == "contact"
    margin = EXP_SPECTRAL_MARGIN_RATTLING if rattling else EXP_SPECTRAL_MARGIN
    spectral = K.exp_stability_limit(decay, w_ball, w_other, scheme, margin=margin)
    return min(spectral, EXP_SWITCHING_DECAY_STEP[(scheme, config["solver.damping_mode"])] / decay)


def stable_step_config(config: SimConfig, safety: float = 0.9) -> SimConfig:
    """``config``, or, if its step in use is beyond :func:`max_stable_step_s`, a copy with the active scheme's
    step parameter (:func:`step_parameter`) set to ``safety`` times the limit."""
    limit = max_stable_step_s(config)
    if step_in_use(config) > limit:
        return config.replace({step_parameter(config): safety * limit})
    return config


def _rounded_down(x: float, digits: int = 4) -> float:
    """``x`` > 0 rounded DOWN to ``digits`` significant digits: a step named in a message as allowed must be."""
    scale = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    return math.floor(x / scale) * scale


def check_step_stability(config: SimConfig, derived: DerivedModel | None = None) -> None:
    """Refuse a step beyond the active scheme's stability limit (:func:`max_stable_step_s`) with a
    :class:`StepTooLarge` naming the cause and the parameters to change."""
    d = derive(config) if derived is None else derived
    step_s = step_in_use(config)
    limit = max_stable_step_s(config, d)
    if step_s <= limit:
        return
    cfg = config
    w_ball, decay, _ = _stability_modes(cfg, d)
    scheme = cfg["solver.scheme"]
    if cfg["damping_ns_per_m"]:
        source = "set by damping_ns_per_m"
        fix = "lower damping_ns_per_m"
    else:
        source = (
            f"from the grease model: {cfg['grease']} at temperature_c = {cfg['temperature_c']:g} degC, "
            f"{cfg['speed_rpm']:g} r/min, {cfg['load_n']:g} N"
        )
        fix = "raise temperature_c (or choose a thinner grease, or set a smaller damping_ns_per_m)"
    if scheme == "rk4":
        damping_limited = 2.7 / decay <= 2.5 / w_ball
    else:  # the limit is the smaller of the spectral bound and the switching (damping) bound
        damping_limited = EXP_SWITCHING_DECAY_STEP[(scheme, cfg["solver.damping_mode"])] / decay <= limit
    if damping_limited:
        cause = (
            f"the ball-raceway damping c_b = {d.ball_damping:.4g} N s/m ({source}) gives the "
            f"{'unloaded ' if scheme == 'rk4' else ''}ball a decay rate 2 c_b / m_b = {decay:.3g} 1/s"
        )
    else:
        cause = f"the loaded ball mode is at {w_ball / 2 / math.pi:.0f} Hz (c_b = {d.ball_damping:.4g} N s/m {source})"
        fix = "the step must shrink"
    parameter = step_parameter(cfg)
    name = "RK4" if scheme == "rk4" else scheme
    allowed = f"{_rounded_down(limit):.4g}"
    raise StepTooLarge(
        f"{parameter}: the {name} step in use, {step_s:.3g} s ({parameter} = {cfg[parameter]:g} s "
        f"at sample_rate_hz = {cfg['sample_rate_hz']:g} Hz), is too large for stability: {cause}, "
        f"stable only up to {allowed} s; {fix}, or give a smaller {parameter} (allowed up to {allowed} s)",
        parameter,
        limit,
        step_s,
    )


#: Equilibria solved lately, keyed by every input they depend on (exact bytes; the kernel parameters as the solver
#: uses them: its own damping in, the defects switched off): a fleet's identical bearings, a node's restarts and
#: a fit's evaluations that change only the grease's damping or a parameter outside the kernel share one solve.
_EQUILIBRIA: OrderedDict[tuple, tuple[np.ndarray, float]] = OrderedDict()
_EQUILIBRIA_KEPT = 64
_EQUILIBRIA_LOCK = threading.Lock()


def static_equilibrium(
    derived: DerivedModel,
    params: np.ndarray,
    angles: np.ndarray,
    damping_ns_per_m: float = 0.0,
    start: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """The static equilibrium of the defect-free bearing with the balls frozen at ``angles`` (rad): the ONE
    solver, for the simulator's starting state (undamped, cage at 0) and the linearisation's equilibrium.

    ``params``: the kernel's parameter vector (the defect is switched off here, the ball-raceway damping
    replaced by ``damping_ns_per_m``, N s/m: with the rolling speed the grease term acts at rest).
    ``start``: a state to start from (e.g. the equilibrium at a smaller damping); default: the rigid-ring
    load distribution, each ball pressed onto the outer raceway. Each ball's radial balance for fixed rings
    is solved by bisection on all balls at once (a monotonic 1-D problem: no Newton step can throw a ball
    off the flat zero of the Hertz law), the four ring coordinates by Levenberg-Marquardt on their net
    forces. Returns ``(state, residual)``: positions, zero velocities, and the largest net force left (N).

    The same inputs give the same answer from a small cache of recent equilibria (a copy of the state)."""
    p_static = np.array(params, dtype=float)
    p_static[K.P_CB] = damping_ns_per_m
    p_static[K.P_DEF_ON] = 0.0
    p_static[K.P_DIN_ON] = 0.0
    p_static[K.P_DBALL_ON] = 0.0
    angles = np.asarray(angles, dtype=float)
    d = derived
    scalars = (d.radial_load, d.clearance, d.k_series, d.k_outer, d.outer_race_radius, d.ball_radius, d.ball_mass)
    key = (
        d.geometry.n_balls,
        np.asarray(scalars, dtype=float).tobytes(),
        p_static.tobytes(),
        angles.tobytes(),
        None if start is None else np.asarray(start, dtype=float).tobytes(),
    )
    with _EQUILIBRIA_LOCK:
        hit = _EQUILIBRIA.get(key)
        if hit is not None:
            _EQUILIBRIA.move_to_end(key)
    if hit is None:
        hit = _solve_static_equilibrium(d, p_static, angles, start)
        with _EQUILIBRIA_LOCK:
            _EQUILIBRIA[key] = hit
            while len(_EQUILIBRIA) > _EQUILIBRIA_KEPT:
                _EQUILIBRIA.popitem(last=False)
    return hit[0].copy(), hit[1]


def _solve_static_equilibrium(
    d: DerivedModel, p_static: np.ndarray, angles: np.ndarray, start: np.ndarray | None
) -> tuple[np.ndarray, float]:
    """:func:`static_equilibrium`'s solver; ``p_static``: the kernel parameters with the defects off and the
    static damping in."""
    nb = d.geometry.n_balls
    nq = K.n_positions(nb)
    balls = K.ball_slice(nb)
    w_c = p_static[K.P_WC]
    m_in = p_static[K.P_MIN]
    if start is None:
        # Starting guess from the rigid-ring load distribution.
        approach = static_approach(d.radial_load, angles, d.clearance, d.k_series)
        y_i = -(d.radial_load + m_in * GRAVITY) / p_static[K.P_KS] if p_static[K.P_KH] == 0 else 0.0
        q0 = np.zeros(nq)
        q0[1] = y_i
        q0[3] = y_i - approach
        # Balls pressed onto the outer raceway by their centrifugal force less their weight, so that the
        # solver does not start on the flat zero of the Hertz law.
        rho = d.outer_race_radius - d.ball_radius
        press = d.ball_mass * (rho * w_c**2 - GRAVITY * np.sin(angles))
        # (rho is measured from the bearing axis, the contact from the displaced outer ring's centre).
        q0[balls] = (
            rho
            + (np.clip(press, 1e-3, None) / d.k_outer) ** (2.0 / 3.0)
            + q0[2] * np.cos(angles)
            + q0[3] * np.sin(angles)
        )
    else:
        q0 = np.array(start[:nq], dtype=float)
    cth, sth = np.cos(angles), np.sin(angles)
    y = np.zeros(2 * nq)
    dy = np.zeros(2 * nq)
    forces = np.zeros((2, nb))
    masses = np.concatenate([[m_in, m_in, p_static[K.P_MOUT], p_static[K.P_MOUT]], np.full(nb, d.ball_mass)])

    work = np.zeros((12, nb))

    def forces_at(q_free: np.ndarray) -> np.ndarray:
        y[: nq - 1] = q_free
        y[nq - 1] = q_free[3]
        y[nq:] = 0.0
        # Balls roll: their tangential velocity enters the deformation rates only through damping.
        K.rhs(y, dy, cth, sth, angles, 0.0, 0.0, p_static, nb, forces, work)
        return dy[nq : 2 * nq - 1] * masses  # net forces (N)

    def balance_balls(q_free: np.ndarray) -> np.ndarray:
        """Each ball's radial balance for fixed rings, by bisection on all balls at once."""
        lo = q_free[balls] - 30e-6
        hi = q_free[balls] + 30e-6
        q = q_free.copy()
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            q[balls] = mid
            outward = forces_at(q)[balls] > 0.0
            lo = np.where(outward, mid, lo)
            hi = np.where(outward, hi, mid)
            if np.all(hi - lo <= 2.0 * np.spacing(hi)):  # down to the float resolution (about 45 halvings)
                break
        q[balls] = 0.5 * (lo + hi)
        return q

    def ring_residual(rings_um: np.ndarray) -> np.ndarray:
        q = q0[: nq - 1].copy()
        q[:4] = rings_um * 1e-6
        q = balance_balls(q)
        q0[balls] = q[balls]  # warm start for the next evaluation
        return forces_at(q)[:4]

    sol = least_squares(ring_residual, q0[:4] * 1e6, xtol=1e-12, ftol=1e-12, gtol=1e-12, method="lm")
    q = q0[: nq - 1].copy()
    q[:4] = sol.x * 1e-6
    q = balance_balls(q)
    residual = float(np.max(np.abs(forces_at(q))))
    y[:] = 0.0
    y[: nq - 1] = q
    y[nq - 1] = q[3]
    return y.copy(), residual


class KernelArrays(NamedTuple):
    """A simulator's own arrays, advanced in place by :func:`kernel.integrate` / :func:`kernel.integrate_exp`
    (see their docstrings for the layouts); ``coef`` is the exponential scheme's table, None for rk4."""

    y: np.ndarray
    phase: np.ndarray
    p: np.ndarray
    th_base: np.ndarray
    last_rev: np.ndarray
    fir: np.ndarray
    fir_buf: np.ndarray
    istate: np.ndarray
    coef: np.ndarray | None


@dataclass(frozen=True)
class CheckedUpdate:
    """A run-time change validated by :meth:`BearingSimulator.check_update`: the configuration and derived model
    to install with :meth:`BearingSimulator.apply_update`."""

    config: SimConfig
    derived: DerivedModel


class BearingSimulator:
    """Stateful simulator of the defective bearing; see the module docstring."""

    RUNTIME_PARAMS = frozenset(name for name, spec in param_specs().items() if spec.runtime)

    def __init__(self, config: SimConfig | Mapping[str, Any] | None = None):
        if not isinstance(config, SimConfig):
            config = SimConfig(config or {})
        self.config = config
        self.derived = derive(config)
        geom = self.derived.geometry
        self.n_balls = geom.n_balls
        self.sample_rate_hz = float(config["sample_rate_hz"])
        self.steps_per_sample = steps_per_sample(config)
        self.step_s = step_in_use(config)
        self._p = np.zeros(K.N_PARAMS)
        self._fill_params(config, self.derived)
        self._check_step_stability()
        self._chain = measurement_chain.from_config(config)  # background, transfer path, acquisition (or None)
        fs_internal = self.sample_rate_hz * self.steps_per_sample
        # exp: the kernel feeds the filter each step's mean acceleration (antialias_fir)
        self._fir = antialias_fir(
            self.sample_rate_hz,
            self.steps_per_sample,
            config["solver.antialias_cutoff"],
            mean_feed=config["solver.scheme"] != "rk4",
        )
        n_taps = self._fir.size
        self.output_delay_s = 0.5 * FIR_TAPS_PER_PHASE * self.steps_per_sample / fs_internal
        self._fir_buf = np.zeros(2 * n_taps)
        self._istate = np.zeros(K.N_ISTATE, dtype=np.int64)
        self._phase = np.zeros(2)
        self._th_base = 2.0 * math.pi * np.arange(self.n_balls) / self.n_balls
        self._last_rev = np.full(self.n_balls, -(2**62), dtype=np.int64)
        self._rng = np.random.default_rng(config["seed"])
        K.seed_kernel_rng(int(config["seed"]))
        self.samples_emitted = 0
        self.steps_taken = 0
        self._y = self._static_equilibrium()
        settle = int(round(config["solver.settle_s"] * self.sample_rate_hz))
        # Also fill the FIR history, so that the first output sample is fully filtered.
        settle = max(settle, FIR_TAPS_PER_PHASE)
        if settle:
            self._run(settle, trace_stride=0)

    # ------------------------------------------------------------------ parameters
    def _fill_params(self, config: SimConfig, d: DerivedModel) -> None:
        p = self._p
        for name, index in K.SLOT.items():
            p[index] = SLOT_VALUES[name](config, d)
        self._gain = config["effects.transmission.gain"] if config["effects.transmission.enabled"] else 1.0
        if config["solver.scheme"] != "rk4":  # exponential RK4: L and its step coefficients, once per change
            # rows 0-2: the step h; rows 3-5: the sub-step of a step redone at a defect crossing
            scheme = config["solver.scheme"]
            self._coef = np.concatenate(
                [
                    K.exp_coefficients(d.ball_damping, d.ball_mass, self.step_s, scheme),
                    K.exp_coefficients(d.ball_damping, d.ball_mass, self.step_s / K.EXP_EVENT_SUBSTEPS, scheme),
                ]
            )
        extra = config["effects.transmission.noise_stddev"] if config["effects.transmission.enabled"] else 0.0
        self._noise = math.hypot(config["noise_stddev"], extra)

    def _check_step_stability(self) -> None:
        """:func:`check_step_stability` on this simulator's configuration (needs ``config``, ``derived``)."""
        check_step_stability(self.config, self.derived)

    # ------------------------------------------------------------------ state
    def _static_equilibrium(self) -> np.ndarray:
        """Positions at static equilibrium of the undamped, defect-free bearing (velocities: zero)."""
        y, self.static_residual_n = static_equilibrium(self.derived, self._p, self._th_base)
        return y

    # ------------------------------------------------------------------ stepping
    def _run(self, n_out: int, trace_stride: int) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
        out = np.empty(n_out)
        if trace_stride > 0:
            n_rec = n_out * (self.steps_per_sample // trace_stride) + 1
            rec_q = np.zeros((n_rec, 4))
            rec_f = np.zeros((n_rec, 2 * self.n_balls))
        else:
            rec_q = np.zeros((1, 4))
            rec_f = np.zeros((1, 2 * self.n_balls))
        self._istate[K.I_REC_N] = 0
        args = (
            self._y,
            self._phase,
            n_out,
            self.steps_per_sample,
            self.step_s,
            self._p,
            self.n_balls,
            self._th_base,
            self._last_rev,
            self._fir,
            self._fir_buf,
            self._istate,
            out,
            trace_stride,
            rec_q,
            rec_f,
        )
        if self.config["solver.scheme"] == "rk4":
            status = K.integrate(*args)
        else:
            status = K.integrate_exp(*args, self._coef)
        self.account_steps(n_out, status)
        if trace_stride > 0:
            n = int(self._istate[K.I_REC_N])
            return out, (rec_q[:n], rec_f[:n])
        return out, None

    def kernel_arrays(self) -> KernelArrays:
        """References to this simulator's own arrays that the compiled integrators advance in place, for a
        caller that advances several simulators in one compiled call (:mod:`bearing_sim_ros.model.fleet`).
        Such a caller then calls :meth:`account_steps` and :meth:`finish_output`, as :meth:`advance` does."""
        coef = None if self.config["solver.scheme"] == "rk4" else self._coef
        return KernelArrays(
            self._y, self._phase, self._p, self._th_base, self._last_rev, self._fir, self._fir_buf, self._istate, coef
        )

    def account_steps(self, n_out: int, status: int) -> None:
        """Count the internal steps of ``n_out`` output samples just integrated and check the state the kernel
        left (``status`` from the integrator): raises :class:`SimulationDiverged`."""
        self.steps_taken += n_out * self.steps_per_sample
        self._check_state(status)

    def finish_output(self, raw: np.ndarray) -> np.ndarray:
        """The kernel's housing acceleration of the next samples (m/s^2) as the sensor reads it: transmission
        gain, then the measurement chain, then the additive noise; counts the samples as emitted."""
        n = raw.size
        accel = raw * self._gain
        if self._chain is not None and n:  # (the chain's filters refuse an empty chunk)
            accel = self._chain.process(accel, self.config["speed_rpm"] / 60.0)
        if self._noise > 0.0:
            accel = accel + self._rng.normal(0.0, self._noise, n)
        self.samples_emitted += n
        return accel

    def _check_state(self, status: int) -> None:
        nb = self.n_balls
        rho = self._y[K.ball_slice(nb)]
        centre = 0.5 * self.derived.geometry.pitch_diameter_m
        bad = status != K.STATUS_OK or not np.all(np.isfinite(self._y))
        bad = bad or bool(np.any(np.abs(rho - centre) > self.derived.ball_radius))
        if bad:
            raise SimulationDiverged(
                f"the integration diverged at t = {self.time_s:.6f} s (step {self.step_s:.3g} s); "
                f"reduce {'solver.step_s' if self.config['solver.scheme'] == 'rk4' else 'solver.exp_step_s'} "
                "or check the load and damping values"
            )

    def advance(self, n_samples: int, trace: bool = False, trace_stride: int | None = None):
        """The next ``n_samples`` of housing vertical acceleration (m/s^2, float64).

        With ``trace=True`` returns ``(accel, Trace)``: ring centres and ball contact forces every
        ``trace_stride`` internal steps (default: once per output sample; must divide the steps per sample).
        """
        n_samples = int(n_samples)
        if n_samples < 0:
            raise ValueError("advance: n_samples must be >= 0")
        t0 = self.time_s
        stride = 0
        if trace:
            stride = self.steps_per_sample if trace_stride is None else int(trace_stride)
            if stride <= 0 or self.steps_per_sample % stride:
                raise ValueError(f"trace_stride must divide the {self.steps_per_sample} steps per sample")
        raw, rec = self._run(n_samples, stride)
        accel = self.finish_output(raw)
        if rec is None:  # no trace asked for
            return accel
        rec_q, rec_f = rec
        nb = self.n_balls
        t = t0 + np.arange(rec_q.shape[0]) * stride * self.step_s
        return accel, Trace(t, rec_q[:, 0:2].copy(), rec_q[:, 2:4].copy(), rec_f[:, :nb].copy(), rec_f[:, nb:].copy())

    # ------------------------------------------------------------------ run-time changes
    def update(self, changes: Mapping[str, Any]) -> None:
        """Apply run-time parameter changes at the next sample, state and angles continuous.

        All changes are validated first; on any error nothing changes (:class:`ConfigError`)."""
        self.apply_update(self.check_update(changes))

    def check_update(
        self, changes: Mapping[str, Any], base: SimConfig | None = None, values_checked: bool = False
    ) -> CheckedUpdate:
        """Validate run-time ``changes`` as a whole without applying them: names (run-time parameters only),
        values and cross-field rules (:meth:`SimConfig.replace`; ``values_checked``: each value was checked by
        its spec already), the derived model and the step stability. ``base`` is the configuration they apply
        to (default: the one in use). Raises :class:`ConfigError` with the reason; the result goes to
        :meth:`apply_update`, which does not validate again."""
        changes = dict(changes)
        not_runtime = sorted(k for k in changes if k in param_specs() and k not in self.RUNTIME_PARAMS)
        if not_runtime:
            raise ConfigError(
                f"{not_runtime[0]}: cannot change while running (restart the simulator); "
                f"run-time parameters are {', '.join(sorted(self.RUNTIME_PARAMS))}"
            )
        config = (self.config if base is None else base).replace(changes, values_checked=values_checked)
        derived = derive(config)
        check_step_stability(config, derived)
        return CheckedUpdate(config, derived)

    def apply_update(self, checked: CheckedUpdate) -> None:
        """Install a configuration :meth:`check_update` accepted, at the next sample, state and angles
        continuous."""
        old = (self.config, self.derived)
        try:
            self.config, self.derived = checked.config, checked.derived
            self._fill_params(checked.config, checked.derived)
        except Exception:
            # _fill_params rewrites every parameter (and gain, noise) from the old configuration
            self.config, self.derived = old
            self._fill_params(*old)
            raise

    # ------------------------------------------------------------------ information
    @property
    def time_s(self) -> float:
        """Simulated time of the next output sample, counted from the end of settling (s)."""
        return self.samples_emitted / self.sample_rate_hz

    def fault_frequencies(self) -> FaultFrequencies:
        return fault_frequencies(self.derived.geometry, self.config["speed_rpm"] / 60.0)

    @property
    def ball_raceway_damping(self) -> float:
        """The c_b in use (N s/m)."""
        return float(self._p[K.P_CB])

    def parameter_vector(self) -> np.ndarray:
        """A copy of the kernel's parameter vector in use (:data:`kernel.PARAM_SLOTS` order, SI units)."""
        return self._p.copy()

    @property
    def state(self) -> np.ndarray:
        """A copy of the current state (m, m/s; layout :func:`kernel.n_positions`, :func:`kernel.ball_slice`)."""
        return self._y.copy()

    def set_state(self, y: np.ndarray) -> None:
        """Replace the current state (m, m/s; the layout of :attr:`state`), e.g. to start from a perturbed or
        saved state. The values are taken as given (not checked for finiteness: the next :meth:`advance`
        detects a diverged state); a wrong length raises ValueError."""
        y = np.asarray(y, dtype=float)
        if y.shape != self._y.shape:
            raise ValueError(f"set_state: the state has {self._y.size} entries, got shape {y.shape}")
        self._y[:] = y

    def step_coefficients(self) -> np.ndarray | None:
        """A copy of the exponential scheme's step-coefficient table in use (:func:`kernel.exp_coefficients`,
        shape (3, N_COEF, 4), s), or None with ``solver.scheme = rk4``."""
        return None if self.config["solver.scheme"] == "rk4" else self._coef[:3].copy()

    @property
    def refined_steps(self) -> int:
        """Exponential schemes: internal steps redone as sub-steps at a defect crossing since the
        start (settling included); 0 for rk4."""
        return int(self._istate[K.I_REFINED])

    @property
    def cage_angle_rad(self) -> float:
        """The cage's current angle (rad): ball ``j`` is at ``2 pi j / Z`` plus this."""
        return float(self._phase[0])

    def ball_angles(self, cage_phase: float = 0.0) -> np.ndarray:
        """Ball angles (rad) with the cage at ``cage_phase`` (rad): ``2 pi j / Z + cage_phase``."""
        return self._th_base + cage_phase

    def ring_positions(self) -> dict[str, float]:
        """Current ring-centre positions (m)."""
        y = self._y
        return {"inner_x": y[0], "inner_y": y[1], "outer_x": y[2], "outer_y": y[3]}

    def diagnostics(self) -> dict[str, Any]:
        """A summary of the model state, for logs and ROS diagnostics."""
        ff = self.fault_frequencies()
        return {
            "bearing": self.derived.geometry.name,
            "speed_rpm": self.config["speed_rpm"],
            "load_n": self.config["load_n"],
            "grease": self.config["grease"],
            "ball_raceway_damping_ns_per_m": round(self.ball_raceway_damping, 3),
            "bpfo_hz": round(ff.bpfo, 4),
            "step_s": self.step_s,
            "simulated_time_s": round(self.time_s, 6),
            "samples_emitted": self.samples_emitted,
            "outer_ring_y_um": round(self._y[3] * 1e6, 4),
            "inner_ring_y_um": round(self._y[1] * 1e6, 4),
        }
