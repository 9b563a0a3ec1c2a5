"""ROS 2 nodes (thin adapters over the model and analysis libraries) and their message encodings.

Importing this package (``run_node``, ``usage_text``) does not import rclpy; a node module that defines its
node class at module level (``sensor``, ``monitor``) imports rclpy when it is imported.
"""

from __future__ import annotations

import functools
import re
import signal
import sys
import textwrap
import time
from collections.abc import Callable, Iterable
from typing import Any


def spin_until_signal(node: Any, rclpy: Any, until: Callable[[], bool] | None = None) -> dict:
    """Spin ``node`` until SIGINT/SIGTERM (or ``until()`` is true), with our own signal handlers so that the
    caller can still use the context to finish cleanly (flush files, stop threads, log).

    On return (or an exception) SIGINT and SIGTERM stay ignored: a second one (``ros2 launch`` forwards
    Ctrl-C to a process group that got it already) must not interrupt the bounded clean-up. Returns the
    previous handlers; the caller restores them when done."""
    stop = {"flag": False}

    def on_signal(signum, frame):
        stop["flag"] = True

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        while rclpy.ok() and not stop["flag"] and not (until is not None and until()):
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        for s in old:
            signal.signal(s, lambda signum, frame: None)
    return old


def destroy_on_failed_init(init: Callable[..., None]) -> Callable[..., None]:
    """Decorate a node class's ``__init__``: if its set-up raises (a bad parameter at start-up), the half-built
    node is destroyed before the error propagates.

    Without this its DDS entities (parameter services, publishers) would outlive ``rclpy.shutdown()`` and be
    torn down by the garbage collector during interpreter exit, an order rmw does not promise to handle."""

    @functools.wraps(init)
    def wrapper(self, *args: Any, **kwargs: Any) -> None:
        try:
            init(self, *args, **kwargs)
        except BaseException:
            if getattr(self, "_Node__node", None) is not None:  # rclpy's Node.__init__ got as far as rcl
                try:
                    self.destroy_node()
                except Exception:  # the set-up's own error is the one to report
                    pass
            raise

    return wrapper


def init_without_signal_handlers(rclpy, args=None) -> None:
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)


def _cli_args(args: list[str] | None) -> list[str]:
    """The command-line words before ``--ros-args`` (the node's own options)."""
    words = list(sys.argv[1:] if args is None else args)
    return words[: words.index("--ros-args")] if "--ros-args" in words else words


def _type_name(spec) -> str:
    if spec.type is list and spec.default and all(isinstance(v, str) for v in spec.default):
        return "string[]"
    return {bool: "bool", int: "integer", float: "double", str: "string", list: "double[]"}.get(
        spec.type, str(spec.type)
    )


def _default_text(spec) -> str:
    value = spec.default
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list):
        return "[" + ", ".join(str(v) for v in value) + "]"
    return f"{value:g}" if isinstance(value, float) else str(value)


def usage_text(program: str, doc: str | None, specs: Iterable[Any] = ()) -> str:
    """The ``--help`` text of a node executable: what it does and its topics (the module docstring), then
    every parameter with type, default, unit, allowed range and whether it changes at run time."""
    lines = [
        f"usage: ros2 run bearing_sim_ros {program} [-h] [--ros-args -p NAME:=VALUE ... "
        f"--params-file FILE -r __ns:=/NAMESPACE]",
        "",
    ]
    if doc:
        text = re.sub(r":[a-z]+:`~?([^`]+)`", r"\1", textwrap.dedent(doc).strip())
        lines += [text.replace("``", ""), ""]
    specs = list(specs)
    if specs:
        rows = [("NAME", "TYPE", "DEFAULT", "ALLOWED", "CHANGE")]
        notes = []
        for spec in specs:
            unit = f" {spec.unit}" if spec.unit else ""
            bounded = spec.choices is not None or spec.min is not None or spec.max is not None
            default = _default_text(spec) + unit
            # A long default (a list of topics) goes under the description, not into the table's column.
            notes.append(f" Default: {default}" if len(default) > 24 else "")
            rows.append(
                (
                    spec.name,
                    _type_name(spec),
                    "(below)" if notes[-1] else default,
                    spec.range_text() if bounded else "any",
                    "run time" if spec.runtime else "restart",
                )
            )
        widths = [max(len(r[i]) for r in rows) for i in range(4)]
        lines.append("parameters (ros2 param describe <node> <name> tells the same):")
        for i, row in enumerate(rows):
            lines.append("  " + "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=False)) + "  " + row[4])
            if i:
                lines.append("      " + specs[i - 1].description + notes[i - 1])
        lines.append("")
        lines.append(
            "A whole number is accepted for a double parameter and a number for a string one; a bad "
            "value at start-up is one line and exit code 2. 'run time' parameters change with ros2 "
            "param set; 'restart' ones only at start-up (setting one to its current value is a no-op)."
        )
    return "\n".join(lines) + "\n"


def run_node(
    program: str,
    make_node: Callable[[], Any],
    args: list[str] | None = None,
    *,
    until: Callable[[Any], bool] | None = None,
    drain_s: float = 0.0,
    close: Callable[[Any], None] | None = None,
    doc: str | None = None,
    specs: Iterable[Any] | None = None,
) -> int:
    """The life of one node process: init, build, spin until SIGINT/SIGTERM (or ``until(node)``), take what is
    still queued for ``drain_s`` seconds, ``close(node)`` while the context is valid, destroy, shut down.

    ``-h`` / ``--help`` before ``--ros-args`` prints :func:`usage_text` (``doc`` and ``specs``; by default the
    docstring and ``NODE_PARAMS`` of the module that defines ``make_node``) and returns 0 without creating a
    node; another word before ``--ros-args`` is refused (exit 2), and so are ``--ros-args`` that rcl cannot
    parse (a malformed ``-p`` rule, a missing or broken ``--params-file``: our one line after rcl's own
    "Failed to parse global arguments"). A bad parameter at start-up -- a
    :class:`~bearing_sim_ros.model.config.ConfigError` (it names the parameter and its range) or rclpy's own
    parameter exceptions -- is printed as one line ``program: invalid parameter: ...``; exit code 2.
    """
    words = _cli_args(args)
    if "-h" in words or "--help" in words:
        module = sys.modules.get(getattr(make_node, "__module__", ""), None)
        if doc is None:
            doc = getattr(module, "__doc__", None)
        if specs is None:
            specs = getattr(module, "NODE_PARAMS", ())
        sys.stdout.write(usage_text(program, doc, specs))
        return 0
    if words:
        print(
            f"{program}: unknown argument {words[0]!r} (parameters go after --ros-args: "
            f"{program} --ros-args -p NAME:=VALUE; {program} --help lists them)",
            file=sys.stderr,
        )
        return 2

    import rclpy
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException

    from ..model.config import ConfigError

    try:
        init_without_signal_handlers(rclpy, args)
    except Exception as exc:  # rclpy's RCLError: unparsable --ros-args (-p rule, --params-file)
        if type(exc).__name__ != "RCLError":
            raise
        print(f"{program}: invalid ROS arguments: {rcl_message(exc)}", file=sys.stderr)
        return 2
    node = None
    old_handlers: dict | None = None
    try:
        try:
            node = make_node()
        except (ConfigError, ParameterException) as exc:
            print(f"{program}: invalid parameter: {one_line(exc)}", file=sys.stderr)
            return 2
        # on return a second SIGINT / SIGTERM is ignored: the drain, close() and destroy_node() are bounded
        old_handlers = spin_until_signal(node, rclpy, until=None if until is None else (lambda: until(node)))
        deadline = time.monotonic() + drain_s
        while rclpy.ok() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.02)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        try:
            if node is not None:
                try:
                    if close is not None:
                        close(node)
                finally:
                    node.destroy_node()
            if rclpy.ok():
                rclpy.shutdown()
        finally:
            for s, h in (old_handlers or {}).items():
                signal.signal(s, h)
    return 0


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (rclpy's parameter exceptions span several)."""
    return " ".join(str(exc).split())


def rcl_message(exc: BaseException) -> str:
    """An rcl error on one line, without rcl's source locations (", at /project/src/...c:239")."""
    text = re.sub(r",? at /\S+:\d+", "", one_line(exc))
    return text.replace("failed to initialize rcl: ", "")
