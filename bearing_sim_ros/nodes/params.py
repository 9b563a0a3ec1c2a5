"""ROS parameters generated from the one parameter schema (:func:`bearing_sim_ros.model.config.param_specs`).

Every :class:`~bearing_sim_ros.model.config.ParamSpec` becomes a ROS parameter of the same dotted name with a
``ParameterDescriptor``: type from the spec, description with unit and allowed values, a
``FloatingPointRange`` / ``IntegerRange`` when both bounds exist, and -- for parameters that cannot change
while running -- a note that a restart is needed. Such parameters are not declared ``read_only`` (that would
only give rclpy's generic "read-only" reason); the set-parameters callback refuses them with a reason saying
how to restart. Node-only parameters use the same :class:`ParamSpec` type.

Semantics, as a ROS user expects them (:func:`declare`, :func:`coercer`, :func:`validator`):

* a whole number is accepted for a double parameter (``-p speed_rpm:=1500``, ``ros2 param set ... load_n 23``)
  and a number for a string one (``-p bearing:=6205``), at start-up and at run time; ``ros2 param get`` then
  shows the declared type (1500.0, "6205");
* a bad value at start-up raises :class:`ConfigError` naming the parameter and its range, which
  :func:`bearing_sim_ros.nodes.run_node` prints as one line (exit code 2), for every node that declares
  through :func:`declare`;
* setting a parameter to its current value is a no-op and accepted, also a fixed one (``ros2 param dump``
  then ``ros2 param load`` reloads cleanly); an actual change of a fixed one is refused with the restart
  reason.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from ..model.config import ConfigError, ParamSpec, SimConfig, defaults_for, param_specs


def ros_type(spec: ParamSpec) -> Any:
    """The ``rclpy.parameter.Parameter.Type`` of a spec."""
    from rclpy.parameter import Parameter

    if spec.type is bool:
        return Parameter.Type.BOOL
    if spec.type is int:
        return Parameter.Type.INTEGER
    if spec.type is float:
        return Parameter.Type.DOUBLE
    if spec.type is str:
        return Parameter.Type.STRING
    if spec.type is list:
        return Parameter.Type.DOUBLE_ARRAY
    raise TypeError(f"{spec.name}: unsupported parameter type {spec.type}")


def ros_value(spec: ParamSpec, value: Any) -> Any:
    """A schema value in the Python type ROS expects for this parameter."""
    if spec.type is float:
        return float(value)
    if spec.type is int:
        return int(value)
    if spec.type is bool:
        return bool(value)
    if spec.type is list:
        return [float(v) for v in value]
    return str(value)


def description_text(spec: ParamSpec) -> str:
    text = spec.description
    if spec.unit:
        text += f" [{spec.unit}]"
    if spec.choices is not None or spec.min is not None or spec.max is not None:
        text += f"; allowed {spec.range_text()}"
    if not spec.runtime:
        text += "; fixed while running (restart the node to change)"
    return text


def descriptor(spec: ParamSpec) -> Any:
    """The ``rcl_interfaces/ParameterDescriptor`` of one spec."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

    d = ParameterDescriptor()
    d.name = spec.name
    d.type = ros_type(spec).value
    d.description = description_text(spec)
    constraints = []
    if spec.choices is not None:
        constraints.append("one of " + ", ".join(spec.choices))
    if spec.min_exclusive and spec.min is not None:
        constraints.append(f"> {spec.min:g}")
    if not spec.runtime:
        constraints.append("restart needed to change")
    d.additional_constraints = "; ".join(constraints)
    if spec.min is not None and spec.max is not None:
        if spec.type is float:
            d.floating_point_range = [
                FloatingPointRange(from_value=float(spec.min), to_value=float(spec.max), step=0.0)
            ]
        elif spec.type is int:
            d.integer_range = [IntegerRange(from_value=int(spec.min), to_value=int(spec.max), step=1)]
    return d


def coerce(spec: ParamSpec, value: Any) -> Any:
    """A value as a ROS user means it, in the parameter's declared type where that loses nothing.

    ``-p speed_rpm:=1500`` and ``ros2 param set ... load_n 23`` arrive as INTEGER: a double parameter takes
    them as 1500.0 / 23.0. ``-p bearing:=6205`` arrives as INTEGER (YAML reads it as a number): a string
    parameter takes its text, "6205". An integer parameter takes a whole double (1000.0 -> 1000); a
    double-array parameter takes integers. Anything else is returned unchanged (and then refused for its
    type, with the reason). A text that reads as a number (``"5e-06"``: YAML 1.1 reads an exponent without a
    dot as text) is taken as that number for a numeric parameter."""
    is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if spec.type in (float, int) and isinstance(value, str):
        value = _number_from_text(value)
        is_number = isinstance(value, (int, float))
    if spec.type is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if spec.type is str and is_number:
        return str(value) if isinstance(value, int) else repr(float(value))
    if spec.type is int and isinstance(value, float) and value.is_integer():
        return int(value)
    if (
        spec.type is list
        and isinstance(value, (list, tuple))
        and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
    ):
        return [float(v) for v in value]
    return value


def _number_from_text(text: str) -> Any:
    """``"5e-06"`` -> 5e-06, ``"23"`` -> 23 (a parameters file's number that YAML read as text); other text
    unchanged."""
    t = text.strip()
    try:
        return int(t)
    except ValueError:
        pass
    try:
        number = float(t)
    except ValueError:
        return text
    return number if math.isfinite(number) else text


def check_value(spec: ParamSpec, value: Any) -> Any:
    """``spec.check`` after :func:`coerce`, with a reason that always names the parameter and its range.

    Raises :class:`ConfigError`."""
    value = coerce(spec, value)
    if spec.type is list:
        if not isinstance(value, list):
            raise ConfigError(f"{spec.name}: expected a list of numbers, got {value!r}")
        return value
    try:
        return spec.check(value)
    except ConfigError as exc:
        text = str(exc)
        if "allowed" not in text and (spec.choices is not None or spec.min is not None or spec.max is not None):
            text += f"; allowed {spec.range_text()}"
        raise ConfigError(text) from None


def coercer(specs: Mapping[str, ParamSpec]) -> Callable[[list], list]:
    """An ``add_pre_set_parameters_callback`` callback: each parameter of ``specs`` in a set request (``ros2
    param set``/``load``, a parameter service call) is converted by :func:`coerce` before rclpy checks its
    type, so ``ros2 param set /bearing_sensor load_n 23`` sets 23.0."""
    from rclpy.parameter import Parameter

    def callback(parameters: list) -> list:
        out = []
        for p in parameters:
            spec = specs.get(p.name)
            if spec is not None and p.type_ != Parameter.Type.NOT_SET:
                value = coerce(spec, p.value)
                if spec.choices is not None and isinstance(value, str):
                    try:
                        value = spec.check(value)  # the canonical spelling ("lgev2" -> "LGEV2")
                    except ConfigError:
                        pass  # refused with the reason by the on-set validator
                if value is not p.value:
                    p = Parameter(p.name, value=value)
            out.append(p)
        return out

    return callback


def _overrides(node) -> Mapping[str, Any]:
    """The node's parameter overrides (``-p``, ``--params-file``, launch ``parameters=``) by name.

    rclpy has no public accessor; ``Node._parameter_overrides`` is what rclpy itself reads in
    ``declare_parameter`` and for ``automatically_declare_parameters_from_overrides`` (read here, never
    written)."""
    return getattr(node, "_parameter_overrides", None) or {}


def declare(node, specs: Iterable[ParamSpec], defaults: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Declare each spec on ``node`` and return the values ROS holds, by name.

    The value is the override (``-p``, parameters file, launch) if there is one, else ``defaults[name]``, else
    the spec's default.
    An override is first converted as a ROS user means it (:func:`coerce`: a whole number for a double, a
    number for a string) and checked against its spec (:func:`check_value`); the parameter is then declared
    in its own type with its descriptor (``ros2 param describe`` shows type and range) and
    ``ignore_override=True``, so rclpy never sees the raw override. A bad override raises
    :class:`ConfigError` naming the parameter and its range (``run_node`` prints it as one line, exit 2).

    Also registers one pre-set callback per node (:func:`coercer`, over the specs of every ``declare`` call on
    that node), so that run-time sets get the same conversion. (rclpy concatenates what several pre-set
    callbacks return, so a node using ``declare`` must not add a pre-set callback of its own.)
    Cross-parameter checks are the caller's (e.g. :class:`SimConfig`)."""
    specs = list(specs)
    overrides = _overrides(node)
    values = {}
    for spec in specs:
        if spec.name in overrides:
            value = check_value(spec, overrides[spec.name].value)
        else:
            value = spec.default if defaults is None else defaults.get(spec.name, spec.default)
        p = node.declare_parameter(spec.name, ros_value(spec, value), descriptor(spec), ignore_override=True)
        values[spec.name] = p.value
    registry = getattr(node, "_coerced_parameter_specs", None)
    if registry is None:
        # rclpy concatenates the lists that several pre-set callbacks return: one callback per node
        registry = node._coerced_parameter_specs = {}
        node.add_pre_set_parameters_callback(coercer(registry))
    registry.update({s.name: s for s in specs})
    return values


#: The sensor nodes' default of ``realism`` (the library's is ``clean``, the paper's model).
SENSOR_REALISM = "realistic"


def sensor_defaults(node, prefix: str = "", sample_rate_hz: float | None = None) -> dict[str, Any]:
    """The defaults of the simulator parameters ``<prefix><name>`` of a sensor node: those of its
    ``realism`` (override, else :data:`SENSOR_REALISM`) at its sampling rate (``sample_rate_hz``, else the
    override or the schema's default), by prefixed name. A bad override of either raises
    :class:`ConfigError` naming it."""
    specs = param_specs()
    overrides = _overrides(node)
    given: dict[str, Any] = {"realism": SENSOR_REALISM}
    if sample_rate_hz is not None:
        given["sample_rate_hz"] = sample_rate_hz
    for name in ("realism", "sample_rate_hz"):
        if prefix + name in overrides and not (name == "sample_rate_hz" and sample_rate_hz is not None):
            spec = dataclasses.replace(specs[name], name=prefix + name)
            given[name] = check_value(spec, overrides[prefix + name].value)
    return {prefix + k: v for k, v in defaults_for(given).items()}


def sensor_param_specs() -> dict[str, ParamSpec]:
    """The simulator parameters as a sensor node declares them: each spec with the sensor's default
    (``realism`` realistic, at the default sampling rate; :func:`sensor_defaults` gives them at another
    rate). For ``--help`` and the shipped parameter files."""
    defaults = defaults_for({"realism": SENSOR_REALISM})
    return {n: dataclasses.replace(s, default=defaults[n]) for n, s in param_specs().items()}


def declare_config(node) -> SimConfig:
    """Declare every simulator parameter and build the validated :class:`SimConfig` from what ROS holds;
    the defaults are the sensor's (:func:`sensor_defaults`: ``realism`` realistic unless overridden).

    Raises :class:`ConfigError` (with the reason) when the overrides are invalid."""
    values = declare(node, param_specs().values(), sensor_defaults(node))
    return SimConfig(values)


def changes_from(parameters) -> dict[str, Any]:
    """rclpy ``Parameter`` list -> {name: value}."""
    return {p.name: p.value for p in parameters}


def validator(
    specs: Mapping[str, ParamSpec], apply: Callable[[dict[str, Any]], None], current: Callable[[str], Any] | None = None
) -> Callable[[list], Any]:
    """An ``add_on_set_parameters_callback`` callback: all-or-nothing.

    Each parameter of ``specs`` is checked against its spec (:func:`check_value`). With ``current`` (name ->
    value the node holds now, e.g. ``lambda n: node.get_parameter(n).value``) a parameter set to its current
    value is a no-op and accepted -- also a fixed one, so ``ros2 param dump`` then ``ros2 param load``
    reloads cleanly; only an actual change of a fixed (non-runtime) parameter is refused, with a reason
    naming the restart. Then ``apply(changes)`` runs with the actual changes only (possibly empty): it must
    validate everything before changing anything and raise ``ConfigError``/``ValueError`` with the reason.
    It must be cheap (it runs in the parameter service's callback). Parameters not in ``specs`` are
    accepted untouched.
    """
    from rcl_interfaces.msg import SetParametersResult

    def callback(parameters) -> SetParametersResult:
        changes = {}
        try:
            for p in parameters:
                spec = specs.get(p.name)
                if spec is None:
                    continue
                value = check_value(spec, p.value)
                if current is not None and _same(value, current(p.name)):
                    continue  # no change: accepted, whatever the runtime flag
                if not spec.runtime:
                    raise ConfigError(
                        f"{p.name}: cannot change while running; restart the node with "
                        f"-p {p.name}:=<value> (or set it in the parameters file)"
                    )
                changes[p.name] = value
            apply(changes)
        except (ConfigError, ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    return callback


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, (list, tuple)) or isinstance(b, (list, tuple)):
        try:
            return len(a) == len(b) and all(x == y for x, y in zip(a, b, strict=False))
        except TypeError:
            return False
    return type(a) is type(b) and a == b


def node_spec(
    name: str,
    type_: type,
    default: Any,
    description: str,
    unit: str = "",
    min: float | None = None,
    max: float | None = None,
    choices: tuple[str, ...] | None = None,
    runtime: bool = True,
    min_exclusive: bool = False,
) -> ParamSpec:
    """A node-only parameter in the schema's own type."""
    return ParamSpec(name, type_, default, description, unit, min, max, choices, runtime, min_exclusive)


def params_yaml(node_name: str, specs: Iterable[ParamSpec]) -> str:
    """A ROS 2 parameters file with every spec at its default, commented.

    Keyed by the wildcard ``/**`` (any node name in any namespace), so the file also applies under ``-r
    __ns:=/line1/b3`` or a launch ``namespace:=``; a file keyed ``bearing_sensor:`` would match only the
    node ``/bearing_sensor`` and be ignored silently in a namespace. ``node_name`` only titles the file:
    each file is meant for one node (``--params-file`` / launch ``parameters=`` of that node)."""
    lines = [f"# Parameters of {node_name} (wildcard key: any namespace)", "/**:", "  ros__parameters:"]
    for spec in specs:
        value = ros_value(spec, spec.default)
        if isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, float):
            text = repr(value)
            if "e" in text and "." not in text.split("e")[0]:
                mant, exp = text.split("e")
                text = f"{mant}.0e{exp}"
        elif isinstance(value, int):
            text = str(value)
        elif isinstance(value, list):
            text = "[" + ", ".join(repr(float(v)) for v in value) + "]"
        else:
            text = f'"{value}"'
        lines.append(f"    # {description_text(spec)}")
        lines.append(f"    {spec.name}: {text}")
    return "\n".join(lines) + "\n"


def default_hardware_id(namespace: str) -> str:
    """``bearing_sim`` followed by the node's namespace (``/line1/b3`` -> ``bearing_sim/line1/b3``; root:
    ``bearing_sim``): the ``hardware_id`` of a node's /diagnostics status when its parameter is left empty, so
    that the bearings of a machine are told apart."""
    return "bearing_sim" + namespace.rstrip("/")
