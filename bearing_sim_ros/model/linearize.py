"""Linearisation of the bearing model about its static equilibrium: modes, frequencies, damping ratios.

An independent check on the damping ratio that the signal estimators find: the housing's ring-down after a
defect impact is, to first order, the free decay of one mode of the linearised model, so its damping ratio
is ``-Re(lambda) / |lambda|`` of that mode's eigenvalue ``lambda``.

Method
------
* The ball angles move (the cage turns), so the model is not time-invariant. We freeze the cage at a chosen
  phase ``phi_c`` (ball ``j`` at ``theta_j = 2 pi j / Z + phi_c``) and linearise about the equilibrium at
  that frozen angle set. The rolling speed still enters through the centrifugal term and through the
  tangential ball velocity in the deformation rates (both kept, as in the kernel). The cage moves only
  about 7 deg during one housing ring-down at 1800 r/min (45 deg between balls), so a frozen-angle
  linearisation at the impact position is a good model of each ring-down; :func:`housing_mode_over_cage`
  shows how the mode varies over one ball spacing.
* The defect is switched off (the ring-down follows the strike at the slot's far edge, where the ball is
  back on intact raceway); the sensor-resonance state (driven one-way by the housing, no feedback) is left
  out of the state vector.
* The Jacobian of :func:`bearing_sim_ros.model.kernel.rhs` is taken by central differences. The kernel
  clips every total normal force at zero (a contact never pulls). Where only the grease-film term acts
  (unloaded inner contacts of the balls in the clearance) the force ``max(c_b d(delta)/dt, 0)`` is a
  half-wave rectified damper, not differentiable at rest; a central difference with a velocity step well
  above the equilibrium deformation rate gives ``c_b / 2`` there, which is the energy-equivalent linear
  damping of a half-wave damper under sinusoidal motion (describing function). The default velocity step,
  ``1e-3 m/s``, is of the order of the housing velocity in a ring-down at the default working point.
* The housing mode is identified by its eigenvectors: among the ring modes (kinetic energy mostly in the
  ring coordinates, not the balls), the one whose contribution to the housing's vertical acceleration
  after a unit impulse between the striking ball and the outer ring (the modal residue
  ``lambda_k (c . v_k)(w_k . b)``, ``v_k``/``w_k`` right/left eigenvectors) is largest. That is the
  mode that rings at the accelerometer. At the default working point it is the mode near 1.84 kHz in
  which the housing vibrates vertically against the shaft through the loaded balls; the lower vertical
  mode (near 510 Hz, both rings together on the shaft stiffness) carries more of the housing's kinetic
  energy but is hardly excited by the strike and weighs less in acceleration.

* The equilibrium is the simulator's own solver (:func:`bearing_sim_ros.model.simulator.static_equilibrium`:
  bisection on each ball's radial balance, Levenberg-Marquardt on the rings) at the frozen ball angles,
  with the grease term switched on by continuation in ``c_b`` (with the grease term always on, the rolling
  motion gives deformation rates at rest). It finds the equilibrium at least up to ``c_b = 1000 N s/m``
  and with LGEV 2 at the paper's working points (an earlier all-coordinate Levenberg-Marquardt solver
  stopped near 250 N s/m); a force residual above 1e-6 N stops it with a ``RuntimeError``.

Usage: ``linearize(SimConfig()).housing_mode`` -> frequency_hz, damped_hz, zeta, energy_share.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import kernel as K
from .config import SimConfig
from .simulator import BearingSimulator, stable_step_config, static_equilibrium

__all__ = [
    "Mode",
    "Linearization",
    "HousingModeSweep",
    "equilibrium",
    "jacobian",
    "linearize",
    "housing_mode_over_cage",
    "impact_cage_phase",
    "DOF_NAMES",
]

#: Names of the position coordinates kept (velocities follow in the same order).
DOF_NAMES_BASE = ("inner_x", "inner_y", "outer_x", "outer_y")


def DOF_NAMES(n_balls: int) -> tuple[str, ...]:
    """Names of the kept position coordinates for a bearing with ``n_balls`` balls."""
    return DOF_NAMES_BASE + tuple(f"ball_{j + 1}_rho" for j in range(n_balls))


@dataclass
class Mode:
    """One oscillatory mode of the linearised model.

    eigenvalue : complex, 1/s (the one with positive imaginary part).
    frequency_hz : undamped natural frequency ``|lambda| / 2 pi``.
    damped_hz : damped frequency ``Im(lambda) / 2 pi`` (what a ring-down rings at).
    zeta : damping ratio ``-Re(lambda) / |lambda|``.
    shape : position part of the eigenvector, (n_dof,), complex, scaled to unit largest entry.
    energy_share : kinetic-energy share of each coordinate, dict name -> fraction (sums to 1).
    """

    eigenvalue: complex
    frequency_hz: float
    damped_hz: float
    zeta: float
    shape: np.ndarray
    energy_share: dict[str, float]
    strike_response: float = 0.0

    @property
    def dominant_dof(self) -> str:
        return max(self.energy_share, key=lambda dof: self.energy_share[dof])

    def to_dict(self) -> dict[str, Any]:
        top = sorted(self.energy_share.items(), key=lambda kv: -kv[1])[:3]
        return {
            "frequency_hz": self.frequency_hz,
            "damped_hz": self.damped_hz,
            "zeta": self.zeta,
            "eigenvalue": [self.eigenvalue.real, self.eigenvalue.imag],
            "strike_response_m_s2_per_n_s": self.strike_response,
            "energy_share_top": {k: round(v, 4) for k, v in top},
        }


@dataclass
class Linearization:
    """The linearised model at one frozen cage phase.

    state : equilibrium state (kernel layout, sensor state included).
    jacobian : (2 n, 2 n) first-order system matrix over the kept coordinates (:func:`DOF_NAMES`).
    eigenvalues : all eigenvalues of ``jacobian`` (1/s).
    modes : oscillatory modes, sorted by frequency.
    housing_mode : the mode of the outer ring's vertical motion.
    cage_phase : the frozen cage phase (rad); ball_angles_rad the ball angles.
    """

    state: np.ndarray
    jacobian: np.ndarray
    eigenvalues: np.ndarray
    modes: list[Mode]
    housing_mode: Mode
    cage_phase: float
    ball_angles_rad: np.ndarray
    ball_damping_ns_per_m: float
    outer_forces_n: np.ndarray = field(default_factory=lambda: np.zeros(0))


@dataclass
class HousingModeSweep:
    """The housing mode over one ball spacing of cage positions."""

    cage_phases: np.ndarray
    frequency_hz: np.ndarray
    zeta: np.ndarray
    at_impact: Mode

    @property
    def mean_zeta(self) -> float:
        return float(np.mean(self.zeta))

    def to_dict(self) -> dict[str, Any]:
        return {
            "cage_phase_deg": np.degrees(self.cage_phases).round(3).tolist(),
            "frequency_hz": self.frequency_hz.tolist(),
            "zeta": self.zeta.tolist(),
            "zeta_mean": self.mean_zeta,
            "zeta_min": float(self.zeta.min()),
            "zeta_max": float(self.zeta.max()),
            "at_impact": self.at_impact.to_dict(),
        }


def _simulator(model: BearingSimulator | SimConfig | Mapping[str, Any] | None) -> BearingSimulator:
    if isinstance(model, BearingSimulator):
        return model
    config = model if isinstance(model, SimConfig) else SimConfig(dict(model or {}))
    # Only the parameter vector and the derived model are needed: no settling run.
    # (and a stable step: linearize integrates nothing, the step must not stop it)
    return BearingSimulator(stable_step_config(config.replace({"solver.settle_s": 0.0})))


def _params(sim: BearingSimulator) -> np.ndarray:
    p = sim.parameter_vector()
    p[K.P_DEF_ON] = 0.0
    p[K.P_SLIP_STD] = 0.0
    p[K.P_UNB] = 0.0  # a rotating force has no static equilibrium
    return p


def impact_cage_phase(sim: BearingSimulator) -> float:
    """Cage phase (rad) at which a ball sits just past the defect's far edge (the strike)."""
    d = sim.derived
    nb = sim.n_balls
    b = d.b_coefficient * math.sqrt(max(d.radial_load / d.k_series, 1e-30) ** (2.0 / 3.0))
    target = d.defect.angle_rad + (0.5 * d.defect.width_m + b) / d.outer_race_radius
    spacing = 2.0 * math.pi / nb
    # ball j sits at 2 pi j / Z + phi: take the smallest phi >= 0 putting some ball at target
    return float(np.mod(target, spacing))


def _rhs(y: np.ndarray, angles: np.ndarray, p: np.ndarray, nb: int, forces: np.ndarray | None = None):
    dy = np.zeros_like(y)
    f = np.zeros((2, nb)) if forces is None else forces
    K.rhs(y, dy, np.cos(angles), np.sin(angles), angles, 0.0, 0.0, p, nb, f, np.zeros((12, nb)))
    return dy


def equilibrium(sim: BearingSimulator, cage_phase: float = 0.0) -> np.ndarray:
    """Equilibrium state at a frozen cage phase (zero velocities, defect off, damping on).

    The simulator's solver (:func:`bearing_sim_ros.model.simulator.static_equilibrium`) at these ball
    angles: first undamped, then with the grease term switched on by continuation in c_b (a quarter at a
    time, each solve starting from the last; the rolling speed gives small deformation rates at rest).
    Raises ``RuntimeError`` if the force residual stays above 1e-6 N."""
    p = _params(sim)
    angles = sim.ball_angles(cage_phase)
    y, err = static_equilibrium(sim.derived, p, angles)
    for frac in (0.25, 0.5, 0.75, 1.0):
        y, err = static_equilibrium(sim.derived, p, angles, frac * p[K.P_CB], start=y)
    if err > 1e-6:
        raise RuntimeError(
            f"linearize: no equilibrium found at cage phase {cage_phase:.4f} rad (force residual {err:.3g} N)"
        )
    return y


def jacobian(
    sim: BearingSimulator,
    state: np.ndarray,
    cage_phase: float = 0.0,
    position_step_m: float = 1e-10,
    velocity_step_m_s: float = 1e-3,
) -> np.ndarray:
    """Central-difference Jacobian of the kernel's right-hand side over rings and balls.

    Returns the (2 n, 2 n) matrix, n = 4 + Z, over positions then velocities in :func:`DOF_NAMES` order
    (the sensor-resonance state is left out). See the module docstring for the step sizes.
    """
    nb = sim.n_balls
    nq = K.n_positions(nb)
    n = K.n_positions(nb) - K.SENSOR_DOFS
    keep = np.r_[0:n, nq : nq + n]
    p = _params(sim)
    angles = sim.ball_angles(cage_phase)
    jac = np.zeros((2 * n, 2 * n))
    for col, idx in enumerate(keep):
        h = position_step_m if idx < nq else velocity_step_m_s
        yp = state.copy()
        ym = state.copy()
        yp[idx] += h
        ym[idx] -= h
        jac[:, col] = (_rhs(yp, angles, p, nb)[keep] - _rhs(ym, angles, p, nb)[keep]) / (2.0 * h)
    return jac


def _modes(
    jac: np.ndarray, masses: np.ndarray, names: tuple[str, ...], strike_ball: int
) -> tuple[np.ndarray, list[Mode]]:
    n = masses.size
    vals, vecs = np.linalg.eig(jac)
    left = np.linalg.inv(vecs)  # rows: left eigenvectors, normalised against the right ones
    # The strike: a unit impulse between the striking ball and the outer ring, vertical (ball at the top):
    # the ring is pushed up, the ball inwards.
    b = np.zeros(2 * n)
    b[n + 3] = 1.0 / masses[3]
    b[n + K.BALL_DOF0 + strike_ball] = -1.0 / masses[K.BALL_DOF0 + strike_ball]
    c = np.zeros(2 * n)
    c[n + 3] = 1.0  # output: housing vertical acceleration = d(v_yo)/dt
    modes = []
    for k, lam in enumerate(vals):
        if lam.imag <= 1e-6 * abs(lam):
            continue
        shape = vecs[:n, k]
        energy = masses * np.abs(lam * shape) ** 2
        share = energy / energy.sum()
        # Housing acceleration after the impulse: sum_k lam_k (c.v_k)(w_k.b) exp(lam_k t) (+ conjugate).
        residue = 2.0 * abs(lam * (vecs[n + 3, k]) * (left[k] @ b))
        shape = shape / shape[np.argmax(np.abs(shape))]
        modes.append(
            Mode(
                eigenvalue=complex(lam),
                frequency_hz=abs(lam) / (2 * math.pi),
                damped_hz=lam.imag / (2 * math.pi),
                zeta=-lam.real / abs(lam),
                shape=shape,
                energy_share={nm: float(s) for nm, s in zip(names, share, strict=False)},
                strike_response=float(residue),
            )
        )
    del c
    modes.sort(key=lambda m: m.frequency_hz)
    return vals, modes


def linearize(
    model: BearingSimulator | SimConfig | Mapping[str, Any] | None = None,
    cage_phase: float | None = None,
    velocity_step_m_s: float = 1e-3,
) -> Linearization:
    """Linearise the model at the frozen cage phase ``cage_phase`` (rad; default: ball at the strike).

    ``model`` is a simulator, a :class:`SimConfig` or a mapping of parameters. Returns a
    :class:`Linearization` with the modes and the identified housing mode."""
    sim = _simulator(model)
    if cage_phase is None:
        cage_phase = impact_cage_phase(sim)
    nb = sim.n_balls
    state = equilibrium(sim, cage_phase)
    jac = jacobian(sim, state, cage_phase, velocity_step_m_s=velocity_step_m_s)
    p = sim.parameter_vector()
    masses = np.concatenate([[p[K.P_MIN]] * 2, [p[K.P_MOUT]] * 2, np.full(nb, p[K.P_MB])])
    names = DOF_NAMES(nb)
    angles = sim.ball_angles(cage_phase)
    strike_ball = int(np.argmax(np.cos(angles - sim.derived.defect.angle_rad)))
    vals, modes = _modes(jac, masses, names, strike_ball)
    structural = [m for m in modes if sum(m.energy_share[nm] for nm in names[:4]) > 0.5]
    if not structural:
        raise RuntimeError("linearize: no ring mode found")
    # The housing mode: the ring mode that dominates the housing's vertical acceleration after a strike.
    housing = max(structural, key=lambda m: m.strike_response)
    forces = np.zeros((2, nb))
    _rhs(state, sim.ball_angles(cage_phase), _params(sim), nb, forces)
    return Linearization(
        state=state,
        jacobian=jac,
        eigenvalues=vals,
        modes=modes,
        housing_mode=housing,
        cage_phase=float(cage_phase),
        ball_angles_rad=sim.ball_angles(cage_phase),
        ball_damping_ns_per_m=float(p[K.P_CB]),
        outer_forces_n=forces[1].copy(),
    )


def housing_mode_over_cage(
    model: BearingSimulator | SimConfig | Mapping[str, Any] | None = None,
    n_phases: int = 9,
    velocity_step_m_s: float = 1e-3,
) -> HousingModeSweep:
    """The housing mode at ``n_phases`` cage phases over one ball spacing, and at the strike."""
    sim = _simulator(model)
    spacing = 2.0 * math.pi / sim.n_balls
    phases = np.linspace(0.0, spacing, n_phases, endpoint=False)
    freq, zeta = [], []
    for ph in phases:
        m = linearize(sim, ph, velocity_step_m_s).housing_mode
        freq.append(m.frequency_hz)
        zeta.append(m.zeta)
    at = linearize(sim, None, velocity_step_m_s).housing_mode
    return HousingModeSweep(phases, np.array(freq), np.array(zeta), at)
