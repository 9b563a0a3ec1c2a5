"""``bearing_recorder``: record chosen topics into a rosbag2-compatible MCAP bag directory.

A small stand-in for ``ros2 bag record`` (not installable from PyPI): it subscribes to each topic in ``topics``
as soon as a publisher appears (type and offered QoS taken from the graph, like rosbag2; the offered profiles
are stored in rosbag2 Jazzy's spelling, e.g. ``reliability: reliable``, ``durability: volatile``), stores the
serialized CDR bytes unchanged (``raw`` subscriptions: no decode/encode) with the receive time as log time and
the publisher's source timestamp as publish time, and on shutdown -- SIGINT, SIGTERM or the end of
``duration_s`` -- finishes the MCAP summary (Statistics, indexes) and writes ``metadata.yaml`` (rosbag2
version 9). The bag is written by :class:`bearing_sim_ros.io.rosbag.BagWriter`; ``ros2 bag info`` and
``rosbags`` read it.

Crash safety: the open MCAP chunk is closed, written and fsync'ed at least every ``flush_period_s`` (1 s)
-- or sooner when it reaches 768 KiB -- and ``metadata.yaml`` is rewritten then; after a ``kill -9`` or a power
loss the bag holds everything received up to the last flush (at most ~``flush_period_s`` + 0.1 s is lost), the
readers of this package read it with a warning, and ``bearing-sim bag reindex BAG`` makes it complete again.
A write error (a full disk) stops the recording with one line on stderr and exit code 1; what was flushed
stays readable.

Parameters: ``output`` (bag directory or ``.mcap`` file; default ``bearing_bag_<date>_<time>``; an existing
one is refused, exit code 2, unless ``overwrite:=true``), ``overwrite``, ``topics`` (names, relative ones
resolve in the node's namespace), ``duration_s`` (0 = until stopped), ``flush_period_s`` (s),
``discovery_period_s`` (s), ``queue_depth``.
"""

from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path

from . import destroy_on_failed_init
from . import messages as M
from .params import declare, node_spec

DEFAULT_TOPICS = [M.TOPIC_BATCH, M.TOPIC_SPEED, M.TOPIC_SPECTRUM, M.TOPIC_INDICATORS, M.TOPIC_DIAGNOSTICS]

NODE_PARAMS = (
    node_spec(
        "output",
        str,
        "",
        "Bag directory to create, or a .mcap file (empty: bearing_bag_<YYYYmmdd_HHMMSS>);"
        " an existing one is refused unless overwrite",
        runtime=False,
    ),
    node_spec(
        "duration_s", float, 0.0, "Stop recording after this long (0 = until SIGINT)", "s", 0.0, 1e7, runtime=False
    ),
    node_spec(
        "discovery_period_s",
        float,
        0.2,
        "How often to look for publishers of the chosen topics",
        "s",
        0.01,
        60.0,
        runtime=False,
    ),
    node_spec("queue_depth", int, 1000, "Subscription history depth (KEEP_LAST)", "", 1, 100000, runtime=False),
    node_spec("overwrite", bool, False, "Replace an existing output (default: refuse it and exit)", runtime=False),
    node_spec(
        "flush_period_s",
        float,
        1.0,
        "Close and fsync the open MCAP chunk at least this often (a crash loses at most this much)",
        "s",
        0.05,
        60.0,
        runtime=False,
    ),
)
TOPICS_SPEC = node_spec(
    "topics", list, DEFAULT_TOPICS, "Topics to record (relative names resolve in the node's namespace)", runtime=False
)


def message_class(type_name: str):
    """``pkg/msg/Type`` -> the Python message class."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def _policy_name(value) -> str:
    """rmw's spelling of one policy value (``rmw_qos_*_policy_to_str``: ``keep_last``, ``reliable``,
    ``transient_local``, ``manual_by_topic``, ``system_default``, ``best_available``, ...), ``unknown`` for
    UNKNOWN -- as rosbag2 Jazzy writes it (rosbag2_storage/src/rosbag2_storage/qos.cpp, version >= 9)."""
    name = getattr(value, "name", None)
    return "unknown" if not name else str(name).lower()


def _duration_dict(d) -> dict:
    """An rclpy Duration as rosbag2's ``{sec, nsec}`` (infinite: ``{9223372036, 854775807}``)."""
    ns = int(d.nanoseconds)
    if ns >= 9223372036854775807 or ns < 0:
        return {"sec": 9223372036, "nsec": 854775807}
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def offered_qos_dict(qos) -> dict:
    """One publisher's offered QoS (an rclpy ``QoSProfile`` from the graph) as rosbag2 version-9 profile.

    Each policy is named from its own enum: the rclpy policy enums are IntEnums whose values collide across
    policies (RELIABLE == KEEP_LAST == TRANSIENT_LOCAL == AUTOMATIC == 1), so one shared lookup table by value
    mixes them up."""
    return {
        "history": _policy_name(qos.history),
        "depth": int(qos.depth),
        "reliability": _policy_name(qos.reliability),
        "durability": _policy_name(qos.durability),
        "deadline": _duration_dict(qos.deadline),
        "lifespan": _duration_dict(qos.lifespan),
        "liveliness": _policy_name(qos.liveliness),
        "liveliness_lease_duration": _duration_dict(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def make_node_class():
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from ..io.rosbag import BagWriteError, BagWriter
    from ..model.config import ConfigError

    class RecorderNode(Node):
        @destroy_on_failed_init
        def __init__(self, **kwargs):
            super().__init__("bearing_recorder", **kwargs)
            self.values = declare(self, NODE_PARAMS)
            # A string array: declared here, not by declare() (whose lists are arrays of numbers).
            topics = self.declare_parameter(
                TOPICS_SPEC.name,
                list(TOPICS_SPEC.default),
                ParameterDescriptor(
                    type=Parameter.Type.STRING_ARRAY.value, read_only=True, description=TOPICS_SPEC.description
                ),
            ).value
            self.topics = [self.resolve_topic_name(t) for t in topics]
            output = self.values["output"] or time.strftime("bearing_bag_%Y%m%d_%H%M%S")
            self.output = output
            if Path(output).exists() and not self.values["overwrite"]:
                raise ConfigError(
                    f"output {output} exists already; not overwriting it "
                    "(choose another output, or pass -p overwrite:=true to replace it)"
                )
            try:
                self.bag = BagWriter(
                    output,
                    custom_data={"recorded_by": "bearing_recorder", "topics": self.topics},
                    flush_period_s=self.values["flush_period_s"],
                    overwrite=bool(self.values["overwrite"]),
                )
            except FileExistsError as exc:
                raise ConfigError(f"output {exc}") from None
            except OSError as exc:
                raise ConfigError(f"output {output}: cannot create it ({exc.strerror or exc})") from None
            self.get_logger().info(f"recording {', '.join(self.topics)} to {output}")
            self._subs = {}
            self.received = 0
            self.failure: str | None = None
            self.t_start = time.monotonic()
            self.done = False
            self._discover()
            self.create_timer(self.values["discovery_period_s"], self._discover)
            # a chunk is flushed at most ~flush_period_s after its first message even when nothing else arrives
            self.create_timer(min(0.1, self.values["flush_period_s"] / 4), self._flush_if_due)

        def _fail(self, exc: BaseException) -> None:
            if self.failure is None:
                self.failure = str(exc)
            self.done = True

        def _flush_if_due(self) -> None:
            if self.failure is not None:
                return
            try:
                self.bag.flush_if_due()
            except BagWriteError as exc:
                self._fail(exc)

        def _discover(self) -> None:
            if self.values["duration_s"] > 0 and time.monotonic() - self.t_start >= self.values["duration_s"]:
                self.done = True
                return
            if self.failure is not None:
                return
            missing = [t for t in self.topics if t not in self._subs]
            if not missing:
                return
            graph = dict(self.get_topic_names_and_types())
            for topic in missing:
                types = graph.get(topic)
                if not types:
                    continue
                type_name = types[0]
                try:
                    cls = message_class(type_name)
                except (ImportError, AttributeError) as exc:
                    self.get_logger().error(f"{topic}: cannot import {type_name}: {exc}", once=True)
                    continue
                infos = self.get_publishers_info_by_topic(topic)
                if not infos:
                    continue  # only subscribers so far: wait for a publisher (its type and QoS)
                offered = [offered_qos_dict(i.qos_profile) for i in infos]
                # rosbag2's Rosbag2QoS::adapt_request_to_offers: reliable / transient local only if all offer it
                all_reliable = all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
                transient = all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for i in infos)
                qos = QoSProfile(
                    history=HistoryPolicy.KEEP_LAST,
                    depth=self.values["queue_depth"],
                    reliability=ReliabilityPolicy.RELIABLE if all_reliable else ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
                )
                try:
                    self.bag.add_topic(topic, type_name, offered)
                except BagWriteError as exc:
                    self._fail(exc)
                    return
                self._subs[topic] = self.create_subscription(cls, topic, self._make_callback(topic), qos, raw=True)
                self.get_logger().info(f"recording {topic} [{type_name}]")

        def _make_callback(self, topic: str):
            bag = self.bag

            def callback(data, info):
                if self.failure is not None:
                    return
                now = time.time_ns()
                src = info.get("source_timestamp") if isinstance(info, dict) else None
                try:
                    bag.write(topic, data, now, src or now)
                except BagWriteError as exc:
                    self._fail(exc)
                    return
                self.received += 1

            return callback

        def close(self) -> None:
            try:
                self.bag.close()  # first: whatever happens next, the bag is complete
            except BagWriteError as exc:
                self._fail(exc)
            for sub in self._subs.values():
                try:
                    self.destroy_subscription(sub)
                except Exception:  # context already shut down by the signal handler
                    pass
            self._subs.clear()
            if self.failure is None:
                self.get_logger().info(
                    f"bag closed: {self.bag.count} messages "
                    + ", ".join(f"{k}={v}" for k, v in self.bag.counts().items())
                )

    return RecorderNode


def main(args=None) -> int:
    from . import run_node

    holder: dict = {}

    def make():
        holder["node"] = make_node_class()()
        return holder["node"]

    # Stop spinning on SIGINT/SIGTERM, at duration_s or when the bag cannot be written, take what is already
    # queued (bounded), then finish the .mcap and metadata.yaml while the context is still valid.
    rc = run_node(
        "bearing_recorder",
        make,
        args,
        specs=(*NODE_PARAMS, TOPICS_SPEC),
        until=lambda node: node.done,
        drain_s=0.5,
        close=lambda node: node.close(),
    )
    node = holder.get("node")
    if node is not None and node.failure is not None:
        out = node.output
        print(
            f"bearing_recorder: recording stopped: {node.failure}; {node.bag.flushed_count} messages saved "
            f"in {out} (repair with: bearing-sim bag reindex {out})",
            file=sys.stderr,
        )
        return 1
    return rc


if __name__ == "__main__":
    sys.exit(main())
