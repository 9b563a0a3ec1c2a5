"""Run the sensor and the monitor as two processes and print the monitor's findings as they update.

    python -m bearing_sim_ros.nodes.run_all [--duration 30] [--sensor-param grease=LGEV2]
        [--monitor-param window_s=2.0] [--record bag_dir] [--sensor-params-file config/sensor.yaml]

The stand-in for ``ros2 launch bearing_sim_ros bearing_sim.launch.py`` where ``launch`` is not installed.
Each child runs ``python -m bearing_sim_ros.nodes.<node> --ros-args ...`` in its own process group and is
stopped (SIGINT, then SIGKILL) when this command ends (Ctrl-C, ``--duration``, or a child exiting).
Set ``ROS_DOMAIN_ID`` / ``ROS_AUTOMATIC_DISCOVERY_RANGE`` as usual to choose where the DDS traffic goes.
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time


def _ros_args(params: list[str], params_file: str | None) -> list[str]:
    args = ["--ros-args"]
    if params_file:
        args += ["--params-file", params_file]
    for p in params:
        if "=" not in p:
            raise SystemExit(f"run_all: expected key=value, got {p!r}")
        k, v = p.split("=", 1)
        args += ["-p", f"{k.rstrip(':')}:={v}"]  # key=value or key:=value
    return args


def _start(module: str, ros_args: list[str]) -> subprocess.Popen:
    env = dict(os.environ)
    env.setdefault("PYTHONUNBUFFERED", "1")
    return subprocess.Popen([sys.executable, "-m", module] + ros_args, env=env, start_new_session=True)


def _stop(proc: subprocess.Popen) -> None:
    for sig, wait in ((signal.SIGINT, 8.0), (signal.SIGKILL, 3.0)):
        if proc.poll() is not None:
            return
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(wait)
        except subprocess.TimeoutExpired:
            pass


def format_finding(values: dict, level: int, message: str) -> str:
    names = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}

    def g(key, fmt="{}", default="-"):
        v = values.get(key)
        if v is None:
            return default
        try:
            return fmt.format(float(v))
        except ValueError:
            return v

    zeta = g("damping_ratio", "{:.4f}")
    if zeta != "-":
        zeta += " +/- " + g("damping_ratio_std", "{:.2g}")
    return (
        f"[{names.get(level, level):5s}] {message} | shaft {g('shaft_hz', '{:.2f}')} Hz, "
        f"BPFO {g('bpfo_hz', '{:.2f}')} Hz line {g('bpfo_1x_amplitude', '{:.3g}')} (m/s^2)^2 "
        f"SNR {g('bpfo_snr_db', '{:.1f}')} dB | decision {g('decision')} ({g('confidence', '{:.2f}')}) | "
        f"zeta {zeta} | received {g('samples_received', '{:.0f}')} lost {g('lost_samples', '{:.0f}')}"
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m bearing_sim_ros.nodes.run_all",
        description=__doc__.split("\n")[0],
        epilog="It reads the monitor's status on /diagnostics and prints a line whenever it changes. The nodes' "
        "parameters (type, default, unit, range, run time or restart) and topics: bearing_sensor --help, "
        "bearing_monitor --help, bearing_recorder --help.",
    )
    ap.add_argument("--duration", type=float, default=0.0, help="stop after this many seconds (0 = Ctrl-C)")
    ap.add_argument(
        "--sensor-param",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a bearing_sensor parameter (repeatable), e.g. grease=LGEV2",
    )
    ap.add_argument(
        "--monitor-param",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a bearing_monitor parameter (repeatable), e.g. window_s=2.0",
    )
    ap.add_argument("--sensor-params-file", help="ROS 2 parameters file of the sensor (e.g. config/sensor.yaml)")
    ap.add_argument("--monitor-params-file", help="ROS 2 parameters file of the monitor (e.g. config/monitor.yaml)")
    ap.add_argument("--record", metavar="BAG_DIR", help="also run bearing_recorder into this bag directory")
    args = ap.parse_args(argv)

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.signals import SignalHandlerOptions

    from .messages import level_of

    procs = [
        _start("bearing_sim_ros.nodes.sensor", _ros_args(args.sensor_param, args.sensor_params_file)),
        _start("bearing_sim_ros.nodes.monitor", _ros_args(args.monitor_param, args.monitor_params_file)),
    ]
    if args.record:
        procs.append(_start("bearing_sim_ros.nodes.recorder", ["--ros-args", "-p", f"output:={args.record}"]))
    stop = threading.Event()

    def on_signal(signum, frame):
        stop.set()

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("bearing_run_all")
    last = {"text": None}

    def on_diag(msg):
        for st in msg.status:
            if "bearing_monitor" not in st.name:
                continue
            values = {kv.key: kv.value for kv in st.values}
            text = format_finding(values, level_of(st), st.message)
            key = (values.get("analyses"), level_of(st))
            if key != last["text"]:
                last["text"] = key
                print(time.strftime("%H:%M:%S ") + text, flush=True)

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, 10)
    t_end = time.monotonic() + args.duration if args.duration > 0 else None
    rc = 0
    try:
        while not stop.is_set():
            rclpy.spin_once(node, timeout_sec=0.1)
            if t_end is not None and time.monotonic() >= t_end:
                break
            dead = [p for p in procs if p.poll() is not None]
            if dead:
                print(f"run_all: a node exited with code {dead[0].returncode}; stopping", file=sys.stderr)
                rc = 1
                break
    finally:
        for p in reversed(procs):
            _stop(p)
        node.destroy_node()
        rclpy.shutdown()
    return rc


if __name__ == "__main__":
    sys.exit(main())
