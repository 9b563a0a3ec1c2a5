"""The exponential RK4 kernels (solver.scheme = krogstad_rk4 | etd_rk4 | lawson_rk4) against classical RK4.

The stiff linear part of each ball (its kinematics and its own viscous damping at the contacts carrying
force) is integrated exactly; the rest by the 4-stage exponential scheme (bearing_sim_ros/model/kernel.py,
docs/kernel.md). Checked here: the coefficient tables against scipy's matrix exponential, the order of
convergence (the scheme on a smooth model problem, and the kernel on the bearing), the agreement of the
recommended scheme at its default step with RK4 at an eight times smaller step than RK4's own default, the
scheme-aware step check and the validation of the new parameters.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from bearing_sim_ros.analysis.scheme_agreement import agreement
from bearing_sim_ros.model import kernel as K
from bearing_sim_ros.model.config import ConfigError, SimConfig
from bearing_sim_ros.model.simulator import BearingSimulator, steps_per_sample

FS = 20000.0
CORNER = {"grease": "LGEV2", "load_n": 23.0, "speed_rpm": 1200.0}  # the paper's stiffest corner
M_B = 2.056e-3  # a 6204 ball (kg)


def _phi_integrals(mat: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray]:
    """``int_0^h e^{sL} ds`` and ``int_0^{h/2} e^{sL} ds`` for a 2x2 L, from an augmented matrix exponential."""
    out = []
    for step in (h, 0.5 * h):
        aug = np.zeros((4, 4))
        aug[:2, :2] = mat * step
        aug[:2, 2:] = np.eye(2) * step
        out.append(expm(aug)[:2, 2:])
    return out[0], out[1]


@pytest.mark.parametrize("scheme", K.EXP_SCHEMES)
@pytest.mark.parametrize("c_b", [0.0, 5.0, 192.0, 474.0, 2000.0])
def test_coefficients_match_matrix_exponential(scheme: str, c_b: float) -> None:
    """The weights of each damping level integrate a constant forcing exactly (sum of W = int e^{sL}), the first
    stage's weight is int_0^{h/2} e^{sL} ds (etd/krogstad), and at h L -> 0 all reduce to RK4's."""
    h = 1.0e-5
    coef = K.exp_coefficients(c_b, M_B, h, scheme)
    for level in range(3):
        lin = np.array([[0.0, 1.0], [0.0, -level * c_b / M_B]])
        full, half = _phi_integrals(lin, h)
        cf = coef[level].reshape(K.N_COEF, 2, 2)
        w_sum = cf[K.C_W1] + cf[K.C_W2] + cf[K.C_W3] + cf[K.C_W4]
        if scheme != "lawson_rk4":
            np.testing.assert_allclose(w_sum, full, rtol=1e-12, atol=1e-12 * np.abs(full).max())
            np.testing.assert_allclose(cf[K.C_A], half, rtol=1e-12, atol=1e-12 * np.abs(half).max())
    rk4_like = K.exp_coefficients(1e-9, M_B, h, scheme)[2].reshape(K.N_COEF, 2, 2)[:, 1, 1] / h
    np.testing.assert_allclose(
        rk4_like[[K.C_A, K.C_B, K.C_C3, K.C_W1, K.C_W2, K.C_W3, K.C_W4]],
        [0.5, 0.5, 1.0, 1 / 6, 1 / 3, 1 / 3, 1 / 6],
        atol=1e-9,
    )


def _model_step(y: np.ndarray, t: float, h: float, coef: np.ndarray, decay: float) -> np.ndarray:
    """One step of the kernel's scheme (same generic form) on x'' = -w^2 x - decay x' - b x^3 + F cos(W t)."""
    w2, b, force, om = 4.0e9, 3.0e19, 50.0, 2.0 * math.pi * 3000.0
    cf = coef.reshape(K.N_COEF, 2, 2)
    lin = np.array([[0.0, 1.0], [0.0, -decay]])

    def g(u: np.ndarray, tt: float) -> np.ndarray:
        f = np.array([u[1], -w2 * u[0] - decay * u[1] - b * u[0] ** 3 + force * math.cos(om * tt)])
        return f - lin @ (u - y)

    g1 = g(y, t)
    g2 = g(y + cf[K.C_A] @ g1, t + 0.5 * h)
    g3 = g(y + cf[K.C_B1] @ g1 + cf[K.C_B] @ g2, t + 0.5 * h)
    g4 = g(y + cf[K.C_C1] @ g1 + cf[K.C_C3] @ g3, t + h)
    return y + cf[K.C_W1] @ g1 + cf[K.C_W2] @ g2 + cf[K.C_W3] @ g3 + cf[K.C_W4] @ g4


@pytest.mark.parametrize("scheme", ["krogstad_rk4", "etd_rk4"])
def test_scheme_is_fourth_order_on_a_smooth_problem(scheme: str) -> None:
    """Error vs step on a smooth forced Duffing ball (damping in L, spring and cubic term in N): slope 4."""
    c_b = 20.0
    decay = 2.0 * c_b / M_B
    t_end = 1.0e-3

    def solve(n: int) -> np.ndarray:
        h = t_end / n
        coef = K.exp_coefficients(c_b, M_B, h, scheme)[2]
        y = np.array([1.0e-6, 0.0])
        for i in range(n):
            y = _model_step(y, i * h, h, coef, decay)
        return y

    ref = solve(8192)
    errs = [np.max(np.abs(solve(n) - ref) / np.abs(ref).max()) for n in (128, 256, 512)]
    slopes = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(slopes > 3.7) and np.all(slopes < 4.5), (errs, slopes)


def test_kernel_converges_at_high_order_on_the_bearing() -> None:
    """The compiled kernel on the bearing itself (no defect, damping on contact, the thick grease), ring
    positions after 0.5 ms vs step: errors fall at an observed order above 3 (the Hertz law's delta^1.5 and
    the contact changes keep the model from being smooth enough for a clean 4) and far below RK4's own
    error at its default step."""
    over = {"grease": "LGEV2", "defect.enabled": False, "solver.damping_mode": "contact", "solver.settle_s": 0.0}

    def final(scheme: str, m: int) -> np.ndarray:
        key = "solver.step_s" if scheme == "rk4" else "solver.exp_step_s"
        sim = BearingSimulator(SimConfig({**over, "solver.scheme": scheme, key: 1.0 / (FS * m)}))
        y = sim.state
        y[K.n_positions(sim.n_balls) + 1] += 1e-4  # a small kick of the inner ring's vertical velocity (m/s)
        sim.set_state(y)
        sim.advance(10)
        return sim.state[:4]

    ref = final("krogstad_rk4", 256)
    errs = [np.max(np.abs(final("krogstad_rk4", m) - ref)) for m in (4, 8, 16)]
    slopes = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(slopes > 3.0), (errs, slopes)
    # and the fine reference agrees with a fine classical RK4 (same physics, m)
    np.testing.assert_allclose(final("rk4", 256), ref, rtol=0, atol=1e-12)


def _lag_s(x: np.ndarray, x_ref: np.ndarray) -> float:
    """The delay (s) of ``x`` behind ``x_ref`` (both at FS): the energy-weighted slope of the cross-spectrum's
    phase over 0.5-6 kHz."""
    f = np.fft.rfftfreq(x.size, 1.0 / FS)
    cross = np.fft.rfft(x) * np.conj(np.fft.rfft(x_ref))
    w = np.abs(cross)
    sel = (f > 500.0) & (f < 6000.0)
    phase = np.angle(cross[sel])
    return float(-np.sum(w[sel] * phase * f[sel]) / np.sum(w[sel] * 2.0 * np.pi * f[sel] ** 2))


@pytest.mark.parametrize("point", [{}, CORNER], ids=["defaults", "LGEV2-23N-1200"])
def test_recommended_scheme_agrees_with_fine_rk4(point: dict) -> None:
    """krogstad_rk4 at its default step vs classical RK4 at 1.25 us (8x finer than RK4's default) on 0.5 s:
    RMS, BPFO envelope line, damping ratio and the band spectrum to 0.45 fs agree within 1 % -- every one of
    the 18 bands, the weak ones 30-41 dB down included (they differed by 5-6 % when the filter took the
    acceleration at one instant per step; the step's mean removes the alias, docs/kernel.md) -- and the
    mean-fed filter keeps the output's timing."""
    n = int(0.5 * FS)
    ref = BearingSimulator(SimConfig({**point, "solver.scheme": "rk4", "solver.step_s": 1.0 / (FS * 40)}))
    x_ref = ref.advance(n)
    sim = BearingSimulator(SimConfig({**point, "solver.scheme": "krogstad_rk4"}))
    assert sim.step_s == pytest.approx(1.0e-5)
    x = sim.advance(n)
    a = agreement(x, x_ref, FS, ref.fault_frequencies().bpfo)
    assert a.rms < 0.01
    assert a.bpfo_line < 0.01
    assert a.zeta < 0.01
    assert a.band_weighted < 0.01
    assert a.band_top < 0.01
    assert a.band_max < 0.01, a.band_levels
    # Timing: as with the point-fed filter, a sample is the filtered signal one internal step before its time
    # (both kernels), so the output lags the 1.25 us reference by the difference of the steps, 8.75 us; a
    # half-step error of the mean-fed filter's delay would show as 3.75 or 13.75 us.
    assert sim.output_delay_s == ref.output_delay_s
    assert _lag_s(x, x_ref) == pytest.approx(sim.step_s - ref.step_s, abs=0.3e-6)


def test_lawson_is_worse_than_krogstad_at_the_stiff_corner() -> None:
    """Why Lawson is not the recommended scheme: at the stiff corner and the same step its BPFO line is
    several times further from the fine reference (it is not exact for a constant forcing)."""
    n = int(0.3 * FS)
    ref = BearingSimulator(SimConfig({**CORNER, "solver.scheme": "rk4", "solver.step_s": 1.0 / (FS * 40)}))
    x_ref = ref.advance(n)
    bpfo = ref.fault_frequencies().bpfo
    errs = {}
    for scheme in ("krogstad_rk4", "lawson_rk4"):
        sim = BearingSimulator(SimConfig({**CORNER, "solver.scheme": scheme, "solver.exp_step_s": 1.0 / (FS * 6)}))
        errs[scheme] = agreement(sim.advance(n), x_ref, FS, bpfo).bpfo_line
    assert errs["lawson_rk4"] > 3.0 * errs["krogstad_rk4"], errs


def test_exponential_scheme_lifts_the_rk4_damping_bound() -> None:
    """At the stiff corner RK4 at 10 us is refused (the ball's damping rate 2 c_b / m_b); the exponential
    scheme at the same step runs, and the run-time damping change recomputes its coefficient table."""
    with pytest.raises(ConfigError, match="solver.step_s"):
        BearingSimulator(SimConfig({**CORNER, "solver.scheme": "rk4", "solver.step_s": 1.0e-5}))
    sim = BearingSimulator(SimConfig({**CORNER, "solver.scheme": "krogstad_rk4"}))
    assert np.all(np.isfinite(sim.advance(200)))
    before = sim.step_coefficients()
    sim.update({"damping_ns_per_m": 900.0})
    after = sim.step_coefficients()
    np.testing.assert_array_equal(after, K.exp_coefficients(900.0, sim.derived.ball_mass, sim.step_s, "krogstad_rk4"))
    assert not np.array_equal(before, after)
    assert np.all(np.isfinite(sim.advance(200)))


def test_exponential_step_check_refuses_an_unstable_step() -> None:
    """The contact spring still bounds the step: one internal step per sample (50 us) is refused with one
    line naming solver.exp_step_s and the largest allowed step, which itself runs."""
    with pytest.raises(ConfigError) as info:
        BearingSimulator(SimConfig({"solver.scheme": "krogstad_rk4", "solver.exp_step_s": 5.0e-5}))
    msg = str(info.value)
    assert msg.startswith("solver.exp_step_s:") and "\n" not in msg
    allowed = float(msg.rsplit("allowed up to ", 1)[1].rstrip(" s)"))
    assert 1.0e-5 < allowed < 5.0e-5
    sim = BearingSimulator(SimConfig({"solver.scheme": "krogstad_rk4", "solver.exp_step_s": allowed}))
    assert np.all(np.isfinite(sim.advance(400)))


def test_scheme_parameters_validated() -> None:
    """Bad values give one-line ConfigErrors naming the field and the allowed values."""
    with pytest.raises(ConfigError) as info:
        SimConfig({"solver.scheme": "euler"})
    msg = str(info.value)
    assert msg.startswith("solver.scheme:") and "rk4" in msg and "krogstad_rk4" in msg and "\n" not in msg
    with pytest.raises(ConfigError, match=r"^solver.exp_step_s:"):
        SimConfig({"solver.exp_step_s": -1.0})
    with pytest.raises(ConfigError, match=r"^solver.exp_step_s: .* longer than one output sample"):
        SimConfig({"solver.scheme": "krogstad_rk4", "solver.exp_step_s": 1.0e-4})
    assert SimConfig()["solver.scheme"] == "rk4"  # the default stays the reference (docs/kernel.md: why)
    assert SimConfig({"solver.scheme": "KROGSTAD_RK4"})["solver.scheme"] == "krogstad_rk4"


def test_step_parameter_follows_the_scheme() -> None:
    """solver.step_s sets the RK4 step only; solver.exp_step_s the exponential schemes' one."""
    cfg = SimConfig({"solver.scheme": "rk4", "solver.step_s": 1.0 / (FS * 7), "solver.exp_step_s": 1.0 / (FS * 3)})
    assert steps_per_sample(cfg) == 7
    assert steps_per_sample(cfg.replace({"solver.scheme": "etd_rk4"})) == 3


def test_divergence_is_detected_by_the_exponential_kernel() -> None:
    """A non-finite state stops the run with SimulationDiverged naming the exponential scheme's step (the
    kernel's finiteness check survives its floating-point flags)."""
    from bearing_sim_ros.model.simulator import SimulationDiverged

    sim = BearingSimulator(SimConfig({"solver.scheme": "krogstad_rk4"}))
    y = sim.state
    y[K.n_positions(sim.n_balls) + K.BALL_DOF0] = np.nan  # ball 1's radial velocity
    sim.set_state(y)
    with pytest.raises(SimulationDiverged, match="solver.exp_step_s"):
        sim.advance(10)


def test_cli_scheme_errors_are_one_line(tmp_path) -> None:
    """bearing-sim simulate: a bad scheme and a too large exponential step each give one line
    'bearing-sim simulate: error: ...' and a non-zero exit; the recommended scheme runs."""
    import subprocess
    import sys

    def run(*sets: str) -> subprocess.CompletedProcess:
        args = [
            sys.executable,
            "-m",
            "bearing_sim_ros.cli.main",
            "simulate",
            "--duration",
            "0.05",
            "--out",
            str(tmp_path / "x.npz"),
            "--quiet",
        ]
        for s in sets:
            args += ["--set", s]
        return subprocess.run(args, capture_output=True, text=True, timeout=120)

    for sets, field in (
        (("solver.scheme=euler",), "solver.scheme"),
        (("solver.scheme=krogstad_rk4", "solver.exp_step_s=5e-5"), "solver.exp_step_s"),
    ):
        res = run(*sets)
        assert res.returncode != 0
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("bearing-sim simulate: error:") and field in lines[0], res.stderr
        assert "Traceback" not in res.stderr
    res = run("solver.scheme=krogstad_rk4")
    assert res.returncode == 0, res.stderr
    data = np.load(tmp_path / "x.npz", allow_pickle=True)
    assert data["accel"].shape == (1000,) and np.all(np.isfinite(data["accel"]))


def test_state_and_coefficient_accessors() -> None:
    """set_state replaces the state (a copy is taken; a wrong length is refused), step_coefficients is a copy
    of the exponential scheme's table and None for the RK4 reference."""
    sim = BearingSimulator(SimConfig({"solver.scheme": "krogstad_rk4", "solver.settle_s": 0.0}))
    y = sim.state
    kicked = y[0] + 1e-7
    y[0] = kicked
    sim.set_state(y)
    y[0] = 1.0  # the simulator holds its own copy
    assert sim.state[0] == kicked
    with pytest.raises(ValueError, match="set_state"):
        sim.set_state(y[:-1])
    coef = sim.step_coefficients()
    assert coef is not None and coef.shape == (3, K.N_COEF, 4)
    coef[:] = 0.0
    assert np.any(sim.step_coefficients() != 0.0)
    assert BearingSimulator(SimConfig({"solver.scheme": "rk4", "solver.settle_s": 0.0})).step_coefficients() is None


@pytest.mark.parametrize("scheme", ["rk4", "krogstad_rk4"])
def test_output_does_not_depend_on_the_chunking(scheme: str) -> None:
    """The exponential loop carries the cage angle's cos/sin from step to step (exact again at each output
    sample) and each ball's coefficients of its level (reset per call): neither may make the output depend on
    how the samples are requested. One call of 300 samples equals 300 calls of one, bit for bit (slip on, so
    that balls move between steps too)."""
    cfg = SimConfig({"solver.scheme": scheme, "effects.slip.enabled": True, "solver.settle_s": 0.0, "seed": 5})
    whole = BearingSimulator(cfg).advance(300)
    sim = BearingSimulator(cfg)
    pieces = np.concatenate([sim.advance(1) for _ in range(300)])
    assert np.array_equal(whole, pieces)
    assert np.std(whole) > 0.0


def test_band_figures_of_the_agreement() -> None:
    """A signal 2 % louder than its reference differs by 2 % in every band; relative to the whole spectrum the
    largest band difference is 2 % times the strongest band's share (<= 2 %, = 2 % for a single band); the
    reference levels are given in dB re the strongest band (0 dB there, negative elsewhere)."""
    rng = np.random.default_rng(1)
    x_ref = np.convolve(rng.standard_normal(int(FS)), np.hanning(9), mode="same")  # a low-pass noise
    a = agreement(1.02 * x_ref, x_ref, FS, 100.0)
    assert a.band_max == pytest.approx(0.02, rel=1e-6) and a.band_top == pytest.approx(0.02, rel=1e-6)
    lv = np.array(a.band_ref_db)
    assert lv.shape == (18,) and lv.max() == 0.0 and lv.min() < -6.0
    share = 10.0 ** (lv / 20.0)
    assert a.band_of_total == pytest.approx(0.02 * share.max() / np.linalg.norm(share), rel=1e-6)
    assert a.band_of_total < a.band_max


@pytest.mark.parametrize("steps", [3, 4, 5, 8, 10])
def test_mean_fed_filter_matches_the_point_fed_one(steps: int) -> None:
    """The exponential schemes' anti-alias filter, fed each step's mean acceleration (a box of one step,
    sinc(f h), centred half a step late), has with the box the point-fed filter's gain to 3e-4 up to 0.425 fs
    and 4e-3 to 0.45 fs, the same delay (symmetric, 48 M + 2 taps: half a step more than the box's advance) and
    unity DC gain."""
    from scipy.signal import freqz

    from bearing_sim_ros.model.simulator import antialias_fir

    fs_in = FS * steps
    point = antialias_fir(FS, steps, 0.4)
    mean = antialias_fir(FS, steps, 0.4, mean_feed=True)
    assert mean.size == point.size + 1 and np.allclose(mean, mean[::-1], rtol=0, atol=1e-15)
    assert math.isclose(mean.sum(), 1.0, rel_tol=1e-12)
    f = np.linspace(50.0, 0.45 * FS, 400)
    g_point = np.abs(freqz(point, worN=2 * np.pi * f / fs_in)[1])
    g_mean = np.abs(freqz(mean, worN=2 * np.pi * f / fs_in)[1]) * np.sinc(f / fs_in)
    ratio = g_mean / g_point
    assert np.max(np.abs(ratio[f <= 0.425 * FS] - 1.0)) < 3e-4
    assert np.max(np.abs(ratio - 1.0)) < 4e-3


def test_rk4_keeps_the_point_fed_filter_and_its_output() -> None:
    """Classical RK4 (the reference) is unchanged: its filter is scipy's firwin, bit for bit, and its output
    equals the stored outer-race reference run (test_fault_kinds' file, rk4 entry) on this machine type."""
    from pathlib import Path

    import llvmlite.binding as llvm
    import numba
    from scipy.signal import firwin

    from bearing_sim_ros.model.simulator import antialias_fir

    np.testing.assert_array_equal(antialias_fir(FS, 10, 0.4), firwin(481, 0.4 * FS, window=("kaiser", 8.0), fs=FS * 10))
    stored = np.load(Path(__file__).parent / "data" / "outer_defect_reference.npz")
    x = BearingSimulator(SimConfig({"solver.scheme": "rk4", "solver.settle_s": 0.02})).advance(1000)
    if str(stored["host_cpu"]) == llvm.get_host_cpu_name() and str(stored["numba_version"]) == numba.__version__:
        assert np.array_equal(x, stored["rk4_acc"])
    else:  # another CPU type or numba version: fastmath rounding only
        np.testing.assert_allclose(x, stored["rk4_acc"], rtol=1e-7, atol=1e-7 * np.abs(stored["rk4_acc"]).max())


def test_defect_crossings_are_sub_stepped() -> None:
    """A step in which a ball crosses the outer-race defect's edge or centre (the drop's slope changes sign
    there: the viscous force jumps) is redone as sub-steps: at the stiff corner and 8 steps per sample the
    4.5-5 kHz band (29 dB down) is within 1 % of the fine reference (1.37 % without the sub-steps, a first-order
    error that depended on where the crossings fell in the step), and under 0.5 % of the steps are redone; RK4
    redoes none."""
    n = int(0.5 * FS)
    ref = BearingSimulator(SimConfig({**CORNER, "solver.scheme": "rk4", "solver.step_s": 1.0 / (FS * 40)}))
    x_ref = ref.advance(n)
    sim = BearingSimulator(SimConfig({**CORNER, "solver.scheme": "krogstad_rk4", "solver.exp_step_s": 1.0 / (FS * 8)}))
    done, steps = sim.refined_steps, sim.steps_taken
    a = agreement(sim.advance(n), x_ref, FS, ref.fault_frequencies().bpfo)
    assert a.band_max < 0.01, a.band_levels
    share = (sim.refined_steps - done) / (sim.steps_taken - steps)
    assert 0.0 < share < 0.005, share
    assert ref.refined_steps == 0


#: Points of the stability check: (scheme, damping mode, bearing, c_b N s/m, load N), each run at the step
#: the simulator allows; the worst points measured by bisection (docs/kernel.md "Stability") are among them.
STABILITY_POINTS = [
    (scheme, mode, bearing, cb, load)
    for scheme in ("krogstad_rk4",)
    for mode in ("always", "contact")
    for bearing in ("6204", "6205")
    for cb in (200.0, 1500.0, 5000.0)
    for load in (0.0, 5000.0)
] + [
    (s, m, "6204", cb, 0.0) for s in ("etd_rk4", "lawson_rk4") for m in ("always", "contact") for cb in (1500.0, 5000.0)
]


def test_the_allowed_exponential_step_is_stable() -> None:
    """At the largest step the stability check allows, every point of the grid runs without diverging
    (4000 samples at 5 kHz, where the step can be set finely). With the linearised ball's bound alone,
    c_b = 5000 N s/m diverged at 10 us where it said 13.9 us; contacts that switch within a step bound the
    step too (``simulator.EXP_SWITCHING_DECAY_STEP``)."""
    from bearing_sim_ros.model.simulator import max_stable_step_s, step_in_use

    for scheme, mode, bearing, cb, load in STABILITY_POINTS:
        cfg = SimConfig(
            {
                "solver.scheme": scheme,
                "solver.damping_mode": mode,
                "bearing": bearing,
                "damping_ns_per_m": cb,
                "load_n": load,
                "sample_rate_hz": 5000.0,
            }
        )
        allowed = cfg.replace({"solver.exp_step_s": max_stable_step_s(cfg)})
        assert step_in_use(allowed) <= max_stable_step_s(cfg)
        x = BearingSimulator(allowed).advance(4000)
        assert np.all(np.isfinite(x)), (scheme, mode, bearing, cb, load)


def test_the_exponential_bound_is_not_far_too_cautious_where_damping_sets_it(monkeypatch) -> None:
    """Where the damping sets the bound (c_b = 5000 N s/m), twice the allowed step diverges (the check
    switched off to try it): the bound is within a factor 2 of the true limit, so it does not throw away the
    scheme's speed."""
    from bearing_sim_ros.model import simulator
    from bearing_sim_ros.model.simulator import SimulationDiverged, max_stable_step_s

    monkeypatch.setattr(simulator, "check_step_stability", lambda *args, **kwargs: None)
    for mode in ("always", "contact"):
        cfg = SimConfig(
            {
                "solver.scheme": "krogstad_rk4",
                "solver.damping_mode": mode,
                "damping_ns_per_m": 5000.0,
                "sample_rate_hz": 5000.0,
            }
        )
        twice = cfg.replace({"solver.exp_step_s": 2.0 * max_stable_step_s(cfg)})
        with pytest.raises(SimulationDiverged):
            BearingSimulator(twice).advance(4000)


def test_the_cached_spectral_limit_is_the_computed_one() -> None:
    """exp_stability_limit caches its scan (a search builds hundreds of simulators with the same ball): a
    cached answer equals a fresh computation, and margin and the other mode are applied after the cache."""
    K._spectral_step_limit.cache_clear()
    first = K.exp_stability_limit(4.6e5, 2.0e5, 0.0, "krogstad_rk4", margin=0.75)
    again = K.exp_stability_limit(4.6e5, 2.0e5, 0.0, "krogstad_rk4", margin=0.75)
    assert K._spectral_step_limit.cache_info().hits >= 1
    K._spectral_step_limit.cache_clear()
    assert first == again == K.exp_stability_limit(4.6e5, 2.0e5, 0.0, "krogstad_rk4", margin=0.75)
    assert K.exp_stability_limit(4.6e5, 2.0e5, 0.0, "krogstad_rk4", margin=0.5) == pytest.approx(first * 0.5 / 0.75)
    assert K.exp_stability_limit(4.6e5, 2.0e5, 2.5 / 1e-6, "krogstad_rk4", margin=0.75) == pytest.approx(1e-6)
