"""``bearing_sensor``: the virtual accelerometer on a defective bearing, streamed over ROS 2.

Parameters: every simulator parameter of :func:`bearing_sim_ros.model.config.param_specs` under its own name
(runtime ones -- ``load_n``, ``speed_rpm``, ``grease``, ``temperature_c``, ``damping_ns_per_m``,
``noise_stddev``, the defect widths; ``bearing_sensor --help`` lists them -- change while running, all others
need a restart), plus the node-only ones in
:data:`NODE_PARAMS`. A whole number is accepted for a double parameter and a number for a string one. A
change is validated as a whole (:meth:`BearingSimulator.check_update` on the candidate configuration: values,
cross-field rules, step stability) in the set-parameters callback, which answers at once; the stream thread
installs the checked configuration between two batches without validating it again (several requests that
arrive during one batch take effect together). A bad value is refused with the reason and changes nothing;
setting a fixed parameter to its current value is a no-op.

Topics (relative, so a namespace ``-r __ns:=/line1/bearing3`` moves them all; the wire format in
:mod:`bearing_sim_ros.io.wire`, the messages built by :mod:`bearing_sim_ros.nodes.messages`):

* ``accel/batch`` ``sensor_msgs/PointCloud2`` -- batches of ``samples_per_message`` samples, system-default
  (reliable) QoS per REP 2003.
* ``speed`` ``sensor_msgs/JointState`` -- tachometer, one per batch, stamped at the batch's first sample.
* ``imu`` ``sensor_msgs/Imu`` -- one per sample, only while ``publish_imu`` is true (low rates only); the
  publisher exists only then (created / destroyed when the parameter changes).
* ``/diagnostics`` ``diagnostic_msgs/DiagnosticArray`` -- real-time factor, late messages, skips, samples
  published, model state.

Timing: sample n is stamped ``start + n / fs`` exactly. With ``realtime`` (default) each batch is published as
soon as the wall-clock time of its last sample has passed. When the model cannot keep up, batches come late
(each late one is counted, logged (throttled) and reported in ``/diagnostics``), but the lag is bounded by
``max_lag_s``: when the batch about to be computed would already be more than ``max_lag_s`` behind the wall
clock, the stream skips ahead -- the sample index jumps to where the wall clock is (a gap that subscribers
count as lost samples), logged as a WARN and counted in ``/diagnostics`` (``skips``, ``samples_skipped``).
The model is not advanced through the skipped samples (that would cost the very computation it lacks); its
time base is re-anchored instead: it continues from its state, so the signal stays physical, and the stream
time runs ``samples_skipped / fs`` ahead of the model time (``model.simulated_time_s`` in ``/diagnostics``).
``samples_per_message`` is bounded so that the stream needs at most 500 messages/s (per-message overhead, not
the model, would otherwise set the pace). ``realtime:=false`` produces as fast as possible (stamps stay on
the stream's own time base; no skips; ``accel/batch`` keep-all, so a slow reliable reader loses nothing).

Scenario: ``scenario_file`` (read-only) makes the stream follow a scenario file in real time (load, speed,
grease, a growing defect; :mod:`bearing_sim_ros.nodes.scenario_driver`): its current values are in
``/diagnostics`` (``scenario.*``), the parameters it drives keep their base values and refuse run-time sets.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState, PointCloud2

from ..model.config import ConfigError, param_specs
from ..model.simulator import BearingSimulator, CheckedUpdate
from . import destroy_on_failed_init
from . import messages as M
from .paced_stream import PacedStream
from .params import declare, declare_config, default_hardware_id, node_spec, sensor_param_specs, validator
from .scenario_driver import SCENARIO_PARAM, ScenarioDriver

#: Most accel/batch messages per second the stream may need (``sample_rate_hz / samples_per_message``).
MAX_MESSAGES_PER_S = 500.0

NODE_PARAMS = (
    node_spec(
        "samples_per_message",
        int,
        1000,
        "Accelerometer samples per accel/batch message (at most "
        f"{MAX_MESSAGES_PER_S:g} messages/s: at least sample_rate_hz / {MAX_MESSAGES_PER_S:g})",
        "",
        2,
        100000,
    ),
    node_spec("frame_id", str, "bearing_accel", "Frame of the accelerometer (z = measuring axis, up)", runtime=False),
    node_spec(
        "hardware_id",
        str,
        "",
        "hardware_id of the /diagnostics status (empty: bearing_sim followed by "
        "the namespace, e.g. bearing_sim/line1/b3)",
        runtime=False,
    ),
    node_spec("publish_imu", bool, False, "Also publish one sensor_msgs/Imu per sample on imu (low rates only)"),
    node_spec(
        "realtime", bool, True, "Pace the stream at wall-clock speed (false = as fast as possible)", runtime=False
    ),
    node_spec(
        "late_tolerance_s",
        float,
        0.02,
        "A batch published later than this after its last sample's time counts as late",
        "s",
        0.0,
        60.0,
    ),
    node_spec(
        "max_lag_s",
        float,
        1.0,
        "Largest lag behind the wall clock (realtime): further behind, the "
        "stream skips ahead (a marked gap in the sample index, counted in /diagnostics)",
        "s",
        0.01,
        3600.0,
    ),
    node_spec(
        "wait_for_subscribers",
        int,
        0,
        "Start streaming only once accel/batch has this many "
        "subscribers (so a recorder gets sample 0); 0 = start at once",
        "",
        0,
        1000,
        runtime=False,
    ),
    node_spec(
        "wait_timeout_s",
        float,
        30.0,
        "Start anyway after waiting this long for subscribers",
        "s",
        0.0,
        3600.0,
        runtime=False,
    ),
    node_spec("diagnostics_period_s", float, 1.0, "Period of the /diagnostics status", "s", 0.05, 60.0, runtime=False),
    SCENARIO_PARAM,
)


def all_specs() -> dict:
    """Simulator and node parameters of the sensor (with the sensor's defaults: realism realistic), by name."""
    specs = sensor_param_specs()
    specs.update({s.name: s for s in NODE_PARAMS})
    return specs


def check_message_rate(samples_per_message: int, sample_rate_hz: float) -> None:
    """Refuse a batch size that needs more than :data:`MAX_MESSAGES_PER_S` messages/s; raise ConfigError."""
    rate = sample_rate_hz / samples_per_message
    if rate > MAX_MESSAGES_PER_S:
        need = math.ceil(sample_rate_hz / MAX_MESSAGES_PER_S)
        raise ConfigError(
            f"samples_per_message: {samples_per_message} at sample_rate_hz {sample_rate_hz:g} Hz means "
            f"{rate:.0f} messages/s; at most {MAX_MESSAGES_PER_S:g}/s (per-message overhead would set the "
            f"pace): use samples_per_message >= {need}"
        )


class SensorNode(PacedStream, Node):
    """The sensor node: a simulator, a stream thread that paces and publishes its batches, parameters.

    Threads: the executor (parameter services, diagnostics timer) and the stream thread. They share only
    ``_pending`` / ``_target`` (under ``_plock``, held for microseconds) and counters; the simulator is
    touched by the stream thread alone (after construction), so a parameter request never waits for a batch.
    """

    @destroy_on_failed_init
    def __init__(self, **kwargs: Any):
        super().__init__("bearing_sensor", **kwargs)
        values = declare(self, NODE_PARAMS)  # raises ConfigError naming the parameter and its range
        config = declare_config(self)
        check_message_rate(values["samples_per_message"], float(config["sample_rate_hz"]))
        t0 = time.perf_counter()
        self.sim = BearingSimulator(config)  # ConfigError from the step-stability check: one line
        self.get_logger().info(
            f"simulator ready in {time.perf_counter() - t0:.1f} s: fs {self.sim.sample_rate_hz:g} Hz, "
            f"{config['bearing']} at {config['speed_rpm']:g} r/min, grease {config['grease']}"
        )
        self.fs = float(self.sim.sample_rate_hz)
        self.scenario = ScenarioDriver.create(values["scenario_file"], config, self.fs)  # None without a file
        self.frame_id = values["frame_id"]
        self._values = dict(values)  # node values as the stream thread uses them
        self._plock = threading.Lock()
        self._target = config  # configuration after every accepted change (applied or pending)
        self._target_values = dict(values)
        self._pending_sim: dict[str, Any] = {}
        self._pending_checked: CheckedUpdate | None = None
        self._pending_node: dict[str, Any] = {}
        self._accepted: tuple | None = None
        self._stop = threading.Event()
        self.pub_batch = self.create_publisher(PointCloud2, M.TOPIC_BATCH, M.batch_qos(values["realtime"]))
        self.pub_speed = self.create_publisher(JointState, M.TOPIC_SPEED, 10)
        self.pub_imu = self.create_publisher(Imu, M.TOPIC_IMU, 1000) if values["publish_imu"] else None
        self.pub_diag = self.create_publisher(DiagnosticArray, M.TOPIC_DIAGNOSTICS, 10)
        self.add_on_set_parameters_callback(
            validator(all_specs(), self._validate, current=lambda name: self.get_parameter(name).value)
        )
        self.add_post_set_parameters_callback(self._commit)
        self.init_stream_counters()
        self._model_diag = self.sim.diagnostics()
        self.create_timer(values["diagnostics_period_s"], self._publish_diagnostics)
        self._thread = threading.Thread(target=self.run_stream, name="bearing_sensor_stream", daemon=True)
        self._thread.start()

    # ---------------------------------------------------------------- parameters
    def _validate(self, changes: dict) -> None:
        """On-set callback body: validate the changes against everything accepted so far; cheap (no lock
        held across a batch). Raises ConfigError with the reason; on success the changes wait for
        :meth:`_commit` (rclpy calls it once the values are stored)."""
        sim_changes = {k: v for k, v in changes.items() if k in param_specs()}
        node_changes = {k: v for k, v in changes.items() if k not in param_specs()}
        if self.scenario is not None:
            self.scenario.check_user_changes(sim_changes)  # the parameters it drives are not the user's
        with self._plock:
            base = self._target
            values = {**self._target_values, **node_changes}
        # Each value was checked by its spec (params.validator, which answers with the reason); here the whole
        # candidate configuration, once: cross-field rules, derived model, stable step. check_update reads only
        # `base` (the stream thread owns the simulator's state).
        checked = self.sim.check_update(sim_changes, base=base, values_checked=True) if sim_changes else None
        check_message_rate(values["samples_per_message"], self.fs)
        self._accepted = (checked, sim_changes, node_changes)

    def _commit(self, parameters) -> None:
        """Post-set callback: queue the accepted changes for the stream thread (applied between batches)."""
        accepted, self._accepted = self._accepted, None
        if accepted is None:
            return
        checked, sim_changes, node_changes = accepted
        if not sim_changes and not node_changes:
            return
        with self._plock:
            self.changes_committed += 1
            if checked is not None:
                self._target = checked.config
                self._pending_checked = checked  # built on every change accepted before: the latest is enough
            self._target_values.update(node_changes)
            self._pending_sim.update(sim_changes)
            self._pending_node.update(node_changes)
        self.get_logger().info(
            "parameters changed: " + ", ".join(f"{k}={v}" for k, v in {**sim_changes, **node_changes}.items())
        )

    def _apply_pending(self) -> None:
        """In the stream thread, between batches: apply every change accepted since the last batch."""
        with self._plock:
            sim_changes, self._pending_sim = self._pending_sim, {}
            checked, self._pending_checked = self._pending_checked, None
            node_changes, self._pending_node = self._pending_node, {}
        if sim_changes and self.scenario is None:
            self.sim.apply_update(checked)  # validated as a whole when accepted: installed as it is
        elif sim_changes:
            # A scenario has moved the parameters it drives since: the user's changes join its current values
            # (a configuration not checked yet; ConfigError changes nothing).
            self.sim.update(sim_changes)
        if node_changes:
            self._values.update(node_changes)
            if "publish_imu" in node_changes:
                if self._values["publish_imu"] and self.pub_imu is None:
                    self.pub_imu = self.create_publisher(Imu, M.TOPIC_IMU, 1000)
                elif not self._values["publish_imu"] and self.pub_imu is not None:
                    pub, self.pub_imu = self.pub_imu, None
                    self.destroy_publisher(pub)
        if sim_changes or node_changes:
            self.changes_applied += 1

    # ---------------------------------------------------------------- streaming (nodes/paced_stream.py)
    def _subscriber_count(self) -> int:
        return self.pub_batch.get_subscription_count()

    def _prepare_stream(self) -> None:
        if self.sim.config["effects.slip.enabled"]:
            # numba's random generator (the slip jitter) is per thread, seeded by the simulator's constructor
            # in the thread that builds it: rebuilt here, the stream is the seeded one, the same as offline
            self.sim = BearingSimulator(self.sim.config)

    def _compute_batch(self, first: int, n: int) -> tuple[np.ndarray, float, float]:
        if self.scenario is not None:
            self.scenario.apply(self.sim, first)  # the scenario's values at this batch's time
        accel = self.sim.advance(n)
        self._model_diag = self.sim.diagnostics()
        return accel, float(self.sim.config["speed_rpm"]) / 60.0, float(self.sim.config["noise_stddev"])

    def _publish_batch(self, batch: tuple[np.ndarray, float, float], first: int, stamp_ns: int) -> None:
        accel, shaft_hz, noise = batch
        msg = M.batch_msg(accel, first, self.fs, stamp_ns, self.frame_id)
        self.pub_speed.publish(M.speed_msg(shaft_hz, stamp_ns, self.frame_id))
        self.pub_batch.publish(msg)
        pub_imu = self.pub_imu
        if pub_imu is not None:
            for m in M.imu_msgs(accel, first, self.fs, self.start_ns, self.frame_id, noise):
                pub_imu.publish(m)

    # ---------------------------------------------------------------- diagnostics
    def _publish_diagnostics(self) -> None:
        values = self.stream_statistics()
        values.update({f"model.{k}": v for k, v in self._model_diag.items()})
        if self.scenario is not None:
            values.update(self.scenario.diagnostics())
        level, text = self.stream_health()
        # the fully qualified name and a per-namespace hardware_id tell several bearings apart
        status = M.diagnostic_status(
            f"{self.get_fully_qualified_name()}: accelerometer stream",
            level,
            text,
            self._values["hardware_id"] or default_hardware_id(self.get_namespace()),
            values,
        )
        self.pub_diag.publish(M.diagnostic_array([status], time.time_ns()))

    def stop(self) -> None:
        """Stop the stream thread (at the end of the batch being computed)."""
        self._stop.set()
        self._thread.join(timeout=5.0)


def main(args: list[str] | None = None) -> int:
    """Entry point of ``bearing_sensor`` (``ros2 run bearing_sim_ros bearing_sensor``); returns the exit code."""
    from . import run_node

    def close(node: SensorNode) -> None:
        node.stop()
        print(
            f"bearing_sensor: published {node.samples_published} samples in {node.messages_published} "
            f"messages ({node.messages_late} late, {node.skips} skips, {node.samples_skipped} samples "
            f"skipped; {node.changes_committed} parameter changes applied at {node.changes_applied} batch "
            f"boundaries)",
            flush=True,
        )

    return run_node("bearing_sensor", SensorNode, args, close=close, doc=__doc__, specs=list(all_specs().values()))


if __name__ == "__main__":
    sys.exit(main())
