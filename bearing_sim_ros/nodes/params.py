"""ROS parameters generated from the one parameter schema (:func:`bearing_sim_ros.model.config.param_specs`).

Every :class:`~bearing_sim_ros.model.config.ParamSpec` becomes a ROS parameter of the same dotted name with a
``ParameterDescriptor``: type from the spec, description with unit and allowed values, a
``FloatingPointRange`` / ``IntegerRange`` when both bounds exist, and -- for parameters that cannot change
while running -- a note that a restart is needed. Such parameters are not declared ``read_only`` (that would
only give rclpy's generic "read-only" reason); the set-parameters callback refuses them with a reason saying
how to restart. Node-only parameters use the same :class:`ParamSpec` type.
"""

from __future__ import annotations

from typing import Any, Callable, Iterable, Mapping

from ..model.config import ConfigError, ParamSpec, SimConfig, param_specs


def ros_type(spec: ParamSpec):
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


def descriptor(spec: ParamSpec):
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
            d.floating_point_range = [FloatingPointRange(from_value=float(spec.min), to_value=float(spec.max),
                                                         step=0.0)]
        elif spec.type is int:
            d.integer_range = [IntegerRange(from_value=int(spec.min), to_value=int(spec.max), step=1)]
    return d


def declare(node, specs: Iterable[ParamSpec]) -> dict[str, Any]:
    """Declare each spec on ``node`` (defaults from the spec; overrides from YAML / ``-p`` apply) and return
    the values ROS holds, by name. Values are not validated here (use :class:`SimConfig` / ``spec.check``)."""
    values = {}
    for spec in specs:
        p = node.declare_parameter(spec.name, ros_value(spec, spec.default), descriptor(spec))
        values[spec.name] = p.value
    return values


def declare_config(node) -> SimConfig:
    """Declare every simulator parameter and build the validated :class:`SimConfig` from what ROS holds.

    Raises :class:`ConfigError` (with the reason) when the overrides are invalid."""
    values = declare(node, param_specs().values())
    return SimConfig(values)


def changes_from(parameters) -> dict[str, Any]:
    """rclpy ``Parameter`` list -> {name: value}."""
    return {p.name: p.value for p in parameters}


def validator(specs: Mapping[str, ParamSpec], apply: Callable[[dict[str, Any]], None]):
    """An ``add_on_set_parameters_callback`` callback: all-or-nothing.

    Each changed parameter is checked against its spec; a non-runtime one is refused with a reason naming the
    restart; then ``apply(changes)`` runs (it must validate everything before changing anything and raise
    ``ConfigError``/``ValueError`` with the reason). Parameters not in ``specs`` are accepted untouched.
    """
    from rcl_interfaces.msg import SetParametersResult

    def callback(parameters) -> SetParametersResult:
        changes = {}
        try:
            for p in parameters:
                spec = specs.get(p.name)
                if spec is None:
                    continue
                if not spec.runtime:
                    raise ConfigError(
                        f"{p.name}: cannot change while running; restart the node with "
                        f"-p {p.name}:=<value> (or set it in the parameters file)")
                changes[p.name] = spec.check(p.value)
            apply(changes)
        except (ConfigError, ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    return callback


def node_spec(name: str, type_: type, default: Any, description: str, unit: str = "", min: float | None = None,
              max: float | None = None, choices: tuple[str, ...] | None = None, runtime: bool = True,
              min_exclusive: bool = False) -> ParamSpec:
    """A node-only parameter in the schema's own type."""
    return ParamSpec(name, type_, default, description, unit, min, max, choices, runtime, min_exclusive)


def params_yaml(node_name: str, specs: Iterable[ParamSpec]) -> str:
    """A ROS 2 parameters file (``node: ros__parameters:``) with every spec at its default, commented."""
    lines = [f"{node_name}:", "  ros__parameters:"]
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


def write_config_files(directory: str = "config") -> None:
    """Regenerate ``config/sensor.yaml`` and ``config/monitor.yaml`` from the schema."""
    from pathlib import Path

    from . import monitor, sensor

    header = ("# Generated from the parameter schema (bearing_sim_ros/model/config.py param_specs() + node "
              "parameters).\n# Regenerate: python -c \"from bearing_sim_ros.nodes.params import "
              "write_config_files; write_config_files()\"\n")
    out = Path(directory)
    (out / "sensor.yaml").write_text(header + params_yaml(
        "bearing_sensor", list(param_specs().values()) + list(sensor.NODE_PARAMS)))
    (out / "monitor.yaml").write_text(header + params_yaml("bearing_monitor", monitor.NODE_PARAMS))
