"""``bearing_param``: get, set and describe a running node's parameters, as ``ros2 param`` does, for
machines where ``ros2cli`` is not installed (it calls the same parameter services).

    bearing_param get /bearing_sensor grease
    bearing_param set /bearing_sensor grease LGEV2
    bearing_param set /bearing_sensor load_n 23.0 speed_rpm 1200     # several at once, all or nothing
    bearing_param describe /bearing_sensor load_n

Values are read as YAML (``23`` an integer, ``23.0`` a double, ``true`` a bool, else a string); for a
double parameter an integer is sent as a double. Exit code 1 when a change is refused (the reason is printed).
"""

from __future__ import annotations

import argparse
import sys

import yaml


def _value_text(value) -> str:
    from rcl_interfaces.msg import ParameterType

    kinds = {
        ParameterType.PARAMETER_BOOL: "bool_value",
        ParameterType.PARAMETER_INTEGER: "integer_value",
        ParameterType.PARAMETER_DOUBLE: "double_value",
        ParameterType.PARAMETER_STRING: "string_value",
    }
    field = kinds.get(value.type)
    return "not set" if field is None else str(getattr(value, field))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="bearing_param", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("verb", choices=("get", "set", "describe"))
    parser.add_argument("node", help="node name, e.g. /bearing_sensor")
    parser.add_argument("items", nargs="+", help="names (get, describe) or name value pairs (set)")
    parser.add_argument("--timeout", type=float, default=10.0, help="seconds to wait for the node (default 10)")
    args = parser.parse_args(argv)

    import rclpy
    from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParametersAtomically
    from rclpy.parameter import Parameter

    node_name = args.node if args.node.startswith("/") else "/" + args.node
    rclpy.init()
    node = rclpy.create_node("bearing_param_client")
    try:

        def call(srv_type, suffix, request):
            client = node.create_client(srv_type, f"{node_name}/{suffix}")
            if not client.wait_for_service(timeout_sec=args.timeout):
                raise SystemExit(f"bearing_param: no node {node_name} (service {suffix} not found)")
            future = client.call_async(request)
            rclpy.spin_until_future_complete(node, future, timeout_sec=args.timeout)
            if future.result() is None:
                raise SystemExit(f"bearing_param: {node_name} did not answer")
            return future.result()

        if args.verb == "get":
            result = call(GetParameters, "get_parameters", GetParameters.Request(names=args.items))
            for name, value in zip(args.items, result.values, strict=False):
                print(f"{name}: {_value_text(value)}")
            return 0
        if args.verb == "describe":
            result = call(DescribeParameters, "describe_parameters", DescribeParameters.Request(names=args.items))
            for d in result.descriptors:
                ranges = [
                    f"[{r.from_value:g}, {r.to_value:g}]" for r in list(d.floating_point_range) + list(d.integer_range)
                ]
                print(f"{d.name}: {d.description} {' '.join(ranges)}{' (read only)' if d.read_only else ''}")
            return 0
        if len(args.items) % 2:
            raise SystemExit("bearing_param set: expected name value pairs")
        current = call(GetParameters, "get_parameters", GetParameters.Request(names=args.items[0::2]))
        params = []
        for (name, text), old in zip(
            zip(args.items[0::2], args.items[1::2], strict=False), current.values, strict=False
        ):
            value = yaml.safe_load(text)
            if isinstance(value, int) and not isinstance(value, bool) and old.type == 3:  # double parameter
                value = float(value)
            if not isinstance(value, (bool, int, float, str)):
                value = text
            params.append(Parameter(name, value=value).to_parameter_msg())
        result = call(
            SetParametersAtomically, "set_parameters_atomically", SetParametersAtomically.Request(parameters=params)
        ).result
        if result.successful:
            print("set parameters successful")
            return 0
        print(f"set parameters failed: {result.reason}", file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
