"""Measurement-chain and machine-background effects (issue 14): transfer_path, background, acquisition, defect_size.

Each effect's signature on its own (through :class:`MeasurementChain` on white noise: no kernel needed), then
through the simulator: chunked == one-shot, seeds reproducible, every effect off = the unchanged output.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import butter, sosfreqz, welch

from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.model.measurement_chain import MeasurementChain, from_config
from bearing_sim_ros.model.params_schema import ConfigError
from bearing_sim_ros.model.simulator import BearingSimulator

FS = 12000.0


def chain(**changes: object) -> MeasurementChain:
    cfg = SimConfig({"sample_rate_hz": FS, **{f"effects.{k.replace('__', '.')}": v for k, v in changes.items()}})
    out = from_config(cfg)
    assert out is not None
    return out


def psd(x: np.ndarray, nperseg: int = 8192) -> tuple[np.ndarray, np.ndarray]:
    return welch(x, FS, nperseg=nperseg)


def white(n: int, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal(n)


def half_power_width(f: np.ndarray, p: np.ndarray, f0: float) -> tuple[float, float]:
    """Centre (midpoint of the -3 dB edges) of the peak near f0 and its -3 dB width (Hz, edges interpolated)."""
    p = np.convolve(p, np.ones(11) / 11.0, mode="same")  # smooth the estimate's scatter (11 bins << width)
    near = (f > 0.7 * f0) & (f < 1.3 * f0)
    i = int(np.flatnonzero(near)[np.argmax(p[near])])
    half = 0.5 * p[i]
    lo = i
    while p[lo] > half:
        lo -= 1
    hi = i
    while p[hi] > half:
        hi += 1
    f_lo = np.interp(half, [p[lo], p[lo + 1]], [f[lo], f[lo + 1]])
    f_hi = np.interp(half, [p[hi], p[hi - 1]], [f[hi], f[hi - 1]])
    return float(0.5 * (f_lo + f_hi)), float(f_hi - f_lo)


@pytest.mark.parametrize(("f0", "zeta"), [(2900.0, 0.03), (5200.0, 0.015)])
def test_mode_is_a_psd_peak_at_its_frequency_with_width_2_zeta_f(f0: float, zeta: float) -> None:
    c = chain(
        transfer_path__enabled=True,
        transfer_path__n_modes=1,
        transfer_path__mode1_hz=f0,
        transfer_path__mode1_zeta=zeta,
        transfer_path__mode1_gain=40.0,
    )
    f, p = psd(c.process(white(2**20), 30.0), nperseg=2**13)
    peak, width = half_power_width(f, p, f0)
    assert abs(peak - f0) < 0.1 * 2.0 * zeta * f0  # edges slightly asymmetric near Nyquist
    assert width == pytest.approx(2.0 * zeta * f0, rel=0.1)
    # height: (1 + g)^2 over the rigid path's unit white level
    floor = np.median(p[(f > 300) & (f < 600)])
    assert p[(f > 0.99 * f0) & (f < 1.01 * f0)].max() / floor == pytest.approx(41.0**2, rel=0.35)


def test_number_of_modes_sets_the_peaks() -> None:
    base = {
        "transfer_path__enabled": True,
        "transfer_path__mode1_hz": 1000.0,
        "transfer_path__mode2_hz": 3000.0,
        "transfer_path__mode3_hz": 4500.0,
    }
    for n in (1, 2, 3):
        f, p = psd(chain(**base, transfer_path__n_modes=n).process(white(2**17), 30.0))
        floor = np.median(p[(f > 200) & (f < 400)])
        for k, fk in enumerate((1000.0, 3000.0, 4500.0), start=1):
            level = p[np.argmin(abs(f - fk))] / floor
            assert (level > 10.0) == (k <= n), (n, fk, level)


def test_mains_lines_at_60_and_120_hz_and_shaft_harmonics() -> None:
    c = chain(
        background__enabled=True,
        background__broadband_rms=0.0,
        background__mains_hz=60.0,
        background__mains_amplitude=1.0,
        background__mains_harmonics=3,
        background__mains_rolloff=0.5,
        background__shaft_amplitude=0.5,
        background__shaft_harmonics=2,
        background__shaft_rolloff=0.5,
    )
    shaft_hz = 1750.0 / 60.0  # 2x = 58.3 Hz, clear of the 60 Hz line
    x = c.process(np.zeros(int(4 * FS)), shaft_hz)
    t = np.arange(x.size) / FS

    def amp(f0: float) -> float:  # least-squares sinusoid amplitude at f0 (4 s: other lines >= 1.7 Hz away)
        return float(2.0 * np.abs(np.mean(x * np.exp(-2j * np.pi * f0 * t))))

    assert amp(120.0) == pytest.approx(1.0, rel=0.02)
    assert amp(60.0) == pytest.approx(0.5, rel=0.05) and amp(180.0) == pytest.approx(0.5, rel=0.05)
    assert amp(240.0) < 1e-3  # only 3 harmonics
    assert amp(shaft_hz) == pytest.approx(0.5, rel=0.1) and amp(2 * shaft_hz) == pytest.approx(0.25, rel=0.1)
    assert amp(3 * shaft_hz) < 1e-3


def test_broadband_background_has_its_rms_and_band() -> None:
    c = chain(
        background__enabled=True,
        background__broadband_rms=2.0,
        background__low_hz=200.0,
        background__high_hz=1500.0,
        background__order=2,
        background__shaft_amplitude=0.0,
        background__mains_amplitude=0.0,
    )
    x = c.process(np.zeros(2**18), 30.0)
    assert np.std(x) == pytest.approx(2.0, rel=0.03)
    f, p = psd(x)
    inband = np.median(p[(f > 450) & (f < 700)])

    def level(f0: float) -> float:
        return float(np.mean(p[np.abs(f - f0) < 0.03 * f0]) / inband)

    # the documented shape: a 2nd-order Butterworth band-pass 200-1500 Hz
    _, h = sosfreqz(butter(2, [200.0, 1500.0], "bandpass", fs=FS, output="sos"), worN=[100.0, 575.0, 3000.0], fs=FS)
    h2 = np.abs(h) ** 2 / np.abs(h[1]) ** 2
    assert level(100.0) == pytest.approx(h2[0], rel=0.25)
    assert level(3000.0) == pytest.approx(h2[2], rel=0.25)
    assert level(3000.0) < 0.03  # a 1st-order edge would give 0.1


def test_acquisition_corners_are_minus_3_db() -> None:
    def gain_db(f0: float, hp_order: int) -> float:
        c = chain(
            acquisition__enabled=True,
            acquisition__highpass_hz=20.0,
            acquisition__highpass_order=hp_order,
            acquisition__antialias_fraction=0.4,
            acquisition__antialias_order=6,
        )
        t = np.arange(int(4 * FS)) / FS
        y = c.process(np.sin(2 * np.pi * f0 * t), 30.0)[int(2 * FS) :]  # steady state
        return float(20 * np.log10(np.sqrt(2.0) * np.std(y)))

    assert gain_db(20.0, 1) == pytest.approx(-3.01, abs=0.1)
    assert gain_db(20.0, 2) == pytest.approx(-3.01, abs=0.1)
    assert gain_db(2.0, 1) == pytest.approx(-20.0, abs=0.5)  # 1st order: -20 dB a decade below
    assert gain_db(2.0, 2) == pytest.approx(-40.0, abs=0.5)
    assert gain_db(1000.0, 1) == pytest.approx(0.0, abs=0.05)
    assert gain_db(0.4 * FS, 1) == pytest.approx(-3.01, abs=0.1)
    assert gain_db(0.46 * FS, 1) < -15.0


def test_mode_at_or_above_0_49_fs_is_refused() -> None:
    with pytest.raises(ConfigError, match="mode2_hz: 5900 Hz is not below 0.49 x sample_rate_hz"):
        chain(transfer_path__enabled=True, transfer_path__n_modes=2, transfer_path__mode2_hz=5900.0)
    # the unused third mode may sit anywhere
    chain(transfer_path__enabled=True, transfer_path__n_modes=2, transfer_path__mode3_hz=9000.0)


ALL_CHAIN = {
    "sample_rate_hz": FS,
    "speed_rpm": 1796.0,
    "effects.background.enabled": True,
    "effects.transfer_path.enabled": True,
    "effects.acquisition.enabled": True,
    "effects.transfer_path.n_modes": 3,
    "effects.transfer_path.mode4_hz": 1000.0,
    "noise_stddev": 0.1,
}


def test_chunked_output_equals_one_shot_output() -> None:
    n = 6000
    whole = BearingSimulator(ALL_CHAIN).advance(n)
    sim = BearingSimulator(ALL_CHAIN)
    sizes = [1, 7, 500, 1024, 2000, 1]
    parts = [sim.advance(k) for k in sizes] + [sim.advance(n - sum(sizes))]
    chunked = np.concatenate(parts)
    assert np.allclose(chunked, whole, rtol=0, atol=1e-9 * np.max(np.abs(whole)))


def test_seed_reproduces_and_another_seed_differs() -> None:
    a = BearingSimulator(ALL_CHAIN).advance(3000)
    b = BearingSimulator(ALL_CHAIN).advance(3000)
    c = BearingSimulator({**ALL_CHAIN, "seed": 5, "noise_stddev": 0.0}).advance(3000)
    d = BearingSimulator({**ALL_CHAIN, "noise_stddev": 0.0}).advance(3000)
    assert np.array_equal(a, b)
    assert not np.allclose(c, d)  # the background's own noise and line phases follow the seed


def test_effects_off_leave_the_output_unchanged() -> None:
    """Off (the default) the chain is not built and the output is bit-identical, whatever the effects' values."""
    plain = BearingSimulator({"sample_rate_hz": FS})
    assert plain._chain is None
    other_values = {
        "sample_rate_hz": FS,
        "effects.transfer_path.mode1_gain": 50.0,
        "effects.background.broadband_rms": 10.0,
        "effects.acquisition.highpass_hz": 50.0,
        "effects.defect_size.width_mm": 1.0,
    }
    assert np.array_equal(plain.advance(3000), BearingSimulator(other_values).advance(3000))


def test_defect_size_replaces_the_nominal_width() -> None:
    sized = BearingSimulator({"effects.defect_size.enabled": True, "effects.defect_size.width_mm": 0.53})
    nominal = BearingSimulator({"defect.width_mm": 0.53})
    assert sized.derived.defect == nominal.derived.defect
    assert np.array_equal(sized.advance(2000), nominal.advance(2000))
