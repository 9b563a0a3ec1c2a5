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
    Effect(
        "transfer_path",
        "Structural transfer path to the sensor",
        "A linear filter on the housing acceleration (measurement-chain model, model/measurement_chain.py): the "
        "rigid path (gain 1) plus a modal sum over n_modes structural modes, each a 2nd-order band-pass "
        "g_k 2 zeta_k w_k s / (s^2 + 2 zeta_k w_k s + w_k^2) (unit peak gain at f_k times the modal gain g_k), "
        "discretised by pole matching (ring-down frequency and damping exact) and run with carried state "
        "(chunked output = one-shot output). Every f_k must lie below 0.49 fs.",
        "Broad humps in the PSD at the mode frequencies (-3 dB width 2 zeta_k f_k, height about g_k^2 over the "
        "rigid path); ring-downs at several frequencies; the kurtogram band follows the strongest mode.",
        (
            EffectParam("n_modes", "modes", 2.0, 1.0, 4.0, "Number of structural modes used (1-4)", integer=True),
            *(
                p
                for k, (f0, z0, g0) in enumerate(
                    ((3000.0, 0.05, 10.0), (5200.0, 0.04, 5.0), (1500.0, 0.08, 3.0), (8000.0, 0.05, 3.0)), start=1
                )
                for p in (
                    EffectParam(f"mode{k}_hz", "Hz", f0, 100.0, 9500.0, f"Mode {k}: natural frequency", log_scale=True),
                    EffectParam(f"mode{k}_zeta", "", z0, 0.005, 0.3, f"Mode {k}: damping ratio", log_scale=True),
                    EffectParam(
                        f"mode{k}_gain", "", g0, 0.1, 100.0, f"Mode {k}: modal gain re the rigid path", log_scale=True
                    ),
                )
            ),
        ),
    ),
    Effect(
        "background",
        "Machine background vibration",
        "The machine's own vibration added to the housing acceleration (before the transfer path): a coloured "
        "broadband part (white noise through a Butterworth band-pass of the given order between two corners, "
        "scaled to its RMS) plus discrete lines at 1x..Nx shaft speed (amplitude of 1x, each next harmonic times "
        "shaft_rolloff) and at the mains frequency and its harmonics (induction motor: the magnetic pull at 2x line "
        "frequency has mains_amplitude, the other harmonics mains_amplitude x mains_rolloff). Line phases and the "
        "noise are drawn from the seed (reproducible, independent of the sensor-noise stream).",
        "A raised, coloured floor (lower envelope-line-to-floor ratio, lower kurtosis, higher spectral flatness); "
        "lines at shaft harmonics and at 60 / 120 / 180 Hz (50 Hz mains: 50 / 100 / 150).",
        (
            EffectParam("broadband_rms", "m/s^2", 0.5, 0.0, 100.0, "RMS of the broadband part"),
            EffectParam("low_hz", "Hz", 20.0, 1.0, 2000.0, "Broadband part: lower corner", log_scale=True),
            EffectParam("high_hz", "Hz", 2000.0, 50.0, 9500.0, "Broadband part: upper corner", log_scale=True),
            EffectParam("order", "", 1.0, 1.0, 4.0, "Broadband part: Butterworth order of each edge", integer=True),
            EffectParam("shaft_amplitude", "m/s^2", 0.05, 0.0, 20.0, "Amplitude of the 1x shaft-speed line"),
            EffectParam("shaft_harmonics", "lines", 3.0, 0.0, 10.0, "Number of shaft-speed harmonics", integer=True),
            EffectParam("shaft_rolloff", "", 0.5, 0.05, 1.0, "Amplitude ratio of each next shaft harmonic"),
            EffectParam("mains_hz", "Hz", 60.0, 45.0, 65.0, "Mains (line) frequency of the drive motor"),
            EffectParam("mains_amplitude", "m/s^2", 0.02, 0.0, 20.0, "Amplitude of the 2x line-frequency line"),
            EffectParam("mains_harmonics", "lines", 3.0, 0.0, 6.0, "Number of line-frequency harmonics", integer=True),
            EffectParam("mains_rolloff", "", 0.3, 0.0, 1.0, "Other line harmonics re the 2x line"),
        ),
    ),
    Effect(
        "acquisition",
        "Acquisition high-pass and anti-alias filter",
        "The accelerometer / ICP coupling high-pass (Butterworth, order and corner) and the acquisition's "
        "anti-alias low-pass (Butterworth, order and corner as a fraction of fs, bilinear at the output rate), "
        "applied last, with carried state.",
        "The PSD falls below the high-pass corner (-20 dB/decade per order) and rolls off above the anti-alias "
        "corner; a slow baseline drift disappears.",
        (
            EffectParam("highpass_hz", "Hz", 2.0, 0.1, 100.0, "Sensor high-pass corner", log_scale=True),
            EffectParam("highpass_order", "", 1.0, 1.0, 4.0, "Sensor high-pass order", integer=True),
            EffectParam("antialias_fraction", "fs", 0.45, 0.2, 0.49, "Anti-alias corner as a fraction of fs"),
            EffectParam("antialias_order", "", 4.0, 1.0, 10.0, "Anti-alias Butterworth order", integer=True),
        ),
    ),
    Effect(
        "defect_size",
        "Defect size different from nominal",
        "Replaces the nominal defect.width_mm (the circumferential width of the outer-race slot): a recording's "
        "nominal size (e.g. CWRU's EDM diameter) need not be the width the balls see.",
        "Impact strength and the entry-to-exit interval of each passage (double impulse); envelope line levels.",
        (EffectParam("width_mm", "mm", 0.5, 0.05, 2.0, "Circumferential defect width", log_scale=True),),
    ),
    Effect(
        "defect_edge",
        "Rough outer-race defect edges",
        "A real spall's or slot's edges are not straight: where a ball crosses the defect (across the raceway, "
        "and as the edge wears) the width it sees differs, so each passage drops the ball by another depth. "
        "The width each ball sees is drawn anew for each of its passes (the defect width times 1 + cv n, n "
        "standard normal, clipped to [0.2, 3]), from the seed; the mean width is the nominal one.",
        "Impact amplitudes vary from impact to impact (a spread of the peak amplitudes; the envelope's BPFO "
        "line holds, the floor between its harmonics rises); the intervals stay periodic (unlike slip).",
        (
            EffectParam(
                "width_cv_percent",
                "% of the width",
                15.0,
                1.0,
                50.0,
                "Coefficient of variation of the width a ball sees from pass to pass",
                log_scale=True,
            ),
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
