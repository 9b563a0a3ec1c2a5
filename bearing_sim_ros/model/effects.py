"""Optional physical effects that extend the paper's model (all off by default).

Each effect is real physics inside the same RK4 kernel the sensor runs, switched on and set with
``effects.<name>.enabled`` and ``effects.<name>.<parameter>`` (config files, ``--set``, ROS parameters).
The catalogue below is the single source of their names, units, bounds and the signature each leaves in
the vibration; the discrepancy workflow searches over exactly these parameters.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .params_schema import ParamSpec


@dataclass(frozen=True)
class EffectParam:
    name: str
    unit: str
    default: float
    low: float
    high: float
    description: str
    log_scale: bool = False
    integer: bool = False


@dataclass(frozen=True)
class Effect:
    name: str
    title: str
    physics: str
    signature: str
    params: tuple[EffectParam, ...] = field(default_factory=tuple)

    def to_dict(self) -> dict:
        return {
            "name": self.name,
            "title": self.title,
            "physics": self.physics,
            "signature": self.signature,
            "parameters": [
                {
                    "name": f"effects.{self.name}.{p.name}",
                    "unit": p.unit,
                    "default": p.default,
                    "bounds": [p.low, p.high],
                    "description": p.description,
                }
                for p in self.params
            ],
        }


EFFECTS: tuple[Effect, ...] = (
    Effect(
        "housing_resonance",
        "Housing / sensor resonance",
        "A sprung mass on the housing (sensor mount, housing mode) excited by the housing's vertical motion; "
        "the accelerometer reads the sprung mass. Its reaction on the housing is neglected (light mass).",
        "Impulse energy moves to a band around the natural frequency; ringing frequency and damping ratio of "
        "the ring-downs follow the resonance; envelope-band centre moves.",
        (
            EffectParam("natural_frequency_hz", "Hz", 3000.0, 500.0, 9000.0, "Natural frequency", log_scale=True),
            EffectParam("damping_ratio", "", 0.03, 0.005, 0.2, "Damping ratio", log_scale=True),
        ),
    ),
    Effect(
        "slip",
        "Rolling-element slip",
        "Each ball's angular position gets a random offset, redrawn each time the ball passes the point "
        "opposite the defect (where it is unloaded), so that impact intervals jitter as with real cage slip.",
        "Fault-line harmonics broaden and fall off faster with order; the periodic impulse train turns "
        "cyclostationary (lower envelope-line-to-floor ratio at high harmonics).",
        (
            EffectParam(
                "jitter_percent",
                "% of ball spacing",
                1.0,
                0.5,
                5.0,
                "Standard deviation of the random ball-position offset, in % of the angular ball spacing 2 pi / Z",
                log_scale=True,
            ),
        ),
    ),
    Effect(
        "unbalance",
        "Shaft unbalance",
        "A force m e w_s^2 rotating at shaft speed acting on the inner ring + shaft.",
        "A line at 1x shaft speed in the acceleration spectrum; shaft-rate modulation sidebands.",
        (EffectParam("mass_eccentricity_kg_m", "kg m", 3e-3, 1e-3, 1e-2, "Unbalance m e", log_scale=True),),
    ),
    Effect(
        "clearance",
        "Radial clearance different from nominal",
        "Replaces the nominal clearance_um: changes the load zone, ball loads and contact stiffnesses.",
        "Housing-mode frequency and ring-down shift; fault-line amplitude and its shaft-rate modulation change.",
        (EffectParam("clearance_um", "um", 5.0, 0.5, 30.0, "Radial clearance (gap each side)"),),
    ),
    Effect(
        "damping",
        "Ball-raceway damping different from the grease model",
        "Multiplies the grease-model damping coefficient c_b (a lubricant, fill or temperature the model did "
        "not assume).",
        "Damping ratio of the ring-downs; fault-line amplitude and harmonic roll-off; kurtosis.",
        (EffectParam("factor", "", 1.0, 0.2, 5.0, "Multiplier on the grease-model c_b", log_scale=True),),
    ),
    Effect(
        "waviness",
        "Raceway waviness",
        "The inner raceway radius varies as A cos(n phi) around the ring (phi in the ring's own frame, so "
        "it turns with the shaft).",
        "Lines at multiples of Z times the inner race's speed relative to the cage, with shaft-rate sidebands: "
        "added low-frequency, deterministic lines independent of the defect.",
        (
            EffectParam("order", "lobes", 10.0, 2.0, 30.0, "Number of lobes n", integer=True),
            EffectParam("amplitude_um", "um", 0.6, 0.3, 2.0, "Amplitude A", log_scale=True),
        ),
    ),
    Effect(
        "transmission",
        "Transmission-path gain and sensor noise",
        "Scales the acceleration on its way to the sensor and adds white sensor noise.",
        "Every amplitude scales by the gain; the spectral floor and the envelope floor rise with noise; "
        "kurtosis falls.",
        (
            EffectParam("gain", "", 1.0, 0.1, 10.0, "Transmission gain", log_scale=True),
            EffectParam("noise_stddev", "m/s^2", 0.0, 0.0, 100.0, "Added white noise"),
        ),
    ),
)

EFFECTS_BY_NAME: dict[str, Effect] = {e.name: e for e in EFFECTS}


def effect_param_specs() -> list[ParamSpec]:
    """The ``effects.*`` parameters for the config schema."""
    specs: list[ParamSpec] = []
    for effect in EFFECTS:
        specs.append(
            ParamSpec(f"effects.{effect.name}.enabled", bool, False, f"{effect.title}: switched on", runtime=False)
        )
        for p in effect.params:
            specs.append(
                ParamSpec(
                    f"effects.{effect.name}.{p.name}",
                    int if p.integer else float,
                    int(p.default) if p.integer else p.default,
                    f"{effect.title}: {p.description}",
                    p.unit,
                    p.low,
                    p.high,
                    runtime=False,
                )
            )
    return specs
