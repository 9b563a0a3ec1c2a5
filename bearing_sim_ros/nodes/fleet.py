"""``bearing_fleet``: several virtual bearings in one node, advanced by one kernel call per batch.

    ros2 run bearing_sim_ros bearing_fleet --ros-args -p bearings:=de,fe -p fe.load_n:=300 -p de.speed_rpm:=1500

Parameters:

* ``bearings`` -- the bearings' names, comma-separated (``de,fe``; letters, digits, underscores, starting
  with a letter); fixed while running.
* per bearing ``<name>.<parameter>`` for every simulator parameter of
  :func:`bearing_sim_ros.model.config.param_specs` except ``sample_rate_hz`` (``de.load_n``, ``fe.grease``,
  ``fe.defect.depth_mm``, ...), with the same descriptors, ranges and run-time rules as ``bearing_sensor``'s
  (``ros2 param set /bearing_fleet de.load_n 900`` changes de only), plus ``<name>.frame_id`` (empty:
  ``<name>_accel``) and ``<name>.hardware_id`` (empty: ``bearing_sim`` followed by the node's namespace and
  the name, e.g. ``bearing_sim/line1/de``); with ``<name>.effects.slip.enabled`` the slip jitter is drawn
  from one generator shared by the bearings (seeded with the first bearing's seed), not the bearing's own;
* shared: ``sample_rate_hz`` (one stream clock for all bearings) and the stream parameters of
  ``bearing_sensor`` (``samples_per_message``, ``realtime``, ``late_tolerance_s``, ``max_lag_s``,
  ``wait_for_subscribers`` -- subscribers of EVERY bearing's accel/batch --, ``wait_timeout_s``,
  ``diagnostics_period_s``) and ``parallel`` (the bearings on numba's threads, one per core; fixed).

A change is validated as a whole in the set-parameters callback (each value against its spec, then each
touched bearing's candidate configuration and its step-stability check, once); a bad value is refused with the
reason and nothing of the request is applied; the stream thread installs accepted configurations between two
batches without validating them again.

Topics, relative to the node's namespace, per bearing ``<name>``: ``<name>/accel/batch``
(``sensor_msgs/PointCloud2``) and ``<name>/speed`` (``sensor_msgs/JointState``), the same messages as
``bearing_sensor`` (wire format: :mod:`bearing_sim_ros.io.wire`), so ``bearing_monitor -r __ns:=/de``
(or a launch ``namespace``) monitors bearing de; ``/diagnostics`` -- one status per bearing, named ``<fully
qualified node name>/<name>: accelerometer stream`` with the bearing's hardware_id. No ``imu`` topic.

Timing and the lag policy are ``bearing_sensor``'s (see its ``--help``): every batch of every bearing covers
the same sample indices; a batch is late for all bearings at once, and a skip ahead skips all of them.
"""

from __future__ import annotations

import dataclasses
import re
import sys
import threading
import time
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState, PointCloud2

from ..model.config import ConfigError, ParamSpec, SimConfig, param_specs
from ..model.fleet import FleetSimulator
from ..model.simulator import CheckedUpdate
from . import destroy_on_failed_init
from . import messages as M
from .paced_stream import PacedStream
from .params import declare, default_hardware_id, node_spec, sensor_defaults, sensor_param_specs, validator
from .sensor import NODE_PARAMS as SENSOR_PARAMS
from .sensor import check_message_rate

NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
MAX_BEARINGS = 64
_SHARED_STREAM = (
    "samples_per_message",
    "realtime",
    "late_tolerance_s",
    "max_lag_s",
    "wait_for_subscribers",
    "wait_timeout_s",
    "diagnostics_period_s",
)
_SENSOR = {s.name: s for s in SENSOR_PARAMS}
BEARINGS_SPEC = node_spec(
    "bearings",
    str,
    "de,fe",
    "Names of the bearings, comma-separated (each: topics <name>/accel/batch, <name>/speed; parameters "
    "<name>.<simulator parameter>)",
    runtime=False,
)
NODE_PARAMS: tuple[ParamSpec, ...] = (
    BEARINGS_SPEC,
    dataclasses.replace(
        param_specs()["sample_rate_hz"], description="Output sample rate of every bearing (one stream clock)"
    ),
    *(_SENSOR[n] for n in _SHARED_STREAM),
    node_spec(
        "parallel",
        bool,
        False,
        "Advance the bearings on numba's threads (one per core, NUMBA_NUM_THREADS) instead of one after the "
        "other in the stream thread; the same output",
        runtime=False,
    ),
)
BEARING_NODE_PARAMS: tuple[ParamSpec, ...] = (
    node_spec("frame_id", str, "", "Frame of the bearing's accelerometer (empty: <name>_accel)", runtime=False),
    node_spec(
        "hardware_id",
        str,
        "",
        "hardware_id of the bearing's /diagnostics status (empty: bearing_sim followed by the namespace and "
        "the name, e.g. bearing_sim/line1/de)",
        runtime=False,
    ),
)
_SIM_PER_BEARING = tuple(s for n, s in sensor_param_specs().items() if n != "sample_rate_hz")
_BEARING_LOCAL = {s.name for s in BEARING_NODE_PARAMS}


def parse_bearings(text: str) -> list[str]:
    """``"de, fe"`` -> ``["de", "fe"]``; raises :class:`ConfigError` for an empty list, a duplicate or a name
    that is not a ROS name token."""
    names = [n.strip() for n in str(text).split(",") if n.strip()]
    if not names:
        raise ConfigError("bearings: give at least one name, e.g. de,fe")
    for n in names:
        if not NAME_RE.match(n):
            raise ConfigError(
                f"bearings: {n!r} is not a valid name (letters, digits and underscores, starting with a letter)"
            )
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"bearings: {dup[0]!r} is given twice")
    if len(names) > MAX_BEARINGS:
        raise ConfigError(f"bearings: {len(names)} names; at most {MAX_BEARINGS}")
    return names


def bearing_specs(name: str) -> list[ParamSpec]:
    """The parameters of bearing ``name``: every simulator parameter but sample_rate_hz, frame_id and
    hardware_id, each named ``<name>.<parameter>``."""
    return [dataclasses.replace(s, name=f"{name}.{s.name}") for s in (*_SIM_PER_BEARING, *BEARING_NODE_PARAMS)]


class FleetNode(PacedStream, Node):
    """The fleet node: a :class:`FleetSimulator`, a stream thread that paces and publishes every bearing's
    batches, parameters. As in ``bearing_sensor``, the executor and the stream thread share only the pending
    changes (under ``_plock``, held for microseconds) and counters; the simulators are touched by the stream
    thread alone after construction."""

    SKIP_SCOPE = " of every bearing"
    MODEL_NAME = "fleet"

    @destroy_on_failed_init
    def __init__(self, **kwargs: Any):
        super().__init__("bearing_fleet", **kwargs)
        names = parse_bearings(declare(self, [BEARINGS_SPEC])["bearings"])
        values = declare(self, NODE_PARAMS[1:])
        fs = float(values["sample_rate_hz"])
        check_message_rate(values["samples_per_message"], fs)
        self.names = names
        self.specs: dict[str, ParamSpec] = {s.name: s for s in NODE_PARAMS}
        configs: dict[str, SimConfig] = {}
        self.local: dict[str, dict[str, Any]] = {}
        for name in names:
            specs = bearing_specs(name)
            self.specs.update({s.name: s for s in specs})
            # raises ConfigError naming <name>.<parameter> and its range
            got = declare(self, specs, sensor_defaults(self, f"{name}.", fs))
            plen = len(name) + 1
            sim_values = {k[plen:]: v for k, v in got.items() if k[plen:] not in _BEARING_LOCAL}
            sim_values["sample_rate_hz"] = fs
            try:
                configs[name] = SimConfig(sim_values)
            except ConfigError as exc:
                raise ConfigError(f"{name}.{exc}") from None
            self.local[name] = {k[plen:]: v for k, v in got.items() if k[plen:] in _BEARING_LOCAL}
        t0 = time.perf_counter()
        self.fleet = FleetSimulator(configs, parallel=values["parallel"])  # a ConfigError names the bearing
        self.get_logger().info(
            f"fleet of {len(names)} bearings ready in {time.perf_counter() - t0:.1f} s: fs {fs:g} Hz, "
            + ", ".join(
                f"{n} ({c['bearing']}, {c['load_n']:g} N, {c['speed_rpm']:g} r/min)" for n, c in configs.items()
            )
        )
        self.fs = fs
        ns = self.get_namespace().rstrip("/")
        self.frame = {n: self.local[n]["frame_id"] or f"{n}_accel" for n in names}
        self.hardware = {n: self.local[n]["hardware_id"] or default_hardware_id(f"{ns}/{n}") for n in names}
        self._values = dict(values)
        self._plock = threading.Lock()
        self._target: dict[str, SimConfig] = dict(configs)  # after every accepted change (applied or pending)
        self._target_values = dict(values)
        self._pending_sim: dict[str, CheckedUpdate] = {}
        self._pending_node: dict[str, Any] = {}
        self._accepted: tuple | None = None
        self._stop = threading.Event()
        self.pub_batch = {
            n: self.create_publisher(PointCloud2, f"{n}/{M.TOPIC_BATCH}", M.batch_qos(self._values["realtime"]))
            for n in names
        }
        self.pub_speed = {n: self.create_publisher(JointState, f"{n}/{M.TOPIC_SPEED}", 10) for n in names}
        self.pub_diag = self.create_publisher(DiagnosticArray, M.TOPIC_DIAGNOSTICS, 10)
        self.add_on_set_parameters_callback(
            validator(self.specs, self._validate, current=lambda p: self.get_parameter(p).value)
        )
        self.add_post_set_parameters_callback(self._commit)
        self.init_stream_counters()  # samples_published, messages_published: per bearing (the same indices)
        self._model_diag = {n: self.fleet.diagnostics(n) for n in names}
        self.create_timer(values["diagnostics_period_s"], self._publish_diagnostics)
        self._thread = threading.Thread(target=self.run_stream, name="bearing_fleet_stream", daemon=True)
        self._thread.start()

    # ---------------------------------------------------------------- parameters
    def _split(self, changes: dict) -> tuple[dict[str, dict[str, Any]], dict[str, Any]]:
        """Changes -> ({bearing: {simulator parameter: value}}, {shared parameter: value})."""
        per: dict[str, dict[str, Any]] = {}
        shared: dict[str, Any] = {}
        for key, value in changes.items():
            head, _, rest = key.partition(".")
            if rest and head in self.fleet.sims:
                per.setdefault(head, {})[rest] = value
            else:
                shared[key] = value
        return per, shared

    def _validate(self, changes: dict) -> None:
        """On-set callback body: validate every touched bearing's candidate configuration against everything
        accepted so far (one SimConfig and one step-stability check each); raises ConfigError naming the
        bearing; changes nothing (the accepted result waits for :meth:`_commit`)."""
        per, shared = self._split(changes)
        with self._plock:
            bases = {n: self._target[n] for n in per}
            values = {**self._target_values, **shared}
        accepted: dict[str, CheckedUpdate] = {}
        for name, sim_changes in per.items():
            try:
                # each value checked by its spec in params.validator already: the whole configuration here
                accepted[name] = self.fleet.check(name, sim_changes, base=bases[name], values_checked=True)
            except ConfigError as exc:
                raise ConfigError(f"{name}.{exc}") from None
        check_message_rate(values["samples_per_message"], self.fs)
        self._accepted = (accepted, shared, changes)

    def _commit(self, parameters) -> None:
        """Post-set callback: queue the accepted changes for the stream thread (applied between batches)."""
        accepted, self._accepted = self._accepted, None
        if accepted is None:
            return
        configs, shared, changes = accepted
        if not configs and not shared:
            return
        with self._plock:
            self.changes_committed += 1
            for name, cd in configs.items():
                self._target[name] = cd.config
                self._pending_sim[name] = cd
            self._target_values.update(shared)
            self._pending_node.update(shared)
        self.get_logger().info("parameters changed: " + ", ".join(f"{k}={v}" for k, v in changes.items()))

    def _apply_pending(self) -> None:
        """In the stream thread, between batches: install every configuration accepted since the last batch."""
        with self._plock:
            sims, self._pending_sim = self._pending_sim, {}
            node, self._pending_node = self._pending_node, {}
        for name, checked in sims.items():
            self.fleet.apply(name, checked)
        self._values.update(node)
        if sims or node:
            self.changes_applied += 1

    # ---------------------------------------------------------------- streaming
    # ---------------------------------------------------------------- streaming (nodes/paced_stream.py)
    def _subscriber_count(self) -> int:
        """The fewest subscribers of any bearing's accel/batch (``wait_for_subscribers`` counts on each)."""
        return min(p.get_subscription_count() for p in self.pub_batch.values())

    def _prepare_stream(self) -> None:
        self.fleet.seed_thread()  # numba's generator (the slip jitter) is per thread: seeded in this one

    def _compute_batch(self, first: int, n: int) -> dict[str, np.ndarray]:
        accel = self.fleet.advance(n)  # one kernel call for every bearing
        self._model_diag = {name: self.fleet.diagnostics(name) for name in self.names}
        return accel

    def _publish_batch(self, batch: dict[str, np.ndarray], first: int, stamp_ns: int) -> None:
        for name in self.names:
            sim = self.fleet.sims[name]
            frame = self.frame[name]
            self.pub_speed[name].publish(M.speed_msg(float(sim.config["speed_rpm"]) / 60.0, stamp_ns, frame))
            self.pub_batch[name].publish(M.batch_msg(batch[name], first, self.fs, stamp_ns, frame))

    # ---------------------------------------------------------------- diagnostics
    def _publish_diagnostics(self) -> None:
        shared = {"bearings": len(self.names), **self.stream_statistics()}
        level, text = self.stream_health()
        fqn = self.get_fully_qualified_name()
        model = self._model_diag
        statuses = []
        for name in self.names:
            values = dict(shared)
            values.update({f"model.{k}": v for k, v in model[name].items()})
            statuses.append(
                M.diagnostic_status(f"{fqn}/{name}: accelerometer stream", level, text, self.hardware[name], values)
            )
        self.pub_diag.publish(M.diagnostic_array(statuses, time.time_ns()))

    def stop(self) -> None:
        """Stop the stream thread (at the end of the batch being computed)."""
        self._stop.set()
        self._thread.join(timeout=5.0)


def all_specs() -> list[ParamSpec]:
    """The parameters ``--help`` lists: the shared ones, then one bearing's (named ``<name>.``)."""
    return [*NODE_PARAMS, *bearing_specs("<name>")]


def main(args: list[str] | None = None) -> int:
    """Entry point of ``bearing_fleet`` (``ros2 run bearing_sim_ros bearing_fleet``); returns the exit code."""
    from . import run_node

    def close(node: FleetNode) -> None:
        node.stop()
        print(
            f"bearing_fleet: {len(node.names)} bearings, published {node.samples_published} samples each in "
            f"{node.messages_published} batches ({node.messages_late} late, {node.skips} skips, "
            f"{node.samples_skipped} samples skipped; {node.changes_committed} parameter changes)",
            flush=True,
        )

    return run_node("bearing_fleet", FleetNode, args, close=close, doc=__doc__, specs=all_specs())


if __name__ == "__main__":
    sys.exit(main())
