"""Hidden-effect generator: "measured" data from the model with effects the workflow is not told about.

Kept apart from the workflow: it imports only the model. Each draw picks the hidden effects' parameters
uniformly in the (log where the catalogue says so) parameter space inside the catalogue bounds, adds
white sensor noise (1-5 % of the RMS) and a random transmission gain (log-uniform 0.2-5). The workflow
then sees only the signal (a file) and the operating conditions.

Two restrictions, both about identifiability, not about making the task easy:

* a draw of ``clearance`` or ``damping`` within a factor 1.5 of the nominal value (5 um, factor 1) is
  redrawn: there the "effect" is the baseline model itself;
* a housing resonance is drawn below 0.36 x the sampling rate (the acquisition low-pass cuts at 0.4 fs,
  so a mode above it leaves nothing in the data).
"""

from __future__ import annotations

import math

import numpy as np

from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.model.effects import EFFECTS_BY_NAME
from bearing_sim_ros.model.simulator import BearingSimulator, StepTooLarge

__all__ = ["HIDDEN_CANDIDATES", "draw_parameters", "generate", "cwru_like_base"]

HIDDEN_CANDIDATES = ("housing_resonance", "slip", "unbalance", "clearance", "damping", "waviness")


def cwru_like_base(duration_fs: float = 12000.0, speed_rpm: float = 1796.0, load_n: float = 200.0) -> dict:
    """The 6205 with a 0.178 mm (0.007 in) outer-race defect in the load zone (our load zone is at the top)."""
    return {
        "bearing": "6205",
        "speed_rpm": speed_rpm,
        "load_n": load_n,
        "sample_rate_hz": duration_fs,
        "defect.width_mm": 0.178,
        "defect.depth_mm": 0.279,
        "defect.angle_deg": 90.0,
    }


def draw_parameters(effect: str, rng: np.random.Generator, fs: float) -> dict:
    eff = EFFECTS_BY_NAME[effect]
    while True:
        out = {f"effects.{effect}.enabled": True}
        for p in eff.params:
            lo, hi = p.low, p.high
            if effect == "housing_resonance" and p.name == "natural_frequency_hz":
                hi = min(hi, 0.36 * fs)
            u = rng.uniform()
            v = math.exp(math.log(lo) + u * (math.log(hi) - math.log(lo))) if p.log_scale else lo + u * (hi - lo)
            if p.integer:
                v = int(round(v))
            out[f"effects.{effect}.{p.name}"] = v
        if effect == "clearance" and abs(math.log(out["effects.clearance.clearance_um"] / 5.0)) < math.log(1.5):
            continue
        if effect == "damping" and abs(math.log(out["effects.damping.factor"])) < math.log(1.5):
            continue
        return out


def _simulate(config: SimConfig, n: int) -> np.ndarray:
    """Simulate ``n`` samples; a step beyond the stability limit shrinks the active scheme's step parameter
    (named by :class:`StepTooLarge`) and retries."""
    for _ in range(4):
        try:
            return BearingSimulator(config).advance(n)
        except StepTooLarge as exc:
            config = config.replace({exc.parameter: 0.9 * exc.max_step_s})
    raise RuntimeError("no stable step found")


def generate(
    effects,
    rng: np.random.Generator,
    base: dict | None = None,
    duration_s: float = 2.0,
    noise_range=(0.01, 0.05),
    gain_range=(0.2, 5.0),
) -> tuple[np.ndarray, dict]:
    """Simulate a "measured" record with the hidden ``effects`` (names; empty for none).

    Returns ``(signal, truth)``; ``truth`` has the effect parameters, the gain, the noise and the seed.
    """
    base = dict(base or cwru_like_base())
    fs = float(base["sample_rate_hz"])
    params: dict = {}
    for e in effects:
        params.update(draw_parameters(e, rng, fs))
    seed = int(rng.integers(1, 2**31 - 1))
    cfg = SimConfig({**base, **params, "seed": seed})
    x = _simulate(cfg, int(round(duration_s * fs)))
    gain = float(math.exp(rng.uniform(math.log(gain_range[0]), math.log(gain_range[1]))))
    noise_frac = float(rng.uniform(*noise_range))
    sigma = noise_frac * float(np.std(x))
    y = gain * (x + rng.normal(0.0, sigma, x.size))
    truth = {
        "effects": list(effects),
        "parameters": params,
        "gain": gain,
        "noise_fraction": noise_frac,
        "seed": seed,
        "base": base,
    }
    return y, truth
