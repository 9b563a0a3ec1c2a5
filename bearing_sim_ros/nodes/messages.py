"""Encoding and decoding of every message the bearing nodes exchange (standard interfaces only).

This module is importable without ROS: the byte layouts and numpy decoders below work on anything with the
message's attributes (an rclpy message, a ``rosbags`` or ``mcap_ros2`` decoded object). ROS message classes are
imported lazily inside the ``*_msg`` builders.

Acceleration batch -- ``accel/batch``, ``sensor_msgs/msg/PointCloud2``
-----------------------------------------------------------------------
``PointCloud2`` is the standard stamped, self-describing typed table of ROS 2 (named fields, datatypes and
offsets, one binary blob): a batch decodes with one ``numpy.frombuffer`` and no per-sample Python work. One
"point" is one accelerometer sample:

* ``header.stamp``  time of the batch's FIRST sample, exactly ``start + first_index / fs`` (rounded to 1 ns).
* ``header.frame_id`` the accelerometer frame (parameter ``frame_id``; z = the measuring axis, up).
* ``height = 1``, ``width = N`` samples (N >= 2), ``is_bigendian = False``, ``is_dense = True``,
  ``point_step = 24``, ``row_step = 24 N``.
* ``fields`` (all ``PointField.FLOAT64``, ``count = 1``), little-endian, in this order:

  ====== ====== ======================================================================================
  offset name   meaning
  ====== ====== ======================================================================================
  0      accel_z housing vertical vibration acceleration in m/s^2 along +z of ``frame_id``; gravity NOT
                included (the simulator's output; see ``imu`` for specific force per REP 145)
  8      t       time of the sample relative to ``header.stamp`` in s: ``t_i = i / fs`` (so ``t_0 = 0``);
                the sample rate is ``fs = (N - 1) / t_{N-1}``
  16     index   global sample index n since the sensor (re)started, integer-valued (exact below 2^53);
                ``index_i = index_0 + i``. Loss: next ``index_0`` larger than expected; restart: smaller.
  ====== ====== ======================================================================================

Consecutive batches are contiguous: batch k+1 starts at ``index_0 + N`` and its stamp is ``stamp + N / fs``.

Tachometer -- ``speed``, ``sensor_msgs/msg/JointState``
-------------------------------------------------------
``name = ['shaft']``, ``velocity = [omega]`` in rad/s (REP 103; shaft_hz = omega / 2 pi), ``position`` and
``effort`` empty (not measured); ``header.stamp`` = the sensor's stream time when the speed was sampled.

Per-sample IMU -- ``imu`` (optional, ``publish_imu``), ``sensor_msgs/msg/Imu``
-----------------------------------------------------------------------------
One message per sample (stamp = sample time). REP 145: ``linear_acceleration`` is specific force in the sensor
frame, z = ``accel_z + g`` (reads +9.80665 m/s^2 at rest), x = y = 0 (not measured); covariance diagonal
``noise_stddev^2`` when ``noise_stddev > 0``, all zeros (unknown) otherwise; orientation and angular velocity
are not reported: element 0 of their covariances is -1. Limited to low rates: at 20 kHz a Python subscriber
cannot keep up (see ``/work/shared/ROS2_PIP.md``); the batch stream is the primary output.

Monitor outputs -- ``sensor_msgs/msg/PointCloud2`` tables
---------------------------------------------------------
The same "stamped table" encoding (height 1, width = rows, FLOAT64 fields, little-endian, dense), ``header.stamp``
= time of the LAST sample of the analysed window, ``frame_id`` = the batch stream's frame:

* ``monitor/envelope_spectrum``: fields ``frequency_hz`` (Hz), ``amplitude`` (squared-envelope spectrum of
  the band-passed acceleration, (m/s^2)^2); one row per frequency bin, so the frequency axis is explicit.
* ``monitor/fault_metrics``: one row per (fault, harmonic order): ``fault`` (code, :data:`FAULT_CODES`:
  0 bpfo, 1 bpfi, 2 bsf, 3 ftf, 4 2bsf (twice the ball spin, a ball defect's line)), ``order``,
  ``frequency_hz``, ``amplitude`` (squared-envelope spectrum amplitude, (m/s^2)^2), ``band_power``,
  ``snr_db`` (the fault's band power and SNR repeated on each of its rows).
* ``monitor/damping``: one row ``zeta``, ``zeta_std`` (1 sigma), ``ringing_hz``, ``n_events``; NaN and 0 events
  when no estimate is available.

The decision (most likely fault) and its confidence are in the monitor's ``/diagnostics`` status.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

GRAVITY = 9.80665  # m/s^2, standard gravity (REP 145 specific force at rest)

FLOAT64 = 8  # sensor_msgs/PointField.FLOAT64
BATCH_FIELDS = ("accel_z", "t", "index")
BATCH_DTYPE = np.dtype([(name, "<f8") for name in BATCH_FIELDS])
SPECTRUM_FIELDS = ("frequency_hz", "amplitude")
METRIC_FIELDS = ("fault", "order", "frequency_hz", "amplitude", "band_power", "snr_db")
DAMPING_FIELDS = ("zeta", "zeta_std", "ringing_hz", "n_events")
FAULT_CODES = {"bpfo": 0, "bpfi": 1, "bsf": 2, "ftf": 3, "2bsf": 4}
FAULT_NAMES = {v: k for k, v in FAULT_CODES.items()}

TOPIC_BATCH = "accel/batch"
TOPIC_IMU = "imu"
TOPIC_SPEED = "speed"
TOPIC_SPECTRUM = "monitor/envelope_spectrum"
TOPIC_METRICS = "monitor/fault_metrics"
TOPIC_DAMPING = "monitor/damping"
TOPIC_DIAGNOSTICS = "/diagnostics"

TYPE_POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
TYPE_JOINTSTATE = "sensor_msgs/msg/JointState"


# ----------------------------------------------------------------------------------------------- time
def split_ns(t_ns: int) -> tuple[int, int]:
    """Nanoseconds since the epoch -> (sec, nanosec) of a ``builtin_interfaces/Time``."""
    t_ns = int(t_ns)
    return t_ns // 1_000_000_000, t_ns % 1_000_000_000


def stamp_ns(stamp: Any) -> int:
    """``builtin_interfaces/Time`` (any object with ``sec`` and ``nanosec``) -> nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def sample_time_ns(start_ns: int, index: int, sample_rate_hz: float) -> int:
    """Exact stream time of sample ``index``: ``start + index / fs``, rounded to the nearest ns."""
    return int(start_ns) + int(round(int(index) * 1e9 / float(sample_rate_hz)))


# ------------------------------------------------------------------------------------- batch payload
@dataclass(frozen=True)
class Batch:
    """A decoded acceleration batch."""

    stamp_ns: int  # time of the first sample
    first_index: int
    sample_rate_hz: float
    accel: np.ndarray  # float64, m/s^2, gravity not included
    frame_id: str = ""

    @property
    def n(self) -> int:
        return int(self.accel.size)

    @property
    def last_stamp_ns(self) -> int:
        return self.stamp_ns + int(round((self.n - 1) * 1e9 / self.sample_rate_hz))


def encode_batch_payload(accel: np.ndarray, first_index: int, sample_rate_hz: float) -> bytes:
    """The ``data`` blob of a batch: N rows of (accel_z, t, index), little-endian float64."""
    accel = np.asarray(accel, dtype=np.float64).ravel()
    n = accel.size
    if n < 2:
        raise ValueError("a batch needs at least 2 samples (the sample rate is carried by t)")
    rows = np.empty(n, dtype=BATCH_DTYPE)
    rows["accel_z"] = accel
    i = np.arange(n, dtype=np.float64)
    rows["t"] = i / float(sample_rate_hz)
    rows["index"] = i + float(first_index)
    return rows.tobytes()


def point_fields_spec(names: Sequence[str]) -> list[dict]:
    """PointField dicts (name, offset, datatype FLOAT64, count 1) for a FLOAT64 table."""
    return [{"name": name, "offset": 8 * k, "datatype": FLOAT64, "count": 1} for k, name in enumerate(names)]


def _fields_dtype(fields: Sequence[Any], point_step: int, bigendian: bool) -> np.dtype:
    names, formats, offsets = [], [], []
    code = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
    for f in fields:
        if int(f.count) != 1:
            raise ValueError(f"field {f.name!r}: count {f.count} not supported")
        names.append(str(f.name))
        formats.append((">" if bigendian else "<") + code[int(f.datatype)])
        offsets.append(int(f.offset))
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": int(point_step)})


def table_from_msg(msg: Any) -> tuple[int, np.ndarray]:
    """A PointCloud2 table -> (header stamp in ns, structured numpy array of its rows). Zero-copy view."""
    dtype = _fields_dtype(msg.fields, msg.point_step, bool(msg.is_bigendian))
    n = int(msg.width) * int(msg.height)
    data = msg.data
    if isinstance(data, (list, tuple)):
        data = np.asarray(data, dtype=np.uint8)
    rows = np.frombuffer(data, dtype=dtype, count=n)
    return stamp_ns(msg.header.stamp), rows


def batch_from_msg(msg: Any) -> Batch:
    """Decode an ``accel/batch`` PointCloud2 (rclpy, rosbags or mcap_ros2 object)."""
    stamp, rows = table_from_msg(msg)
    n = rows.size
    if n < 2:
        raise ValueError("batch with fewer than 2 samples")
    span = float(rows["t"][-1] - rows["t"][0])
    fs = (n - 1) / span
    # Rates are set in the sensor as a decimal number; remove the float round-off of (N-1)/t.
    fs = float(np.round(fs, 6))
    return Batch(stamp, int(rows["index"][0]), fs, np.ascontiguousarray(rows["accel_z"]),
                 str(getattr(msg.header, "frame_id", "")))


# ------------------------------------------------------------------------------- ROS message builders
def _header(stamp_ns_: int, frame_id: str):
    from std_msgs.msg import Header
    from builtin_interfaces.msg import Time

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


def speed_msg(shaft_hz: float, stamp_ns_: int, frame_id: str = ""):
    """Tachometer: ``sensor_msgs/JointState`` name ['shaft'], velocity [rad/s]."""
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header = _header(stamp_ns_, frame_id)
    msg.name = ["shaft"]
    msg.velocity = [2.0 * np.pi * float(shaft_hz)]
    return msg


def speed_from_msg(msg: Any) -> float | None:
    """Shaft speed in Hz from a tachometer JointState (None when it carries no 'shaft' velocity)."""
    names = list(msg.name)
    if "shaft" not in names:
        return None
    k = names.index("shaft")
    if len(msg.velocity) <= k:
        return None
    return float(msg.velocity[k]) / (2.0 * np.pi)


def imu_msgs(accel: np.ndarray, first_index: int, sample_rate_hz: float, start_ns: int, frame_id: str,
             noise_stddev: float = 0.0) -> list:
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


def level_of(status: Any) -> int:
    """DiagnosticStatus.level as int (rclpy gives bytes)."""
    lv = status.level
    return lv[0] if isinstance(lv, (bytes, bytearray)) else int(lv)
