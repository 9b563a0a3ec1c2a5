"""rosbag2-compatible MCAP writing and reading of the acceleration stream (no ROS installation needed).

What is written follows ROS 2 Jazzy's rosbag2 (``rosbag2_storage_mcap/src/mcap_storage.cpp``,
``rosbag2_storage/src/rosbag2_storage/qos.cpp``, ``rosbag2_storage/include/rosbag2_storage/yaml.hpp``), so that
``ros2 bag info/play/reindex`` and ``rosbags`` treat our bags like their own:

* MCAP profile ``ros2``; schemas in ``ros2msg`` encoding (the .msg text, then each dependency after a line of 80
  ``=`` and ``MSG: pkg/Type``); message encoding ``cdr``; chunks uncompressed (the plugin's default), at most
  :data:`DEFAULT_CHUNK_SIZE` bytes (the mcap C++ default the plugin keeps); a Metadata record ``rosbag2`` with
  ``ROS_DISTRO``; Statistics, chunk/message/metadata indexes and summary offsets in the summary.
* channel metadata ``offered_qos_profiles`` (the YAML text of the publishers' offered profiles, metadata
  version 9 spelling: policies as rmw's strings ``keep_last``/``reliable``/``volatile``/``automatic``/...,
  durations as ``{sec, nsec}``, infinity ``{9223372036, 854775807}``) and ``topic_type_hash`` (RIHS01).
* a bag *directory* also gets ``metadata.yaml`` (version 9, key ``rosbag2_bagfile_information``, every field,
  ``offered_qos_profiles`` as a YAML sequence, ``custom_data``, ``ros_distro: jazzy``).

Deliberate differences: the library string names this package (rosbag2's is the mcap C++ library's default);
chunk CRCs are written (rosbag2 sets ``noChunkCRC``), so a torn chunk is detected when a bag is recovered. The
log time is the receive time, the publish time the publisher's source timestamp when known (the plugin
version read for this writes the receive time in both; Jazzy's recorder also keeps a send timestamp -- no
reader relies on the publish time).

Crash safety (:class:`BagWriter`): the open chunk is closed, written, flushed and fsync'ed whichever comes first
of :data:`DEFAULT_CHUNK_SIZE` bytes or ``flush_period_s`` (1 s), and a bag directory's ``metadata.yaml`` is
rewritten then, so a ``kill -9``, a power loss or a full disk loses at most the messages of the last open chunk
(received during the last ~1 s). A file cut off like that has no summary/footer: every reader here falls back
to a streaming read of the complete chunks and warns ``truncated bag: no footer; recovered N messages up to
t``; :func:`reindex_bag` (``bearing-sim bag reindex``) rewrites it into a complete MCAP and ``metadata.yaml``.

* :class:`BagWriter` -- low-level: register topics (type, definition, QoS), write serialized CDR messages, close.
  Used by the ``bearing_recorder`` node with the raw bytes received from DDS.
* :func:`write_acceleration_mcap` / :func:`read_acceleration_mcap` -- our ``accel/batch`` stream
  (``sensor_msgs/msg/PointCloud2``, encoding documented in :mod:`bearing_sim_ros.io.wire`) to and from a
  ``.mcap`` file or a bag directory. Run metadata (config, units, ...) goes into an MCAP Metadata record named
  ``bearing_sim`` (values JSON-encoded) and, for a bag directory, into ``custom_data`` of ``metadata.yaml``.
  The reader splits the stream into *segments* where the sample index restarts (a sensor restart), and takes
  the shaft speed from a recorded ``speed`` topic (``sensor_msgs/JointState``, ``shaft``, rad/s).
* :func:`read_bag_messages`, :func:`inspect_mcap`, :func:`reindex_bag` -- raw messages (with the fallback),
  the state of a file, the repair.
"""

from __future__ import annotations

import json
import os
import re
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from .wire import (
    BATCH_FIELDS,
    TOPIC_BATCH,
    TOPIC_SPEED,
    TYPE_JOINTSTATE,
    TYPE_POINTCLOUD2,
    batch_from_msg,
    encode_batch_payload,
    point_fields_spec,
    speed_from_msg,
    split_ns,
    stamp_ns,
)

METADATA_NAME = "bearing_sim"
ROSBAG2_METADATA_NAME = "rosbag2"  # mcap_storage.cpp update_metadata(): {"ROS_DISTRO": ...}
ROS_DISTRO = "jazzy"
METADATA_VERSION = 9
DEFAULT_CHUNK_SIZE = 768 * 1024  # mcap C++ McapWriterOptions::chunkSize, kept by rosbag2's default preset
DEFAULT_FLUSH_PERIOD_S = 1.0
MCAP_MAGIC = b"\x89MCAP0\r\n"
SEPARATOR = "=" * 80
INFINITE = {"sec": 9223372036, "nsec": 854775807}

# Definitions of the types our own writer needs without ROS (comments stripped; same structure as Jazzy's).
_BUILTIN_MSGDEFS = {
    "sensor_msgs/msg/PointCloud2": (
        "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\nbool is_bigendian\n"
        "uint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n"
    ),
    "sensor_msgs/msg/PointField": (
        "uint8 INT8 = 1\nuint8 UINT8 = 2\nuint8 INT16 = 3\nuint8 UINT16 = 4\nuint8 INT32 = 5\nuint8 UINT32 = 6\n"
        "uint8 FLOAT32 = 7\nuint8 FLOAT64 = 8\nstring name\nuint32 offset\nuint8 datatype\nuint32 count\n"
    ),
    "std_msgs/msg/Header": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "builtin_interfaces/msg/Time": "int32 sec\nuint32 nanosec\n",
}
_BUILTIN_HASHES = {
    "sensor_msgs/msg/PointCloud2": "RIHS01_9198cabf7da3796ae6fe19c4cb3bdd3525492988c70522628af5daa124bae2b5",
}
_PRIMITIVES = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
    "wstring",
}


# --------------------------------------------------------------------------------- message definitions
def _share_dirs() -> list[Path]:
    dirs = []
    try:
        from ament_index_python.packages import get_package_share_directory  # noqa: F401

        prefixes = os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)
    except ImportError:
        prefixes = []
    import sys

    prefixes = [p for p in prefixes if p] + [sys.prefix]
    for p in prefixes:
        d = Path(p) / "share"
        if d.is_dir():
            dirs.append(d)
    return dirs


def _find_interface_file(type_name: str, suffix: str) -> Path | None:
    pkg, kind, name = type_name.split("/")
    for share in _share_dirs():
        f = share / pkg / kind / f"{name}{suffix}"
        if f.is_file():
            return f
    return None


def _raw_msg_text(type_name: str) -> str:
    f = _find_interface_file(type_name, ".msg")
    if f is not None:
        return f.read_text()
    if type_name in _BUILTIN_MSGDEFS:
        return _BUILTIN_MSGDEFS[type_name]
    raise LookupError(f"no message definition found for {type_name}")


def _dependencies(type_name: str, text: str) -> list[str]:
    pkg = type_name.split("/")[0]
    deps = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        ftype = line.split()[0]
        if "=" in line.split(None, 1)[-1] and ftype in _PRIMITIVES:
            continue  # constant
        ftype = re.sub(r"\[.*\]$", "", ftype)
        ftype = re.sub(r"<=\d+$", "", ftype)
        if ftype in _PRIMITIVES:
            continue
        if "/" in ftype:
            parts = ftype.split("/")
            full = f"{parts[0]}/msg/{parts[-1]}"
        else:
            full = f"{pkg}/msg/{ftype}"
        if full == "std_msgs/msg/Header" and ftype == "Header":
            full = "std_msgs/msg/Header"
        deps.append(full)
    return deps


def ros2msg_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text of ``type_name`` (e.g. ``sensor_msgs/msg/PointCloud2``) with dependencies."""
    main = _raw_msg_text(type_name)
    seen: list[str] = []
    stack = list(_dependencies(type_name, main))
    while stack:
        dep = stack.pop(0)
        if dep in seen or dep == type_name:
            continue
        seen.append(dep)
        stack.extend(_dependencies(dep, _raw_msg_text(dep)))
    parts = [main.rstrip("\n")]
    for dep in seen:
        pkg, _, name = dep.split("/")
        parts.append(f"{SEPARATOR}\nMSG: {pkg}/{name}\n{_raw_msg_text(dep).rstrip(chr(10))}")
    return "\n".join(parts) + "\n"


def type_description_hash(type_name: str) -> str:
    """RIHS01 type hash from the installed ``<Type>.json`` (Jazzy), or '' when unknown."""
    f = _find_interface_file(type_name, ".json")
    if f is not None:
        try:
            for entry in json.loads(f.read_text())["type_hashes"]:
                if entry["type_name"] == type_name:
                    return entry["hash_string"]
        except (KeyError, ValueError):
            pass
    return _BUILTIN_HASHES.get(type_name, "")


def qos_profile_dict(
    reliability: str = "reliable",
    durability: str = "volatile",
    history: str = "keep_last",
    depth: int = 10,
    liveliness: str = "automatic",
) -> dict:
    """One offered QoS profile in rosbag2 v9 form (lower-case policy names, durations sec/nsec)."""
    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": dict(INFINITE),
        "lifespan": dict(INFINITE),
        "liveliness": liveliness,
        "liveliness_lease_duration": dict(INFINITE),
        "avoid_ros_namespace_conventions": False,
    }


def _qos_yaml(profiles: Sequence[Mapping]) -> str:
    return yaml.safe_dump([dict(p) for p in profiles], default_flow_style=False, sort_keys=False).strip()


# ------------------------------------------------------------------------------------------ writer
class BagWriteError(OSError):
    """Writing the bag failed (e.g. the disk is full); the message is one line. What was flushed before stays
    readable (and ``bearing-sim bag reindex`` completes it)."""

    def __str__(self) -> str:
        return self.strerror or super().__str__()


class _YamlDumper(yaml.SafeDumper):
    """PyYAML dumper writing null as ``~`` (as yaml-cpp does in rosbag2's metadata.yaml)."""


_YamlDumper.add_representer(type(None), lambda d, _v: d.represent_scalar("tag:yaml.org,2002:null", "~"))


def metadata_yaml_text(info: Mapping[str, Any]) -> str:
    """``metadata.yaml`` text for ``info`` (the ``rosbag2_bagfile_information`` mapping)."""
    return yaml.dump(
        {"rosbag2_bagfile_information": dict(info)}, Dumper=_YamlDumper, default_flow_style=False, sort_keys=False
    )


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise


def bag_info(
    mcap_name: str,
    topics: Sequence[Mapping[str, Any]],
    min_ns: int | None,
    max_ns: int | None,
    custom_data: Mapping[str, str] | None,
) -> dict:
    """The version-9 ``rosbag2_bagfile_information`` fields, in the order of rosbag2_storage's yaml.hpp
    (``convert<BagMetadata>::encode``). ``topics``: dicts with name, type, qos (list of profile dicts), hash,
    count; times in ns since the epoch."""
    count = int(sum(int(t["count"]) for t in topics))
    start = int(min_ns or 0)
    duration = int(max_ns - min_ns) if count and min_ns is not None and max_ns is not None else 0
    return {
        "version": METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t["name"],
                    "type": t["type"],
                    "serialization_format": "cdr",
                    "offered_qos_profiles": [dict(p) for p in t["qos"]],
                    "type_description_hash": t["hash"],
                },
                "message_count": int(t["count"]),
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [mcap_name],
        "files": [
            {
                "path": mcap_name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }
        ],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ROS_DISTRO,
    }


def _fsync(fh) -> None:
    """fsync a file object that has a descriptor (a test's in-memory stand-in has none)."""
    try:
        fd = fh.fileno()
    except (AttributeError, OSError, ValueError):
        return
    os.fsync(fd)


def _is_bag_dir(path: Path) -> bool:
    """A directory holding only what a bag holds (metadata.yaml, *.mcap, our temporaries)."""
    return path.is_dir() and all(
        p.is_file() and (p.name.startswith("metadata.yaml") or ".mcap" in p.name) for p in path.iterdir()
    )


class BagWriter:
    """Write a rosbag2-compatible MCAP file; optionally as a bag directory with ``metadata.yaml``.

    ``path`` ending in ``.mcap`` -> that single file (``ros2 bag info x.mcap`` and ``rosbags`` open it);
    otherwise ``path`` is a bag directory holding ``<name>_0.mcap`` and ``metadata.yaml``.
    ``overwrite``: ``False`` refuses an existing ``path`` (:class:`FileExistsError`), ``True`` replaces it (a
    directory only when it holds nothing but bag files); ``None`` (default, the historic behaviour) replaces an
    existing ``.mcap`` file and refuses an existing directory.

    Crash safety: the open chunk is closed and the file flushed and fsync'ed when it reaches ``chunk_size``
    bytes or when ``flush_period_s`` seconds have passed since the last flush (checked on every
    :meth:`write` and by :meth:`flush_if_due`, which a recorder calls from a timer), whichever comes first;
    a bag directory's ``metadata.yaml`` is rewritten then too. ``close()`` (idempotent) writes the summary
    (Statistics, indexes) and the final ``metadata.yaml``. A failing write (full disk) raises
    :class:`BagWriteError` once with one line; the writer is then :attr:`failed` and ``close()`` only closes
    the file. ``opener(path) -> binary file`` replaces ``open(path, "wb")`` (tests).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        custom_data: Mapping[str, Any] | None = None,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        flush_period_s: float | None = DEFAULT_FLUSH_PERIOD_S,
        overwrite: bool | None = None,
        opener: Callable[[Path], Any] | None = None,
    ):
        import shutil

        path = Path(path)
        if path.suffix == ".mcap":
            if path.exists() and (overwrite is False or path.is_dir()):
                raise FileExistsError(f"{path} exists already, not overwriting")
            path.parent.mkdir(parents=True, exist_ok=True)
            self.bag_dir = None
            self.mcap_path = path
        else:
            if path.exists():
                if not overwrite:
                    raise FileExistsError(f"{path} exists already, not overwriting")
                if path.is_dir() and not _is_bag_dir(path):
                    raise FileExistsError(f"{path} exists and holds more than a bag, not overwriting")
                if path.is_dir():
                    shutil.rmtree(path)
                else:
                    path.unlink()
            path.mkdir(parents=True)
            self.bag_dir = path
            self.mcap_path = path / f"{path.name}_0.mcap"
        self._fh = (opener or (lambda p: open(p, "wb")))(self.mcap_path)
        self._writer = McapWriter(self._fh, chunk_size=int(chunk_size), compression=CompressionType.NONE)
        self.flush_period_s = flush_period_s
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, dict] = {}
        self.custom_data = {str(k): _json_str(v) for k, v in (custom_data or {}).items()}
        self.min_ns: int | None = None
        self.max_ns: int | None = None
        self.count = 0
        self.flushed_count = 0
        self.closed = False
        self.failed: BagWriteError | None = None
        self._last_flush = time.monotonic()
        self._guard(self._start)

    def _start(self) -> None:
        self._writer.start(profile="ros2", library=f"bearing_sim_ros (mcap {_mcap_version()})")
        self._writer.add_metadata(ROSBAG2_METADATA_NAME, {"ROS_DISTRO": ROS_DISTRO})
        if self.custom_data:  # at the start, so that a bag cut off later still has it
            self._writer.add_metadata(METADATA_NAME, dict(self.custom_data))
        self._flush_now()

    def _guard(self, fn: Callable[[], None]) -> None:
        if self.failed is not None:
            raise self.failed
        try:
            fn()
        except OSError as exc:
            reason = exc.strerror or str(exc)
            self.failed = BagWriteError(exc.errno, f"cannot write {self.mcap_path}: {reason}")
            raise self.failed from None

    # topics
    def add_topic(
        self,
        topic: str,
        type_name: str,
        qos_profiles: Sequence[Mapping] | None = None,
        msgdef: str | None = None,
        type_hash: str | None = None,
    ) -> None:
        """Register a topic (name as recorded, e.g. ``/accel/batch``) and its type ``pkg/msg/Type``;
        ``qos_profiles``: the publishers' offered profiles (dicts as :func:`qos_profile_dict`)."""
        if topic in self._topics:
            return
        profiles = list(qos_profiles) if qos_profiles else [qos_profile_dict()]
        thash = type_hash if type_hash is not None else type_description_hash(type_name)

        def register() -> None:
            if type_name not in self._schemas:
                text = msgdef if msgdef is not None else ros2msg_definition(type_name)
                self._schemas[type_name] = self._writer.register_schema(type_name, "ros2msg", text.encode())
            channel_id = self._writer.register_channel(
                topic=topic,
                message_encoding="cdr",
                schema_id=self._schemas[type_name],
                metadata={"offered_qos_profiles": _qos_yaml(profiles), "topic_type_hash": thash},
            )
            self._topics[topic] = {"channel": channel_id, "type": type_name, "qos": profiles, "count": 0, "hash": thash}

        self._guard(register)

    def has_topic(self, topic: str) -> bool:
        return topic in self._topics

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Write one serialized (CDR) message. ``log_time_ns`` is the receive time (rosbag2 semantics)."""
        if self.closed:
            raise ValueError("bag is closed")
        t = self._topics[topic]
        log_time_ns = int(log_time_ns)

        def add() -> None:
            self._writer.add_message(
                t["channel"],
                log_time=log_time_ns,
                data=bytes(data),
                publish_time=int(publish_time_ns if publish_time_ns is not None else log_time_ns),
                sequence=0,
            )  # rosbag2's mcap_storage.cpp writes sequence 0

        self._guard(add)
        t["count"] += 1
        self.count += 1
        self.min_ns = log_time_ns if self.min_ns is None else min(self.min_ns, log_time_ns)
        self.max_ns = log_time_ns if self.max_ns is None else max(self.max_ns, log_time_ns)
        self.flush_if_due()

    def flush_if_due(self) -> bool:
        """Flush (see :meth:`flush`) if ``flush_period_s`` has passed since the last flush; True if it did."""
        if self.closed or self.failed is not None or self.flush_period_s is None:
            return False
        if time.monotonic() - self._last_flush < self.flush_period_s:
            return False
        self.flush()
        return True

    def flush(self) -> None:
        """Close the open chunk, write and fsync it; rewrite ``metadata.yaml`` of a bag directory."""
        self._guard(self._flush_now)
        self.flushed_count = self.count
        if self.bag_dir is not None:
            self._guard(self._write_metadata_yaml)

    def _flush_now(self) -> None:
        self._last_flush = time.monotonic()
        self._writer.flush()
        self._fh.flush()
        _fsync(self._fh)

    def counts(self) -> dict[str, int]:
        return {k: v["count"] for k, v in self._topics.items()}

    def close(self) -> None:
        """Finish the MCAP (summary, footer) and write ``metadata.yaml``. After a failure only closes the file
        (what was flushed stays readable); raises :class:`BagWriteError` if finishing fails now."""
        if self.closed:
            return
        self.closed = True
        if self.failed is not None:
            try:
                self._fh.close()
            except OSError:
                pass
            return
        try:
            self._guard(self._finish)
        finally:
            try:
                self._fh.close()
            except OSError:
                pass
        self.flushed_count = self.count
        if self.bag_dir is not None:
            self._guard(self._write_metadata_yaml)

    def _finish(self) -> None:
        self._writer.finish()
        self._fh.flush()
        _fsync(self._fh)

    def _topic_rows(self) -> list[dict]:
        return [
            {"name": k, "type": v["type"], "qos": v["qos"], "hash": v["hash"], "count": v["count"]}
            for k, v in self._topics.items()
        ]

    def _write_metadata_yaml(self) -> None:
        if self.bag_dir is None:  # a plain .mcap file: no metadata.yaml beside it
            return
        info = bag_info(self.mcap_path.name, self._topic_rows(), self.min_ns, self.max_ns, self.custom_data)
        _write_atomic(self.bag_dir / "metadata.yaml", metadata_yaml_text(info))

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _mcap_version() -> str:
    try:
        from importlib.metadata import version

        return version("mcap")
    except Exception:  # pragma: no cover
        return "?"


def _json_str(v: Any) -> str:
    return v if isinstance(v, str) else json.dumps(v, sort_keys=True, default=_json_default)


def _json_default(o: Any):
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


# ------------------------------------------------------------------------ CDR of the batch message
def _cdr_pointcloud2(stamp_ns: int, frame_id: str, names: Sequence[str], n: int, payload: bytes) -> bytes:
    """Little-endian CDR (XCDR1, as rmw_fastrtps) of a FLOAT64-table PointCloud2 (same bytes as rclpy's)."""
    import struct

    out = bytearray(b"\x00\x01\x00\x00")  # encapsulation CDR_LE
    pos = lambda: len(out) - 4  # noqa: E731  (alignment is relative to the payload start)

    def align(k: int) -> None:
        out.extend(b"\x00" * ((-pos()) % k))

    def u32(v: int) -> None:
        align(4)
        out.extend(struct.pack("<I", v))

    def string(s: str) -> None:
        b = s.encode() + b"\x00"
        u32(len(b))
        out.extend(b)

    sec, nsec = split_ns(stamp_ns)
    align(4)
    out.extend(struct.pack("<iI", sec, nsec))
    string(frame_id)
    u32(1)  # height
    u32(n)  # width
    fields = point_fields_spec(names)
    u32(len(fields))
    for f in fields:
        string(f["name"])
        u32(f["offset"])
        out.append(f["datatype"])
        u32(f["count"])
    out.append(0)  # is_bigendian
    u32(8 * len(names))  # point_step
    u32(8 * len(names) * n)  # row_step
    u32(len(payload))
    out.extend(payload)
    out.append(1)  # is_dense
    return bytes(out)


def write_acceleration_mcap(
    path: str | os.PathLike,
    accel: np.ndarray,
    sample_rate_hz: float,
    samples_per_message: int = 1000,
    start_time_ns: int | None = None,
    frame_id: str = "bearing_accel",
    metadata: Mapping[str, Any] | None = None,
    topic: str = "/" + TOPIC_BATCH,
) -> Path:
    """Write ``accel`` (m/s^2, gravity excluded) as the ``accel/batch`` stream to ``path``.

    ``path`` ending in ``.mcap`` -> a single rosbag2-compatible MCAP file; otherwise a bag directory
    (``metadata.yaml`` + ``<name>_0.mcap``). Message k holds samples ``[k N, (k+1) N)`` (the last may be
    shorter, but at least 2 samples), stamped at ``start + k N / fs``; log time = the time of its last sample
    (when a live sensor would have published it). ``metadata`` (JSON-serialisable values) is stored in the
    MCAP Metadata record ``bearing_sim`` (and ``custom_data`` of a bag directory). Returns the path written.
    """
    from .wire import sample_time_ns

    accel = np.asarray(accel, dtype=np.float64).ravel()
    fs = float(sample_rate_hz)
    n_per = int(samples_per_message)
    if n_per < 2:
        raise ValueError("samples_per_message must be >= 2")
    if accel.size < 2:
        raise ValueError("need at least 2 samples")
    if start_time_ns is None:
        start_time_ns = time.time_ns()
    meta = {
        "sample_rate_hz": fs,
        "samples_per_message": n_per,
        "n_samples": int(accel.size),
        "start_time_ns": int(start_time_ns),
        "frame_id": frame_id,
        "units": "m/s^2",
        "gravity_included": False,
    }
    meta.update(dict(metadata or {}))
    bounds = list(range(0, accel.size, n_per))
    if len(bounds) > 1 and accel.size - bounds[-1] < 2:  # keep every message >= 2 samples
        bounds.pop()
    bounds.append(accel.size)
    with BagWriter(path, custom_data=meta) as bag:
        bag.add_topic(topic, TYPE_POINTCLOUD2, [qos_profile_dict()])
        for a, b in zip(bounds[:-1], bounds[1:], strict=True):
            stamp = sample_time_ns(start_time_ns, a, fs)
            payload = encode_batch_payload(accel[a:b], a, fs)
            data = _cdr_pointcloud2(stamp, frame_id, BATCH_FIELDS, b - a, payload)
            bag.write(topic, data, sample_time_ns(start_time_ns, b - 1, fs), stamp)
    return Path(path)


# ------------------------------------------------------------------------------------------ reader
class BagReadError(ValueError):
    """A bag cannot be read (or holds nothing usable); the message is one line."""


def _default_warn(message: str) -> None:
    print(f"warning: {message}", file=sys.stderr)


def _fmt_time(ns: int) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(ns // 1_000_000_000)) + f".{(ns // 1_000_000) % 1000:03d}Z"


@dataclass
class McapState:
    """What :func:`inspect_mcap` found: ``complete`` = magic, footer and summary readable."""

    path: Path
    complete: bool
    problem: str | None
    size: int


def inspect_mcap(path: str | os.PathLike) -> McapState:
    """Check one ``.mcap`` file: complete (footer and summary readable) or not, and why not."""
    from mcap.reader import make_reader

    path = Path(path)
    size = path.stat().st_size
    with open(path, "rb") as fh:
        if fh.read(8) != MCAP_MAGIC:
            return McapState(path, False, "empty file" if size == 0 else "not an MCAP file (bad magic)", size)
        fh.seek(max(size - 8, 0))
        if size < 16 + 8 + 21 or fh.read(8) != MCAP_MAGIC:
            return McapState(path, False, "no footer", size)
        fh.seek(0)
        try:
            summary = make_reader(fh).get_summary()
        except Exception as exc:  # noqa: BLE001 - any parse failure means "no usable summary"
            return McapState(path, False, f"unreadable footer/summary ({type(exc).__name__})", size)
    if summary is None or summary.statistics is None:
        return McapState(path, False, "no summary", size)
    return McapState(path, True, None, size)


@dataclass
class ReadReport:
    """Filled while :func:`iter_bag_messages` runs: files read, MCAP Metadata records, warnings given."""

    files: list[Path] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    truncated: list[Path] = field(default_factory=list)
    header: Any = None


def _mcap_files(path: Path) -> list[Path]:
    if not path.exists():
        raise BagReadError(f"{path}: no such file or directory")
    if path.is_dir():
        meta = path / "metadata.yaml"
        if meta.is_file():
            try:
                info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
                files = [path / p for p in info["relative_file_paths"]]
                if all(f.is_file() for f in files):
                    return files
            except (yaml.YAMLError, KeyError, TypeError):
                pass  # a damaged metadata.yaml: take the .mcap files present
        files = sorted(p for p in path.glob("*.mcap") if p.is_file())
        if not files:
            raise BagReadError(f"{path}: no .mcap file in this bag directory")
        return files
    return [path]


class _RecoveredRecords:
    """The records of an MCAP file without a valid footer, in file order (chunks opened, chunk CRCs checked), up
    to its Footer or the end of what is readable. Counts the messages of known channels and their log-time
    span; after the iteration ``stop`` says why reading ended (None: a clean end or the Footer)."""

    def __init__(self, fh) -> None:
        self._fh = fh
        self.schemas: dict[int, Any] = {}
        self.channels: dict[int, Any] = {}
        self.n_messages = 0
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        self.stop: str | None = None

    def __iter__(self) -> Iterator[Any]:
        from mcap.records import Channel, Footer, Message, Schema
        from mcap.stream_reader import StreamReader

        records = StreamReader(self._fh, validate_crcs=True, record_size_limit=1 << 31).records
        while True:
            try:
                record = next(records)
            except StopIteration:
                return
            except Exception as exc:  # noqa: BLE001 - EndOfFile, RecordLengthLimitExceeded, CRC, struct.error ...
                self.stop = type(exc).__name__
                return
            if isinstance(record, Footer):
                return
            if isinstance(record, Schema):
                self.schemas[record.id] = record
            elif isinstance(record, Channel):
                self.channels[record.id] = record
            elif isinstance(record, Message):
                if record.channel_id not in self.channels:
                    continue  # a message whose channel record was lost: nothing can decode it
                self.n_messages += 1
                t = record.log_time
                self.first_ns = t if self.first_ns is None else min(self.first_ns, t)
                self.last_ns = t if self.last_ns is None else max(self.last_ns, t)
            yield record

    def span_text(self) -> str:
        """`` up to <time> (x s after the first)`` and why reading stopped, for a warning line."""
        text = ""
        if self.last_ns is not None and self.first_ns is not None:
            text += f" up to {_fmt_time(self.last_ns)} ({(self.last_ns - self.first_ns) / 1e9:.1f} s after the first)"
        if self.stop not in (None, "EndOfFile"):  # EndOfFile: the file simply ends (no footer)
            text += f" (then an unreadable record: {self.stop})"
        return text


def iter_bag_messages(
    path: str | os.PathLike, report: ReadReport | None = None, warn: Callable[[str], None] | None = None
) -> Iterator[tuple[Any, Any, Any]]:
    """``(schema, channel, message)`` of every message of a bag directory or ``.mcap`` file, in log-time order
    (file order for a file without footer). A file without a valid footer/summary is read with a streaming
    reader up to its last complete chunk, and ``warn`` (default: a ``warning: ...`` line on stderr) is told
    ``<file>: truncated bag: no footer; recovered N messages up to <time>``. ``report`` collects the MCAP
    Metadata records and the warnings (complete once the iterator is exhausted)."""
    from mcap.reader import make_reader
    from mcap.records import Header, Message, Metadata

    report = report if report is not None else ReadReport()
    warn = warn or _default_warn
    for f in _mcap_files(Path(path)):
        report.files.append(f)
        state = inspect_mcap(f)
        if state.complete:
            with open(f, "rb") as fh:
                reader = make_reader(fh)
                report.header = reader.get_header()
                yield from reader.iter_messages(log_time_order=True)
                for record in reader.iter_metadata():
                    report.metadata[record.name] = dict(record.metadata)
            continue
        if state.problem is not None and state.problem.startswith("not an MCAP"):
            raise BagReadError(f"{f}: {state.problem}")
        with open(f, "rb") as fh:
            recovered = _RecoveredRecords(fh)
            for record in recovered:
                if isinstance(record, Header):
                    report.header = record
                elif isinstance(record, Metadata):
                    report.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Message):
                    channel = recovered.channels[record.channel_id]
                    yield recovered.schemas.get(channel.schema_id), channel, record
        what = state.problem or "no footer"
        if what == "no footer" or what == "empty file":
            what = "no footer" if state.size else "empty file"
        msg = f"{f}: truncated bag: {what}; recovered {recovered.n_messages} messages" + recovered.span_text()
        msg += f"; repair with: bearing-sim bag reindex {path}"
        report.warnings.append(msg)
        report.truncated.append(f)
        warn(msg)


def read_bag_messages(
    path: str | os.PathLike, topics: Sequence[str] | None = None, warn: Callable[[str], None] | None = None
) -> tuple[list[tuple[str, str, int, bytes]], ReadReport]:
    """All messages (``topic, type, log_time_ns, cdr bytes``), optionally only of ``topics``, and the
    :class:`ReadReport` (see :func:`iter_bag_messages` for the fallback on a truncated file)."""
    report = ReadReport()
    out = []
    for schema, channel, message in iter_bag_messages(path, report, warn):
        if topics is not None and channel.topic not in topics:
            continue
        out.append((channel.topic, schema.name if schema is not None else "", message.log_time, bytes(message.data)))
    return out, report


# ------------------------------------------------------------------------------------- segments, speed
@dataclass
class Segment:
    """One continuous run of the sensor stream (the sample index counts up from ``first_index``; a sensor
    restart begins a new segment). ``accel`` in m/s^2 with NaN where samples are missing."""

    index: int
    sample_rate_hz: float
    first_index: int
    start_time_ns: int  # time of sample index 0 of this run (stamp - first_index / fs)
    frame_id: str
    accel: np.ndarray
    missing_samples: int
    stamp_range_ns: tuple[int, int]  # first sample .. last sample
    speed_hz: list[float] = field(default_factory=list)

    @property
    def duration_s(self) -> float:
        return self.accel.size / self.sample_rate_hz

    @property
    def speed_rpm(self) -> float | None:
        return None if not self.speed_hz else float(np.median(self.speed_hz)) * 60.0

    def summary(self) -> dict:
        out: dict[str, Any] = {
            "index": self.index,
            "first_index": self.first_index,
            "n_samples": int(self.accel.size),
            "duration_s": self.duration_s,
            "start_time_ns": self.start_time_ns,
            "missing_samples": self.missing_samples,
        }
        if self.speed_hz:
            out["speed_rpm"] = self.speed_rpm
        return out


def _split_segments(batches: list, path: Path) -> list[list]:
    """Group batches (in arrival order) into runs: same sample rate, same time of sample 0 (within 1 ms),
    no repeated sample index except an exact duplicate (dropped)."""
    runs: list[dict] = []
    for b in batches:
        implied = b.stamp_ns - int(round(b.first_index * 1e9 / b.sample_rate_hz))
        placed = False
        for run in reversed(runs[-2:]):  # the current run (or, for a late batch, the one before)
            if abs(b.sample_rate_hz - run["fs"]) > 1e-6 * run["fs"] or abs(implied - run["t0"]) > 1_000_000:
                continue
            if b.first_index in run["seen"]:
                placed = True  # a duplicate of a batch already there
                break
            run["seen"].add(b.first_index)
            run["batches"].append(b)
            placed = True
            break
        if not placed:
            runs.append({"fs": b.sample_rate_hz, "t0": implied, "seen": {b.first_index}, "batches": [b]})
    return [r["batches"] for r in runs]


def _segment_of(k: int, batches: list) -> Segment:
    batches = sorted(batches, key=lambda b: b.first_index)
    fs = batches[0].sample_rate_hz
    first = batches[0].first_index
    end = max(b.first_index + b.n for b in batches)
    accel = np.full(end - first, np.nan)
    covered = np.zeros(end - first, dtype=bool)
    for b in batches:
        s = b.first_index - first
        accel[s : s + b.n] = b.accel
        covered[s : s + b.n] = True
    t0 = batches[0].stamp_ns - int(round(first * 1e9 / fs))
    last = batches[-1]
    return Segment(
        k,
        fs,
        first,
        t0,
        batches[0].frame_id,
        accel,
        int((~covered).sum()),
        (batches[0].stamp_ns, int(last.stamp_ns + round((last.n - 1) * 1e9 / fs))),
    )


def _decode(factory: Any, schema: Any, channel: Any, message: Any) -> Any:
    """One CDR message decoded with mcap-ros2-support's decoder for its schema."""
    decoder = factory.decoder_for(channel.message_encoding, schema)
    if decoder is None:
        raise BagReadError(f"{channel.topic}: no decoder for encoding {channel.message_encoding!r}")
    return decoder(message.data)


def read_acceleration_segments(
    path: str | os.PathLike, topic: str | None = None, warn: Callable[[str], None] | None = None
) -> tuple[list[Segment], dict]:
    """The ``accel/batch`` stream of a bag as :class:`Segment` s (one per sensor run), with the shaft speed
    of each from a recorded ``speed`` topic (``sensor_msgs/JointState``, ``shaft``, rad/s) when present, and
    the run metadata (``bearing_sim`` record, JSON values decoded; ``warnings``)."""
    from mcap_ros2.decoder import DecoderFactory

    path = Path(path)
    factory = DecoderFactory()
    batches, speeds = [], []
    report = ReadReport()
    try:
        for schema, channel, message in iter_bag_messages(path, report, warn):
            if schema is None:
                continue
            if schema.name == TYPE_POINTCLOUD2 and (
                channel.topic == topic if topic is not None else channel.topic.endswith(TOPIC_BATCH)
            ):
                batches.append(batch_from_msg(_decode(factory, schema, channel, message)))
            elif schema.name == TYPE_JOINTSTATE and channel.topic.endswith(TOPIC_SPEED):
                decoded = _decode(factory, schema, channel, message)
                hz = speed_from_msg(decoded)
                if hz is not None and np.isfinite(hz) and hz > 0:
                    speeds.append((stamp_ns(decoded.header.stamp), hz))
    except BagReadError:
        raise
    except Exception as exc:  # noqa: BLE001 - a damaged record or undecodable message: one line
        detail = str(exc).splitlines()[0] if str(exc) else ""
        raise BagReadError(f"{path}: cannot read ({type(exc).__name__}: {detail})") from None
    meta: dict[str, Any] = {k: _json_load(v) for k, v in report.metadata.get(METADATA_NAME, {}).items()}
    meta["warnings"] = list(report.warnings)
    if not batches:
        raise BagReadError(f"{path}: no {TOPIC_BATCH} messages")
    segments = [_segment_of(k, run) for k, run in enumerate(_split_segments(batches, path))]
    for t, hz in speeds:
        for seg in segments:
            lo, hi = seg.stamp_range_ns
            if lo <= t <= hi:
                seg.speed_hz.append(hz)
                break
    return segments, meta


def read_acceleration_mcap(
    path: str | os.PathLike,
    topic: str | None = None,
    allow_gaps: bool = False,
    segment: int | None = None,
    warn: Callable[[str], None] | None = None,
) -> tuple[np.ndarray, float, dict]:
    """Read an ``accel/batch`` stream back: ``(accel, sample_rate_hz, metadata)``.

    Works on a ``.mcap`` file or a bag directory (ours, or recorded by ``ros2 bag record`` /
    ``bearing_recorder``), complete or cut off (see :func:`iter_bag_messages`: a streaming read, and a
    warning saying what was recovered). The stream is split into segments where the sample index restarts
    (a sensor restart): one is returned -- ``segment`` (0-based), by default the longest -- and when there are
    several, ``warn`` says so. Within it, batches are ordered by sample index and duplicates dropped; a gap
    raises :class:`BagReadError` unless ``allow_gaps`` (then missing samples are NaN). ``metadata`` holds the
    ``bearing_sim`` record (JSON values decoded), ``start_time_ns``/``frame_id``/``first_index``/
    ``missing_samples`` of the segment, ``segments`` (a summary of each), ``segment``, ``warnings``, and
    ``speed_rpm`` (r/min, median) from a recorded ``speed`` topic when there is one.
    """
    warn = warn or _default_warn
    path = Path(path)
    segments, meta = read_acceleration_segments(path, topic, warn)
    if segment is None:
        chosen = max(segments, key=lambda s: (s.accel.size - s.missing_samples, -s.index))
        if len(segments) > 1:
            msg = (
                f"{path}: the sensor stream restarts {len(segments) - 1} time(s) (sample index back to "
                f"{segments[1].first_index}): {len(segments)} segments of "
                + ", ".join(f"{s.duration_s:.1f}" for s in segments)
                + f" s; using segment {chosen.index} (the longest; choose another with segment=)"
            )
            meta["warnings"].append(msg)
            warn(msg)
    else:
        if not 0 <= segment < len(segments):
            raise BagReadError(f"{path}: no segment {segment}; the stream has {len(segments)}")
        chosen = segments[segment]
    if chosen.missing_samples and not allow_gaps:
        where = f" in segment {chosen.index}" if len(segments) > 1 else ""
        raise BagReadError(
            f"{path}: {chosen.missing_samples} samples missing from the stream{where} (gaps in the sample index)"
        )
    if len(segments) > 1 or "start_time_ns" not in meta:
        meta["start_time_ns"] = chosen.start_time_ns
    meta.setdefault("frame_id", chosen.frame_id)
    meta["first_index"] = chosen.first_index
    meta["missing_samples"] = chosen.missing_samples
    meta["segments"] = [s.summary() for s in segments]
    meta["segment"] = chosen.index
    if chosen.speed_hz:
        rpm = np.asarray(chosen.speed_hz) * 60.0
        meta["speed_rpm"] = float(np.median(rpm))
        meta["speed_source"] = "recorded speed topic (median)"
        if rpm.max() - rpm.min() > 0.005 * np.median(rpm):
            msg = (
                f"{path}: the shaft speed varies from {rpm.min():.6g} to {rpm.max():.6g} r/min in the segment; "
                f"using the median {np.median(rpm):.6g}"
            )
            meta["warnings"].append(msg)
            warn(msg)
    return chosen.accel, chosen.sample_rate_hz, meta


def _json_load(v: str) -> Any:
    try:
        return json.loads(v)
    except ValueError:
        return v


# ------------------------------------------------------------------------------------------ repair
def _topics_from_summary(summary) -> list[dict]:
    rows = []
    counts = summary.statistics.channel_message_counts if summary.statistics else {}
    for cid, ch in sorted(summary.channels.items()):
        schema = summary.schemas.get(ch.schema_id)
        try:
            qos = yaml.safe_load(ch.metadata.get("offered_qos_profiles", "")) or []
        except yaml.YAMLError:
            qos = []
        rows.append(
            {
                "name": ch.topic,
                "type": schema.name if schema else "",
                "qos": qos,
                "hash": ch.metadata.get("topic_type_hash", ""),
                "count": int(counts.get(cid, 0)),
            }
        )
    return rows


def reindex_bag(path: str | os.PathLike, warn: Callable[[str], None] | None = None) -> dict:
    """Repair a bag (like ``ros2 bag reindex``): a ``.mcap`` without a valid footer/summary is rewritten --
    every recoverable message (complete chunks, read with mcap's streaming reader) with its schemas,
    channels and Metadata records -- into a complete MCAP that atomically replaces it; a bag directory then
    gets a fresh ``metadata.yaml`` (version 9) built from the file's summary. A complete bag only gets its
    ``metadata.yaml`` rewritten. Returns ``{"files", "rewritten", "message_count", "topics"}``."""
    from mcap.reader import make_reader
    from mcap.records import Channel, Header, Message, Metadata, Schema

    path = Path(path)
    files = _mcap_files(path)
    if path.is_dir() and len(files) != 1:
        raise BagReadError(f"{path}: {len(files)} .mcap files; only single-file bags can be reindexed here")
    warn = warn or _default_warn
    rewritten = []
    for f in files:
        state = inspect_mcap(f)
        if state.complete:
            continue
        if state.problem and state.problem.startswith("not an MCAP"):
            raise BagReadError(f"{f}: {state.problem}")
        tmp = f.with_name(f.name + ".reindex.tmp")
        with open(f, "rb") as src, open(tmp, "wb") as dst:
            writer = McapWriter(dst, chunk_size=DEFAULT_CHUNK_SIZE, compression=CompressionType.NONE)
            schema_ids: dict[int, int] = {}
            channel_ids: dict[int, int] = {}
            started = False
            recovered = _RecoveredRecords(src)
            for record in recovered:
                if isinstance(record, Header):
                    writer.start(profile=record.profile, library=record.library)
                    started = True
                    continue
                if not started:
                    writer.start(profile="ros2", library=f"bearing_sim_ros reindex (mcap {_mcap_version()})")
                    started = True
                if isinstance(record, Schema) and record.id not in schema_ids:
                    schema_ids[record.id] = writer.register_schema(record.name, record.encoding, record.data)
                elif isinstance(record, Channel) and record.id not in channel_ids:
                    channel_ids[record.id] = writer.register_channel(
                        topic=record.topic,
                        message_encoding=record.message_encoding,
                        schema_id=schema_ids.get(record.schema_id, 0),
                        metadata=dict(record.metadata),
                    )
                elif isinstance(record, Metadata):
                    writer.add_metadata(record.name, dict(record.metadata))
                elif isinstance(record, Message):
                    writer.add_message(
                        channel_ids[record.channel_id],
                        record.log_time,
                        bytes(record.data),
                        record.publish_time,
                        record.sequence,
                    )
            if not started:
                writer.start(profile="ros2", library=f"bearing_sim_ros reindex (mcap {_mcap_version()})")
            writer.finish()
            dst.flush()
            os.fsync(dst.fileno())
        os.replace(tmp, f)
        rewritten.append(f)
        msg = f"{f}: rewritten with {recovered.n_messages} recovered messages" + recovered.span_text()
        warn(msg)
    total = 0
    topics: list[dict] = []
    for f in files:
        with open(f, "rb") as fh:
            reader = make_reader(fh)
            summary = reader.get_summary()
            custom = {r.name: dict(r.metadata) for r in reader.iter_metadata()}.get(METADATA_NAME)
        if summary is None:
            raise BagReadError(f"{f}: no summary after reindexing")
        topics = _topics_from_summary(summary)
        total += sum(t["count"] for t in topics)
        st = summary.statistics
        if path.is_dir():
            start_ns, end_ns = (st.message_start_time, st.message_end_time) if st and st.message_count else (None, None)
            info = bag_info(f.name, topics, start_ns, end_ns, custom)
            _write_atomic(path / "metadata.yaml", metadata_yaml_text(info))
    return {
        "files": [str(f) for f in files],
        "rewritten": [str(f) for f in rewritten],
        "message_count": total,
        "topics": {t["name"]: t["count"] for t in topics},
    }
