"""Inner-race and ball defects (issue 13) against independent facts: the kinematic fault frequencies and
their modulation sidebands in the envelope spectrum, the load zone seen in the contact forces, the outer-race
defect unchanged bit for bit, all kinds at once, and one clear line for a bad value."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bearing_sim_ros.analysis.envelope import squared_envelope_spectrum
from bearing_sim_ros.model import kernel as K
from bearing_sim_ros.model.config import ConfigError, SimConfig
from bearing_sim_ros.model.defect import ball_drop
from bearing_sim_ros.model.geometry import fault_frequencies, get_bearing
from bearing_sim_ros.model.hertz import edge_load_fraction, raceway_contacts
from bearing_sim_ros.model.simulator import BearingSimulator, ball_spin_ratio

BAND = (1000.0, 8000.0)
SPEEDS = (900.0, 1500.0, 1797.0)
REFERENCE = Path(__file__).parent / "data" / "outer_defect_reference.npz"

#: Configurations of the stored outer-race-only reference (:func:`reference_runs`).
REFERENCE_CONFIGS: dict[str, dict[str, object]] = {
    "rk4": {"solver.settle_s": 0.02, "solver.scheme": "rk4"},
    "rk4_slow": {
        "solver.settle_s": 0.02,
        "solver.scheme": "rk4",
        "speed_rpm": 900.0,
        "load_n": 200.0,
        "defect.angle_deg": 80.0,
    },
    "krogstad": {"solver.settle_s": 0.02, "solver.scheme": "krogstad_rk4"},
}


def reference_runs() -> dict[str, np.ndarray]:
    """The outer-race-only runs stored in :data:`REFERENCE`: 1000 samples of acceleration (m/s^2) and every
    10th sample of the contact forces (N). The file was written by this function with the kernel of commit
    889ab14, before the inner-race and ball defects existed (fastmath code: the comparison holds on the same
    machine type and numba version); its krogstad_* entries were re-stored after the faster exponential loop
    (issue 15), which moved them by rounding only (<= 1.6e-11 relative; the rk4 entries unchanged), and
    krogstad_* again when the exponential schemes' filter took each step's mean acceleration and their steps
    across a defect edge or centre were sub-stepped (issue 15: the acceleration by up to 2.4 % of its peak per
    sample, the forces by up to 0.1 %; every rk4 entry unchanged, bit for bit), and once more (<= 1e-11
    relative) when the sub-step routine stopped being inlined (inlined, a fresh compile and the cached one
    differed by 1e-10)."""
    out: dict[str, np.ndarray] = {}
    for tag, cfg in REFERENCE_CONFIGS.items():
        sim = BearingSimulator(SimConfig(cfg))
        acc, tr = sim.advance(1000, trace=True)
        out[tag + "_acc"] = acc
        out[tag + "_fin"] = tr.inner_force[::10]
        out[tag + "_fout"] = tr.outer_force[::10]
    return out


def _same_compiled_code(stored) -> bool:
    """Whether this machine compiles the kernel as the one that wrote the reference did: fastmath lets LLVM
    reassociate the per-ball sums, so another CPU type (vector width) or numba version may differ in the last
    bits while the arithmetic is the same."""
    import llvmlite.binding as llvm
    import numba

    return str(stored["host_cpu"]) == llvm.get_host_cpu_name() and str(stored["numba_version"]) == numba.__version__


def test_outer_only_output_is_bit_identical_to_before_the_new_defects():
    stored = np.load(REFERENCE)
    now = reference_runs()
    assert set(stored.files) - {"host_cpu", "numba_version"} == set(now)
    exact = _same_compiled_code(stored)
    for key in now:
        if exact:
            assert np.array_equal(stored[key], now[key]), f"{key} differs from the stored outer-race-only run"
        else:  # rounding-level differences only (a changed model differs by far more: the defect moves forces)
            scale = np.abs(stored[key]).max()
            assert np.allclose(stored[key], now[key], rtol=1e-7, atol=1e-7 * scale), key


def test_new_defects_are_off_by_default_and_the_outer_defect_parameters_unchanged():
    cfg = SimConfig()
    assert cfg["defect.enabled"] is True and cfg["defect.inner.enabled"] is False
    assert cfg["defect.ball.enabled"] is False
    p = BearingSimulator(SimConfig({"solver.settle_s": 0.0})).parameter_vector()
    assert p[K.P_DIN_ON] == 0.0 and p[K.P_DBALL_ON] == 0.0
    assert p[K.P_DEF_HALF] == pytest.approx(0.1e-3) and p[K.P_DEF_ON] == 1.0


def _contacts_at(sim: BearingSimulator, p: np.ndarray, phi_c: float, phi_s: float):
    """One call of the kernel's rhs() on the simulator's current positions (velocities zero): each ball's
    inner and outer deformation (m) and Hertz force (N)."""
    nb = sim.n_balls
    y = sim.state
    y[K.n_positions(nb) :] = 0.0
    th = sim.ball_angles()
    forces = np.zeros((2, nb))
    work = np.zeros((12, nb))
    K.rhs(y, np.zeros_like(y), np.cos(th + phi_c), np.sin(th + phi_c), th, phi_c, phi_s, p, nb, forces, work)
    return work[2].copy(), work[6].copy(), forces[0].copy(), forces[1].copy()


def _loaded_sim() -> tuple[BearingSimulator, np.ndarray, int, float]:
    """A settled simulator without defects, its parameter vector with no damping (forces = pure Hertz), the
    ball nearest the top (the centre of the load zone) and the cage angle (rad)."""
    sim = BearingSimulator(SimConfig({"defect.enabled": False, "load_n": 300.0, "solver.settle_s": 0.01}))
    p = sim.parameter_vector()
    p[K.P_CB] = 0.0
    p[K.P_DEF_ON] = 0.0
    phi_c = sim.cage_angle_rad
    return sim, p, int(np.argmax(np.sin(sim.ball_angles(phi_c)))), phi_c


def _expected(delta: float, arc: float, half: float, r_b: float, r_race: float, convex: bool, contact):
    """Independent expectation at one contact: the drop from defect.ball_drop, and the load share of the
    eq. 7 strip integral (hertz.edge_load_fraction) with the ellipse half-width from the contact's own
    Hertz constants at the reduced deformation."""
    drop = ball_drop(half - abs(arc), r_b, r_race, convex=convex) if abs(arc) < half else 0.0
    reduced = delta - drop
    load = contact.stiffness * reduced**1.5
    b = contact.semi_axes(load)[1]
    centre = math.copysign(half, arc) if abs(arc) < half else arc
    share = 1.0 - edge_load_fraction((-half - centre) / b, (half - centre) / b)
    return drop, share * load


@pytest.mark.parametrize("arc_um", [-160.0, -60.0, 30.0, 120.0])
def test_inner_race_defect_drop_and_eq7_share_match_the_independent_formulas(arc_um):
    sim, p, j, phi_c = _loaded_sim()
    inner, _ = raceway_contacts(get_bearing("6204"), 208e9, 0.3)
    r_i, r_b, half = p[K.P_RI], p[K.P_RB], 0.1e-3
    arc = arc_um * 1e-6
    p[K.P_DIN_ON], p[K.P_DIN_HALF], p[K.P_DIN_ANGLE] = 1.0, half, 0.25
    phi_s = sim.ball_angles(phi_c)[j] - 0.25 - arc / r_i  # puts ball j at ``arc`` from the defect centre
    d_off = _contacts_at(sim, np.where(np.arange(p.size) == K.P_DIN_ON, 0.0, p), phi_c, phi_s)
    d_on = _contacts_at(sim, p, phi_c, phi_s)
    drop, force = _expected(d_off[0][j], arc, half, r_b, r_i, True, inner)
    assert d_off[0][j] > 1e-6  # loaded
    assert d_on[2][j] == pytest.approx(force, rel=1e-6)
    assert d_on[2][j] < d_off[2][j]
    if drop > 0.0:  # convex raceway: the ball drops deeper than into the same slot in the outer race
        assert drop > ball_drop(half - abs(arc), r_b, p[K.P_RO])
    others = np.arange(sim.n_balls) != j
    assert np.array_equal(d_on[2][others], d_off[2][others]) and np.array_equal(d_on[3], d_off[3])


@pytest.mark.parametrize(("facing", "arc_um"), [("outer", 40.0), ("outer", -130.0), ("inner", 70.0), ("inner", -20.0)])
def test_ball_defect_drop_and_eq7_share_on_each_raceway(facing, arc_um):
    sim, p, j, phi_c = _loaded_sim()
    inner, outer = raceway_contacts(get_bearing("6204"), 208e9, 0.3)
    r_b, half = p[K.P_RB], 0.1e-3
    arc = arc_um * 1e-6
    p[K.P_DBALL_ON], p[K.P_DBALL_INDEX], p[K.P_DBALL_HALF], p[K.P_DBALL_ANGLE] = 1.0, float(j), half, 0.5
    ratio = ball_spin_ratio(get_bearing("6204"))
    target = arc / r_b + (math.pi if facing == "inner" else 0.0)  # the defect's angle from the radial
    phi_s = phi_c + (target - 0.5) / ratio
    off = _contacts_at(sim, np.where(np.arange(p.size) == K.P_DBALL_ON, 0.0, p), phi_c, phi_s)
    on = _contacts_at(sim, p, phi_c, phi_s)
    k = 0 if facing == "inner" else 1
    race = (p[K.P_RI], True, inner) if facing == "inner" else (p[K.P_RO], False, outer)
    drop, force = _expected(off[k][j], arc, half, r_b, race[0], race[1], race[2])
    assert on[k + 2][j] == pytest.approx(force, rel=1e-6)
    assert on[k + 2][j] < off[k + 2][j]
    other = 1 - k  # the contact the defect does not face is untouched
    assert on[other][j] == off[other][j] and on[other + 2][j] == off[other + 2][j]


def test_ball_spin_ratio_gives_the_kinematic_bsf():
    # Pure rolling seen from the cage: the inner raceway moves at (w_s - w_c) R_i, the ball's surface at
    # w_b r: |w_b| = (w_s - w_c) (D_p - d) / d, i.e. 2 pi BSF; the ball turns against the shaft (sign < 0).
    geom = get_bearing("6204")
    ff = fault_frequencies(geom, 25.0)
    ratio = ball_spin_ratio(geom)
    assert ratio < 0.0
    assert ratio == pytest.approx(-(34.25 - 7.938) / 7.938, rel=1e-12)
    assert abs(ratio) * (ff.shaft_hz - ff.ftf) == pytest.approx(ff.bsf, rel=1e-12)


def _run(cfg: dict, seconds: float) -> tuple[BearingSimulator, np.ndarray]:
    sim = BearingSimulator(SimConfig(cfg))
    return sim, sim.advance(int(seconds * sim.sample_rate_hz))


def _line(f: np.ndarray, ses: np.ndarray, centre: float, half_window: float) -> tuple[float, float]:
    """Frequency (Hz) and height of the tallest SES line within ``centre +/- half_window`` Hz."""
    m = (f >= centre - half_window) & (f <= centre + half_window)
    k = int(np.argmax(ses[m]))
    return float(f[m][k]), float(ses[m][k])


def _check_family(accel: np.ndarray, fs: float, carrier: float, spacing: float) -> None:
    """The carrier and its first sidebands at +/- spacing: each the tallest line of its neighbourhood
    (+/- spacing / 2), within one bin of the kinematic value, and well above the spectrum's median level."""
    f, ses = squared_envelope_spectrum(accel, fs, BAND, window=None)
    df = f[1] - f[0]
    floor = float(np.median(ses[(f > 5.0) & (f < 500.0)]))
    for target in (carrier - spacing, carrier, carrier + spacing):
        peak, height = _line(f, ses, target, 0.5 * spacing)
        assert abs(peak - target) <= df, f"line at {peak:.2f} Hz, expected {target:.2f} +/- {df:.2f} Hz"
        assert height > 5.0 * floor, f"line at {target:.2f} Hz only {height / floor:.1f} x the median level"


@pytest.mark.parametrize("rpm", SPEEDS)
def test_inner_race_defect_bpfi_with_shaft_sidebands(rpm):
    sim, accel = _run({"speed_rpm": rpm, "defect.enabled": False, "defect.inner.enabled": True}, 1.0)
    ff = fault_frequencies(get_bearing("6204"), rpm / 60.0)
    assert ff.bpfi == pytest.approx(0.5 * 8 * rpm / 60.0 * (1 + 7.938 / 34.25), rel=1e-12)
    _check_family(accel, sim.sample_rate_hz, ff.bpfi, ff.shaft_hz)


@pytest.mark.parametrize("rpm", SPEEDS)
def test_ball_defect_twice_bsf_with_cage_sidebands(rpm):
    sim, accel = _run({"speed_rpm": rpm, "defect.enabled": False, "defect.ball.enabled": True}, 1.0)
    ff = fault_frequencies(get_bearing("6204"), rpm / 60.0)
    gamma = 7.938 / 34.25
    assert ff.bsf == pytest.approx(34.25 / (2 * 7.938) * rpm / 60.0 * (1 - gamma**2), rel=1e-12)
    _check_family(accel, sim.sample_rate_hz, 2.0 * ff.bsf, ff.ftf)
    # Twice per spin period (outer race, then inner race): the 2 BSF line dominates the BSF line, which
    # would be the fundamental if only one raceway were struck.
    f, ses = squared_envelope_spectrum(accel, sim.sample_rate_hz, BAND, window=None)
    assert _line(f, ses, 2.0 * ff.bsf, 0.5 * ff.ftf)[1] > 2.0 * _line(f, ses, ff.bsf, 0.5 * ff.ftf)[1]


def _strikes(sim: BearingSimulator, seconds: float) -> tuple[np.ndarray, np.ndarray]:
    """Each passage of a ball over the inner-race defect: the defect's angle then (deg, 0..360, 90 = top,
    the load zone's centre) and the strike, the range of that ball's inner contact force during the passage
    (N)."""
    p = sim.parameter_vector()
    w_c, w_s = p[K.P_WC], p[K.P_WS]
    cage0 = sim.cage_angle_rad
    t0 = sim.time_s
    _, tr = sim.advance(int(seconds * sim.sample_rate_hz), trace=True, trace_stride=1)
    phi_c = cage0 + w_c * (tr.t - t0)
    phi_s = phi_c * w_s / w_c  # both angles start at 0 and advance at constant rates
    defect = p[K.P_DIN_ANGLE] + phi_s
    near = 3.0 * p[K.P_DIN_HALF] / p[K.P_RI]  # rad: the passage window, three half-widths either side
    angles, strikes = [], []
    for j, th in enumerate(sim.ball_angles()):
        rel = np.angle(np.exp(1j * (th + phi_c - defect)))
        inside = np.abs(rel) < near
        edges = np.flatnonzero(np.diff(inside.astype(int)))
        starts = edges[::2] + 1 if inside[0] == 0 else np.r_[0, edges[1::2] + 1]
        for s in starts:
            e = s + int(np.argmin(inside[s:])) if not inside[s:].all() else len(inside)
            if e - s < 3 or e == len(inside) or s == 0:
                continue  # a passage cut by the record's ends
            force = tr.inner_force[s:e, j]
            strikes.append(float(force.max() - force.min()))
            angles.append(math.degrees(float(np.angle(np.exp(1j * defect[s + (e - s) // 2])))) % 360.0)
    return np.array(angles), np.array(strikes)


def test_inner_race_strikes_are_largest_at_the_centre_of_the_load_zone():
    sim = BearingSimulator(SimConfig({"speed_rpm": 1500.0, "defect.enabled": False, "defect.inner.enabled": True}))
    angles, strikes = _strikes(sim, 0.5)
    assert len(strikes) > 40  # 0.5 s x BPFI 123 Hz passages
    off = np.abs(angles - 90.0)  # degrees from the load zone's centre (the load pushes the housing down)
    assert off[int(np.argmax(strikes))] < 30.0
    centre = strikes[off < 30.0]
    flank = strikes[(off >= 30.0) & (off < 60.0)]
    unloaded = strikes[off > 120.0]
    assert centre.size and flank.size and unloaded.size
    assert centre.mean() > flank.mean() > unloaded.mean()
    # Every strike near the centre is harder than any on the unloaded side (there a ball carries next to no
    # load, and its force only rings with the rest of the bearing).
    assert centre.min() > unloaded.max()


def test_all_three_defects_together_show_all_families():
    rpm = 1500.0
    cfg = {"speed_rpm": rpm, "defect.inner.enabled": True, "defect.ball.enabled": True, "defect.ball.index": 3}
    sim, accel = _run(cfg, 2.0)
    assert np.all(np.isfinite(accel))
    ff = fault_frequencies(get_bearing("6204"), rpm / 60.0)
    f, ses = squared_envelope_spectrum(accel, sim.sample_rate_hz, BAND, window=None)
    df = f[1] - f[0]
    floor = float(np.median(ses[(f > 5.0) & (f < 500.0)]))
    for name, target, window in (
        ("BPFO", ff.bpfo, 0.5 * ff.ftf),
        ("BPFI", ff.bpfi, 0.5 * ff.ftf),
        ("BPFI + shaft", ff.bpfi + ff.shaft_hz, 0.5 * ff.ftf),
        ("2 BSF", 2.0 * ff.bsf, 0.5 * ff.ftf),
        ("2 BSF - FTF", 2.0 * ff.bsf - ff.ftf, 0.5 * ff.ftf),
    ):
        peak, height = _line(f, ses, target, window)
        assert abs(peak - target) <= df, f"{name}: line at {peak:.2f} Hz, expected {target:.2f} Hz"
        assert height > 5.0 * floor, f"{name}: only {height / floor:.1f} x the median level"


def test_a_wider_inner_defect_strikes_harder_and_width_changes_at_run_time():
    base = {"speed_rpm": 1500.0, "defect.enabled": False, "defect.inner.enabled": True, "solver.settle_s": 0.05}
    sim = BearingSimulator(SimConfig(base))
    narrow = np.sqrt(np.mean(sim.advance(4000) ** 2))
    sim.update({"defect.inner.width_mm": 0.6})
    sim.advance(400)
    wide = np.sqrt(np.mean(sim.advance(4000) ** 2))
    assert sim.parameter_vector()[K.P_DIN_HALF] == pytest.approx(0.3e-3)
    assert wide > 1.2 * narrow


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"defect.inner.width_mm": 8.0}, "defect.inner.width_mm: 8 mm is not narrower than the ball"),
        ({"defect.ball.width_mm": 7.938}, "defect.ball.width_mm: 7.938 mm is not narrower than the ball"),
        ({"defect.ball.index": 8}, "defect.ball.index: 8 is not a ball of bearing 6204 (8 balls)"),
        ({"defect.ball.index": -1}, "defect.ball.index: -1 is out of range"),
        ({"defect.inner.depth_mm": 0.0}, "defect.inner.depth_mm: 0.0 is out of range; allowed (0, 10] mm"),
        ({"defect.ball.angle_deg": 400.0}, "defect.ball.angle_deg: 400.0 is out of range; allowed [0, 360] deg"),
        ({"defect.inner.enabled": "maybe"}, "defect.inner.enabled: 'maybe' is not a boolean"),
        ({"defect.inner.widht_mm": 0.1}, "defect.inner.widht_mm: unknown parameter (did you mean"),
    ],
)
def test_bad_values_rejected_with_one_clear_line(values, message):
    with pytest.raises(ConfigError) as err:
        SimConfig(values)
    text = str(err.value)
    assert "\n" not in text
    assert text.startswith(message), text


def test_bad_value_at_run_time_leaves_the_simulator_unchanged():
    sim = BearingSimulator(SimConfig({"defect.inner.enabled": True, "solver.settle_s": 0.0}))
    before = sim.parameter_vector()
    with pytest.raises(ConfigError, match="defect.inner.width_mm"):
        sim.update({"defect.inner.width_mm": 9.0})
    assert np.array_equal(before, sim.parameter_vector())


def test_growth_laws_follow_their_documented_formulas():
    from bearing_sim_ros.model.defect_growth import GrowthLaw, defect_width_mm, defect_width_mm_at_cycles

    exp_law = GrowthLaw.from_mapping({"law": "exponential", "w0_mm": 0.2, "w_max_mm": 1.0, "tau_s": 100.0})
    assert defect_width_mm(0.0, exp_law) == pytest.approx(0.2)
    assert defect_width_mm(100.0, exp_law) == pytest.approx(1.0 - 0.8 / math.e)
    assert defect_width_mm(1e6, exp_law) == pytest.approx(1.0)
    lin = GrowthLaw("linear", 0.2, 1.0, 100.0)
    assert defect_width_mm(50.0, lin) == pytest.approx(0.6) and defect_width_mm(200.0, lin) == 1.0
    paris = GrowthLaw("paris", 0.2, 1.0, 100.0, 3.0)
    # dw/dt = (w0 / (tau (m - 1))) (w / w0)^m, checked by a central difference at t = 40 s
    t, h = 40.0, 1e-3
    rate = (defect_width_mm(t + h, paris) - defect_width_mm(t - h, paris)) / (2 * h)
    w = defect_width_mm(t, paris)
    assert rate == pytest.approx(0.2 / (100.0 * 2.0) * (w / 0.2) ** 3, rel=1e-6)
    widths = [defect_width_mm(t, paris) for t in np.linspace(0.0, 120.0, 50)]
    assert all(b >= a for a, b in zip(widths, widths[1:], strict=False)) and widths[-1] == 1.0
    # cycles at the over-rolling frequency: 1000 cycles at 100 Hz = 10 s
    assert defect_width_mm_at_cycles(1000.0, 100.0, exp_law) == defect_width_mm(10.0, exp_law)


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"law": "cubic"}, "growth law: unknown law 'cubic'"),
        ({"w0_mm": 0.5, "w_max_mm": 0.3}, "growth law: w_max_mm (0.3 mm) is below w0_mm (0.5 mm)"),
        ({"tau_s": 0.0}, "growth law: tau_s must be > 0 s"),
        ({"law": "paris", "exponent": 1.0}, "growth law: the paris exponent must be > 1"),
        ({"w0": 0.1}, "growth law: unknown key(s) w0"),
        ({"tau_s": "soon"}, "growth law: tau_s must be a number"),
    ],
)
def test_growth_law_bad_values_one_line(values, message):
    from bearing_sim_ros.model.defect_growth import GrowthLaw

    with pytest.raises(ValueError) as err:
        GrowthLaw.from_mapping(values)
    assert "\n" not in str(err.value) and str(err.value).startswith(message), str(err.value)
