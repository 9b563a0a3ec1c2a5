"""``bearing_recorder``: record chosen topics into a rosbag2-compatible MCAP bag directory.

A small stand-in for ``ros2 bag record`` (not installable from PyPI): it subscribes to each topic in ``topics``
as soon as a publisher appears (type and offered QoS taken from the graph, like rosbag2), stores the serialized
CDR bytes unchanged (``raw`` subscriptions: no decode/encode) with the receive time as log time and the
publisher's source timestamp as publish time, and on shutdown -- SIGINT, SIGTERM or the end of ``duration_s``
-- finishes the MCAP summary (Statistics, indexes) and writes ``metadata.yaml`` (rosbag2 version 9). The bag is
written by :class:`bearing_sim_ros.io.rosbag.BagWriter`; ``ros2 bag info`` and ``rosbags`` read it.

Parameters: ``output`` (bag directory, must not exist; default ``bearing_bag_<date>_<time>``), ``topics``
(names, relative ones resolve in the node's namespace), ``duration_s`` (0 = until stopped),
``discovery_period_s``, ``queue_depth``.
"""

from __future__ import annotations

import importlib
import sys
import time

from . import messages as M
from .params import declare, node_spec

DEFAULT_TOPICS = [M.TOPIC_BATCH, M.TOPIC_SPEED, M.TOPIC_SPECTRUM, M.TOPIC_METRICS, M.TOPIC_DAMPING,
                  M.TOPIC_DIAGNOSTICS]

NODE_PARAMS = (
    node_spec("output", str, "", "Bag directory to create (empty: bearing_bag_<YYYYmmdd_HHMMSS>)", runtime=False),
    node_spec("duration_s", float, 0.0, "Stop recording after this long (0 = until SIGINT)", "s", 0.0, 1e7,
              runtime=False),
    node_spec("discovery_period_s", float, 0.2, "How often to look for publishers of the chosen topics", "s",
              0.01, 60.0, runtime=False),
    node_spec("queue_depth", int, 1000, "Subscription history depth (KEEP_LAST)", "", 1, 100000, runtime=False),
)


def message_class(type_name: str):
    """``pkg/msg/Type`` -> the Python message class."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def _qos_profile_dict(qos) -> dict:
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, ReliabilityPolicy

    def dur(d):
        ns = d.nanoseconds
        if ns >= 9223372036854775807 or ns < 0:
            return {"sec": 9223372036, "nsec": 854775807}
        return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}

    names = {
        ReliabilityPolicy.RELIABLE: "reliable", ReliabilityPolicy.BEST_EFFORT: "best_effort",
        DurabilityPolicy.VOLATILE: "volatile", DurabilityPolicy.TRANSIENT_LOCAL: "transient_local",
        HistoryPolicy.KEEP_LAST: "keep_last", HistoryPolicy.KEEP_ALL: "keep_all",
        LivelinessPolicy.AUTOMATIC: "automatic", LivelinessPolicy.MANUAL_BY_TOPIC: "manual_by_topic",
    }
    return {
        "history": names.get(qos.history, "unknown"), "depth": int(qos.depth),
        "reliability": names.get(qos.reliability, "system_default"),
        "durability": names.get(qos.durability, "system_default"),
        "deadline": dur(qos.deadline), "lifespan": dur(qos.lifespan),
        "liveliness": names.get(qos.liveliness, "system_default"),
        "liveliness_lease_duration": dur(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def make_node_class():
    from rclpy.node import Node
    from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
    from rcl_interfaces.msg import ParameterDescriptor
    from rclpy.parameter import Parameter

    from ..io.rosbag import BagWriter

    class RecorderNode(Node):
        def __init__(self, **kwargs):
            super().__init__("bearing_recorder", **kwargs)
            self.values = declare(self, NODE_PARAMS)
            topics = self.declare_parameter(
                "topics", DEFAULT_TOPICS,
                ParameterDescriptor(type=Parameter.Type.STRING_ARRAY.value, read_only=True,
                                    description="Topics to record (relative names resolve in the node's "
                                                "namespace)")).value
            self.topics = [self.resolve_topic_name(t) for t in topics]
            output = self.values["output"] or time.strftime("bearing_bag_%Y%m%d_%H%M%S")
            self.bag = BagWriter(output, custom_data={"recorded_by": "bearing_recorder",
                                                      "topics": self.topics})
            self.get_logger().info(f"recording {', '.join(self.topics)} to {output}")
            self._subs = {}
            self.received = 0
            self.t_start = time.monotonic()
            self.done = False
            self._discover()
            self.create_timer(self.values["discovery_period_s"], self._discover)

        def _discover(self) -> None:
            if self.values["duration_s"] > 0 and time.monotonic() - self.t_start >= self.values["duration_s"]:
                self.done = True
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
                offered = [_qos_profile_dict(i.qos_profile) for i in infos]
                all_reliable = infos and all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos)
                transient = infos and all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                          for i in infos)
                qos = QoSProfile(
                    history=HistoryPolicy.KEEP_LAST, depth=self.values["queue_depth"],
                    reliability=ReliabilityPolicy.RELIABLE if all_reliable else ReliabilityPolicy.BEST_EFFORT,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)
                self.bag.add_topic(topic, type_name, offered or None)
                self._subs[topic] = self.create_subscription(
                    cls, topic, self._make_callback(topic), qos, raw=True)
                self.get_logger().info(f"recording {topic} [{type_name}]")

        def _make_callback(self, topic: str):
            bag = self.bag

            def callback(data, info):
                now = time.time_ns()
                src = info.get("source_timestamp") if isinstance(info, dict) else None
                bag.write(topic, data, now, src or now)
                self.received += 1

            return callback

        def close(self) -> None:
            self.bag.close()  # first: whatever happens next, the bag is complete
            for sub in self._subs.values():
                try:
                    self.destroy_subscription(sub)
                except Exception:  # context already shut down by the signal handler
                    pass
            self._subs.clear()
            self.get_logger().info(
                f"bag closed: {self.bag.count} messages "
                + ", ".join(f"{k}={v}" for k, v in self.bag.counts().items()))

    return RecorderNode


def main(args=None) -> int:
    from . import run_node

    # Stop spinning on SIGINT/SIGTERM or at duration_s, take what is already queued (bounded), then finish the
    # .mcap and metadata.yaml while the context is still valid: a complete, readable bag.
    return run_node("bearing_recorder", lambda: make_node_class()(), args, until=lambda node: node.done,
                    drain_s=0.5, close=lambda node: node.close())


if __name__ == "__main__":
    sys.exit(main())
