"""ROS 2 nodes (thin adapters over the model and analysis libraries) and their message encodings.

Importing this package does not import rclpy; each node module imports ROS only when its node is built.
"""

from __future__ import annotations

import signal
import time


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
