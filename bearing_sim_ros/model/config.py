"""The one parameter schema shared by config files, ``--set``, JSON outputs and ROS parameters.

Parameters have flat, dotted names (``load_n``, ``defect.width_mm``, ``solver.step_s``,
``effects.unbalance.enabled``). A YAML file may write them flat or nested; both mean the same.
:class:`SimConfig` holds a complete, validated set; every change makes a new validated object, so a
rejected change never leaves a half-applied configuration behind.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

from .constants import PAPER_LOAD_N
from .effects import effect_param_specs
from .geometry import PRESETS, get_bearing
from .grease import GREASES as _GREASE_TABLE
from .params_schema import MAX_ECHO, ConfigError, ParamSpec, clip, show
from .realism import REALISM_CHOICES, realism_defaults

__all__ = [
    "ConfigError",
    "ParamSpec",
    "SimConfig",
    "param_specs",
    "clip",
    "show",
    "MAX_ECHO",
    "load_config",
    "check_values",
    "read_parameter_file",
    "read_yaml_file",
    "parse_assignment",
    "flatten",
    "nest",
    "BASE_PARAMS",
    "GREASES",
    "EXP_STEP_DEFAULT",
    "MAX_YAML_BYTES",
    "MAX_YAML_NODES",
    "defaults_for",
]

#: Largest parameter / conditions / geometry YAML file read (bytes).
MAX_YAML_BYTES = 1 << 20
#: Largest number of YAML nodes a file may expand to, counting every alias at each place it is used.
MAX_YAML_NODES = 10_000


def _yaml_problem(exc: yaml.YAMLError) -> str:
    """One line from a PyYAML error: the problem and where (line, column, 1-based)."""
    problem = getattr(exc, "problem", None) or getattr(exc, "reason", None) or str(exc).splitlines()[0]
    mark = getattr(exc, "problem_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    if getattr(exc, "position", None) is not None and not where:
        where = f" at byte {exc.position}"
    hint = "; YAML cannot be indented with tabs, use spaces" if "'\\t'" in str(problem) else ""
    return f"{clip(problem, 120)}{where}{hint}"


def _expanded_nodes(root: yaml.Node, limit: int) -> int:
    """Number of nodes ``root`` expands to when every alias is copied out (stops counting past ``limit``);
    raises :class:`ValueError` for a recursive alias."""
    sizes: dict[int, int] = {}
    active: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, children_done = stack.pop()
        key = id(node)
        if children_done:
            active.discard(key)
            if isinstance(node, yaml.MappingNode):
                kids = [n for pair in node.value for n in pair]
            elif isinstance(node, yaml.SequenceNode):
                kids = list(node.value)
            else:
                kids = []
            sizes[key] = min(limit + 1, 1 + sum(sizes[id(k)] for k in kids))
            continue
        if key in sizes:
            continue
        if key in active:
            raise ValueError("a recursive alias (a node that contains itself)")
        active.add(key)
        stack.append((node, True))
        if isinstance(node, yaml.MappingNode):
            stack.extend((n, False) for pair in node.value for n in pair if id(n) not in sizes)
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((n, False) for n in node.value if id(n) not in sizes)
    return sizes[id(root)]


def read_yaml_file(path: str | os.PathLike, option: str = "--config") -> Any:
    """Read a small YAML file given by the user through ``option``; raise :class:`ConfigError` with one
    line ``PATH: what is wrong`` for a missing, unreadable, huge, binary or malformed file.

    At most :data:`MAX_YAML_BYTES` bytes are read; aliases are allowed, but a document expanding to more
    than :data:`MAX_YAML_NODES` nodes (an alias bomb) is refused before any Python object is built."""
    name = clip(os.fspath(path), 120)
    if "\0" in os.fspath(path):
        raise ConfigError(f"{name!r}: a path cannot contain a NUL byte (given to {option})")
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ConfigError(f"{name}: no such file (given to {option})") from None
    except OSError as exc:
        raise ConfigError(f"{name}: cannot read ({exc.strerror}; given to {option})") from None
    import stat as _stat

    if _stat.S_ISDIR(st.st_mode):
        raise ConfigError(f"{name}: is a directory; {option} expects a YAML file")
    if not _stat.S_ISREG(st.st_mode):
        raise ConfigError(f"{name}: not a regular file; {option} expects a YAML file")
    if st.st_size > MAX_YAML_BYTES:
        raise ConfigError(
            f"{name}: {st.st_size} bytes is too large for a YAML file given to {option} "
            f"(at most {MAX_YAML_BYTES} bytes)"
        )
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_YAML_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"{name}: cannot read ({exc.strerror}; given to {option})") from None
    if len(raw) > MAX_YAML_BYTES:
        raise ConfigError(f"{name}: too large for a YAML file given to {option} (at most {MAX_YAML_BYTES} bytes)")
    nul = raw.find(b"\0")
    if nul >= 0:
        raise ConfigError(f"{name}: a binary file (NUL byte at offset {nul}), not YAML text")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{name}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}), not a YAML file"
        ) from None
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        try:
            n_nodes = _expanded_nodes(node, MAX_YAML_NODES)
        except ValueError as exc:
            raise ConfigError(f"{name}: not usable YAML: {exc}") from None
        if n_nodes > MAX_YAML_NODES:
            raise ConfigError(
                f"{name}: refused: its aliases expand to more than {MAX_YAML_NODES} YAML nodes "
                "(an alias bomb?); write the values out"
            )
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{name}: not valid YAML: {_yaml_problem(exc)}") from None
    except RecursionError:
        raise ConfigError(f"{name}: not usable YAML: nested too deeply") from None
    finally:
        loader.dispose()


def _p(*args, **kwargs) -> ParamSpec:
    return ParamSpec(*args, **kwargs)


#: The grease names (the table of their properties is :data:`.grease.GREASES`).
GREASES: tuple[str, ...] = tuple(_GREASE_TABLE)
#: Default step of the exponential schemes (s): five steps per sample at 20 kHz, from the convergence study
#: in docs/kernel.md (1 % agreement with fine-step RK4 at the defaults and the corner points).
EXP_STEP_DEFAULT = 1.0e-5

BASE_PARAMS: tuple[ParamSpec, ...] = (
    _p("bearing", str, "6204", "Bearing preset", choices=tuple(sorted(PRESETS))),
    _p("load_n", float, PAPER_LOAD_N, "Radial load applied downward on the housing", "N", 0.0, 5000.0, runtime=True),
    _p("speed_rpm", float, 1800.0, "Shaft (inner-ring) speed", "r/min", 0.0, 20000.0, runtime=True, min_exclusive=True),
    _p(
        "grease",
        str,
        "LGHP2",
        "Grease (sets the ball-raceway damping through the grease model)",
        choices=GREASES,
        runtime=True,
    ),
    _p(
        "temperature_c",
        float,
        40.0,
        "Bearing operating temperature (grease viscosity)",
        "degC",
        -30.0,
        150.0,
        runtime=True,
    ),
    _p(
        "damping_ns_per_m",
        float,
        0.0,
        "Ball-raceway viscous damping coefficient c_b; 0 = from the grease model",
        "N s/m",
        0.0,
        5000.0,
        runtime=True,
    ),
    _p("sample_rate_hz", float, 20000.0, "Output sampling rate of the accelerometer", "Hz", 1000.0, 200000.0),
    _p(
        "realism",
        str,
        "clean",
        "What the other parameters' defaults describe: clean (the paper's model: no machine background, "
        "structural path, acquisition filters, noise or slip) or realistic (a real machine's: those added, "
        "model/realism.py); explicitly given parameters win. The sensor nodes and bearing-sim simulate start "
        "from realistic, the library and the paper's figures from clean",
        choices=REALISM_CHOICES,
    ),
    _p("noise_stddev", float, 0.0, "White sensor noise standard deviation", "m/s^2", 0.0, 1000.0, runtime=True),
    _p("seed", int, 0, "Random seed of the sensor noise and stochastic effects", "", 0, 2**31 - 1),
    _p(
        "clearance_um",
        float,
        5.0,
        "Radial clearance: gap between ball and raceways at each ball with concentric rings "
        "(R_o - R_i - d; half the diametral clearance)",
        "um",
        0.0,
        100.0,
    ),
    _p(
        "axial_preload_n",
        float,
        0.0,
        "Axial spring preload (a motor bearing's wave spring; SKF: F = k d, k 0.005-0.01 kN/mm of bore): every "
        "ball carries its load; the planar model takes it as the radial interference giving each ball that load "
        "(model/preload.py). 0 = none, the paper's bearing",
        "N",
        0.0,
        5000.0,
    ),
    _p("defect.enabled", bool, True, "Localised outer-race defect present"),
    _p(
        "defect.width_mm",
        float,
        0.2,
        "Defect width in the rolling direction",
        "mm",
        0.0,
        20.0,
        min_exclusive=True,
        runtime=True,
    ),
    _p(
        "defect.length_mm",
        float,
        0.0,
        "Defect length across the raceway (axial); 0 = across the whole raceway (the paper's 14 mm slot "
        "on the 14 mm wide 6204). The model assumes it spans the contact ellipse",
        "mm",
        0.0,
        50.0,
    ),
    _p("defect.depth_mm", float, 1.0, "Defect depth (a limit on the ball's drop)", "mm", 0.0, 10.0, min_exclusive=True),
    _p(
        "defect.angle_deg",
        float,
        90.0,
        "Angular position of the defect centre, from +x towards +y (90 = top)",
        "deg",
        0.0,
        360.0,
    ),
    # Inner-race defect (issue 13): a slot across the inner raceway, turning with the shaft.
    _p("defect.inner.enabled", bool, False, "Localised inner-race defect present (turns with the shaft)"),
    _p(
        "defect.inner.width_mm",
        float,
        0.2,
        "Inner-race defect width in the rolling direction",
        "mm",
        0.0,
        20.0,
        min_exclusive=True,
        runtime=True,
    ),
    _p(
        "defect.inner.depth_mm",
        float,
        1.0,
        "Inner-race defect depth (a limit on the ball's drop)",
        "mm",
        0.0,
        10.0,
        min_exclusive=True,
    ),
    _p(
        "defect.inner.angle_deg",
        float,
        90.0,
        "Inner-race defect centre at t = 0 in the shaft frame, from +x towards +y (90 = top, the load zone's "
        "centre); it then turns with the shaft",
        "deg",
        0.0,
        360.0,
    ),
    # Ball defect (issue 13): a slot on one ball's surface, turning with the ball's spin.
    _p("defect.ball.enabled", bool, False, "Localised defect on one ball (strikes both raceways in turn)"),
    _p(
        "defect.ball.width_mm",
        float,
        0.2,
        "Ball defect width along the ball's rolling circumference",
        "mm",
        0.0,
        20.0,
        min_exclusive=True,
        runtime=True,
    ),
    _p(
        "defect.ball.depth_mm",
        float,
        1.0,
        "Ball defect depth (a limit on the drop)",
        "mm",
        0.0,
        10.0,
        min_exclusive=True,
    ),
    _p("defect.ball.index", int, 0, "Which ball carries the defect (0 = the first, at angle 0 at t = 0)", "", 0, 63),
    _p(
        "defect.ball.angle_deg",
        float,
        0.0,
        "Ball defect's spin phase at t = 0: the angle of the defect from the ball's outward radial direction "
        "(0 = facing the outer race, 180 = facing the inner race)",
        "deg",
        0.0,
        360.0,
    ),
    _p(
        "structure.inner_mass_kg",
        float,
        0.5,
        "Mass of inner ring + shaft share M_in",
        "kg",
        0.0,
        1000.0,
        min_exclusive=True,
    ),
    _p(
        "structure.outer_mass_kg",
        float,
        1.0,
        "Mass of outer ring + housing M_out",
        "kg",
        0.0,
        1000.0,
        min_exclusive=True,
    ),
    _p(
        "structure.shaft_stiffness_n_per_m",
        float,
        2.0e7,
        "Shaft stiffness K_s at the bearing (x and y)",
        "N/m",
        0.0,
        1e12,
        min_exclusive=True,
    ),
    _p(
        "structure.shaft_loss_factor",
        float,
        0.02,
        "Shaft material loss factor (c_s = eta sqrt(K_s M_in))",
        "",
        0.0,
        2.0,
    ),
    _p(
        "structure.housing_stiffness_n_per_m",
        float,
        0.0,
        "Optional vertical support stiffness of the housing",
        "N/m",
        0.0,
        1e12,
    ),
    _p(
        "structure.housing_damping_ns_per_m",
        float,
        0.0,
        "Optional vertical support damping of the housing",
        "N s/m",
        0.0,
        1e9,
    ),
    _p("material.youngs_modulus_pa", float, 208e9, "Young's modulus of balls and rings", "Pa", 1e9, 1e12),
    _p("material.poisson_ratio", float, 0.3, "Poisson's ratio of balls and rings", "", 0.0, 0.5),
    _p("material.density_kg_per_m3", float, 7850.0, "Density of the balls", "kg/m^3", 100.0, 30000.0),
    _p(
        "solver.step_s",
        float,
        5.0e-6,
        "Largest RK4 step; the step used is 1 / (sample_rate_hz * ceil(1 / (sample_rate_hz * step_s)))",
        "s",
        1e-8,
        1e-4,
    ),
    _p(
        "solver.damping_mode",
        str,
        "always",
        "Ball-raceway damping acts always (grease film) or only while in contact",
        choices=("always", "contact"),
    ),
    _p(
        "solver.antialias_cutoff",
        float,
        0.4,
        "Cut-off of the acquisition's anti-alias low-pass as a fraction of sample_rate_hz",
        "",
        0.2,
        0.48,
    ),
    _p(
        "solver.settle_s",
        float,
        0.05,
        "Simulated time discarded after start to let the start transient die out",
        "s",
        0.0,
        10.0,
    ),
    _p(
        "solver.scheme",
        str,
        "rk4",
        "Integrator: rk4 (classical, the reference; step solver.step_s) or an exponential RK4 that integrates "
        "each ball's stiff radial damping exactly, krogstad_rk4 (2.5x faster at light loads; its 10 us step "
        "is unstable above about 500 N), etd_rk4 or lawson_rk4 (step solver.exp_step_s; docs/kernel.md)",
        choices=("rk4", "etd_rk4", "krogstad_rk4", "lawson_rk4"),
    ),
    _p(
        "solver.exp_step_s",
        float,
        EXP_STEP_DEFAULT,
        "Largest step of the exponential schemes (solver.scheme other than rk4); the step used is "
        "1 / (sample_rate_hz * ceil(1 / (sample_rate_hz * exp_step_s)))",
        "s",
        1e-8,
        1e-3,
    ),
)


def _all_specs() -> dict[str, ParamSpec]:
    specs = {s.name: s for s in BASE_PARAMS}
    for spec in effect_param_specs():
        specs[spec.name] = spec
    return specs


_SPECS: dict[str, ParamSpec] | None = None


def param_specs() -> dict[str, ParamSpec]:
    """All parameters by name, base model then effects."""
    global _SPECS
    if _SPECS is None:
        _SPECS = _all_specs()
    return _SPECS


def flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Flatten nested mappings into dotted names: ``{'defect': {'width_mm': 1}} -> {'defect.width_mm': 1}``."""
    flat: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and name not in param_specs():
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def nest(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Inverse of :func:`flatten`."""
    out: dict[str, Any] = {}
    for name, value in flat.items():
        node = out
        parts = name.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return out


class SimConfig(Mapping):
    """A complete, validated set of parameters (immutable mapping of dotted name -> value)."""

    def __init__(self, values: Mapping[str, Any] | None = None):
        given = _checked(values or {})
        merged = defaults_for(given)
        merged.update(given)
        _check_cross_fields(merged)
        self._values = merged

    @classmethod
    def _from_valid(cls, values: dict[str, Any]) -> SimConfig:
        """A config from a complete set of values each already checked by its spec (cross-field check only)."""
        _check_cross_fields(values)
        obj = cls.__new__(cls)
        obj._values = values
        return obj

    def __getitem__(self, name: str) -> Any:
        return self._values[name]

    def __iter__(self):
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def replace(
        self, changes: Mapping[str, Any] | None = None, *, values_checked: bool = False, **kwargs: Any
    ) -> SimConfig:
        """A new validated config with ``changes`` applied; ``self`` is untouched on error. Only the changed
        values are checked (the others were checked when ``self`` was made); with ``values_checked`` the caller
        has checked each of them by its spec already (a ROS parameter service does, to answer with the
        reason), and only the names and the cross-field rules are checked here."""
        given = dict(changes or {})
        given.update(kwargs)
        if values_checked:
            unknown = [k for k in given if k not in self._values]
            if unknown:
                raise ConfigError(f"{clip(unknown[0], 80)}: unknown parameter{_suggest(unknown[0], param_specs())}")
        else:
            # checked in schema order, unknown names last (the first problem reported is the same as for
            # SimConfig(merged))
            ordered = {k: given[k] for k in self._values if k in given}
            ordered.update({k: v for k, v in given.items() if k not in self._values})
            given = _checked(ordered)
        return SimConfig._from_valid(self._follow_realism(given))

    def _follow_realism(self, given: dict[str, Any]) -> dict[str, Any]:
        """``self`` with ``given`` applied; when ``realism`` or ``sample_rate_hz`` changes, each value that
        was its realism default takes the new one (a value set explicitly stays)."""
        merged = {**self._values, **given}
        keys = ("realism", "sample_rate_hz")
        if all(merged[k] == self._values[k] for k in keys):
            return merged
        old = defaults_for({k: self._values[k] for k in keys})
        new = defaults_for({k: merged[k] for k in keys})
        for k, v in new.items():
            if k not in given and self._values[k] == old[k]:
                merged[k] = v
        return merged

    def to_dict(self) -> dict[str, Any]:
        return dict(self._values)

    def to_nested(self) -> dict[str, Any]:
        return nest(self._values)

    def to_json(self) -> str:
        return json.dumps(self._values, sort_keys=True)

    def changed_from_default(self) -> dict[str, Any]:
        specs = param_specs()
        return {k: v for k, v in self._values.items() if v != specs[k].default}

    def __repr__(self) -> str:
        return f"SimConfig({self.changed_from_default()!r})"


def defaults_for(given: Mapping[str, Any]) -> dict[str, Any]:
    """Every parameter's default under the ``realism`` of ``given`` (at its ``sample_rate_hz``): the schema's
    defaults, with :func:`~.realism.realism_defaults` on top. ``given`` holds checked values."""
    merged = {name: spec.default for name, spec in param_specs().items()}
    merged["realism"] = given.get("realism", merged["realism"])
    merged.update(realism_defaults(merged["realism"], given.get("sample_rate_hz", merged["sample_rate_hz"])))
    return merged


def _checked(values: Mapping[str, Any]) -> dict[str, Any]:
    """Each of ``values`` checked and coerced by its spec (``damping_ns_per_m: None`` means 0: the grease
    model); raises :class:`ConfigError` naming an unknown parameter or the first bad value."""
    specs = param_specs()
    out: dict[str, Any] = {}
    for name, value in values.items():
        if name not in specs:
            raise ConfigError(f"{clip(name, 80)}: unknown parameter{_suggest(name, specs)}")
        if value is None and name == "damping_ns_per_m":
            value = 0.0
        out[name] = specs[name].check(value)
    return out


def _suggest(name: str, specs: Mapping[str, ParamSpec]) -> str:
    import difflib

    close = difflib.get_close_matches(name, list(specs), n=3)
    return f" (did you mean {', '.join(close)}?)" if close else ""


def _check_cross_fields(v: dict[str, Any]) -> None:
    geom = get_bearing(v["bearing"])
    d_mm = geom.ball_diameter_m * 1e3
    if v["defect.width_mm"] >= d_mm:
        raise ConfigError(
            f"defect.width_mm: {v['defect.width_mm']:g} mm is not narrower than the ball "
            f"({d_mm:.3f} mm); allowed (0, {d_mm:.3f}) mm for bearing {geom.name}"
        )
    for kind in ("inner", "ball"):
        width = v[f"defect.{kind}.width_mm"]
        if width >= d_mm - 1e-9:  # (the diameter itself, rounded in mm, is refused too)
            raise ConfigError(
                f"defect.{kind}.width_mm: {width:g} mm is not narrower than the ball "
                f"({d_mm:.3f} mm); allowed (0, {d_mm:.3f}) mm for bearing {geom.name}"
            )
    if v["axial_preload_n"] > 0.0 and v["clearance_um"] <= 0.0 and not v["effects.clearance.enabled"]:
        raise ConfigError(
            f"axial_preload_n: {v['axial_preload_n']:g} N needs a radial clearance (clearance_um > 0): "
            "the preload sets the contact angle by moving the rings apart within the clearance"
        )
    if v["defect.ball.index"] >= geom.n_balls:
        raise ConfigError(
            f"defect.ball.index: {v['defect.ball.index']} is not a ball of bearing {geom.name} "
            f"({geom.n_balls} balls); allowed 0 to {geom.n_balls - 1}"
        )
    if v["defect.length_mm"] > geom.width_m * 1e3 + 1e-9:
        raise ConfigError(
            f"defect.length_mm: {v['defect.length_mm']:g} mm is longer than the raceway is wide "
            f"({geom.width_m * 1e3:g} mm for bearing {geom.name}); allowed (0, {geom.width_m * 1e3:g}] mm"
        )
    if v["solver.scheme"] != "rk4" and v["solver.exp_step_s"] > 1.0 / v["sample_rate_hz"] * (1 + 1e-9):
        raise ConfigError(
            f"solver.exp_step_s: {v['solver.exp_step_s']:g} s is longer than one output sample "
            f"(1/{v['sample_rate_hz']:g} Hz)"
        )
    if v["solver.step_s"] > 1.0 / v["sample_rate_hz"]:
        raise ConfigError(
            f"solver.step_s: {v['solver.step_s']:g} s is longer than one output sample (1/{v['sample_rate_hz']:g} Hz)"
        )


def parse_assignment(text: str) -> tuple[str, Any]:
    """Parse one ``--set key=value``; the value is read as YAML (numbers, true/false, strings)."""
    if "=" not in text:
        raise ConfigError(f"--set {show(text)}: expected key=value")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key:
        raise ConfigError(f"--set {show(text)}: empty parameter name; expected key=value")
    if key not in param_specs():
        raise ConfigError(f"--set {clip(key, 80)}: unknown parameter{_suggest(key, param_specs())}")
    if len(raw) > MAX_ECHO * 5:
        raise ConfigError(
            f"--set {key}: the value is {len(raw)} characters long; a parameter value is a number, true/false or a name"
        )
    try:
        value = yaml.safe_load(raw) if raw.strip() else raw
    except yaml.YAMLError:
        value = raw
    return key, value


def check_values(values: Mapping[str, Any], where: str, sep: str = ": ") -> dict[str, Any]:
    """Check every name and value of ``values`` (flat names) on its own; a problem raises
    :class:`ConfigError` ``WHERE: name: what is wrong`` (``sep`` between them). Returns the coerced values."""
    specs = param_specs()
    out: dict[str, Any] = {}
    for name, value in values.items():
        name = str(name)
        if name not in specs:
            raise ConfigError(
                f"{where}{sep}{clip(name, 80)}: unknown parameter{_suggest(name, specs)} "
                "(bearing-sim params lists them)"
            )
        if value is None and name == "damping_ns_per_m":
            value = 0.0
        try:
            out[name] = specs[name].check(value)
        except ConfigError as exc:
            raise ConfigError(f"{where}{sep}{exc}") from None
    return out


def read_parameter_file(path: str | os.PathLike, option: str = "--config") -> dict[str, Any]:
    """The flat, checked parameters of a YAML parameter file (flat or nested names, or a ROS
    ``node: ros__parameters:`` file); one-line :class:`ConfigError` ``PATH: ...`` for any problem."""
    name = clip(os.fspath(path), 120)
    data = read_yaml_file(path, option)
    if data is None:
        return {}
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"{name}: expected a mapping of parameter names at the top level, found {describe_yaml(data)}"
        )
    data = _strip_ros_wrapper(data, name)
    return check_values(flatten(data), name)


def describe_yaml(data: Any) -> str:
    """What a YAML value is, for an error message: "a list", "the text ...", "int 5"."""
    if isinstance(data, list):
        return "a list"
    if isinstance(data, str):
        return f"the text {show(data)}"
    return f"{type(data).__name__} {show(data)}"


def load_config(
    path: str | Path | None = None,
    overrides: Iterable[str] = (),
    option: str = "--config",
    realism: str | None = None,
) -> SimConfig:
    """Read a YAML config (flat or nested names, or a ROS ``node: ros__parameters:`` file) and apply
    ``key=value`` overrides; returns a validated :class:`SimConfig`. ``option`` names the file's
    command-line option in error messages. ``realism``: the ``realism`` where neither the file nor an
    override gives one (``None``: the schema's, clean; the sensor's commands pass realistic)."""
    values: dict[str, Any] = {}
    if path is not None:
        values = read_parameter_file(path, option)
    for text in overrides:
        key, value = parse_assignment(text)
        values.update(check_values({key: value}, "--set", " "))
    if realism is not None:
        values.setdefault("realism", param_specs()["realism"].check(realism))
    merged = defaults_for(values)
    merged.update(values)  # each value checked once, by read_parameter_file or check_values
    return SimConfig._from_valid(merged)


def _strip_ros_wrapper(data: Mapping[str, Any], where: str = "") -> Mapping[str, Any]:
    """Accept a ROS 2 parameter file (``node_name: {ros__parameters: {...}}``): take the model's keys."""
    for value in data.values():
        if isinstance(value, Mapping) and "ros__parameters" in value:
            inner = value["ros__parameters"]
            if not isinstance(inner, Mapping):
                raise ConfigError(f"{where}: ros__parameters must hold a mapping, found {describe_yaml(inner)}")
            params = flatten(inner)
            return {k: v for k, v in params.items() if k in param_specs()}
    return data
