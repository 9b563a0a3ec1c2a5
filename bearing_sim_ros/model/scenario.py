"""Scenario files: operating conditions and a growing defect over time, for offline runs and the sensor node.

This module reads, validates and evaluates a scenario (no simulation: the sensor node uses it too); running one
offline is :func:`bearing_sim_ros.workflows.scenario.run_scenario`.

A scenario is a YAML file::

    description: run-in, then a load step and a slow speed ramp while an outer-race spall grows
    duration_s: 7200            # simulated seconds (required), (0, 2592000]
    chunk_s: 0.1                # optional: the time step of ramps and growth (s), [0.001, 10]; default 0.1
    keyframes:                  # optional; times strictly increasing, within [0, duration_s]
      - {t_s: 0,    load_n: 500, speed_rpm: 1797, grease: LGEV2}
      - {t_s: 1800, load_n: 1500}                   # a step: 1500 N from t = 1800 s on
      - {t_s: 3600, speed_rpm: 1200, ramp: linear}  # a ramp: 1797 -> 1200 r/min from 0 s to 3600 s
    defect_growth:              # optional: the defect width over running time (model/defect_growth.py)
      {location: outer, law: exponential, w0_mm: 0.1, w_max_mm: 1.5, tau_s: 3600, start_s: 0}
      # or over over-rolling cycles: {location: outer, clock: cycles, law: linear, w0_mm: 0.1, tau_cycles: 2.0e6}

Keyframes set any run-time parameter of the simulator (``BearingSimulator.RUNTIME_PARAMS``: ``load_n``,
``speed_rpm``, ``grease``, ``temperature_c``, ``damping_ns_per_m``, ``noise_stddev``, the defect widths, ...);
everything else (bearing, sample rate, solver, defect position) comes from the configuration the scenario runs
on (``--config`` / ``--set``, or the node's parameters) and cannot change during a run.

Semantics, per parameter (each parameter has its own keyframes, the ones that name it):

* Before the first keyframe that names a parameter it has its configuration (base) value.
* ``ramp: step`` (the default): the keyframe's value holds from its time ``t_s`` until the next keyframe that
  names the parameter.
* ``ramp: linear``: the parameter moves linearly to the keyframe's value, from the value of the previous
  keyframe naming it, starting at that keyframe's time (from the base value at t = 0 if there is none), and
  arrives at ``t_s``. Only numbers ramp: a keyframe with ``ramp: linear`` cannot set a name (``grease``).
* After the last keyframe (and after ``duration_s``) the values hold.
* ``defect_growth`` sets the width of the defect at ``location`` (``outer`` -> ``defect.width_mm``,
  ``inner`` -> ``defect.inner.width_mm``, ``ball`` -> ``defect.ball.width_mm``) to
  ``defect_width_mm(t - start_s, law)`` (the law's width ``w0_mm`` before ``start_s``); no keyframe may set
  that width too. The defect at that location must be enabled in the configuration. With ``clock: cycles`` the
  law runs on the number of over-rollings of the defect since ``start_s`` instead of the time, N(t) = integral
  of the over-rolling frequency (BPFO, BPFI or 2 BSF: kinematic, at the speed in force), and its constant is
  ``tau_cycles`` (over-rollings) instead of ``tau_s``; a slower shaft then grows the defect more slowly.

Time base and chunking: the scenario's time is the stream's sample time, ``t = n / sample_rate_hz`` (sample
``n``). Offline (:func:`bearing_sim_ros.workflows.scenario.run_scenario`), the simulator advances in chunks of
``chunk_s`` (0.1 s default, so that a ramp or a growth moves in steps of at most 0.1 s: 1/36000 of an hour-long
ramp) and every keyframe time is a chunk boundary, rounded to the nearest sample; at each boundary the values at
its time are computed and only those that differ from the ones in force are passed to
:meth:`BearingSimulator.update` (state continuous). Steps therefore take effect exactly at their sample; a ramp
or growth is piecewise constant over each chunk, at the value of the chunk's start. The sensor node
(:mod:`bearing_sim_ros.nodes.scenario_driver`) applies the same values at the start of the batch holding each
boundary (at most ``samples_per_message / sample_rate_hz`` late, 50 ms at the defaults).

Validation happens fully before anything runs (:func:`load_scenario`): the file's structure, each name and
value against the parameter schema, time order, and the complete configuration at every keyframe time, at each
ramp's ends and at the growth's largest width (cross-field rules and the integrator's step stability). An error
is one line ``FILE:LINE: name: what is wrong`` (:class:`ScenarioError`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import yaml

from .config import ConfigError, SimConfig, clip, describe_yaml, param_specs, read_yaml_file, show
from .defect_growth import GrowthLaw, defect_width_mm
from .geometry import fault_frequencies, get_bearing
from .simulator import BearingSimulator, check_step_stability

__all__ = [
    "CHUNK_S_DEFAULT",
    "GROWTH_LOCATIONS",
    "MAX_DURATION_S",
    "DefectGrowth",
    "Keyframe",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "parse_scenario",
]

#: Default time step of ramps and growth (s).
CHUNK_S_DEFAULT = 0.1
#: Longest scenario (s): 30 days.
MAX_DURATION_S = 30 * 86400.0
#: Defect location -> the width parameter a growth law drives, and the parameter that enables that defect.
GROWTH_LOCATIONS: dict[str, tuple[str, str]] = {
    "outer": ("defect.width_mm", "defect.enabled"),
    "inner": ("defect.inner.width_mm", "defect.inner.enabled"),
    "ball": ("defect.ball.width_mm", "defect.ball.enabled"),
}
_TOP_KEYS = ("description", "duration_s", "chunk_s", "keyframes", "defect_growth")
_RAMPS = ("step", "linear")


class ScenarioError(ConfigError):
    """A scenario file that cannot run: one line ``FILE:LINE: name: what is wrong``."""


@dataclass(frozen=True)
class Keyframe:
    """One keyframe: from ``t_s`` (s) on, ``values`` (flat parameter names, checked values); ``ramp`` is
    ``step`` or ``linear`` (how the values are reached, see the module docstring); ``line``: its line in the file."""

    t_s: float
    values: dict[str, Any]
    ramp: str = "step"
    line: int = 0


@dataclass(frozen=True)
class DefectGrowth:
    """A growing defect: ``parameter`` (e.g. ``defect.width_mm``) follows ``law`` from ``start_s`` (s) on.

    ``clock``: ``time`` (the law's variable is the running time since ``start_s``, s) or ``cycles`` (the number of
    over-rollings of the defect since ``start_s``; the law's ``tau_s`` then holds ``tau_cycles``);
    ``cycles_per_rev``: over-rollings per shaft revolution (BPFO, BPFI or 2 BSF over the shaft frequency)."""

    location: str
    parameter: str
    law: GrowthLaw
    start_s: float = 0.0
    line: int = 0
    clock: str = "time"
    cycles_per_rev: float = 0.0

    def width_mm(self, t_s: float) -> float:
        """The defect width (mm) at scenario time ``t_s`` (s) (``clock: time``)."""
        return defect_width_mm(t_s - self.start_s, self.law)

    def width_mm_at_cycles(self, cycles: float) -> float:
        """The defect width (mm) after ``cycles`` over-rollings (``clock: cycles``)."""
        return defect_width_mm(cycles, self.law)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (see the module docstring); ``base`` is the configuration it was checked against."""

    duration_s: float
    keyframes: tuple[Keyframe, ...]
    growth: DefectGrowth | None
    base: SimConfig
    chunk_s: float = CHUNK_S_DEFAULT
    source: str = "<scenario>"
    description: str = ""

    @property
    def controlled(self) -> tuple[str, ...]:
        """The parameters the scenario sets (schema order)."""
        names = {k for kf in self.keyframes for k in kf.values}
        if self.growth is not None:
            names.add(self.growth.parameter)
        return tuple(n for n in param_specs() if n in names)

    def values_at(self, t_s: float) -> dict[str, Any]:
        """The value of every controlled parameter at scenario time ``t_s`` (s) (exact, not chunked)."""
        return self._values(float(t_s), [kf.t_s for kf in self.keyframes])

    def values_at_sample(self, index: int, sample_rate_hz: float) -> dict[str, Any]:
        """The values at sample ``index`` (time ``index / sample_rate_hz``), keyframe times rounded to samples."""
        fs = float(sample_rate_hz)
        return self._values(float(index), [float(round(kf.t_s * fs)) for kf in self.keyframes], fs)

    def _values(self, t: float, times: list[float], fs: float = 0.0) -> dict[str, Any]:
        """Values at ``t`` in the unit of ``times`` (s, or samples at ``fs``)."""
        out: dict[str, Any] = {}
        growth = self.growth
        for name in self.controlled:
            if growth is not None and name == growth.parameter:
                if growth.clock == "cycles":
                    out[name] = growth.width_mm_at_cycles(self._cycles(t, times, fs))
                else:
                    out[name] = growth.width_mm(t / fs if fs else t)
            else:
                out[name] = self._value(name, t, times)
        return out

    def _value(self, name: str, t: float, times: list[float]) -> Any:
        """One keyframed parameter's value at ``t`` (the unit of ``times``)."""
        before: tuple[float, Any] | None = None
        after: tuple[float, Any, str] | None = None
        for kf, tk in zip(self.keyframes, times, strict=True):
            if name not in kf.values:
                continue
            if tk <= t:
                before = (tk, kf.values[name])
            else:
                after = (tk, kf.values[name], kf.ramp)
                break
        if after is not None and after[2] == "linear":
            t0, v0 = before if before is not None else (0.0, self.base[name])
            t1, v1 = after[0], after[1]
            return v0 + (v1 - v0) * (t - t0) / (t1 - t0)
        if before is not None:
            return before[1]
        return self.base[name]

    def over_rolling_cycles(self, t_s: float) -> float:
        """Over-rollings of the growing defect from its ``start_s`` to scenario time ``t_s`` (s), at the speed
        in force (0 without a growth)."""
        return self._cycles(float(t_s), [kf.t_s for kf in self.keyframes])

    def _cycles(self, t: float, times: list[float], fs: float = 0.0) -> float:
        """Over-rollings from ``start_s`` to ``t`` (the unit of ``times``): the speed is piecewise linear between
        the keyframes naming it, so each piece's integral is its length times the speed at its midpoint."""
        growth = self.growth
        if growth is None:
            return 0.0
        unit = fs if fs else 1.0
        start = growth.start_s * unit
        if t <= start:
            return 0.0
        cuts = sorted({start, t, *(tk for kf, tk in zip(self.keyframes, times, strict=True) if start < tk < t)})
        revs = 0.0
        for a, b in zip(cuts[:-1], cuts[1:], strict=True):
            speed = self._value("speed_rpm", 0.5 * (a + b), times) if "speed_rpm" in self.controlled else None
            revs += (b - a) / unit * (self.base["speed_rpm"] if speed is None else speed) / 60.0
        return revs * growth.cycles_per_rev

    def boundaries(self, sample_rate_hz: float, stop: int) -> list[int]:
        """Sample indices in ``[0, stop)`` at which values are (re)computed: every chunk start and every
        keyframe time (rounded to a sample)."""
        fs = float(sample_rate_hz)
        chunk = max(1, int(round(self.chunk_s * fs)))
        marks = set(range(0, stop, chunk))
        marks.update(i for i in (int(round(kf.t_s * fs)) for kf in self.keyframes) if 0 <= i < stop)
        return sorted(marks)

    def schedule(self, sample_rate_hz: float, stop: int) -> Iterator[tuple[int, dict[str, Any]]]:
        """``(sample index, changes)`` in index order for samples ``[0, stop)``: the changes to apply before
        that sample (only values that differ from those in force; the first entry, at 0, may be empty)."""
        current = {name: self.base[name] for name in self.controlled}
        end = int(round(self.duration_s * sample_rate_hz))  # the values hold after duration_s
        for index in self.boundaries(sample_rate_hz, stop):
            values = self.values_at_sample(min(index, end), sample_rate_hz)
            changes = {k: v for k, v in values.items() if v != current[k]}
            current.update(changes)
            if changes or index == 0:
                yield index, changes


# ------------------------------------------------------------------------------------------------ parsing
def _fail(where: str, line: int, text: str) -> ScenarioError:
    return ScenarioError(f"{where}:{line}: {text}" if line else f"{where}: {text}")


def _mapping_lines(node: yaml.Node, where: str) -> dict[str, tuple[int, yaml.Node]]:
    """Keys of a mapping node -> (1-based line of the key, value node); duplicate keys refused."""
    out: dict[str, tuple[int, yaml.Node]] = {}
    for key_node, value_node in node.value:
        key = str(key_node.value)
        line = key_node.start_mark.line + 1
        if key in out:
            raise _fail(where, line, f"{clip(key, 80)}: given twice (first on line {out[key][0]})")
        out[key] = (line, value_node)
    return out


def _number(value: Any, where: str, line: int, name: str, low: float, high: float, low_open: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise _fail(where, line, f"{name}: expected a number, got {show(value)}")
    v = float(value)
    if not math.isfinite(v) or (v <= low if low_open else v < low) or v > high:
        left = "(" if low_open else "["
        raise _fail(where, line, f"{name}: {show(value)} is out of range; allowed {left}{low:g}, {high:g}]")
    return v


def load_scenario(path: str | os.PathLike, base: SimConfig, option: str = "--scenario") -> Scenario:
    """Read and validate a scenario file against the configuration ``base`` it will run on; raises
    :class:`ScenarioError` (one line, ``FILE:LINE: ...``) for any problem (file problems: ``FILE: ...``)."""
    data = read_yaml_file(path, option)  # size, encoding, syntax, alias bombs: one line
    with open(path, encoding="utf-8-sig") as fh:
        node = yaml.compose(fh.read(), Loader=yaml.SafeLoader)
    return parse_scenario(data, node, base, clip(os.fspath(path), 120))


def parse_scenario(data: Any, node: yaml.Node | None, base: SimConfig, where: str = "<scenario>") -> Scenario:
    """A validated :class:`Scenario` from the YAML ``data`` and its composed ``node`` (for line numbers)."""
    if not isinstance(data, Mapping) or not isinstance(node, yaml.MappingNode):
        found = "an empty file" if data is None else describe_yaml(data)
        raise _fail(where, 1, f"expected a mapping (duration_s, keyframes, defect_growth, ...), found {found}")
    top = _mapping_lines(node, where)
    for key, (line, _) in top.items():
        if key not in _TOP_KEYS:
            raise _fail(where, line, f"{clip(key, 80)}: unknown key; allowed: {', '.join(_TOP_KEYS)}")
    if "duration_s" not in top:
        raise _fail(where, 1, "duration_s: missing (the scenario's length in seconds)")
    duration = _number(data["duration_s"], where, top["duration_s"][0], "duration_s", 0.0, MAX_DURATION_S, True)
    chunk_s = CHUNK_S_DEFAULT
    if "chunk_s" in top:
        chunk_s = _number(data["chunk_s"], where, top["chunk_s"][0], "chunk_s", 0.001, 10.0)
    description = str(data.get("description") or "")
    specs = param_specs()
    runtime = BearingSimulator.RUNTIME_PARAMS
    keyframes: list[Keyframe] = []
    if "keyframes" in top:
        kline, knode = top["keyframes"]
        items = data["keyframes"]
        if items is None:
            items = []
        if not isinstance(items, list) or not isinstance(knode, (yaml.SequenceNode, yaml.ScalarNode)):
            raise _fail(where, kline, f"keyframes: expected a list of mappings, found {describe_yaml(items)}")
        for item, inode in zip(items, knode.value if isinstance(knode, yaml.SequenceNode) else [], strict=True):
            line = inode.start_mark.line + 1
            if not isinstance(item, Mapping) or not isinstance(inode, yaml.MappingNode):
                raise _fail(where, line, f"keyframe: expected a mapping with t_s, found {describe_yaml(item)}")
            lines = _mapping_lines(inode, where)
            if "t_s" not in item:
                raise _fail(where, line, "t_s: missing (the keyframe's time in seconds)")
            t_s = _number(item["t_s"], where, lines["t_s"][0], "t_s", 0.0, duration)
            if keyframes and t_s <= keyframes[-1].t_s:
                raise _fail(
                    where,
                    lines["t_s"][0],
                    f"t_s: {t_s:g} s is not after the previous keyframe's {keyframes[-1].t_s:g} s "
                    f"(line {keyframes[-1].line}); keyframe times must increase",
                )
            ramp = str(item.get("ramp", "step"))
            if ramp not in _RAMPS:
                raise _fail(where, lines["ramp"][0], f"ramp: unknown value {show(ramp)}; allowed: {', '.join(_RAMPS)}")
            values: dict[str, Any] = {}
            flat = _flatten_with_lines(item, lines)
            for name, (value, vline) in flat.items():
                if name in ("t_s", "ramp"):
                    continue
                if name not in specs:
                    raise _fail(where, vline, f"{clip(name, 80)}: unknown parameter (bearing-sim params lists them)")
                if name not in runtime:
                    raise _fail(
                        where,
                        vline,
                        f"{name}: cannot change while running (set it in the configuration); a scenario can "
                        f"change {', '.join(n for n in specs if n in runtime)}",
                    )
                try:
                    checked = specs[name].check(value)
                except ConfigError as exc:
                    raise _fail(where, vline, str(exc)) from None
                if ramp == "linear" and (isinstance(checked, bool) or not isinstance(checked, (int, float))):
                    raise _fail(
                        where,
                        vline,
                        f"{name}: {show(checked)} cannot ramp (only numbers do); set it in a keyframe "
                        "without ramp: linear",
                    )
                values[name] = checked
            if not values:
                raise _fail(where, line, "keyframe: sets no parameter besides t_s")
            keyframes.append(Keyframe(t_s, values, ramp, line))
    growth = None
    if "defect_growth" in top:
        growth = _parse_growth(data["defect_growth"], top["defect_growth"], where, base, keyframes)
    scenario = Scenario(duration, tuple(keyframes), growth, base, chunk_s, where, description)
    _check_configurations(scenario, where)
    return scenario


def _flatten_with_lines(item: Mapping[str, Any], lines: Mapping[str, tuple[int, yaml.Node]]) -> dict:
    """A keyframe's values with flat names (``defect: {width_mm: 1}`` -> ``defect.width_mm``) and their lines."""
    out: dict[str, tuple[Any, int]] = {}
    specs = param_specs()

    def walk(value: Any, node: yaml.Node, name: str, line: int) -> None:
        if isinstance(value, Mapping) and name not in specs and isinstance(node, yaml.MappingNode):
            for key, (kline, knode) in _mapping_lines(node, "").items():
                walk(value[key] if key in value else None, knode, f"{name}.{key}", kline)
        else:
            out[name] = (value, line)

    for key, value in item.items():
        kline, knode = lines[str(key)]
        walk(value, knode, str(key), kline)
    return out


def _parse_growth(
    data: Any, entry: tuple[int, yaml.Node], where: str, base: SimConfig, keyframes: list[Keyframe]
) -> DefectGrowth:
    line, node = entry
    if not isinstance(data, Mapping) or not isinstance(node, yaml.MappingNode):
        raise _fail(where, line, f"defect_growth: expected a mapping (location, law, ...), found {describe_yaml(data)}")
    lines = _mapping_lines(node, where)
    values = dict(data)
    location = str(values.pop("location", "outer"))
    if location not in GROWTH_LOCATIONS:
        raise _fail(
            where,
            lines.get("location", (line, None))[0],
            f"defect_growth.location: unknown value {show(location)}; allowed: {', '.join(GROWTH_LOCATIONS)}",
        )
    parameter, enabled = GROWTH_LOCATIONS[location]
    specs = param_specs()
    loc_line = lines.get("location", (line, None))[0]
    if parameter not in specs or enabled not in specs:
        raise _fail(where, loc_line, f"defect_growth.location: {location}: this model has no {parameter}")
    if parameter not in BearingSimulator.RUNTIME_PARAMS:
        raise _fail(where, loc_line, f"defect_growth.location: {location}: {parameter} cannot change while running")
    if not base[enabled]:
        raise _fail(
            where,
            loc_line,
            f"defect_growth.location: {location}: {enabled} is false in the configuration; enable that defect "
            f"(e.g. --set {enabled}=true)",
        )
    override = "effects.defect_size.enabled"  # that effect's width replaces defect.width_mm in the model
    if parameter == "defect.width_mm" and override in specs and base[override]:
        raise _fail(
            where,
            loc_line,
            f"defect_growth.location: outer: {override} is true in the configuration, so its fixed width replaces "
            "defect.width_mm and the growth would change nothing; switch that effect off",
        )
    clock = str(values.pop("clock", "time"))
    if clock not in ("time", "cycles"):
        raise _fail(
            where, lines["clock"][0], f"defect_growth.clock: unknown value {show(clock)}; allowed: time, cycles"
        )
    tau_key = "tau_cycles" if clock == "cycles" else "tau_s"
    wrong = "tau_s" if clock == "cycles" else "tau_cycles"
    if wrong in values:
        raise _fail(
            where,
            lines[wrong][0],
            f"defect_growth.{wrong}: with clock: {clock} the law's constant is {tau_key} "
            f"({'over-rollings' if clock == 'cycles' else 'seconds'})",
        )
    if clock == "cycles":
        if "tau_cycles" not in values:
            raise _fail(where, line, "defect_growth.tau_cycles: missing (the law's constant in over-rollings)")
        values["tau_s"] = values.pop("tau_cycles")
        lines = {("tau_s" if k == "tau_cycles" else k): v for k, v in lines.items()}
    start_s = 0.0
    if "start_s" in values:
        start_s = _number(values.pop("start_s"), where, lines["start_s"][0], "defect_growth.start_s", 0.0, 1e12)
    try:
        law = GrowthLaw.from_mapping(values)
    except (ValueError, TypeError) as exc:
        text = str(exc).replace("; allowed: ", "; allowed: location, clock, start_s, tau_cycles, ")
        bad = next((k for k in values if f" {k}" in text), None)
        text = text.removeprefix("growth law: ")
        if clock == "cycles":
            text = text.replace("tau_s must be > 0 s", "tau_cycles must be > 0").replace("tau_s", "tau_cycles")
        raise _fail(where, lines[bad][0] if bad else line, f"defect_growth: {text}") from None
    for kf in keyframes:
        if parameter in kf.values:
            raise _fail(
                where,
                kf.line,
                f"{parameter}: set by defect_growth (line {line}) already; a keyframe cannot set it too",
            )
    ff = fault_frequencies(get_bearing(base["bearing"]), 1.0)  # per shaft revolution (proportional to speed)
    per_rev = {"outer": ff.bpfo, "inner": ff.bpfi, "ball": 2.0 * ff.bsf}[location]
    return DefectGrowth(location, parameter, law, start_s, line, clock, per_rev)


def _check_configurations(scenario: Scenario, where: str) -> None:
    """The complete configuration at every keyframe time, just before it (a ramp's end), and at the growth's
    start and largest width: valid and step-stable, else a :class:`ScenarioError` naming the keyframe's line."""
    checks: list[tuple[float, int, dict[str, Any]]] = [
        (0.0, scenario.keyframes[0].line if scenario.keyframes else 1, {})
    ]
    checks += [(kf.t_s, kf.line, {}) for kf in scenario.keyframes]
    growth = scenario.growth
    if growth is not None:
        # the largest width the law reaches, with the conditions at the scenario's end
        checks += [(scenario.duration_s, growth.line, {growth.parameter: growth.law.w_max_mm})]
    for t_s, line, extra in checks:
        values = {**scenario.values_at(t_s), **extra}
        try:
            config = scenario.base.replace(values)
            check_step_stability(config)
        except ConfigError as exc:
            raise _fail(where, line, f"at t = {t_s:g} s: {exc}") from None
