"""rosbag2-compatible MCAP writing and reading of the acceleration stream (no ROS installation needed).

Files follow what ROS 2 Jazzy's ``rosbag2_storage_mcap`` writes, so that ``ros2 bag info/play`` and ``rosbags``
accept them: MCAP profile ``ros2``, schemas in ``ros2msg`` encoding (the .msg text, then each dependency after a
line of 80 ``=`` and ``MSG: pkg/Type``), message encoding ``cdr``, a Statistics record in the summary, channel
metadata ``offered_qos_profiles`` (YAML). A bag *directory* also gets a ``metadata.yaml`` (version 9, key
``rosbag2_bagfile_information``, every field present).

* :class:`BagWriter` -- low-level: register topics (type, definition, QoS), write serialized CDR messages, close.
  Used by the ``bearing_recorder`` node with the raw bytes received from DDS.
* :func:`write_acceleration_mcap` / :func:`read_acceleration_mcap` -- our ``accel/batch`` stream
  (``sensor_msgs/msg/PointCloud2``, encoding documented in :mod:`bearing_sim_ros.nodes.messages`) to and from a
  ``.mcap`` file or a bag directory. Run metadata (config, units, ...) goes into an MCAP Metadata record named
  ``bearing_sim`` (values JSON-encoded) and, for a bag directory, into ``custom_data`` of ``metadata.yaml``.
"""

from __future__ import annotations

import json
import os
import re
import time
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import yaml

from mcap.writer import CompressionType, Writer as McapWriter

from ..nodes.messages import (
    BATCH_FIELDS,
    TOPIC_BATCH,
    TYPE_POINTCLOUD2,
    batch_from_msg,
    encode_batch_payload,
    point_fields_spec,
    split_ns,
)

try:  # mcap compresses chunks only when these optional modules are present
    import zstandard  # noqa: F401

    _COMPRESSION = CompressionType.ZSTD
except ImportError:  # pragma: no cover - depends on the environment
    _COMPRESSION = CompressionType.NONE

METADATA_NAME = "bearing_sim"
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
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32",
    "int64", "uint64", "string", "wstring",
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


def qos_profile_dict(reliability: str = "reliable", durability: str = "volatile", history: str = "keep_last",
                     depth: int = 10, liveliness: str = "automatic") -> dict:
    """One offered QoS profile in rosbag2 v9 form (lower-case policy names, durations sec/nsec)."""
    return {
        "history": history, "depth": int(depth), "reliability": reliability, "durability": durability,
        "deadline": dict(INFINITE), "lifespan": dict(INFINITE), "liveliness": liveliness,
        "liveliness_lease_duration": dict(INFINITE), "avoid_ros_namespace_conventions": False,
    }


def _qos_yaml(profiles: Sequence[Mapping]) -> str:
    return yaml.safe_dump([dict(p) for p in profiles], default_flow_style=False, sort_keys=False).strip()


# ------------------------------------------------------------------------------------------ writer
class BagWriter:
    """Write a rosbag2-compatible MCAP file; optionally as a bag directory with ``metadata.yaml``.

    ``path`` ending in ``.mcap`` -> that single file (``ros2 bag info x.mcap`` and ``rosbags`` open it);
    otherwise ``path`` is a bag directory (must not exist) holding ``<name>_0.mcap`` and ``metadata.yaml``.
    ``close()`` (idempotent) writes the summary (Statistics, indexes) and ``metadata.yaml``.
    """

    def __init__(self, path: str | os.PathLike, custom_data: Mapping[str, Any] | None = None,
                 chunk_size: int = 1 << 20):
        path = Path(path)
        if path.suffix == ".mcap":
            self.bag_dir = None
            self.mcap_path = path
            path.parent.mkdir(parents=True, exist_ok=True)
        else:
            if path.exists():
                raise FileExistsError(f"{path} exists already, not overwriting")
            path.mkdir(parents=True)
            self.bag_dir = path
            self.mcap_path = path / f"{path.name}_0.mcap"
        self._fh = open(self.mcap_path, "wb")
        self._writer = McapWriter(self._fh, chunk_size=chunk_size, compression=_COMPRESSION)
        self._writer.start(profile="ros2", library=f"bearing_sim_ros (mcap {_mcap_version()})")
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, dict] = {}
        self.custom_data = {str(k): _json_str(v) for k, v in (custom_data or {}).items()}
        self.min_ns: int | None = None
        self.max_ns: int | None = None
        self.count = 0
        self.closed = False

    # topics
    def add_topic(self, topic: str, type_name: str, qos_profiles: Sequence[Mapping] | None = None,
                  msgdef: str | None = None, type_hash: str | None = None) -> None:
        """Register a topic (name as recorded, e.g. ``/accel/batch``) and its type ``pkg/msg/Type``."""
        if topic in self._topics:
            return
        if type_name not in self._schemas:
            text = msgdef if msgdef is not None else ros2msg_definition(type_name)
            self._schemas[type_name] = self._writer.register_schema(type_name, "ros2msg", text.encode())
        profiles = list(qos_profiles) if qos_profiles else [qos_profile_dict()]
        channel_id = self._writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=self._schemas[type_name],
            metadata={"offered_qos_profiles": _qos_yaml(profiles)},
        )
        self._topics[topic] = {
            "channel": channel_id, "type": type_name, "qos": profiles, "count": 0, "seq": 0,
            "hash": type_hash if type_hash is not None else type_description_hash(type_name),
        }

    def has_topic(self, topic: str) -> bool:
        return topic in self._topics

    def write(self, topic: str, data: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        """Write one serialized (CDR) message. ``log_time_ns`` is the receive time (rosbag2 semantics)."""
        if self.closed:
            raise ValueError("bag is closed")
        t = self._topics[topic]
        log_time_ns = int(log_time_ns)
        self._writer.add_message(t["channel"], log_time=log_time_ns, data=bytes(data),
                                 publish_time=int(publish_time_ns if publish_time_ns is not None else log_time_ns),
                                 sequence=t["seq"])
        t["seq"] += 1
        t["count"] += 1
        self.count += 1
        self.min_ns = log_time_ns if self.min_ns is None else min(self.min_ns, log_time_ns)
        self.max_ns = log_time_ns if self.max_ns is None else max(self.max_ns, log_time_ns)

    def counts(self) -> dict[str, int]:
        return {k: v["count"] for k, v in self._topics.items()}

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        if self.custom_data:
            self._writer.add_metadata(METADATA_NAME, dict(self.custom_data))
        self._writer.finish()
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._fh.close()
        if self.bag_dir is not None:
            self._write_metadata_yaml()

    def _write_metadata_yaml(self) -> None:
        start = self.min_ns or 0
        duration = (self.max_ns - self.min_ns) if self.count else 0
        info = {
            "version": 9,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": int(duration)},
            "starting_time": {"nanoseconds_since_epoch": int(start)},
            "message_count": int(self.count),
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": topic, "type": t["type"], "serialization_format": "cdr",
                        "offered_qos_profiles": t["qos"], "type_description_hash": t["hash"],
                    },
                    "message_count": int(t["count"]),
                }
                for topic, t in self._topics.items()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.mcap_path.name],
            "files": [
                {
                    "path": self.mcap_path.name,
                    "starting_time": {"nanoseconds_since_epoch": int(start)},
                    "duration": {"nanoseconds": int(duration)},
                    "message_count": int(self.count),
                }
            ],
            "custom_data": dict(self.custom_data) if self.custom_data else None,
            "ros_distro": "jazzy",
        }
        tmp = self.bag_dir / "metadata.yaml.tmp"
        with open(tmp, "w") as fh:
            yaml.safe_dump({"rosbag2_bagfile_information": info}, fh, default_flow_style=False, sort_keys=False)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, self.bag_dir / "metadata.yaml")

    def __enter__(self) -> "BagWriter":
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


def write_acceleration_mcap(path: str | os.PathLike, accel: np.ndarray, sample_rate_hz: float,
                            samples_per_message: int = 1000, start_time_ns: int | None = None,
                            frame_id: str = "bearing_accel", metadata: Mapping[str, Any] | None = None,
                            topic: str = "/" + TOPIC_BATCH) -> Path:
    """Write ``accel`` (m/s^2, gravity excluded) as the ``accel/batch`` stream to ``path``.

    ``path`` ending in ``.mcap`` -> a single rosbag2-compatible MCAP file; otherwise a bag directory
    (``metadata.yaml`` + ``<name>_0.mcap``). Message k holds samples ``[k N, (k+1) N)`` (the last may be
    shorter, but at least 2 samples), stamped at ``start + k N / fs``; log time = the time of its last sample
    (when a live sensor would have published it). ``metadata`` (JSON-serialisable values) is stored in the
    MCAP Metadata record ``bearing_sim`` (and ``custom_data`` of a bag directory). Returns the path written.
    """
    from ..nodes.messages import sample_time_ns

    accel = np.asarray(accel, dtype=np.float64).ravel()
    fs = float(sample_rate_hz)
    n_per = int(samples_per_message)
    if n_per < 2:
        raise ValueError("samples_per_message must be >= 2")
    if accel.size < 2:
        raise ValueError("need at least 2 samples")
    if start_time_ns is None:
        start_time_ns = time.time_ns()
    meta = {"sample_rate_hz": fs, "samples_per_message": n_per, "n_samples": int(accel.size),
            "start_time_ns": int(start_time_ns), "frame_id": frame_id, "units": "m/s^2",
            "gravity_included": False}
    meta.update(dict(metadata or {}))
    bounds = list(range(0, accel.size, n_per))
    if len(bounds) > 1 and accel.size - bounds[-1] < 2:  # keep every message >= 2 samples
        bounds.pop()
    bounds.append(accel.size)
    with BagWriter(path, custom_data=meta) as bag:
        bag.add_topic(topic, TYPE_POINTCLOUD2, [qos_profile_dict()])
        for a, b in zip(bounds[:-1], bounds[1:]):
            stamp = sample_time_ns(start_time_ns, a, fs)
            payload = encode_batch_payload(accel[a:b], a, fs)
            data = _cdr_pointcloud2(stamp, frame_id, BATCH_FIELDS, b - a, payload)
            bag.write(topic, data, sample_time_ns(start_time_ns, b - 1, fs), stamp)
    return Path(path)


# ------------------------------------------------------------------------------------------ reader
def _mcap_files(path: Path) -> list[Path]:
    if path.is_dir():
        meta = path / "metadata.yaml"
        if meta.is_file():
            info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
            return [path / p for p in info["relative_file_paths"]]
        return sorted(path.glob("*.mcap"))
    return [path]


def read_acceleration_mcap(path: str | os.PathLike, topic: str | None = None, allow_gaps: bool = False
                           ) -> tuple[np.ndarray, float, dict]:
    """Read an ``accel/batch`` stream back: ``(accel, sample_rate_hz, metadata)``.

    Works on a ``.mcap`` file or a bag directory (ours, or recorded by ``ros2 bag record`` /
    ``bearing_recorder``). Batches are ordered by sample index; duplicated batches are dropped. A gap in
    the indexes raises ``ValueError`` unless ``allow_gaps`` (then missing samples are NaN). ``metadata`` holds
    the ``bearing_sim`` record (JSON values decoded), plus ``start_time_ns``/``frame_id`` from the stream.
    """
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    path = Path(path)
    batches = []
    meta: dict[str, Any] = {}
    for f in _mcap_files(path):
        with open(f, "rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for schema, channel, _message, decoded in reader.iter_decoded_messages():
                if schema is None or schema.name != TYPE_POINTCLOUD2:
                    continue
                if topic is not None and channel.topic != topic:
                    continue
                if topic is None and not channel.topic.endswith(TOPIC_BATCH):
                    continue
                batches.append(batch_from_msg(decoded))
            fh.seek(0)
            reader = make_reader(fh)
            for record in reader.iter_metadata():
                if record.name == METADATA_NAME:
                    for k, v in record.metadata.items():
                        meta[k] = _json_load(v)
    if not batches:
        raise ValueError(f"{path}: no {TOPIC_BATCH} messages")
    batches.sort(key=lambda b: b.first_index)
    fs = batches[0].sample_rate_hz
    first = batches[0].first_index
    end = max(b.first_index + b.n for b in batches)
    accel = np.full(end - first, np.nan)
    covered = np.zeros(end - first, dtype=bool)
    for b in batches:
        if abs(b.sample_rate_hz - fs) > 1e-6 * fs:
            raise ValueError(f"{path}: sample rate changes from {fs} to {b.sample_rate_hz} Hz in the stream")
        s = b.first_index - first
        accel[s:s + b.n] = b.accel
        covered[s:s + b.n] = True
    missing = int((~covered).sum())
    if missing and not allow_gaps:
        raise ValueError(f"{path}: {missing} samples missing from the stream (gaps in the sample index)")
    meta.setdefault("start_time_ns", batches[0].stamp_ns - int(round(first * 1e9 / fs)))
    meta.setdefault("frame_id", batches[0].frame_id)
    meta["first_index"] = first
    meta["missing_samples"] = missing
    return accel, fs, meta


def _json_load(v: str) -> Any:
    try:
        return json.loads(v)
    except ValueError:
        return v
