"""The model's public API and its one-table parameter layout (issue 12): slots, packing, state layout, the one
stable-step formula and the structured StepTooLarge the step retries use."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pytest

from bearing_sim_ros.discrepancy import generator, search
from bearing_sim_ros.model import kernel as K
from bearing_sim_ros.model.config import ConfigError, SimConfig
from bearing_sim_ros.model.effects import EFFECTS
from bearing_sim_ros.model.simulator import (
    SLOT_VALUES,
    BearingSimulator,
    StepTooLarge,
    check_step_stability,
    max_stable_step_s,
    parameter_vector,
    stable_step_config,
    step_in_use,
    step_parameter,
)
from bearing_sim_ros.workflows.calibration import stable_config

MODEL = Path(__file__).resolve().parents[1] / "bearing_sim_ros" / "model"
ALL_EFFECTS = {f"effects.{e.name}.enabled": True for e in EFFECTS}


def test_slot_indices_come_from_the_one_table() -> None:
    """Every P_* constant is the position of its name in PARAM_SLOTS; the indices are 0..N-1 without gaps."""
    names = [name for name, _ in K.PARAM_SLOTS]
    assert len(set(names)) == len(names) == K.N_PARAMS
    constants = {k: v for k, v in vars(K).items() if k.startswith("P_") and isinstance(v, int)}
    assert sorted(constants.values()) == list(range(K.N_PARAMS))
    for const, index in constants.items():
        assert names[index] == const[2:].lower()
    assert list(SLOT_VALUES) == names


@pytest.mark.parametrize("values", [{}, {**ALL_EFFECTS, "solver.damping_mode": "contact", "load_n": 80.0}])
def test_parameter_vector_is_what_the_simulator_integrates(values: dict) -> None:
    cfg = SimConfig({**values, "solver.settle_s": 0.0})
    sim = BearingSimulator(cfg)
    p = sim.parameter_vector()
    np.testing.assert_array_equal(p, parameter_vector(cfg))
    assert p.shape == (K.N_PARAMS,)
    assert p[K.P_FL] == cfg["load_n"]
    assert p[K.P_CB] == sim.ball_raceway_damping
    p[K.P_FL] = -1.0  # a copy: the simulator's vector is untouched
    assert sim.parameter_vector()[K.P_FL] == cfg["load_n"]


def test_state_layout_helpers() -> None:
    sim = BearingSimulator(SimConfig({"solver.settle_s": 0.0}))
    nb = sim.n_balls
    y = sim.state
    assert y.size == 2 * K.n_positions(nb)
    rho = y[K.ball_slice(nb)]
    # the balls sit between their raceways, near the pitch radius
    assert np.all(np.abs(rho - 0.5 * sim.derived.geometry.pitch_diameter_m) < sim.derived.ball_radius)
    assert K.sensor_index(nb) == K.n_positions(nb) - 1
    y[:] = np.nan  # a copy
    assert np.all(np.isfinite(sim.state))
    np.testing.assert_allclose(np.diff(sim.ball_angles(0.0)), 2 * math.pi / nb)
    np.testing.assert_allclose(sim.ball_angles(0.1) - sim.ball_angles(0.0), 0.1)


@pytest.mark.parametrize(
    "values, parameter",
    [
        ({"solver.scheme": "rk4", "damping_ns_per_m": 4000.0}, "solver.step_s"),
        ({"solver.scheme": "krogstad_rk4", "solver.exp_step_s": 5.0e-5}, "solver.exp_step_s"),
        ({"solver.scheme": "krogstad_rk4", "damping_ns_per_m": 5000.0}, "solver.exp_step_s"),
    ],
)
def test_step_too_large_carries_the_limit_and_the_parameter(values: dict, parameter: str) -> None:
    cfg = SimConfig(values)
    with pytest.raises(StepTooLarge) as info:
        BearingSimulator(cfg)
    exc = info.value
    assert isinstance(exc, ConfigError) and "\n" not in str(exc)
    assert exc.parameter == parameter == step_parameter(cfg)
    assert exc.max_step_s == max_stable_step_s(cfg)
    assert exc.step_s == step_in_use(cfg) > exc.max_step_s
    assert str(exc).startswith(parameter + ":")
    # the message's rounded limit is the attribute's
    assert float(str(exc).rsplit("allowed up to ", 1)[1].split()[0]) == pytest.approx(exc.max_step_s, rel=2e-3)
    fixed = stable_step_config(cfg)
    assert fixed[parameter] == 0.9 * exc.max_step_s
    check_step_stability(fixed)  # no error
    assert stable_step_config(fixed) is fixed


def test_calibration_uses_the_simulators_limit() -> None:
    for scheme in ("rk4", "krogstad_rk4"):
        cfg = stable_config(SimConfig({"solver.scheme": scheme}), 3000.0)
        assert cfg["damping_ns_per_m"] == 3000.0
        limit = max_stable_step_s(SimConfig({"solver.scheme": scheme, "damping_ns_per_m": 3000.0}))
        assert cfg[step_parameter(cfg)] == 0.9 * limit
        check_step_stability(cfg)


@pytest.mark.parametrize("run", [search.run_simulation, generator._simulate], ids=["search", "generator"])
def test_retries_shrink_the_active_schemes_step(run) -> None:
    """An exponential scheme at too large a step is retried with a smaller solver.exp_step_s (shrinking
    solver.step_s, which it does not use, could never succeed), and gives what the stable config gives."""
    cfg = SimConfig({"solver.scheme": "krogstad_rk4", "solver.exp_step_s": 5.0e-5, "solver.settle_s": 0.01})
    x = run(cfg, 300)
    expected = BearingSimulator(stable_step_config(cfg)).advance(300)
    np.testing.assert_array_equal(x, expected)


def test_effects_and_config_do_not_import_each_other() -> None:
    def imports(name: str) -> set[str]:
        tree = ast.parse((MODEL / name).read_text())
        return {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom) and node.module}

    assert "config" not in imports("effects.py")
    assert "params_schema" in imports("effects.py") and "params_schema" in imports("config.py")


def test_no_private_reach_ins_outside_the_simulator() -> None:
    """linearize, calibration, the discrepancy search and generator and the benchmark use the public API."""
    root = MODEL.parent.parent
    files = [
        MODEL / "linearize.py",
        root / "bearing_sim_ros" / "workflows" / "calibration.py",
        root / "bearing_sim_ros" / "discrepancy" / "search.py",
        root / "bearing_sim_ros" / "discrepancy" / "generator.py",
        root / "bench" / "bench_simulator.py",
    ]
    for path in files:
        tree = ast.parse(path.read_text())
        private = {
            node.attr
            for node in ast.walk(tree)
            if isinstance(node, ast.Attribute)
            and node.attr
            in (
                "_p",
                "_y",
                "_th_base",
                "_phase",
                "_coef",
                "_fill_params",
                "_static_equilibrium",
                "_check_step_stability",
            )
        }
        assert not private, f"{path.name} reaches into {sorted(private)}"


def test_a_value_is_checked_once(monkeypatch) -> None:
    """SimConfig.replace and load_config check each given value once, and the values already in the config
    not again (a run-time update checks only its change)."""
    from bearing_sim_ros.model import config as C

    base = SimConfig({"load_n": 30.0})
    calls: list[str] = []
    real = C.ParamSpec.check

    def counting(self, value):
        calls.append(self.name)
        return real(self, value)

    monkeypatch.setattr(C.ParamSpec, "check", counting)
    cfg = base.replace({"load_n": 23.0, "speed_rpm": 1200})
    assert sorted(calls) == ["load_n", "speed_rpm"] and cfg["speed_rpm"] == 1200.0
    calls.clear()
    sim_cfg = C.load_config(None, ["load_n=23", "grease=lgev2"])
    assert sorted(calls) == ["grease", "load_n"] and sim_cfg["grease"] == "LGEV2"
    calls.clear()
    sim = BearingSimulator(SimConfig({"solver.settle_s": 0.0}))
    calls.clear()
    sim.update({"speed_rpm": 1500.0})
    assert calls == ["speed_rpm"]
    with pytest.raises(ConfigError, match="^load_n: "):
        base.replace({"load_n": -1.0})


def test_one_static_equilibrium_solver() -> None:
    """The simulator's starting state and the linearisation's equilibrium come from the same solver: at cage
    phase 0 without damping it gives exactly the simulator's start (same residual force, bit for bit); with
    the grease term (LGEV 2, where the former separate solver failed) the equilibrium balances every force."""
    from bearing_sim_ros.model import linearize as L
    from bearing_sim_ros.model.simulator import static_equilibrium

    cfg = SimConfig({"solver.settle_s": 0.0})
    sim = BearingSimulator(cfg)
    y, residual = static_equilibrium(sim.derived, sim.parameter_vector(), sim.ball_angles(0.0))
    assert residual == sim.static_residual_n < 1e-6
    assert np.all(y[K.n_positions(sim.n_balls) :] == 0.0)  # at rest
    lin = L.linearize(SimConfig({"grease": "LGEV2", "load_n": 23.0, "speed_rpm": 1200.0}))
    assert 0.0 < lin.housing_mode.zeta < 1.0
    s2 = L._simulator(SimConfig({"grease": "LGEV2", "load_n": 23.0, "speed_rpm": 1200.0}))
    p = L._params(s2)
    _, res = static_equilibrium(s2.derived, p, s2.ball_angles(lin.cage_phase), p[K.P_CB], start=lin.state)
    assert res < 1e-6


def test_static_equilibrium_cache_answers_only_the_same_question(monkeypatch) -> None:
    """Simulators that differ only where the resting bearing cannot tell (the grease's damping: the solver puts
    its own in) start from one solve, the state a fresh solve gives; a new load is solved again; the state
    handed out is a copy (changing it does not change the next answer)."""
    from bearing_sim_ros.model import simulator as S

    solves = []
    solver = S._solve_static_equilibrium
    monkeypatch.setattr(S, "_solve_static_equilibrium", lambda *a: solves.append(1) or solver(*a))
    monkeypatch.setattr(S, "_EQUILIBRIA", S.OrderedDict())
    base = {"solver.settle_s": 0.0}
    first = BearingSimulator(SimConfig(base))
    damped = BearingSimulator(SimConfig({**base, "effects.damping.enabled": True, "effects.damping.factor": 2.0}))
    assert damped.parameter_vector()[K.P_CB] != first.parameter_vector()[K.P_CB]
    assert len(solves) == 1 and damped.static_residual_n == first.static_residual_n
    angles = first.ball_angles(0.0)
    y, residual = S.static_equilibrium(damped.derived, damped.parameter_vector(), angles)
    assert len(solves) == 1
    S._EQUILIBRIA.clear()
    fresh, fresh_residual = S.static_equilibrium(first.derived, first.parameter_vector(), angles)
    assert len(solves) == 2 and np.array_equal(y, fresh) and residual == fresh_residual
    y[:] = 0.0
    again, _ = S.static_equilibrium(first.derived, first.parameter_vector(), angles)
    assert np.array_equal(again, fresh)
    loaded = BearingSimulator(SimConfig({**base, "load_n": 800.0}))
    assert len(solves) == 3 and loaded.static_residual_n != first.static_residual_n


def test_check_update_with_values_checked_still_checks_names_cross_fields_and_the_step():
    """``values_checked`` (a ROS parameter service checked each value by its spec already) skips only the
    per-value checks: unknown names, cross-field rules and the stable step are still refused; a good change
    gives the same configuration as the fully checked path."""
    import pytest

    from bearing_sim_ros.model.config import ConfigError, SimConfig
    from bearing_sim_ros.model.simulator import BearingSimulator, StepTooLarge

    sim = BearingSimulator(SimConfig({"solver.settle_s": 0.0}))
    full = sim.check_update({"load_n": 200.0})
    quick = sim.check_update({"load_n": 200.0}, values_checked=True)
    assert quick.config.to_dict() == full.config.to_dict()
    with pytest.raises(ConfigError, match="unknown parameter"):
        sim.check_update({"lod_n": 200.0}, values_checked=True)
    with pytest.raises(ConfigError, match="defect.width_mm"):  # cross-field: not narrower than the ball
        sim.check_update({"defect.width_mm": 9.0}, values_checked=True)
    with pytest.raises(StepTooLarge):
        sim.check_update({"damping_ns_per_m": 1e5}, values_checked=True)
    assert sim.config["load_n"] == SimConfig()["load_n"]  # nothing applied
