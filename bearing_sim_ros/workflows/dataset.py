"""Labelled datasets of simulated recordings (``bearing-sim dataset``): a design of conditions, one
simulation per record, HDF5 shards and a manifest.

A **spec** (YAML, :func:`load_spec`) describes the design:

.. code-block:: yaml

    name: example
    seed: 2026                 # design seed: the random design and every record's own seed
    records_per_shard: 8       # records per HDF5 shard file
    record: {duration_s: 0.5, sample_rate_hz: 20000}
    base: {solver.scheme: krogstad_rk4}      # fixed model parameters (bearing-sim params lists them)
    design:
      kind: grid               # grid: the cartesian product of the listed values (x repeats)
      repeats: 1
      parameters:
        fault: [none, outer_race]           # a defect kind of the model's schema, or none
        fault.width_mm: [0.1, 0.3]           # a field of the chosen kind's defect
        load_n: [23.0, 42.6]
        grease: [LGHP2, LGEV2]

or ``kind: random`` / ``kind: lhs`` (Latin hypercube, :class:`scipy.stats.qmc.LatinHypercube`) with
``records: N`` and per parameter ``{uniform: [low, high]}``, ``{log_uniform: [low, high]}`` or
``{choice: [a, b, ...]}`` (a plain list is a choice too, a scalar a fixed value).

Design variables are any parameter of the model's schema (:func:`~bearing_sim_ros.model.config.param_specs`:
load, speed, grease, temperature, defect size, ``effects.*``, ``noise_stddev``, ...) plus two of this module:
``fault`` (one of :func:`defect_kinds`, read off the schema: ``defect.enabled`` is the outer race, each
``defect.<kind>.enabled`` another kind, so defect kinds added to the model appear here without a change;
the short names ``outer``, ``inner``, ``ball`` are accepted too, labels are always the long ones)
and ``fault.<field>`` (the chosen kind's ``defect[.<kind>].<field>``, e.g. ``fault.width_mm``).

Every record is one task: its complete parameter set and its own ``seed``, derived from the design seed and
the record index only (:func:`record_seed`), so the data do not depend on the number of workers or the
order in which they finish. The whole spec, every record's configuration included, is validated before
anything runs; a problem is one :class:`DatasetSpecError` ``FILE:LINE: what is wrong``.

Output directory (:func:`build_dataset`)::

    DIR/dataset.json            format, spec, spec hash, sizes, units, shard list, complete: true/false
    DIR/manifest.csv            one row per record: record, shard, row, label, fault_width_mm, effects,
                                rms_m_s2, then every model parameter, seed included (written when complete)
    DIR/shards/shard-00000.h5   signals (n, n_samples) float32 m/s^2, record, seed, label, fault_width_mm,
                                effects, rms_m_s2, params/<name> (one dataset per parameter)

A shard is written under a temporary name and renamed once complete and flushed to disk, so an
interrupted run never leaves a partial shard under a final name; a new run in the same directory keeps the
finished shards and computes only the missing ones, and refuses a directory made from a different spec.
"""

from __future__ import annotations

import csv
import functools
import hashlib
import io
import itertools
import json
import math
import os
import re
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..analysis.faults import FAULT_KINDS
from ..model.config import ConfigError, ParamSpec, SimConfig, clip, param_specs, read_yaml_file, show
from ..model.effects import EFFECTS

__all__ = [
    "FORMAT_VERSION",
    "DatasetSpecError",
    "DatasetError",
    "Axis",
    "Record",
    "DatasetSpec",
    "DatasetResult",
    "defect_kinds",
    "record_seed",
    "load_spec",
    "parse_spec",
    "simulate_record",
    "check_out_dir",
    "build_dataset",
    "read_manifest",
    "shard_name",
]

#: Version of the directory layout written by :func:`build_dataset`.
FORMAT_VERSION = 1
#: Largest number of records one spec may describe.
MAX_RECORDS = 1_000_000
#: Longest record (s).
MAX_DURATION_S = 3600.0
#: Pseudo-parameter choosing the defect kind, and the prefix of its fields.
FAULT = "fault"
NO_FAULT = "none"
DISTRIBUTIONS = ("uniform", "log_uniform", "choice")
DESIGN_KINDS = ("grid", "random", "lhs")
TOP_KEYS = ("name", "seed", "records_per_shard", "record", "base", "design")
RECORD_KEYS = ("duration_s", "sample_rate_hz")
#: Parameters a spec may not set per record (one rate per dataset; seeds derived per record).
RESERVED = {
    "sample_rate_hz": "the sample rate is one for the whole dataset: set record.sample_rate_hz",
    "seed": "every record's seed is derived from the design seed (top-level seed) and its index",
}


class DatasetSpecError(ConfigError):
    """A bad dataset spec: ``FILE:LINE: what is wrong`` (one line)."""


class DatasetError(ConfigError):
    """A dataset that cannot be built or continued in the given directory (one line)."""


# ------------------------------------------------------------------------------------------ defect kinds
def _kind_label(sub: str) -> str:
    """Label of the defect kind with parameters ``defect.<sub>.*``: the analysis' decision name when there
    is one (``inner`` -> ``inner_race``, ``ball`` -> ``ball``), else ``sub``."""
    decisions = {k.decision for k in FAULT_KINDS}
    for candidate in (f"{sub}_race", sub):
        if candidate in decisions:
            return candidate
    return sub


def defect_kinds(specs: Mapping[str, ParamSpec] | None = None) -> dict[str, str]:
    """The defect kinds of the model's schema: label -> parameter prefix. ``defect.enabled`` is the outer
    race (``'outer_race' -> 'defect.'``); every ``defect.<kind>.enabled`` is another kind
    (``'inner_race' -> 'defect.inner.'``). Read off the schema, so kinds added to the model appear here."""
    specs = param_specs() if specs is None else specs
    kinds: dict[str, str] = {}
    if "defect.enabled" in specs:
        kinds["outer_race"] = "defect."
    for name, spec in specs.items():
        m = re.fullmatch(r"defect\.([a-z0-9_]+)\.enabled", name)
        if m and spec.type is bool:
            kinds[_kind_label(m.group(1))] = f"defect.{m.group(1)}."
    return kinds


def record_seed(design_seed: int, index: int) -> int:
    """The seed of record ``index`` (0-based) of a design with seed ``design_seed``: a function of the two
    only (numpy ``SeedSequence``), in [0, 2**31 - 1] as the model's ``seed`` parameter takes."""
    state = np.random.SeedSequence([int(design_seed), int(index)]).generate_state(1, dtype=np.uint32)
    return int(state[0]) & 0x7FFFFFFF


# ------------------------------------------------------------------------------------------ YAML line numbers
def _line_index(text: str) -> dict[tuple, int]:
    """1-based line of every node of a YAML document by its path (mapping keys as str, list indices as int);
    a mapping key's own line under ``path + ('<key>',)``."""
    lines: dict[tuple, int] = {}
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError:
        return lines
    stack: list[tuple[yaml.Node, tuple]] = [(root, ())] if root is not None else []
    seen: set[int] = set()
    while stack:
        node, path = stack.pop()
        lines.setdefault(path, node.start_mark.line + 1)
        if id(node) in seen:  # an alias: its children already indexed where it was defined
            continue
        seen.add(id(node))
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                k = str(key.value) if isinstance(key, yaml.ScalarNode) else "?"
                lines.setdefault(path + (k, "<key>"), key.start_mark.line + 1)
                stack.append((value, path + (k,)))
        elif isinstance(node, yaml.SequenceNode):
            for i, value in enumerate(node.value):
                stack.append((value, path + (i,)))
    return lines


class _Where:
    """Makes ``FILE:LINE: message`` errors from paths into the spec."""

    def __init__(self, name: str, lines: Mapping[tuple, int]):
        self.name = name
        self.lines = lines

    def line(self, path: Sequence) -> int | None:
        path = tuple(path)
        while path:
            for key in (path + ("<key>",), path):
                if key in self.lines:
                    return self.lines[key]
            path = path[:-1]
        return self.lines.get(())

    def error(self, path: Sequence, message: str) -> DatasetSpecError:
        line = self.line(path)
        where = f"{self.name}:{line}" if line is not None else self.name
        parts = [str(p) for p in path if not isinstance(p, int)]
        suffixes = [".".join(parts[i:]) for i in range(len(parts))]
        named = any(message.startswith(s) for s in suffixes) or any(message.startswith(p + ":") for p in parts)
        prefix = "" if not parts or named else f"{'.'.join(parts)}: "
        return DatasetSpecError(f"{where}: {prefix}{clip(message, 400)}")


# ------------------------------------------------------------------------------------------ spec objects
@dataclass(frozen=True)
class Axis:
    """One design variable: a parameter name (of the schema, ``fault`` or ``fault.<field>``) and how its
    values are given: ``dist`` is ``values`` (grid list), ``choice``, ``uniform`` or ``log_uniform``
    (``low``/``high`` in the parameter's unit)."""

    name: str
    dist: str
    values: tuple = ()
    low: float = math.nan
    high: float = math.nan
    integer: bool = False

    def from_unit(self, u: float) -> Any:
        """The value at ``u`` in [0, 1) of this variable's distribution (random and LHS designs)."""
        if self.dist in ("choice", "values"):
            return self.values[min(int(u * len(self.values)), len(self.values) - 1)]
        if self.dist == "uniform":
            x = self.low + u * (self.high - self.low)
        else:
            x = math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        return int(round(x)) if self.integer else float(x)


@dataclass(frozen=True)
class Record:
    """One record of a dataset: index, seed, the complete model configuration and its label.

    label : the enabled defect kinds joined by ``+`` (``none`` without a defect);
    fault_width_mm : width of the first enabled kind's defect (mm; 0 without a defect);
    effects : the enabled optional effects joined by ``+`` (``none``); design : the design variables' values."""

    index: int
    seed: int
    params: dict[str, Any]
    label: str
    fault_width_mm: float
    effects: str
    design: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class DatasetSpec:
    """A validated dataset spec with its records (see the module docstring)."""

    source: str
    name: str
    seed: int
    duration_s: float
    sample_rate_hz: float
    records_per_shard: int
    kind: str
    axes: tuple[Axis, ...]
    records: tuple[Record, ...]
    raw: dict[str, Any]

    @property
    def n_samples(self) -> int:
        """Samples per record."""
        return int(round(self.duration_s * self.sample_rate_hz))

    @property
    def n_shards(self) -> int:
        return -(-len(self.records) // self.records_per_shard)

    def shard_records(self, shard: int) -> tuple[Record, ...]:
        """The records of shard ``shard`` (0-based), in row order."""
        return self.records[shard * self.records_per_shard : (shard + 1) * self.records_per_shard]

    @functools.cached_property
    def spec_hash(self) -> str:
        """SHA-256 of everything that decides the data (sizes, every record's seed and parameters)."""
        h = hashlib.sha256()
        head = {
            "format_version": FORMAT_VERSION,
            "duration_s": self.duration_s,
            "sample_rate_hz": self.sample_rate_hz,
            "n_samples": self.n_samples,
            "records_per_shard": self.records_per_shard,
        }
        h.update(json.dumps(head, sort_keys=True).encode())
        for r in self.records:
            h.update(json.dumps([r.index, r.seed, r.params], sort_keys=True, default=str).encode())
        return h.hexdigest()

    @property
    def simulated_s(self) -> float:
        """Total simulated time of the dataset (s)."""
        return len(self.records) * self.n_samples / self.sample_rate_hz


# ------------------------------------------------------------------------------------------ parsing
def load_spec(path: str | os.PathLike) -> DatasetSpec:
    """Read and validate a dataset spec file; raises :class:`DatasetSpecError` (``FILE:LINE: ...``)."""
    name = clip(os.fspath(path), 160)
    data = read_yaml_file(path, "SPEC")  # size, encoding, alias bombs, YAML syntax: one line each
    with open(path, encoding="utf-8-sig") as fh:
        text = fh.read()
    return parse_spec(data, name, _line_index(text))


def parse_spec(data: Any, source: str = "<spec>", lines: Mapping[tuple, int] | None = None) -> DatasetSpec:
    """Validate a spec given as parsed YAML (``lines``: node lines from :func:`_line_index`) and build all
    its records; raises :class:`DatasetSpecError` at the first problem."""
    w = _Where(source, lines or {})
    if not isinstance(data, Mapping):
        raise w.error((), "expected a mapping at the top level (name, seed, records_per_shard, record, base, design)")
    for key in data:
        if str(key) not in TOP_KEYS:
            raise w.error((str(key),), f"unknown key{_suggest(str(key), TOP_KEYS)}; allowed: {', '.join(TOP_KEYS)}")
    for key in ("record", "design"):
        if key not in data:
            raise w.error((), f"missing {key!r}")
    name = str(data.get("name", Path(source).stem))
    seed = _integer(w, ("seed",), data.get("seed", 0), 0, 2**32 - 1)
    per_shard = _integer(w, ("records_per_shard",), data.get("records_per_shard", 16), 1, 100_000)
    rec = data["record"]
    if not isinstance(rec, Mapping):
        raise w.error(("record",), "expected a mapping with duration_s and sample_rate_hz")
    for key in rec:
        if str(key) not in RECORD_KEYS:
            raise w.error(("record", str(key)), f"unknown key{_suggest(str(key), RECORD_KEYS)}")
    if "duration_s" not in rec:
        raise w.error(("record",), "missing duration_s (seconds per record)")
    duration = _number(w, ("record", "duration_s"), rec["duration_s"], 0.0, MAX_DURATION_S, low_open=True, unit="s")
    specs = param_specs()
    try:
        fs = float(specs["sample_rate_hz"].check(rec.get("sample_rate_hz", specs["sample_rate_hz"].default)))
    except ConfigError as exc:
        raise w.error(("record", "sample_rate_hz"), str(exc).removeprefix("sample_rate_hz: ")) from None
    if int(round(duration * fs)) < 2:
        raise w.error(("record", "duration_s"), f"{duration:g} s at {fs:g} Hz is fewer than 2 samples")

    kinds = defect_kinds(specs)
    base_raw = data.get("base") or {}
    if not isinstance(base_raw, Mapping):
        raise w.error(("base",), "expected a mapping of model parameters")
    base_flat = _flat(w, base_raw, ("base",), kinds)
    base = {n: _fixed_value(w, p, n, v, kinds) for n, (v, p) in base_flat.items()}

    design = data["design"]
    if not isinstance(design, Mapping):
        raise w.error(("design",), "expected a mapping with kind and parameters")
    kind = str(design.get("kind", "grid"))
    if kind not in DESIGN_KINDS:
        raise w.error(("design", "kind"), f"unknown design kind {show(kind)}; allowed: {', '.join(DESIGN_KINDS)}")
    allowed = ("kind", "parameters", "repeats") if kind == "grid" else ("kind", "parameters", "records")
    for key in design:
        if str(key) not in allowed:
            raise w.error(("design", str(key)), f"not a key of a {kind} design; allowed: {', '.join(allowed)}")
    params_raw = design.get("parameters") or {}
    if not isinstance(params_raw, Mapping):
        raise w.error(("design", "parameters"), "expected a mapping of parameter names")
    axes: list[Axis] = []
    fixed: dict[str, Any] = {}
    paths: dict[str, tuple] = {}
    for n, (value, path) in _flat(w, params_raw, ("design", "parameters"), kinds).items():
        if n in base:
            raise w.error(path, f"{n} is set in base as well; give it in one place")
        paths[n] = path
        axis_or_value = _design_value(w, path, n, value, kind, kinds)
        if isinstance(axis_or_value, Axis):
            axes.append(axis_or_value)
        else:
            fixed[n] = axis_or_value
    for n, (_, path) in base_flat.items():
        paths[n] = path
    _check_fault_fields(w, {**base, **fixed}, axes, paths, kinds)

    if kind == "grid":
        repeats = _integer(w, ("design", "repeats"), design.get("repeats", 1), 1, MAX_RECORDS)
        n_records = repeats * math.prod(len(a.values) for a in axes)
        if n_records > MAX_RECORDS:
            raise w.error(("design",), f"the grid has {n_records} records; at most {MAX_RECORDS}")
        points = [dict(zip([a.name for a in axes], combo, strict=True)) for combo in _product(axes)]
        designs = [p for p in points for _ in range(repeats)]
    else:
        if "records" not in design:
            raise w.error(("design",), f"a {kind} design needs records: N (the number of records)")
        n_records = _integer(w, ("design", "records"), design["records"], 1, MAX_RECORDS)
        designs = _sample(axes, n_records, seed, kind)

    cache: dict[tuple, str | None] = {}
    records = tuple(
        _make_record(w, i, seed, base, fixed, d, fs, paths, kinds, axes, cache) for i, d in enumerate(designs)
    )
    raw = json.loads(json.dumps(data, default=str))
    return DatasetSpec(source, name, seed, duration, fs, per_shard, kind, tuple(axes), records, raw)


def _suggest(name: str, options: Iterable[str]) -> str:
    import difflib

    close = difflib.get_close_matches(name, list(options), n=3)
    return f" (did you mean {', '.join(close)}?)" if close else ""


def _integer(w: _Where, path: tuple, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value):
        raise w.error(path, f"expected an integer in [{low}, {high}], got {show(value)}")
    if not low <= int(value) <= high:
        raise w.error(path, f"{int(value)} is out of range; allowed [{low}, {high}]")
    return int(value)


def _number(
    w: _Where, path: tuple, value: Any, low: float, high: float, low_open: bool = False, unit: str = ""
) -> float:
    u = f" {unit}" if unit else ""
    allowed = f"{'(' if low_open else '['}{low:g}, {high:g}]{u}"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise w.error(path, f"expected a number, got {show(value)}; allowed {allowed}")
    if (value <= low if low_open else value < low) or value > high:
        raise w.error(path, f"{value:g} is out of range; allowed {allowed}")
    return float(value)


def _known(name: str, kinds: Mapping[str, str]) -> bool:
    return name in param_specs() or name == FAULT or _fault_field(name) is not None


def _fault_field(name: str) -> str | None:
    return name[len(FAULT) + 1 :] if name.startswith(FAULT + ".") and len(name) > len(FAULT) + 1 else None


def _flat(w: _Where, data: Mapping, path: tuple, kinds: Mapping[str, str]) -> dict[str, tuple[Any, tuple]]:
    """Flatten nested parameter names (as the model's config files allow) to ``{name: (value, path)}``;
    an unknown name is an error at its line."""
    out: dict[str, tuple[Any, tuple]] = {}

    def walk(node: Mapping, prefix: str, p: tuple) -> None:
        for key, value in node.items():
            n = f"{prefix}{key}"
            here = p + (str(key),)
            if isinstance(value, Mapping) and not set(map(str, value)) & set(DISTRIBUTIONS):
                if not value:
                    raise w.error(here, f"{clip(n, 80)}: an empty mapping; expected a value, a list or a distribution")
                walk(value, n + ".", here)  # a group of nested names (no model parameter takes a mapping)
            elif _known(n, kinds):
                if n in RESERVED:
                    raise w.error(here, f"{n} cannot be set here: {RESERVED[n]}")
                out[n] = (value, here)
            else:
                names = list(param_specs()) + [FAULT]
                raise w.error(here, f"{clip(n, 80)}: unknown parameter{_suggest(n, names)} (bearing-sim params)")

    walk(data, "", path)
    return out


def _check_param(w: _Where, path: tuple, name: str, value: Any, kinds: Mapping[str, str]) -> Any:
    """One value of parameter ``name`` checked (``fault``: a kind or none; ``fault.<field>``: checked
    later against the chosen kinds' own parameters)."""
    if name == FAULT:
        text = str(value)
        aliases = {_alias(prefix): label for label, prefix in kinds.items()}  # outer, inner, ball
        text = aliases.get(text, text)
        allowed = [NO_FAULT, *kinds]
        if text not in allowed:
            raise w.error(
                path,
                f"fault: unknown defect kind {show(value)}; allowed: {', '.join(allowed)} "
                f"(or {', '.join(a for a in aliases if a not in allowed)})",
            )
        return text
    if _fault_field(name) is not None:
        return value
    if name == "damping_ns_per_m" and value is None:
        value = 0.0
    try:
        return param_specs()[name].check(value)
    except ConfigError as exc:
        raise w.error(path, str(exc)) from None


def _alias(prefix: str) -> str:
    """Short name of a defect kind from its parameter prefix: ``defect.`` -> ``outer``, ``defect.inner.`` ->
    ``inner`` (the names the discrepancy workflow's ``fault`` condition takes)."""
    parts = prefix.strip(".").split(".")
    return "outer" if len(parts) == 1 else parts[-1]


def _fixed_value(w: _Where, path: tuple, name: str, value: Any, kinds: Mapping[str, str]) -> Any:
    if isinstance(value, (list, Mapping)):
        raise w.error(path, f"base holds fixed values; give the values of {name} under design.parameters")
    return _check_param(w, path, name, value, kinds)


def _design_value(w: _Where, path: tuple, name: str, value: Any, kind: str, kinds: Mapping[str, str]) -> Axis | Any:
    """An :class:`Axis` for a varied parameter, or the checked value of a fixed one."""
    spec = param_specs().get(name)
    numeric = spec is not None and spec.type in (int, float)
    if isinstance(value, list):
        if not value:
            raise w.error(path, "an empty list of values")
        vals = tuple(_check_param(w, path + (i,), name, v, kinds) for i, v in enumerate(value))
        return Axis(name, "values" if kind == "grid" else "choice", vals)
    if isinstance(value, Mapping):
        keys = [str(k) for k in value]
        if len(keys) != 1 or keys[0] not in DISTRIBUTIONS:
            raise w.error(path, f"a distribution is one of {{{'|'.join(DISTRIBUTIONS)}: [...]}}, got keys {keys}")
        dist = keys[0]
        args = value[next(iter(value))]
        here = path + (dist,)
        if kind == "grid":
            raise w.error(here, "a grid design takes lists of values; distributions need kind: random or lhs")
        if not isinstance(args, list) or not args:
            raise w.error(here, f"{dist} takes a list ({'[low, high]' if dist != 'choice' else '[a, b, ...]'})")
        if dist == "choice":
            vals = tuple(_check_param(w, here + (i,), name, v, kinds) for i, v in enumerate(args))
            return Axis(name, "choice", vals)
        if not numeric and _fault_field(name) is None:
            raise w.error(
                here, f"{dist} needs a numeric parameter; {name} takes {spec.type.__name__ if spec else 'a name'}"
            )
        if len(args) != 2:
            raise w.error(here, f"{dist} takes [low, high], got {len(args)} values")
        low, high = (_check_param(w, here + (i,), name, v, kinds) for i, v in enumerate(args))
        for i, v in enumerate((low, high)):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise w.error(here + (i,), f"{dist}: expected a number, got {show(v)}")
        if not low < high:
            raise w.error(here, f"{dist}: low {low:g} is not below high {high:g}")
        if dist == "log_uniform" and low <= 0:
            raise w.error(here, f"log_uniform needs low > 0, got {low:g}")
        return Axis(name, dist, (), float(low), float(high), integer=spec is not None and spec.type is int)
    return _check_param(w, path, name, value, kinds)


def _check_fault_fields(
    w: _Where, fixed: Mapping[str, Any], axes: Sequence[Axis], paths: Mapping[str, tuple], kinds: Mapping[str, str]
) -> None:
    """``fault`` and the defect enable flags are not set together; every ``fault.<field>`` exists for each
    defect kind the design can choose."""
    names = set(fixed) | {a.name for a in axes}
    if FAULT not in names:
        for n in names:
            if _fault_field(n) is not None:
                raise w.error(paths[n], f"{n} needs fault (the defect kind it applies to) in base or the design")
        return
    for n in names:
        if n in {prefix + "enabled" for prefix in kinds.values()}:
            raise w.error(paths[n], f"{n} and fault both choose the defect; give one of them")
    choices = [fixed[FAULT]] if FAULT in fixed else next(a for a in axes if a.name == FAULT).values
    for n in sorted(names):
        sub = _fault_field(n)
        if sub is None:
            continue
        for kind in choices:
            if kind == NO_FAULT:
                continue
            target = kinds[kind] + sub
            if target not in param_specs():
                raise w.error(paths[n], f"{n}: the {kind} defect has no parameter {target}")
            if n in fixed:
                _check_param(w, paths[n], target, fixed[n], kinds)
            else:
                axis = next(a for a in axes if a.name == n)
                for i, v in enumerate(axis.values):
                    _check_param(w, paths[n] + (i,), target, v, kinds)
                if axis.dist in ("uniform", "log_uniform"):
                    for i, v in enumerate((axis.low, axis.high)):
                        _check_param(w, paths[n] + (axis.dist, i), target, v, kinds)


def _product(axes: Sequence[Axis]) -> Iterator[tuple]:
    return itertools.product(*(a.values for a in axes))


def _sample(axes: Sequence[Axis], n: int, seed: int, kind: str) -> list[dict[str, Any]]:
    """``n`` points of a random or Latin-hypercube design over ``axes`` (seeded by the design seed)."""
    if not axes:
        return [{} for _ in range(n)]
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x44A7A5E7]))
    if kind == "lhs":
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(axes), rng=rng).random(n)
    else:
        u = rng.random((n, len(axes)))
    return [{a.name: a.from_unit(float(u[i, j])) for j, a in enumerate(axes)} for i in range(n)]


def _apply(
    base: Mapping[str, Any], fixed: Mapping[str, Any], point: Mapping[str, Any], kinds: Mapping[str, str]
) -> dict[str, Any]:
    """Model parameters of one design point: schema parameters as given, then ``fault`` (all kinds off but
    the chosen one), then ``fault.<field>`` on the chosen kind."""
    given = {**base, **fixed, **point}
    values = {n: v for n, v in given.items() if n in param_specs()}
    chosen = given.get(FAULT)
    if chosen is not None:
        for prefix in kinds.values():
            values[prefix + "enabled"] = False
        if chosen != NO_FAULT:
            values[kinds[chosen] + "enabled"] = True
            for n, v in given.items():
                sub = _fault_field(n)
                if sub is not None:
                    values[kinds[chosen] + sub] = param_specs()[kinds[chosen] + sub].check(v)
    return values


def _make_record(
    w: _Where,
    index: int,
    seed: int,
    base: Mapping[str, Any],
    fixed: Mapping[str, Any],
    point: Mapping[str, Any],
    fs: float,
    paths: Mapping[str, tuple],
    kinds: Mapping[str, str],
    axes: Sequence[Axis],
    stability_cache: dict[tuple, str | None],
) -> Record:
    values = _apply(base, fixed, point, kinds)
    values["sample_rate_hz"] = fs
    values["seed"] = record_seed(seed, index)
    where = paths[axes[0].name] if axes else (("design",) if not base else ("base",))
    shown = ", ".join(f"{k}={_fmt(v)}" for k, v in point.items())
    try:
        config = SimConfig(values)
        _check_step(config, stability_cache)
    except ConfigError as exc:
        raise w.error(where[:2], f"record {index}{f' ({shown})' if shown else ''}: {exc}") from None
    params = config.to_dict()
    enabled = [k for k, prefix in kinds.items() if params.get(prefix + "enabled")]
    width = float(params.get(kinds[enabled[0]] + "width_mm", 0.0)) if enabled else 0.0
    effects = [e.name for e in EFFECTS if params.get(f"effects.{e.name}.enabled")]
    return Record(
        index,
        int(params["seed"]),
        params,
        "+".join(enabled) or NO_FAULT,
        width,
        "+".join(effects) or "none",
        dict(point),
    )


def _check_step(config: SimConfig, cache: dict[tuple, str | None]) -> None:
    """The simulator's step-stability check of ``config`` (:func:`~bearing_sim_ros.model.simulator.
    check_step_stability`), its outcome reused for records alike in what the check reads (the scheme, the
    step in use, the derived ball mass, ball damping, series contact stiffness and radial load, the sensor
    resonance): the exponential schemes' check costs tens of ms per call."""
    from ..model.simulator import StepTooLarge, check_step_stability, derive, step_in_use

    d = derive(config)
    fields = ("ball_mass", "ball_damping", "k_series", "radial_load")
    key = (
        config["solver.scheme"],
        step_in_use(config),
        config["effects.housing_resonance.enabled"],
        config["effects.housing_resonance.natural_frequency_hz"],
        *(getattr(d, f, None) for f in fields),
    )
    if any(getattr(d, f, None) is None for f in fields):  # the derived model changed shape: no reuse
        check_step_stability(config, d)
        return
    if key not in cache:
        try:
            check_step_stability(config, d)
            cache[key] = None
        except StepTooLarge as exc:
            cache[key] = str(exc)
    if cache[key] is not None:
        check_step_stability(config, d)  # raises, with this record's own values in the message
        raise ConfigError(str(cache[key]))


def _fmt(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


# ------------------------------------------------------------------------------------------ one record
def simulate_record(task: tuple[int, dict[str, Any], int]) -> tuple[np.ndarray | None, float | str]:
    """The worker's function: simulate one record ``(index, params, n_samples)``; returns the housing
    acceleration as float32 (m/s^2) and its RMS (m/s^2, of the float64 signal), or ``(None, message)`` if
    the integration diverged. Depends on the task alone (its seed is in ``params``)."""
    from ..model.simulator import BearingSimulator, SimulationDiverged

    _, params, n_samples = task
    try:
        accel = BearingSimulator(SimConfig(params)).advance(n_samples)
    except SimulationDiverged as exc:
        return None, str(exc)
    return accel.astype(np.float32), float(np.sqrt(np.mean(accel**2)))


# ------------------------------------------------------------------------------------------ output directory
def _h5py() -> Any:
    """h5py, imported when first needed (the workers never need it)."""
    import h5py

    return h5py


def shard_name(shard: int) -> str:
    """Relative path of shard ``shard`` in a dataset directory."""
    return f"shards/shard-{shard:05d}.h5"


def _part_name(shard: int) -> str:
    return f"shards/.shard-{shard:05d}.h5.part"


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.part")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _metadata(spec: DatasetSpec, complete: bool, timings: Mapping[str, float] | None = None) -> dict[str, Any]:
    specs = param_specs()
    return {
        "format": "bearing-sim dataset",
        "format_version": FORMAT_VERSION,
        "name": spec.name,
        "spec_file": spec.source,
        "spec_hash": spec.spec_hash,
        "spec": spec.raw,
        "design_kind": spec.kind,
        "design_variables": [a.name for a in spec.axes],
        "n_records": len(spec.records),
        "records_per_shard": spec.records_per_shard,
        "n_shards": spec.n_shards,
        "shards": [shard_name(k) for k in range(spec.n_shards)],
        "sample_rate_hz": spec.sample_rate_hz,
        "duration_s": spec.duration_s,
        "n_samples": spec.n_samples,
        "signal": "housing vertical acceleration, m/s^2, float32",
        "fault_kinds": [NO_FAULT, *defect_kinds()],
        "units": {n: s.unit for n, s in specs.items() if s.unit},
        "complete": complete,
        **({"timings_s": dict(timings)} if timings else {}),
    }


def check_out_dir(spec: DatasetSpec, out: str | os.PathLike) -> tuple[list[int], list[int]]:
    """Check that ``out`` can take ``spec``'s dataset: new, empty, or a directory of the same spec (any
    other content is refused with one :class:`DatasetError`). Returns (finished shards, missing shards);
    finished ones are those under their final name holding this spec's hash and row count."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise DatasetError(f"--out {clip(str(out), 160)}: is a file, expected a directory")
    if not out.exists():
        return [], list(range(spec.n_shards))
    meta_path = out / "dataset.json"
    if not meta_path.exists():
        others = [p.name for p in out.iterdir() if p.name not in (".lock", "shards")]
        if others or any((out / "shards").glob("shard-*.h5")):
            raise DatasetError(
                f"--out {clip(str(out), 160)}: not empty and not a dataset directory (no dataset.json); "
                "give a new or empty directory"
            )
        return [], list(range(spec.n_shards))
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, ValueError) as exc:
        raise DatasetError(f"{clip(str(meta_path), 160)}: unreadable ({clip(str(exc), 100)})") from None
    if meta.get("spec_hash") != spec.spec_hash:
        raise DatasetError(
            f"--out {clip(str(out), 160)}: holds a dataset of a different spec ({meta.get('spec_file', '?')}, "
            f"{meta.get('n_records', '?')} records); refusing to mix them: give another --out"
        )
    done: list[int] = []
    missing: list[int] = []
    for k in range(spec.n_shards):
        (done if _shard_ok(out / shard_name(k), spec, k) else missing).append(k)
    return done, missing


def _shard_ok(path: Path, spec: DatasetSpec, shard: int) -> bool:
    if not path.is_file():
        return False
    h5py = _h5py()

    try:
        with h5py.File(path, "r") as f:
            n = len(spec.shard_records(shard))
            return bool(
                f.attrs.get("spec_hash") == spec.spec_hash
                and f["signals"].shape == (n, spec.n_samples)
                and int(f["record"][0]) == shard * spec.records_per_shard
            )
    except (OSError, KeyError, ValueError):
        return False


def _write_shard(out: Path, spec: DatasetSpec, shard: int, results: Mapping[int, tuple[np.ndarray, float]]) -> None:
    """Write shard ``shard`` under a temporary name, flush it to disk, rename it to its final name."""
    h5py = _h5py()

    records = spec.shard_records(shard)
    part = out / _part_name(shard)
    final = out / shard_name(shard)
    specs = param_specs()
    text = h5py.string_dtype()
    with h5py.File(part, "w") as f:
        f.attrs.update(
            {
                "format_version": FORMAT_VERSION,
                "dataset": spec.name,
                "spec_hash": spec.spec_hash,
                "shard": shard,
                "first_record": records[0].index,
                "sample_rate_hz": spec.sample_rate_hz,
                "duration_s": spec.duration_s,
                "units": "m/s^2",
            }
        )
        sig = f.create_dataset("signals", (len(records), spec.n_samples), dtype="float32", chunks=(1, spec.n_samples))
        for row, r in enumerate(records):
            sig[row] = results[r.index][0]
        sig.attrs["units"] = "m/s^2"
        f["record"] = np.array([r.index for r in records], dtype=np.int64)
        f["seed"] = np.array([r.seed for r in records], dtype=np.int64)
        f.create_dataset("label", data=[r.label for r in records], dtype=text)
        f["fault_width_mm"] = np.array([r.fault_width_mm for r in records])
        f.create_dataset("effects", data=[r.effects for r in records], dtype=text)
        f["rms_m_s2"] = np.array([results[r.index][1] for r in records])
        group = f.create_group("params")
        for name, s in specs.items():
            column = [r.params[name] for r in records]
            if s.type is str:
                ds = group.create_dataset(name, data=column, dtype=text)
            else:
                ds = group.create_dataset(
                    name, data=np.array(column, dtype={bool: bool, int: np.int64}.get(s.type, float))
                )
            if s.unit:
                ds.attrs["units"] = s.unit
        f.flush()
    with open(part, "rb") as fh:
        os.fsync(fh.fileno())
    os.replace(part, final)
    _fsync_dir(final.parent)


def _write_manifest(out: Path, spec: DatasetSpec) -> None:
    """manifest.csv from the shards: every record once, with its shard, row, label and parameters."""
    h5py = _h5py()

    names = list(param_specs())
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(["record", "shard", "row", "label", "fault_width_mm", "effects", "rms_m_s2", *names])
    for k in range(spec.n_shards):
        with h5py.File(out / shard_name(k), "r") as f:
            rms = f["rms_m_s2"][:]
        for row, r in enumerate(spec.shard_records(k)):
            writer.writerow(
                [
                    r.index,
                    shard_name(k),
                    row,
                    r.label,
                    repr(r.fault_width_mm),
                    r.effects,
                    repr(float(rms[row])),
                    *(_csv_value(r.params[n]) for n in names),
                ]
            )
    _write_atomic(out / "manifest.csv", buf.getvalue().encode())


def _csv_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return repr(v) if isinstance(v, float) else str(v)


def read_manifest(out: str | os.PathLike) -> list[dict[str, Any]]:
    """The rows of ``DIR/manifest.csv`` with parameters converted to their schema types."""
    specs = param_specs()
    conv: dict[str, Callable[[str], Any]] = {
        "record": int,
        "row": int,
        "fault_width_mm": float,
        "rms_m_s2": float,
    }
    for n, s in specs.items():
        conv[n] = (lambda t: t == "true") if s.type is bool else s.type
    with open(Path(out) / "manifest.csv", newline="") as fh:
        return [{k: conv.get(k, str)(v) for k, v in row.items()} for row in csv.DictReader(fh)]


# ------------------------------------------------------------------------------------------ building
@dataclass(frozen=True)
class DatasetResult:
    """What :func:`build_dataset` did: shards kept from an earlier run and computed now, records simulated,
    simulated seconds, wall and CPU (this process) time (s)."""

    out: Path
    shards_kept: int
    shards_written: int
    records_simulated: int
    simulated_s: float
    wall_s: float
    cpu_s: float

    @property
    def throughput(self) -> float:
        """Simulated seconds per wall second of this run."""
        return self.simulated_s / self.wall_s if self.wall_s > 0 else math.inf


def build_dataset(
    spec: DatasetSpec,
    out: str | os.PathLike,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    executor: Any = None,
    progress: bool = True,
    log: Callable[[str], None] | None = print,
) -> DatasetResult:
    """Build (or continue) ``spec``'s dataset in directory ``out``: shards already finished there are kept,
    the missing ones simulated on ``executor`` (or a :func:`~bearing_sim_ros.batch.executor.make_executor`
    of ``workers`` / ``scheduler``), each written atomically as soon as its records are in, then the
    manifest. ``log`` receives one-line messages (resume, summary)."""
    import fcntl

    from tqdm import tqdm

    say = log or (lambda _msg: None)
    out = Path(out)
    _, missing = check_out_dir(spec, out)  # refuse a wrong directory before starting any worker
    wall0, cpu0 = time.perf_counter(), time.process_time()
    own = executor is None
    if executor is None and missing:
        from ..batch.executor import make_executor

        schemes = tuple(sorted({str(r.params["solver.scheme"]) for r in spec.records}))
        executor = make_executor(workers=workers, scheduler=scheduler, warm_schemes=schemes)
    lock = None
    try:
        (out / "shards").mkdir(parents=True, exist_ok=True)
        lock = open(out / ".lock", "w")  # noqa: SIM115 - held for the whole run
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise DatasetError(f"--out {clip(str(out), 160)}: another bearing-sim dataset is writing there") from None
        done, missing = check_out_dir(spec, out)  # again, under the lock
        for stale in (out / "shards").glob(".shard-*.h5.part"):
            stale.unlink()  # a shard an interrupted run did not finish
        if missing or not (out / "manifest.csv").exists():
            _write_atomic(out / "dataset.json", json.dumps(_metadata(spec, False), indent=1).encode())
        if done:
            say(
                f"resuming {out}: {len(done)} of {spec.n_shards} shards already complete, kept; "
                f"computing the other {len(missing)}"
            )
        records = [r for k in missing for r in spec.shard_records(k)]
        n = spec.n_samples
        tasks = [(r.index, r.params, n) for r in records]
        pending: dict[int, dict[int, tuple[np.ndarray, float]]] = {}
        written = 0
        if tasks:
            if executor is None:  # shards went missing since the first look (removed by hand)
                raise DatasetError(f"--out {clip(str(out), 160)}: changed while starting; run again")
            with tqdm(
                total=len(spec.records),
                initial=len(spec.records) - len(records),
                unit="record",
                desc="dataset",
                disable=not progress,
            ) as bar:
                for i, (signal, rms) in executor.as_completed(simulate_record, tasks, progress=False):
                    r = records[i]
                    if signal is None:
                        raise DatasetError(
                            f"record {r.index} ({', '.join(f'{k}={_fmt(v)}' for k, v in r.design.items())}): "
                            f"{rms}; {written + len(done)} complete shards kept"
                        )
                    shard = r.index // spec.records_per_shard
                    pending.setdefault(shard, {})[r.index] = (signal, float(rms))
                    bar.update(1)
                    if len(pending[shard]) == len(spec.shard_records(shard)):
                        _write_shard(out, spec, shard, pending.pop(shard))
                        written += 1
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        _write_manifest(out, spec)
        simulated = len(records) * n / spec.sample_rate_hz
        timings = {"wall_s": wall, "cpu_s_main_process": cpu, "simulated_s": simulated}
        _write_atomic(out / "dataset.json", json.dumps(_metadata(spec, True, timings), indent=1).encode())
        result = DatasetResult(out, len(done), written, len(records), simulated, wall, cpu)
        if records:
            say(
                f"wrote {out}: {len(spec.records)} records in {spec.n_shards} shards "
                f"({written} now, {len(done)} kept); {simulated:.3g} s simulated in {wall:.1f} s wall "
                f"({result.throughput:.2f} simulated s per wall s)"
            )
        else:
            say(f"{out}: already complete ({len(spec.records)} records in {spec.n_shards} shards); nothing to do")
        return result
    finally:
        if lock is not None:
            lock.close()
        close = getattr(executor, "close", None)
        if own and close is not None:
            close()
