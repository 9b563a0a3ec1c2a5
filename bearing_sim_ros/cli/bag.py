"""``bearing-sim bag``: look at and repair MCAP bags (like ``ros2 bag info`` / ``ros2 bag reindex``).

* ``bearing-sim bag reindex BAG`` -- a bag directory or ``.mcap`` file cut off by ``kill -9``, a power loss or a
  full disk (no summary/footer) is rewritten, every recoverable message included, into a complete MCAP that
  atomically replaces the damaged one; a bag directory gets a fresh ``metadata.yaml`` (rosbag2 version 9).
  A complete bag only gets ``metadata.yaml`` rebuilt.
* ``bearing-sim bag info BAG`` -- complete or truncated, message counts per topic, offered QoS.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "bag",
        help="inspect or repair (reindex) a recorded MCAP bag",
        description="Inspect or repair an MCAP bag written by bearing_recorder / bearing-sim simulate.",
    )
    sub = parser.add_subparsers(dest="bag_command", metavar="ACTION")
    sub.required = True
    p = sub.add_parser(
        "reindex",
        help="complete a bag cut off by a crash (summary, footer, metadata.yaml)",
        description="Rewrite a bag without footer/summary into a complete MCAP (atomically) "
        "and rebuild metadata.yaml, like `ros2 bag reindex`.",
    )
    p.add_argument("bag", help="bag directory or .mcap file")
    p.set_defaults(func=run_reindex)
    p = sub.add_parser("info", help="state, message counts and QoS of a bag")
    p.add_argument("bag", help="bag directory or .mcap file")
    p.set_defaults(func=run_info)


def _fail(action: str, exc: BaseException) -> int:
    print(
        f"bearing-sim bag {action}: error: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}",
        file=sys.stderr,
    )
    return 2


def run_reindex(args: argparse.Namespace) -> int:
    from ..io.rosbag import reindex_bag

    try:
        out = reindex_bag(args.bag, warn=lambda m: print(m, file=sys.stderr))
    except (ValueError, OSError) as exc:
        return _fail("reindex", exc)
    state = "rewritten" if out["rewritten"] else "already complete"
    per_topic = ", ".join(f"{k}={v}" for k, v in out["topics"].items())
    print(f"{args.bag}: {state}; {out['message_count']} messages" + (f": {per_topic}" if per_topic else ""))
    return 0


def run_info(args: argparse.Namespace) -> int:
    from collections import Counter

    from ..io.rosbag import _mcap_files, inspect_mcap, iter_bag_messages

    try:
        states = [inspect_mcap(f) for f in _mcap_files(Path(args.bag))]
        counts: Counter = Counter()
        qos: dict[str, str] = {}
        types: dict[str, str] = {}
        for schema, channel, _msg in iter_bag_messages(args.bag, warn=lambda m: print(m, file=sys.stderr)):
            counts[channel.topic] += 1
            types[channel.topic] = schema.name if schema is not None else ""
            qos.setdefault(channel.topic, channel.metadata.get("offered_qos_profiles", ""))
    except (ValueError, OSError) as exc:
        return _fail("info", exc)
    import yaml

    for s in states:
        print(f"{s.path}: {'complete' if s.complete else 'TRUNCATED (' + str(s.problem) + ')'}, {s.size} bytes")
    for topic, n in counts.items():
        profiles = yaml.safe_load(qos[topic]) or [{}]
        p = profiles[0]
        print(
            f"  {topic} [{types[topic]}] {n} messages; offered QoS: {p.get('reliability')}, "
            f"{p.get('durability')}, history {p.get('history')} depth {p.get('depth')}"
        )
    return 0
