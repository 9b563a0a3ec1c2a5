"""ROS 2 nodes (thin adapters over the model and analysis libraries) and their message encodings.

Importing this package does not import rclpy; each node module imports ROS only when its node is built.
"""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Callable
from typing import Any


def spin_until_signal(node, rclpy, until=None) -> None:
    """Spin ``node`` until SIGINT/SIGTERM (or ``until()`` is true), with our own signal handlers so that the
    caller can still use the context to finish cleanly (flush files, stop threads, log)."""
    stop = {"flag": False}

    def on_signal(signum, frame):
        stop["flag"] = True

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        while rclpy.ok() and not stop["flag"] and not (until is not None and until()):
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def init_without_signal_handlers(rclpy, args=None) -> None:
    from rclpy.signals import SignalHandlerOptions

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)


def run_node(program: str, make_node: Callable[[], Any], args=None, *, until: Callable[[Any], bool] | None = None,
             drain_s: float = 0.0, close: Callable[[Any], None] | None = None) -> int:
    """The life of one node process: init, build, spin until SIGINT/SIGTERM (or ``until(node)``), take what is
    still queued for ``drain_s`` seconds, ``close(node)`` while the context is valid, destroy, shut down.

    A :class:`~bearing_sim_ros.model.config.ConfigError` while building is printed as one line; exit code 2.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from ..model.config import ConfigError

    init_without_signal_handlers(rclpy, args)
    node = None
    try:
        try:
            node = make_node()
        except ConfigError as exc:
            print(f"{program}: invalid parameter: {exc}", file=sys.stderr)
            return 2
        spin_until_signal(node, rclpy, until=None if until is None else (lambda: until(node)))
        deadline = time.monotonic() + drain_s
        while rclpy.ok() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.02)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            try:
                if close is not None:
                    close(node)
            finally:
                node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0
