"""``bearing_monitor``: condition monitoring of one bearing from its ``accel/batch`` stream.

Subscribes (topics relative to the node's namespace, so ``-r __ns:=/line1/b3`` monitors that bearing) to
``accel/batch`` (``sensor_msgs/PointCloud2``, sensor-data QoS: best effort) and the tachometer ``speed``
(``sensor_msgs/JointState``), feeds :class:`bearing_sim_ros.analysis.streaming.StreamingMonitor` and, at
``publish_rate_hz``, publishes (wire formats in :mod:`bearing_sim_ros.io.wire`; every result stamped
with the time of the analysed window's last sample):

* ``monitor/indicators`` ``sensor_msgs/JointState`` -- named scalar indicators (``name[i]`` -> ``position[i]``):
  per fault line (BPFO, BPFI, BSF, 2xBSF, FTF) its frequency, harmonic amplitudes and SNR; the decided fault as
  ``decision_<kind>`` = 1 (``decision_unclear`` = 1 when fault lines are there but the kind is unclear, see
  :mod:`bearing_sim_ros.analysis.faults`; all 0 for no fault); the band's spectral kurtosis; damping ratio of the
  dominant structural mode, its uncertainty covering the band and estimator choice (``damping_ratio_std``,
  docs/damping.md), ringing frequency; RMS, kurtosis and crest factor of the window; health level.
  ``ros2 topic echo`` shows names and values; PlotJuggler plots them by name.
* ``monitor/envelope_spectrum`` ``sensor_msgs/PointCloud2`` -- the squared-envelope spectrum as a table with
  fields ``frequency_hz``, ``amplitude`` (one row per bin: the frequency axis travels with the values).
* ``/diagnostics`` ``diagnostic_msgs/DiagnosticArray`` (1 Hz) -- one status named ``<fully qualified node
  name>: bearing <preset>`` with ``hardware_id`` from the parameter, or ``bearing_sim<namespace>`` when it is
  empty. Level and message from :mod:`bearing_sim_ros.analysis.health`: OK / WARN / ERROR from the decided
  fault's line SNR and amplitude against the thresholds; STALE when the analysed data is older than
  ``max_data_age_s`` or the stream stopped for ``stale_timeout_s``; a fault of unclear kind: the level of the
  best candidate's line, the message saying the kind is unclear and why; at least WARN while malformed messages
  arrive (until 10 s after the last one). Key-values: the indicators, the decision by name (``decision``: a
  kind, ``none`` or ``unclear``; ``candidate`` the best-scoring kind, ``unclear_reasons`` why it was not named),
  the damping ratio's mode and bands (``damping_mode_hz``, ``damping_band_hz``, ``damping_ratio_range``,
  ``damping_ratio_stat_std``, ``damping_choices``, ``damping_decay_range_db``: :func:`damping_values`), stream
  counters, ``bad_messages`` and ``last_bad_message``.

Input checking: every ``accel/batch`` and ``speed`` message is validated (:class:`~bearing_sim_ros.nodes.
messages.MessageError`); a malformed one is dropped, counted, logged (throttled) and reported -- it never stops
the node. Lost or late batches are detected from the sample index (the analysis window restarts at a gap and
counts it); a smaller index than expected is a sensor restart (counted, window restarts); a tachometer change
moves the fault frequencies.

Parameters (:data:`NODE_PARAMS`) are checked at start-up (a bad value: one line naming the parameter and its
range, exit code 2) and at run time in the on-set callback (refused with the reason); accepted changes are
applied in the post-set callback. ``window_s``, the band, ``speed_rpm`` (used until a tachometer message
arrives) and the thresholds change at run time.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import threading
import time
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, qos_profile_sensor_data
from sensor_msgs.msg import JointState, PointCloud2

from ..analysis.faults import UNCLEAR
from ..analysis.health import (
    Assessment,
    HealthLevel,
    HealthThresholds,
    assess,
    assess_result,
    decided_line,
    stream_health,
)
from ..analysis.streaming import RESONANCE, StreamingMonitor
from ..model.config import ConfigError, param_specs
from ..model.geometry import get_bearing
from . import destroy_on_failed_init
from . import messages as M
from .params import declare, default_hardware_id, node_spec, validator

NODE_PARAMS = (
    # The model's own specs (type, default, unit, range, choices), with what they mean to the monitor.
    dataclasses.replace(
        param_specs()["bearing"],
        description="Bearing preset being monitored (geometry for the fault frequencies)",
        runtime=True,  # the monitor re-reads the geometry at once; the simulator needs a restart
    ),
    dataclasses.replace(
        param_specs()["speed_rpm"], description="Shaft speed used until a tachometer (speed) message arrives"
    ),
    node_spec("window_s", float, 1.0, "Analysis window length", "s", 0.05, 60.0),
    node_spec(
        "band_mode",
        str,
        "kurtogram",
        "How the demodulation band is chosen: kurtogram (fast kurtogram, "
        "Antoni 2007), resonance (around the dominant structural resonance, where the lubricant's damping "
        "shapes the envelope), fixed (band_low_hz to band_high_hz)",
        choices=("kurtogram", "resonance", "fixed"),
    ),
    node_spec("band_low_hz", float, 0.0, "Lower edge of the demodulation band with band_mode fixed", "Hz", 0.0, 1e6),
    node_spec("band_high_hz", float, 0.0, "Upper edge of the demodulation band with band_mode fixed", "Hz", 0.0, 1e6),
    node_spec("n_harmonics", int, 3, "Fault-line harmonics evaluated", "", 1, 20, runtime=False),
    node_spec("publish_rate_hz", float, 2.0, "Rate of analysis results", "Hz", 0.05, 50.0, runtime=False),
    node_spec("warn_snr_db", float, 6.0, "WARN when the decided fault's line SNR reaches this", "dB", -100.0, 200.0),
    node_spec("error_snr_db", float, 12.0, "ERROR when the decided fault's line SNR reaches this", "dB", -100.0, 200.0),
    node_spec(
        "warn_amplitude",
        float,
        0.0,
        "WARN when the decided fault's first-harmonic envelope amplitude reaches this (0 = off)",
        "(m/s^2)^2",
        0.0,
        1e6,
    ),
    node_spec(
        "error_amplitude",
        float,
        0.0,
        "ERROR when the decided fault's first-harmonic envelope amplitude reaches this (0 = off)",
        "(m/s^2)^2",
        0.0,
        1e6,
    ),
    node_spec("stale_timeout_s", float, 2.0, "STALE when no batch arrived for this long", "s", 0.1, 3600.0),
    node_spec(
        "max_data_age_s",
        float,
        5.0,
        "STALE when the analysed window's last sample is older than this "
        "(node clock minus the sample's stamp; a stream far behind after CPU starvation); 0 = never",
        "s",
        0.0,
        86400.0,
    ),
    node_spec(
        "queue_depth", int, 100, "accel/batch subscription depth (best effort, KEEP_LAST)", "", 1, 10000, runtime=False
    ),
    node_spec(
        "hardware_id",
        str,
        "",
        "hardware_id of the /diagnostics status (empty: bearing_sim followed by "
        "the node's namespace, e.g. bearing_sim/line1/b3, so that each bearing's status is distinct)",
        runtime=False,
    ),
)
SPECS = {s.name: s for s in NODE_PARAMS}
MAX_SHAFT_HZ = SPECS["speed_rpm"].max / 60.0  # a tachometer reading above the speed range is malformed
MIN_WINDOW_SAMPLES = 256  # StreamingMonitor's smallest window


def check_cross(p: dict[str, Any], sample_rate_hz: float | None = None) -> None:
    """Checks across parameters (each value is already checked on its own); raises :class:`ConfigError`."""
    lo, hi = p["band_low_hz"], p["band_high_hz"]
    if p["band_mode"] == "fixed" and not (hi > lo):
        raise ConfigError(f"band_high_hz: {hi:g} Hz must exceed band_low_hz {lo:g} Hz with band_mode fixed")
    if sample_rate_hz and p["band_mode"] == "fixed" and hi >= sample_rate_hz / 2:
        raise ConfigError(f"band_high_hz: {hi:g} Hz is not below the Nyquist frequency {sample_rate_hz / 2:g} Hz")
    if sample_rate_hz and p["window_s"] * sample_rate_hz < MIN_WINDOW_SAMPLES:
        raise ConfigError(
            f"window_s: {p['window_s']:g} s holds fewer than {MIN_WINDOW_SAMPLES} samples at {sample_rate_hz:g} Hz"
        )
    if p["error_snr_db"] < p["warn_snr_db"]:
        raise ConfigError(f"error_snr_db ({p['error_snr_db']:g}) must not be below warn_snr_db ({p['warn_snr_db']:g})")


class MonitorNode(Node):
    """The ``bearing_monitor`` node (see the module docstring)."""

    @destroy_on_failed_init
    def __init__(self, **kwargs: Any) -> None:
        super().__init__("bearing_monitor", **kwargs)
        values = declare(self, NODE_PARAMS)
        self.p = {name: SPECS[name].check(v) for name, v in values.items()}  # ConfigError names the parameter
        check_cross(self.p)
        self.hardware_id = self.p["hardware_id"] or default_hardware_id(self.get_namespace())
        self.status_name = f"{self.get_fully_qualified_name()}: bearing {self.p['bearing']}"
        self._lock = threading.Lock()
        self.monitor: StreamingMonitor | None = None
        self.fs: float | None = None
        self.frame_id = ""
        self.shaft_hz = self.p["speed_rpm"] / 60.0
        self.tacho = False
        self.expected_index: int | None = None
        self.anchor_ns = 0.0  # stream time of sample index 0
        self.samples_received = 0
        self.messages_received = 0
        self.lost_samples = 0
        self.lost_messages = 0
        self.restarts = 0
        self.gaps = 0
        self.bad_batches = 0
        self.bad_speeds = 0
        self.last_bad_reason = ""
        self.last_bad_wall: float | None = None
        self.analysis_errors = 0
        self.last_batch_wall: float | None = None
        self.pushed_since_analysis = False
        self.last_result = None
        self.last_assessment: Assessment | None = None
        self.last_values: dict[str, Any] = {}
        self.latency_s = float("nan")
        self.max_latency_s = 0.0
        self.analyses = 0
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=self.p["queue_depth"],
            reliability=qos_profile_sensor_data.reliability,
            durability=qos_profile_sensor_data.durability,
        )
        self.create_subscription(PointCloud2, M.TOPIC_BATCH, self._on_batch, qos)
        self.create_subscription(JointState, M.TOPIC_SPEED, self._on_speed, qos_profile_sensor_data)
        self.pub_spec = self.create_publisher(PointCloud2, M.TOPIC_SPECTRUM, 10)
        self.pub_indicators = self.create_publisher(JointState, M.TOPIC_INDICATORS, 10)
        self.pub_diag = self.create_publisher(DiagnosticArray, M.TOPIC_DIAGNOSTICS, 10)
        self.validate_parameters = validator(SPECS, self._check_changes)  # on-set: validates, changes nothing
        self.add_on_set_parameters_callback(self.validate_parameters)
        self.add_post_set_parameters_callback(self._apply_changes)  # post-set: applies what was accepted
        self.create_timer(1.0 / self.p["publish_rate_hz"], self._analyze)
        self.create_timer(1.0, self._publish_diagnostics)

    # ------------------------------------------------------------ parameters
    def _check_changes(self, changes: dict[str, Any]) -> None:
        """On-set: validate the set as a whole (raises ConfigError); changes nothing."""
        new = dict(self.p)
        new.update(changes)
        check_cross(new, self.fs)

    def _apply_changes(self, parameters: list[Parameter]) -> None:
        """Post-set: apply what the on-set callback accepted."""
        changes = {q.name: SPECS[q.name].check(q.value) for q in parameters if q.name in SPECS}
        changes = {k: v for k, v in changes.items() if v != self.p.get(k)}
        if not changes:
            return
        with self._lock:
            old = self.p
            new = dict(old)
            new.update(changes)
            self.p = new
            if self.monitor is not None:
                if new["bearing"] != old["bearing"]:
                    self.monitor = None  # rebuilt with the new geometry at the next batch
                    self.expected_index = None
                else:
                    try:
                        if new["window_s"] != old["window_s"]:
                            self.monitor.set_window(new["window_s"])
                        if any(new[k] != old[k] for k in ("band_mode", "band_low_hz", "band_high_hz")):
                            self.monitor.set_band(self._band())
                    except ValueError as exc:  # checked in the on-set callback; never stop the node
                        self.get_logger().error(f"could not apply {changes}: {exc}; analysis restarts")
                        self.monitor = None
                        self.expected_index = None
            if "speed_rpm" in changes and not self.tacho:
                self._set_speed(new["speed_rpm"] / 60.0)
            if "bearing" in changes:
                self.status_name = f"{self.get_fully_qualified_name()}: bearing {new['bearing']}"
        self.get_logger().info("parameters changed: " + ", ".join(f"{k}={v}" for k, v in changes.items()))

    def _band(self):
        mode = self.p["band_mode"]
        if mode == "fixed":
            return (self.p["band_low_hz"], self.p["band_high_hz"])
        return RESONANCE if mode == "resonance" else None

    # ------------------------------------------------------------ inputs
    def _bad(self, topic: str, reason: str) -> None:
        """Count, remember and log (throttled) a malformed message; the caller holds the lock."""
        if topic == M.TOPIC_BATCH:
            self.bad_batches += 1
        else:
            self.bad_speeds += 1
        self.last_bad_reason = f"{topic}: {reason}"
        self.last_bad_wall = time.monotonic()
        self.get_logger().warn(
            f"malformed {topic} message dropped ({self.bad_batches + self.bad_speeds} so far): {reason}",
            throttle_duration_sec=2.0,
        )

    def _set_speed(self, shaft_hz: float) -> None:
        if not math.isclose(shaft_hz, self.shaft_hz, rel_tol=1e-9):
            self.get_logger().info(f"shaft speed {self.shaft_hz * 60:g} -> {shaft_hz * 60:g} r/min")
        self.shaft_hz = shaft_hz
        if self.monitor is not None:
            self.monitor.set_shaft_speed(shaft_hz)

    def _on_speed(self, msg: JointState) -> None:
        with self._lock:
            try:
                hz = M.shaft_hz_from_msg(msg)
                if hz > MAX_SHAFT_HZ:
                    raise M.MessageError(
                        f"shaft speed {hz * 60:g} r/min above the range (max {MAX_SHAFT_HZ * 60:g} r/min)"
                    )
            except M.MessageError as exc:
                self._bad(M.TOPIC_SPEED, str(exc))
                return
            if hz == 0:
                return  # shaft at rest: nothing to analyse at zero speed; keep the last speed
            self.tacho = True
            if not math.isclose(hz, self.shaft_hz, rel_tol=1e-9) or self.monitor is None:
                self._set_speed(hz)

    def _on_batch(self, msg: PointCloud2) -> None:
        with self._lock:
            try:
                b = M.batch_from_msg(msg)
                if self.monitor is None or self.fs != b.sample_rate_hz:
                    monitor = self._new_monitor(b.sample_rate_hz)
            except (M.MessageError, ConfigError, ValueError) as exc:
                self._bad(M.TOPIC_BATCH, str(exc))
                return
            except Exception as exc:  # noqa: BLE001 - one message must never stop the node
                self._bad(M.TOPIC_BATCH, f"{type(exc).__name__}: {exc}")
                return
            self.last_batch_wall = time.monotonic()
            self.frame_id = b.frame_id
            if self.monitor is None or self.fs != b.sample_rate_hz:
                if self.fs is not None and self.fs != b.sample_rate_hz:
                    self.get_logger().warn(f"sample rate changed {self.fs:g} -> {b.sample_rate_hz:g} Hz")
                self.fs = b.sample_rate_hz
                self.monitor = monitor
                self.expected_index = None
            if self.expected_index is not None and b.first_index != self.expected_index:
                if b.first_index > self.expected_index:
                    gap = b.first_index - self.expected_index
                    self.lost_samples += gap
                    self.lost_messages += max(1, int(round(gap / b.n)))
                    self.gaps += 1
                    self.get_logger().warn(
                        f"lost {gap} samples before index {b.first_index}", throttle_duration_sec=2.0
                    )
                else:
                    self.restarts += 1
                    self.get_logger().warn(
                        f"stream restarted (index {b.first_index}, expected {self.expected_index})",
                        throttle_duration_sec=2.0,
                    )
            self.anchor_ns = b.stamp_ns - b.first_index * 1e9 / b.sample_rate_hz
            self.expected_index = b.first_index + b.n
            self.monitor.push(b.accel, b.first_index)
            self.samples_received += b.n
            self.messages_received += 1
            self.pushed_since_analysis = True

    def _new_monitor(self, fs: float) -> StreamingMonitor:
        """A StreamingMonitor for sample rate ``fs`` (Hz) with the current parameters; a rate the parameters
        cannot serve raises ConfigError (the batch is then counted as malformed)."""
        check_cross(self.p, fs)
        monitor = StreamingMonitor(
            fs,
            get_bearing(self.p["bearing"]),
            window_s=self.p["window_s"],
            band_hz=self._band(),
            n_harmonics=self.p["n_harmonics"],
        )
        monitor.set_shaft_speed(self.shaft_hz)
        return monitor

    # ------------------------------------------------------------ outputs
    def _analyze(self) -> None:
        with self._lock:
            if self.monitor is None or not self.pushed_since_analysis or not self.monitor.ready:
                return
            self.pushed_since_analysis = False
            anchor, fs, frame = self.anchor_ns, self.fs, self.frame_id
            shaft_hz, p = self.shaft_hz, dict(self.p)
            try:
                result = self.monitor.analyze()
            except Exception as exc:  # noqa: BLE001 - report, keep monitoring
                self.analysis_errors += 1
                self.get_logger().error(f"analysis failed: {type(exc).__name__}: {exc}", throttle_duration_sec=5.0)
                return
        end_ns = int(round(anchor + result.window_end_index * 1e9 / fs))
        age = (self.get_clock().now().nanoseconds - end_ns) * 1e-9
        assessment = assess_result(result, HealthThresholds.from_mapping(p), data_age_s=age)
        if result.decision == UNCLEAR:
            assessment = unclear_assessment(result, HealthThresholds.from_mapping(p), age)
        indicators = M.indicators_from_result(result, shaft_hz, p["n_harmonics"], int(assessment.level), age)
        self.pub_spec.publish(
            M.table_msg({"frequency_hz": result.frequencies_hz, "amplitude": result.envelope_spectrum}, end_ns, frame)
        )
        self.pub_indicators.publish(M.indicators_msg(indicators, end_ns, frame))
        values: dict[str, Any] = {"decision": result.decision, "candidate": result.candidate}
        if result.unclear_reasons:
            values["unclear_reasons"] = "; ".join(result.unclear_reasons)
        values.update(indicators)
        if result.band_hz is not None:
            values["band_hz"] = f"{result.band_hz[0]:.0f}-{result.band_hz[1]:.0f}"
        if result.damping is not None:
            values.update(damping_values(result.damping))
        latency = (time.time_ns() - end_ns) * 1e-9
        with self._lock:
            self.latency_s = latency
            self.max_latency_s = max(self.max_latency_s, latency)
            self.analyses += 1
            self.last_result = result
            self.last_assessment, self.last_values = assessment, values

    def _publish_diagnostics(self) -> None:
        with self._lock:
            now = time.monotonic()
            idle = None if self.last_batch_wall is None else now - self.last_batch_wall
            bad_age = None if self.last_bad_wall is None else now - self.last_bad_wall
            values = dict(self.last_values)
            values.update(
                {
                    "samples_received": self.samples_received,
                    "messages_received": self.messages_received,
                    "lost_messages": self.lost_messages,
                    "lost_samples": self.lost_samples,
                    "gaps": self.gaps,
                    "restarts": self.restarts,
                    "window_s": self.p["window_s"],
                    "sample_rate_hz": self.fs or float("nan"),
                    "latency_s": self.latency_s,
                    "max_latency_s": self.max_latency_s,
                    "analyses": self.analyses,
                    "analysis_errors": self.analysis_errors,
                    "tachometer": self.tacho,
                    "bad_messages": self.bad_batches + self.bad_speeds,
                    "bad_batch_messages": self.bad_batches,
                    "bad_speed_messages": self.bad_speeds,
                    "last_bad_message": self.last_bad_reason,
                }
            )
            assessment, reason, p = self.last_assessment, self.last_bad_reason, self.p
            name, hardware_id = self.status_name, self.hardware_id
        level, text = stream_health(assessment, HealthThresholds.from_mapping(p), idle, bad_age, reason)
        values["health"] = HealthLevel(level).name
        values["seconds_since_data"] = idle if idle is not None else float("nan")
        status = M.diagnostic_status(name, int(level), text, hardware_id, values)
        self.pub_diag.publish(M.diagnostic_array([status], time.time_ns()))


def damping_values(d: Any) -> dict[str, Any]:
    """The ``/diagnostics`` key-values of a window's damping estimate (``d`` a
    :class:`~bearing_sim_ros.analysis.damping.ModeDamping`, or a plain ``DampingEstimate`` which gives only the
    method): which mode was measured (``damping_mode_hz``, Hz), in which bands (``damping_band_hz``, the union,
    Hz), the range of the band x method choices (``damping_ratio_range``), how many counted
    (``damping_choices``), the largest statistical error of one choice (``damping_ratio_stat_std``) and how far
    the ring-downs stand above the band's floor (``damping_decay_range_db``, dB); the indicator
    ``damping_ratio_std`` is the total uncertainty that covers the choices."""
    out: dict[str, Any] = {"damping_method": d.method}
    mode_hz = getattr(d, "mode_hz", None)
    if mode_hz is None:
        return out
    out.update(
        {
            "damping_mode_hz": float(mode_hz),
            "damping_band_hz": f"{d.band_hz[0]:.0f}-{d.band_hz[1]:.0f}",
            "damping_ratio_range": f"{d.zeta_low:.4f}-{d.zeta_high:.4f}",
            "damping_ratio_stat_std": float(d.zeta_stat_std),
            "damping_choices": f"{d.n_accepted} of {len(d.choices)}",
            "damping_decay_range_db": float(d.decay_range_db),
        }
    )
    return out


def unclear_assessment(result: Any, thresholds: HealthThresholds, data_age_s: float | None = None) -> Assessment:
    """The health of a window whose fault kind is 'unclear': the level the best candidate's line would give
    (strong lines still warn, whatever their kind), the message saying that the kind is unclear and why
    (``result`` a :class:`~bearing_sim_ros.analysis.streaming.MonitorResult`; ``data_age_s`` in s)."""
    a = assess(result.candidate, decided_line(result.candidate, result.metrics), thresholds, data_age_s)
    why = "; ".join(result.unclear_reasons)
    return dataclasses.replace(a, message=f"fault kind unclear ({why}); best candidate: {a.message}", decision=UNCLEAR)


def main(args: list[str] | None = None) -> int:
    """``ros2 run bearing_sim_ros bearing_monitor [--ros-args ...]``; returns the exit code."""
    from . import run_node

    return run_node("bearing_monitor", MonitorNode, args)


if __name__ == "__main__":
    sys.exit(main())
