"""``bearing_monitor``: condition monitoring of the ``accel/batch`` stream.

Subscribes to ``accel/batch`` (sensor-data QoS: best effort) and the tachometer ``speed``, feeds
:class:`bearing_sim_ros.analysis.streaming.StreamingMonitor` and, at ``publish_rate_hz``, publishes (encodings in
:mod:`bearing_sim_ros.nodes.messages`; every output stamped with the time of the window's last sample):

* ``monitor/envelope_spectrum`` (PointCloud2 table ``frequency_hz``, ``amplitude``),
* ``monitor/fault_metrics`` (PointCloud2 table, one row per fault and harmonic),
* ``monitor/damping`` (PointCloud2 table ``zeta``, ``zeta_std``, ``ringing_hz``, ``n_events``),
* ``/diagnostics``: one status per bearing, OK / WARN / ERROR from the fault line's SNR and amplitude against
  the threshold parameters, STALE when the stream stops for ``stale_timeout_s``; key-values with the fault
  frequencies, line amplitudes, SNRs, decision, damping ratio, lost messages and samples.

Lost or late batches are detected from the sample index (the analysis window restarts at a gap and counts it);
a smaller index than expected is a sensor restart (counted, window restarts); a tachometer change moves the
fault frequencies; ``window_s``, the band, ``speed_rpm`` (used until a tachometer message arrives) and the
thresholds change at run time.
"""

from __future__ import annotations

import math
import sys
import threading
import time

import numpy as np

from ..analysis.streaming import RESONANCE
from ..model.config import ConfigError
from ..model.geometry import PRESETS, get_bearing
from . import messages as M
from .params import declare, node_spec, validator

NODE_PARAMS = (
    node_spec("bearing", str, "6204", "Bearing preset being monitored (geometry for the fault frequencies)",
              choices=tuple(sorted(PRESETS))),
    node_spec("speed_rpm", float, 1800.0, "Shaft speed used until a tachometer (speed) message arrives",
              "r/min", 0.0, 20000.0, min_exclusive=True),
    node_spec("window_s", float, 1.0, "Analysis window length", "s", 0.05, 60.0),
    node_spec("band_mode", str, "kurtogram", "How the demodulation band is chosen: kurtogram (fast kurtogram, "
              "Antoni 2007), resonance (around the dominant structural resonance, where the lubricant's damping "
              "shapes the envelope), fixed (band_low_hz to band_high_hz)",
              choices=("kurtogram", "resonance", "fixed")),
    node_spec("band_low_hz", float, 0.0, "Lower edge of the demodulation band with band_mode fixed", "Hz", 0.0,
              1e6),
    node_spec("band_high_hz", float, 0.0, "Upper edge of the demodulation band with band_mode fixed", "Hz", 0.0,
              1e6),
    node_spec("n_harmonics", int, 3, "Fault-line harmonics evaluated", "", 1, 20, runtime=False),
    node_spec("publish_rate_hz", float, 2.0, "Rate of analysis results", "Hz", 0.05, 50.0, runtime=False),
    node_spec("warn_snr_db", float, 6.0, "WARN when the decided fault's line SNR reaches this", "dB", -100.0,
              200.0),
    node_spec("error_snr_db", float, 12.0, "ERROR when the decided fault's line SNR reaches this", "dB", -100.0,
              200.0),
    node_spec("warn_amplitude", float, 0.0, "WARN when the decided fault's first-harmonic envelope amplitude "
              "reaches this (0 = off)", "(m/s^2)^2", 0.0, 1e6),
    node_spec("error_amplitude", float, 0.0, "ERROR when the decided fault's first-harmonic envelope amplitude "
              "reaches this (0 = off)", "(m/s^2)^2", 0.0, 1e6),
    node_spec("stale_timeout_s", float, 2.0, "STALE when no batch arrived for this long", "s", 0.1, 3600.0),
    node_spec("queue_depth", int, 100, "accel/batch subscription depth (best effort, KEEP_LAST)", "", 1, 10000,
              runtime=False),
    node_spec("hardware_id", str, "bearing_sim", "hardware_id of the /diagnostics status", runtime=False),
)
LEVEL_NAMES = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


def make_node_class():
    from rclpy.node import Node
    from rclpy.qos import HistoryPolicy, QoSProfile, qos_profile_sensor_data
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState, PointCloud2

    from ..analysis.streaming import StreamingMonitor

    class MonitorNode(Node):
        def __init__(self, **kwargs):
            super().__init__("bearing_monitor", **kwargs)
            self.p = declare(self, NODE_PARAMS)
            specs = {s.name: s for s in NODE_PARAMS}
            for name, spec in specs.items():
                self.p[name] = spec.check(self.p[name])
            self._check_cross(self.p)
            self._lock = threading.Lock()
            self.monitor = None
            self.fs = None
            self.frame_id = ""
            self.shaft_hz = self.p["speed_rpm"] / 60.0
            self.tacho = False
            self.expected_index = None
            self.anchor_ns = 0.0  # stream time of sample index 0
            self.samples_received = 0
            self.messages_received = 0
            self.lost_samples = 0
            self.lost_messages = 0
            self.restarts = 0
            self.gaps = 0
            self.last_batch_wall = None
            self.pushed_since_analysis = False
            self.last_result = None
            self.last_level = 0
            self.last_text = "waiting for data"
            self.last_values = {}
            self.latency_s = float("nan")
            self.max_latency_s = 0.0
            self.analyses = 0
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=self.p["queue_depth"],
                             reliability=qos_profile_sensor_data.reliability,
                             durability=qos_profile_sensor_data.durability)
            self.create_subscription(PointCloud2, M.TOPIC_BATCH, self._on_batch, qos)
            self.create_subscription(JointState, M.TOPIC_SPEED, self._on_speed, qos_profile_sensor_data)
            self.pub_spec = self.create_publisher(PointCloud2, M.TOPIC_SPECTRUM, 10)
            self.pub_metrics = self.create_publisher(PointCloud2, M.TOPIC_METRICS, 10)
            self.pub_damping = self.create_publisher(PointCloud2, M.TOPIC_DAMPING, 10)
            self.pub_diag = self.create_publisher(DiagnosticArray, M.TOPIC_DIAGNOSTICS, 10)
            self.add_on_set_parameters_callback(validator(specs, self._apply))
            self.create_timer(1.0 / self.p["publish_rate_hz"], self._analyze)
            self.create_timer(1.0, self._publish_diagnostics)

        # ------------------------------------------------------------ parameters
        def _check_cross(self, p: dict) -> None:
            lo, hi = p["band_low_hz"], p["band_high_hz"]
            if p["band_mode"] == "fixed" and not (hi > lo):
                raise ConfigError(f"band_high_hz: {hi:g} Hz must exceed band_low_hz {lo:g} Hz with band_mode fixed")
            fs = getattr(self, "fs", None)
            if fs and hi >= fs / 2:
                raise ConfigError(f"band_high_hz: {hi:g} Hz is not below the Nyquist frequency {fs / 2:g} Hz")
            if p["error_snr_db"] < p["warn_snr_db"]:
                raise ConfigError(f"error_snr_db ({p['error_snr_db']:g}) must not be below warn_snr_db "
                                  f"({p['warn_snr_db']:g})")

        def _band(self):
            mode = self.p["band_mode"]
            if mode == "fixed":
                return (self.p["band_low_hz"], self.p["band_high_hz"])
            return RESONANCE if mode == "resonance" else None

        def _apply(self, changes: dict) -> None:
            new = dict(self.p)
            new.update(changes)
            self._check_cross(new)
            with self._lock:
                old = self.p
                self.p = new
                if self.monitor is not None:
                    if new["bearing"] != old["bearing"]:
                        self.monitor = None  # rebuilt with the new geometry at the next batch
                        self.expected_index = None
                    else:
                        if new["window_s"] != old["window_s"]:
                            self.monitor.set_window(new["window_s"])
                        band_keys = ("band_mode", "band_low_hz", "band_high_hz")
                        if any(new[k] != old[k] for k in band_keys):
                            self.monitor.set_band(self._band())
                if "speed_rpm" in changes and not self.tacho:
                    self._set_speed(new["speed_rpm"] / 60.0)
            if changes:
                self.get_logger().info("parameters changed: " + ", ".join(f"{k}={v}" for k, v in changes.items()))

        # ------------------------------------------------------------ inputs
        def _set_speed(self, shaft_hz: float) -> None:
            if not math.isclose(shaft_hz, self.shaft_hz, rel_tol=1e-9):
                self.get_logger().info(f"shaft speed {self.shaft_hz * 60:g} -> {shaft_hz * 60:g} r/min")
            self.shaft_hz = shaft_hz
            if self.monitor is not None:
                self.monitor.set_shaft_speed(shaft_hz)

        def _on_speed(self, msg) -> None:
            hz = M.speed_from_msg(msg)
            if hz is None or not hz > 0:
                return
            with self._lock:
                self.tacho = True
                if not math.isclose(hz, self.shaft_hz, rel_tol=1e-9) or self.monitor is None:
                    self._set_speed(hz)

        def _on_batch(self, msg) -> None:
            b = M.batch_from_msg(msg)
            with self._lock:
                self.last_batch_wall = time.monotonic()
                self.frame_id = b.frame_id
                if self.monitor is None or self.fs != b.sample_rate_hz:
                    if self.fs is not None and self.fs != b.sample_rate_hz:
                        self.get_logger().warn(f"sample rate changed {self.fs:g} -> {b.sample_rate_hz:g} Hz")
                    self.fs = b.sample_rate_hz
                    self.monitor = StreamingMonitor(self.fs, get_bearing(self.p["bearing"]),
                                                    window_s=self.p["window_s"], band_hz=self._band(),
                                                    n_harmonics=self.p["n_harmonics"])
                    self.monitor.set_shaft_speed(self.shaft_hz)
                    self.expected_index = None
                if self.expected_index is not None and b.first_index != self.expected_index:
                    if b.first_index > self.expected_index:
                        gap = b.first_index - self.expected_index
                        self.lost_samples += gap
                        self.lost_messages += max(1, int(round(gap / b.n)))
                        self.gaps += 1
                        self.get_logger().warn(f"lost {gap} samples before index {b.first_index}",
                                               throttle_duration_sec=2.0)
                    else:
                        self.restarts += 1
                        self.get_logger().warn(f"stream restarted (index {b.first_index}, expected "
                                               f"{self.expected_index})")
                self.anchor_ns = b.stamp_ns - b.first_index * 1e9 / b.sample_rate_hz
                self.expected_index = b.first_index + b.n
                self.monitor.push(b.accel, b.first_index)
                self.samples_received += b.n
                self.messages_received += 1
                self.pushed_since_analysis = True

        # ------------------------------------------------------------ outputs
        def _analyze(self) -> None:
            with self._lock:
                if self.monitor is None or not self.pushed_since_analysis or not self.monitor.ready:
                    return
                self.pushed_since_analysis = False
                result = self.monitor.analyze()
                anchor, fs, frame = self.anchor_ns, self.fs, self.frame_id
                shaft_hz = self.shaft_hz
            end_ns = int(round(anchor + result.window_end_index * 1e9 / fs))
            self.pub_spec.publish(M.table_msg({"frequency_hz": result.frequencies_hz,
                                               "amplitude": result.envelope_spectrum}, end_ns, frame))
            rows = {k: [] for k in M.METRIC_FIELDS}
            for fault, code in M.FAULT_CODES.items():
                m = result.metrics.get(fault)
                if not m:
                    continue
                for h in m["harmonics"]:
                    rows["fault"].append(code)
                    rows["order"].append(h["order"])
                    rows["frequency_hz"].append(h["frequency_hz"])
                    rows["amplitude"].append(h["amplitude"])
                    rows["band_power"].append(m.get("band_power", float("nan")))
                    rows["snr_db"].append(m.get("snr_db", float("nan")))
            self.pub_metrics.publish(M.table_msg(rows, end_ns, frame))
            d = result.damping
            self.pub_damping.publish(M.table_msg({
                "zeta": d.zeta if d else np.nan, "zeta_std": d.zeta_std if d else np.nan,
                "ringing_hz": d.ringing_hz if d else np.nan, "n_events": d.n_events if d else 0}, end_ns, frame))
            latency = (time.time_ns() - end_ns) * 1e-9
            level, text, values = self._assess(result, shaft_hz)
            with self._lock:
                self.latency_s = latency
                self.max_latency_s = max(self.max_latency_s, latency)
                self.analyses += 1
                self.last_result = result
                self.last_level, self.last_text, self.last_values = level, text, values

        def _assess(self, result, shaft_hz: float):
            p = self.p
            values = {"shaft_hz": shaft_hz}
            ff = result.fault_frequencies
            ffd = ff.to_dict() if hasattr(ff, "to_dict") else dict(ff)
            for k in ("bpfo", "bpfi", "bsf", "ftf"):
                if k in ffd:
                    values[f"{k}_hz"] = float(ffd[k])
            for fault, m in result.metrics.items():
                for h in m["harmonics"]:
                    values[f"{fault}_{h['order']}x_amplitude"] = float(h["amplitude"])
                values[f"{fault}_snr_db"] = float(m.get("snr_db", float("nan")))
            decision = result.decision
            values["decision"] = decision
            values["confidence"] = float(result.confidence)
            if result.band_hz is not None:
                values["band_hz"] = f"{result.band_hz[0]:.0f}-{result.band_hz[1]:.0f}"
            d = result.damping
            if d is not None:
                values.update({"damping_ratio": d.zeta, "damping_ratio_std": d.zeta_std,
                               "ringing_hz": d.ringing_hz, "damping_events": d.n_events,
                               "damping_method": d.method})
            level, text = 0, "no fault detected"
            if decision in ("outer_race", "inner_race", "ball", "cage"):
                key = {"outer_race": "bpfo", "inner_race": "bpfi", "ball": "2bsf", "cage": "ftf"}[decision]
                if key not in result.metrics and key == "2bsf":
                    key = "bsf"
                m = result.metrics.get(key, {})
                snr = float(m.get("snr_db", float("-inf")))
                amp = float(m["harmonics"][0]["amplitude"]) if m.get("harmonics") else 0.0
                if snr >= p["error_snr_db"] or (p["error_amplitude"] > 0 and amp >= p["error_amplitude"]):
                    level = 2
                elif snr >= p["warn_snr_db"] or (p["warn_amplitude"] > 0 and amp >= p["warn_amplitude"]):
                    level = 1
                text = (f"{decision.replace('_', ' ')} fault indicated: {key.upper()} "
                        f"{values.get(key + '_hz', float('nan')):.2f} Hz, SNR {snr:.1f} dB, "
                        f"line {amp:.3g} (m/s^2)^2" if level else f"{decision} signature below thresholds")
            return level, text, values

        def _publish_diagnostics(self) -> None:
            with self._lock:
                since = None if self.last_batch_wall is None else time.monotonic() - self.last_batch_wall
                values = dict(self.last_values)
                values.update({
                    "samples_received": self.samples_received, "messages_received": self.messages_received,
                    "lost_messages": self.lost_messages, "lost_samples": self.lost_samples,
                    "gaps": self.gaps, "restarts": self.restarts, "window_s": self.p["window_s"],
                    "sample_rate_hz": self.fs or float("nan"), "latency_s": self.latency_s,
                    "max_latency_s": self.max_latency_s, "analyses": self.analyses,
                    "tachometer": self.tacho,
                })
                level, text = self.last_level, self.last_text
            if since is None:
                level, text = 3, "no accelerometer data received yet"
            elif since > self.p["stale_timeout_s"]:
                level, text = 3, f"stream stopped: no accel/batch for {since:.1f} s"
            values["seconds_since_data"] = since if since is not None else float("nan")
            status = M.diagnostic_status(f"{self.get_name()}: bearing {self.p['bearing']}", level, text,
                                         self.p["hardware_id"], values)
            self.pub_diag.publish(M.diagnostic_array([status], time.time_ns()))

    return MonitorNode


def main(args=None) -> int:
    from . import run_node

    return run_node("bearing_monitor", lambda: make_node_class()(), args)


if __name__ == "__main__":
    sys.exit(main())
