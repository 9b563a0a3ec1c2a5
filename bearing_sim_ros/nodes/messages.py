"""The rclpy message builders of the bearing nodes, and the monitor's indicator list.

The wire format itself (byte layouts, field and topic names, decoders, :class:`MessageError`, :class:`Batch`) is
ROS-free and lives in :mod:`bearing_sim_ros.io.wire`, documented there; it is re-exported here so that
``from bearing_sim_ros.nodes import messages as M`` gives both. ROS message classes are imported lazily inside the
builders.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..analysis.faults import FAULT_KINDS, UNCLEAR
from ..io.wire import (  # noqa: F401  (re-exported: the wire format, for the nodes, tests and bench)
    BATCH_DTYPE,
    BATCH_FIELDS,
    FLOAT64,
    GRAVITY,
    LINE_KEYS,
    SPECTRUM_FIELDS,
    TOPIC_BATCH,
    TOPIC_DIAGNOSTICS,
    TOPIC_IMU,
    TOPIC_INDICATORS,
    TOPIC_SPECTRUM,
    TOPIC_SPEED,
    TYPE_JOINTSTATE,
    TYPE_POINTCLOUD2,
    Batch,
    MessageError,
    batch_from_msg,
    encode_batch_payload,
    indicators_from_msg,
    level_of,
    point_fields_spec,
    sample_time_ns,
    shaft_hz_from_msg,
    speed_from_msg,
    split_ns,
    stamp_ns,
    table_from_msg,
)


# ------------------------------------------------------------------------------- ROS message builders
def _header(stamp_ns_: int, frame_id: str):
    from builtin_interfaces.msg import Time
    from std_msgs.msg import Header

    sec, nsec = split_ns(stamp_ns_)
    return Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=frame_id)


def table_msg(columns: Mapping[str, Any], stamp_ns_: int, frame_id: str = ""):
    """A ``sensor_msgs/PointCloud2`` FLOAT64 table from equal-length columns."""
    names = list(columns)
    n = len(np.atleast_1d(columns[names[0]])) if names else 0
    rows = np.empty(n, dtype=np.dtype([(name, "<f8") for name in names]))
    for name in names:
        rows[name] = np.atleast_1d(np.asarray(columns[name], dtype=np.float64))
    return _cloud(rows.tobytes(), n, names, stamp_ns_, frame_id)


def _cloud(payload: bytes, n: int, names: Sequence[str], stamp_ns_: int, frame_id: str):
    from sensor_msgs.msg import PointCloud2, PointField

    msg = PointCloud2()
    msg.header = _header(stamp_ns_, frame_id)
    msg.height = 1
    msg.width = n
    msg.fields = [PointField(**f) for f in point_fields_spec(names)]
    msg.is_bigendian = False
    msg.point_step = 8 * len(names)
    msg.row_step = msg.point_step * n
    msg.data = payload
    msg.is_dense = True
    return msg


def batch_msg(accel: np.ndarray, first_index: int, sample_rate_hz: float, stamp_ns_: int, frame_id: str):
    """The ``accel/batch`` message for samples ``first_index ..`` whose first sample is at ``stamp_ns_``."""
    payload = encode_batch_payload(accel, first_index, sample_rate_hz)
    return _cloud(payload, len(accel), BATCH_FIELDS, stamp_ns_, frame_id)


def batch_qos(realtime: bool):
    """The QoS of the ``accel/batch`` publisher: REP 2003's reliable default, keep-last 50 while paced to the
    clock (a reader that falls further behind a live sensor loses the oldest), keep-all when streaming as fast
    as possible (a writer there outruns any Python reader by far, and a keep-last history would overwrite
    batches before a lost packet's repair, seen as a 2-batch gap with a slow reader: keep-all holds each batch
    until every reliable reader has acknowledged it, so a recording of an as-fast-as-possible run is complete)."""
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    if realtime:
        return QoSProfile(depth=50, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)


def speed_msg(shaft_hz: float, stamp_ns_: int, frame_id: str = ""):
    """Tachometer: ``sensor_msgs/JointState`` name ['shaft'], velocity [rad/s]."""
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header = _header(stamp_ns_, frame_id)
    msg.name = ["shaft"]
    msg.velocity = [2.0 * np.pi * float(shaft_hz)]
    return msg


# ------------------------------------------------------------------------------------- monitor indicators
def indicator_names(n_harmonics: int = 3) -> list[str]:
    """The names of ``monitor/indicators``, in their order (see the module docstring for units)."""
    names = []
    for key in LINE_KEYS:
        names += [f"{key}_hz", f"{key}_line_hz"]
        names += [f"{key}_{k}x_amplitude" for k in range(1, int(n_harmonics) + 1)]
        names.append(f"{key}_snr_db")
    names += [f"decision_{k.decision}" for k in FAULT_KINDS] + [f"decision_{UNCLEAR}"]
    names += [
        "confidence",
        "health_level",
        "damping_ratio",
        "damping_ratio_std",
        "ringing_hz",
        "damping_events",
        "damping_mode_hz",
        "damping_band_low_hz",
        "damping_band_high_hz",
        "rms",
        "kurtosis",
        "crest_factor",
        "band_kurtosis",
        "shaft_hz",
        "band_low_hz",
        "band_high_hz",
        "data_age_s",
    ]
    return names


def indicators_from_result(
    result: Any, shaft_hz: float, n_harmonics: int = 3, health_level: int = 0, data_age_s: float = float("nan")
) -> dict[str, float]:
    """The ``monitor/indicators`` values of one analysed window (a
    :class:`~bearing_sim_ros.analysis.streaming.MonitorResult`), keyed and ordered by :func:`indicator_names`;
    NaN where the window has no value. ``shaft_hz`` in Hz, ``data_age_s`` in s."""
    nan = float("nan")
    out = dict.fromkeys(indicator_names(n_harmonics), nan)
    ff = result.fault_frequencies
    ffd = ff.to_dict() if hasattr(ff, "to_dict") else dict(ff)
    for key in LINE_KEYS:
        base = key[1:] if key == "2bsf" else key
        if base in ffd:
            out[f"{key}_hz"] = float(ffd[base]) * (2.0 if key == "2bsf" else 1.0)
        m = result.metrics.get(key)
        if m is None:
            continue
        for h in m.harmonics:
            name = f"{key}_{h.order}x_amplitude"
            if name in out:
                out[name] = float(h.amplitude)
            if h.order == 1:
                out[f"{key}_line_hz"] = float(h.frequency_hz)
        out[f"{key}_snr_db"] = float(m.snr_db)
    for k in FAULT_KINDS:
        out[f"decision_{k.decision}"] = 1.0 if result.decision == k.decision else 0.0
    out[f"decision_{UNCLEAR}"] = 1.0 if result.decision == UNCLEAR else 0.0
    out["confidence"] = float(result.confidence)
    out["health_level"] = float(health_level)
    d = result.damping
    out["damping_events"] = 0.0
    if d is not None:
        out.update(
            {
                "damping_ratio": float(d.zeta),
                "damping_ratio_std": float(d.zeta_std),
                "ringing_hz": float(d.ringing_hz),
                "damping_events": float(d.n_events),
            }
        )
        if hasattr(d, "mode_hz"):  # a ModeDamping: the mode measured and the union of its bands (Hz)
            out["damping_mode_hz"] = float(d.mode_hz)
            out["damping_band_low_hz"], out["damping_band_high_hz"] = float(d.band_hz[0]), float(d.band_hz[1])
    out["rms"] = float(getattr(result, "rms", nan))
    out["kurtosis"] = float(getattr(result, "kurtosis", nan))
    out["crest_factor"] = float(getattr(result, "crest_factor", nan))
    out["band_kurtosis"] = float(getattr(result, "band_kurtosis", nan))
    out["shaft_hz"] = float(shaft_hz)
    if result.band_hz is not None:
        out["band_low_hz"], out["band_high_hz"] = float(result.band_hz[0]), float(result.band_hz[1])
    out["data_age_s"] = float(data_age_s)
    return out


def indicators_msg(values: Mapping[str, float], stamp_ns_: int, frame_id: str = ""):
    """``monitor/indicators``: a ``sensor_msgs/JointState`` with ``name`` = the keys, ``position`` = the values."""
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header = _header(stamp_ns_, frame_id)
    msg.name = [str(k) for k in values]
    msg.position = [float(v) for v in values.values()]
    return msg


def imu_msgs(
    accel: np.ndarray, first_index: int, sample_rate_hz: float, start_ns: int, frame_id: str, noise_stddev: float = 0.0
) -> list:
    """One REP 145 ``sensor_msgs/Imu`` per sample (specific force: +g on z)."""
    from sensor_msgs.msg import Imu

    var = float(noise_stddev) ** 2
    lin_cov = [var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, var] if var > 0 else [0.0] * 9
    not_reported = [-1.0] + [0.0] * 8
    out = []
    for i, a in enumerate(np.asarray(accel, dtype=np.float64)):
        msg = Imu()
        msg.header = _header(sample_time_ns(start_ns, first_index + i, sample_rate_hz), frame_id)
        msg.orientation_covariance = not_reported
        msg.angular_velocity_covariance = not_reported
        msg.linear_acceleration.z = float(a) + GRAVITY
        msg.linear_acceleration_covariance = lin_cov
        out.append(msg)
    return out


def diagnostic_status(name: str, level: int, message: str, hardware_id: str, values: Mapping[str, Any]):
    """A ``diagnostic_msgs/DiagnosticStatus`` (level 0 OK, 1 WARN, 2 ERROR, 3 STALE)."""
    from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

    st = DiagnosticStatus()
    st.level = bytes([int(level)])
    st.name = name
    st.message = message
    st.hardware_id = hardware_id
    st.values = [KeyValue(key=str(k), value=_fmt(v)) for k, v in values.items()]
    return st


def diagnostic_array(statuses: list, stamp_ns_: int):
    from diagnostic_msgs.msg import DiagnosticArray

    arr = DiagnosticArray()
    arr.header = _header(stamp_ns_, "")
    arr.status = statuses
    return arr


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)
