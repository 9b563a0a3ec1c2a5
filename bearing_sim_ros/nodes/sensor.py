"""``bearing_sensor``: the virtual accelerometer on a defective bearing, streamed over ROS 2.

Parameters: every simulator parameter of :func:`bearing_sim_ros.model.config.param_specs` under its own name
(runtime ones -- ``load_n``, ``speed_rpm``, ``grease``, ``temperature_c``, ``damping_ns_per_m``,
``noise_stddev`` -- change while running, all others need a restart), plus the node-only ones in
:data:`NODE_PARAMS`. A change is validated as a whole through ``SimConfig`` / ``BearingSimulator.update``;
a bad value is refused with the reason and changes nothing.

Topics (relative, so a namespace ``-r __ns:=/line1/bearing3`` moves them all; encodings in
:mod:`bearing_sim_ros.nodes.messages`):

* ``accel/batch`` ``sensor_msgs/PointCloud2`` -- batches of ``samples_per_message`` samples, system-default
  (reliable) QoS per REP 2003.
* ``speed`` ``sensor_msgs/JointState`` -- tachometer, one per batch, stamped at the batch's first sample.
* ``imu`` ``sensor_msgs/Imu`` -- one per sample, only with ``publish_imu`` (low rates only).
* ``/diagnostics`` ``diagnostic_msgs/DiagnosticArray`` -- real-time factor, late messages, samples published,
  model state.

Timing: sample n is stamped ``start + n / fs`` exactly. With ``realtime`` (default) each batch is published as
soon as the wall-clock time of its last sample has passed; when the model cannot keep up, the batches come
late but complete (never dropped or duplicated): each late one is counted, logged (throttled) and reported in
``/diagnostics``. ``realtime:=false`` produces as fast as possible (stamps stay on the stream's own time base).
"""

from __future__ import annotations

import sys
import threading
import time

from ..model.config import param_specs
from . import messages as M
from .params import declare, declare_config, node_spec, validator

NODE_PARAMS = (
    node_spec("samples_per_message", int, 1000, "Accelerometer samples per accel/batch message", "", 2, 100000),
    node_spec("frame_id", str, "bearing_accel", "Frame of the accelerometer (z = measuring axis, up)",
              runtime=False),
    node_spec("hardware_id", str, "bearing_sim", "hardware_id of the /diagnostics status", runtime=False),
    node_spec("publish_imu", bool, False, "Also publish one sensor_msgs/Imu per sample on imu (low rates only)"),
    node_spec("realtime", bool, True, "Pace the stream at wall-clock speed (false = as fast as possible)",
              runtime=False),
    node_spec("late_tolerance_s", float, 0.02, "A batch published later than this after its last sample's time "
              "counts as late", "s", 0.0, 60.0),
    node_spec("wait_for_subscribers", int, 0, "Start streaming only once accel/batch has this many "
              "subscribers (so a recorder gets sample 0); 0 = start at once", "", 0, 1000, runtime=False),
    node_spec("wait_timeout_s", float, 30.0, "Start anyway after waiting this long for subscribers", "s", 0.0,
              3600.0, runtime=False),
    node_spec("diagnostics_period_s", float, 1.0, "Period of the /diagnostics status", "s", 0.05, 60.0,
              runtime=False),
)


def all_specs() -> dict:
    specs = dict(param_specs())
    specs.update({s.name: s for s in NODE_PARAMS})
    return specs


def _import_rclpy():
    import rclpy
    from rclpy.node import Node

    return rclpy, Node


def make_node_class():
    rclpy, Node = _import_rclpy()
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import Imu, JointState, PointCloud2

    from ..model.simulator import BearingSimulator

    class SensorNode(Node):
        def __init__(self, **kwargs):
            super().__init__("bearing_sensor", **kwargs)
            self._node_values = declare(self, NODE_PARAMS)
            for spec in NODE_PARAMS:
                self._node_values[spec.name] = spec.check(self._node_values[spec.name])
            config = declare_config(self)  # raises ConfigError with the reason
            t0 = time.perf_counter()
            self.sim = BearingSimulator(config)
            self.get_logger().info(
                f"simulator ready in {time.perf_counter() - t0:.1f} s: fs {self.sim.sample_rate_hz:g} Hz, "
                f"{config['bearing']} at {config['speed_rpm']:g} r/min, grease {config['grease']}")
            self.fs = float(self.sim.sample_rate_hz)
            self.frame_id = self._node_values["frame_id"]
            self._lock = threading.Lock()
            self._stop = threading.Event()
            self._fatal = ""
            self.pub_batch = self.create_publisher(PointCloud2, M.TOPIC_BATCH, 50)
            self.pub_speed = self.create_publisher(JointState, M.TOPIC_SPEED, 10)
            self.pub_imu = self.create_publisher(Imu, M.TOPIC_IMU, 1000)
            self.pub_diag = self.create_publisher(DiagnosticArray, M.TOPIC_DIAGNOSTICS, 10)
            self.add_on_set_parameters_callback(validator(all_specs(), self._apply))
            # statistics
            self.start_ns = 0
            self.samples_published = 0
            self.messages_published = 0
            self.messages_late = 0
            self.max_lag_s = 0.0
            self.last_lag_s = 0.0
            self.compute_s = 0.0
            self.wall_start = None
            self._late_in_period = 0
            self.create_timer(self._node_values["diagnostics_period_s"], self._publish_diagnostics)
            self._thread = threading.Thread(target=self._run, name="bearing_sensor_stream", daemon=True)
            self._thread.start()

        # ---------------------------------------------------------------- parameters
        def _apply(self, changes: dict) -> None:
            sim_changes = {k: v for k, v in changes.items() if k in param_specs()}
            node_changes = {k: v for k, v in changes.items() if k not in param_specs()}
            with self._lock:
                if sim_changes:
                    self.sim.update(sim_changes)  # validates all first; raises ConfigError, changes nothing
                self._node_values.update(node_changes)
            if changes:
                self.get_logger().info("parameters changed: " + ", ".join(f"{k}={v}" for k, v in changes.items()))

        # ---------------------------------------------------------------- streaming
        def _run(self) -> None:
            try:
                self._stream()
            except Exception as exc:  # a diverged model etc.: say so loudly, stop streaming
                self.get_logger().fatal(f"stream stopped: {type(exc).__name__}: {exc}")
                self._fatal = f"{type(exc).__name__}: {exc}"

        def _stream(self) -> None:
            fs = self.fs
            realtime = self._node_values["realtime"]
            want = self._node_values["wait_for_subscribers"]
            if want > 0:
                deadline = time.monotonic() + self._node_values["wait_timeout_s"]
                while self.pub_batch.get_subscription_count() < want and time.monotonic() < deadline:
                    if self._stop.wait(0.05):
                        return
                self.get_logger().info(f"{self.pub_batch.get_subscription_count()} subscribers; streaming")
                self._stop.wait(0.5)  # let the subscribers' side of discovery complete as well
            self.start_ns = time.time_ns()
            self.wall_start = time.monotonic()
            n_next = 0
            while not self._stop.is_set():
                with self._lock:
                    n = int(self._node_values["samples_per_message"])
                    c0 = time.perf_counter()
                    accel = self.sim.advance(n)
                    self.compute_s += time.perf_counter() - c0
                    shaft_hz = float(self.sim.config["speed_rpm"]) / 60.0
                    noise = float(self.sim.config["noise_stddev"])
                    imu = bool(self._node_values["publish_imu"])
                    tol_ns = int(self._node_values["late_tolerance_s"] * 1e9)
                first = n_next
                n_next += n
                stamp = M.sample_time_ns(self.start_ns, first, fs)
                due = M.sample_time_ns(self.start_ns, first + n - 1, fs)
                if realtime:
                    now = time.time_ns()
                    if now < due:
                        if self._stop.wait((due - now) * 1e-9):
                            break
                        now = time.time_ns()
                    lag = (now - due) * 1e-9
                    self.last_lag_s = lag
                    self.max_lag_s = max(self.max_lag_s, lag)
                    if now - due > tol_ns:
                        self.messages_late += 1
                        self._late_in_period += 1
                        self.get_logger().warn(
                            f"cannot keep up: batch at sample {first} published {lag * 1e3:.1f} ms after its "
                            f"last sample's time (model real-time factor {self.real_time_factor():.2f})",
                            throttle_duration_sec=5.0)
                msg = M.batch_msg(accel, first, fs, stamp, self.frame_id)
                self.pub_speed.publish(M.speed_msg(shaft_hz, stamp, self.frame_id))
                self.pub_batch.publish(msg)
                if imu:
                    for m in M.imu_msgs(accel, first, fs, self.start_ns, self.frame_id, noise):
                        self.pub_imu.publish(m)
                self.samples_published += n
                self.messages_published += 1

        def real_time_factor(self) -> float:
            """Simulated seconds per second of model computation (> 1: faster than real time)."""
            return (self.samples_published / self.fs) / self.compute_s if self.compute_s > 0 else float("nan")

        # ---------------------------------------------------------------- diagnostics
        def _publish_diagnostics(self) -> None:
            with self._lock:
                model = self.sim.diagnostics()
            rtf = self.real_time_factor()
            wall = time.monotonic() - self.wall_start if self.wall_start else 0.0
            values = {
                "samples_published": self.samples_published,
                "messages_published": self.messages_published,
                "messages_late": self.messages_late,
                "sample_rate_hz": self.fs,
                "samples_per_message": self._node_values["samples_per_message"],
                "real_time_factor": rtf,
                "stream_rate_ratio": (self.samples_published / self.fs) / wall if wall > 0 else float("nan"),
                "last_lag_s": self.last_lag_s,
                "max_lag_s": self.max_lag_s,
                "realtime": self._node_values["realtime"],
                "stream_start_ns": self.start_ns,
            }
            values.update({f"model.{k}": v for k, v in model.items()})
            if self._fatal:
                level, text = 2, "stream stopped: " + self._fatal
            elif self._late_in_period:
                level, text = 1, f"cannot keep up: {self._late_in_period} late batches (real-time factor {rtf:.2f})"
            else:
                level, text = 0, "streaming"
            self._late_in_period = 0
            status = M.diagnostic_status(f"{self.get_name()}: accelerometer stream", level, text,
                                         self._node_values["hardware_id"], values)
            self.pub_diag.publish(M.diagnostic_array([status], time.time_ns()))

        def stop(self) -> None:
            self._stop.set()
            self._thread.join(timeout=5.0)

    return SensorNode


def main(args=None) -> int:
    from . import run_node

    def close(node) -> None:
        node.stop()
        print(f"bearing_sensor: published {node.samples_published} samples in {node.messages_published} "
              f"messages ({node.messages_late} late)", flush=True)

    return run_node("bearing_sensor", lambda: make_node_class()(), args, close=close)


if __name__ == "__main__":
    sys.exit(main())
