"""The wire format of every message the bearing nodes exchange (standard interfaces only), without ROS.

Byte layouts, field and topic names, the numpy decoders and their validation (:class:`MessageError`): they work
on anything with the message's attributes (an rclpy message, a ``rosbags`` or ``mcap_ros2`` decoded object), so
the bag reader/writer (:mod:`bearing_sim_ros.io.rosbag`) and the offline tools need no ROS. The rclpy message
builders (``batch_msg``, ``speed_msg``, ``table_msg``, ``indicators_msg``, ``imu_msgs``, ``diagnostic_*``) and
the monitor's indicator list (``indicator_names``, ``indicators_from_result``) are in
:mod:`bearing_sim_ros.nodes.messages`.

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

Monitor outputs (topics relative to the monitor's namespace, all stamped with the time of the LAST sample of the
analysed window, ``frame_id`` = the batch stream's frame)
-----------------------------------------------------------------------------------------------------------------
``monitor/indicators`` -- ``sensor_msgs/msg/JointState`` used as a stamped name -> value list
    ``name[i]`` is the indicator's name, ``position[i]`` its value (``velocity``/``effort`` empty), so
    ``ros2 topic echo`` shows the names and the numbers, PlotJuggler plots ``<ns>/monitor/indicators/<name>/position``
    by name and Foxglove/rqt_plot ``position[i]``. The list is the same, in the same order, in every message of a
    run (:func:`bearing_sim_ros.nodes.messages.indicator_names`); a value not available in a window is NaN. Names
    (:func:`bearing_sim_ros.nodes.messages.indicators_from_result`):

    * per fault line ``F`` in ``bpfo``, ``bpfi``, ``bsf``, ``2bsf`` (twice the ball spin: a ball defect's line),
      ``ftf``: ``F_hz`` (kinematic fault frequency, Hz), ``F_line_hz`` (measured frequency of the tallest bin
      near it: slip puts real lines 0.5-2 % off, Hz), ``F_Kx_amplitude`` for the harmonics K = 1..
      ``n_harmonics`` (squared-envelope amplitude of the tallest bin near K F, (m/s^2)^2), ``F_snr_db`` (line SNR
      over the harmonics, dB);
    * ``decision_outer_race``, ``decision_inner_race``, ``decision_ball``, ``decision_cage``, ``decision_unclear``:
      1 for the decided fault (``decision_unclear``: fault lines whose kind the evidence does not single out,
      :mod:`bearing_sim_ros.analysis.faults`), 0 otherwise (all 0: no fault); ``confidence`` (0..1);
      ``health_level`` (the /diagnostics level: 0 OK, 1 WARN, 2 ERROR, 3 STALE);
    * ``damping_ratio``, ``damping_ratio_std`` (1 sigma), ``ringing_hz`` (Hz), ``damping_events`` (ring-downs
      used): NaN and 0 events without an estimate;
    * ``rms`` (m/s^2), ``kurtosis`` (4th standardised moment, 3 for Gaussian noise), ``crest_factor`` (peak / RMS)
      of the analysed window; ``band_kurtosis`` (spectral kurtosis of the demodulated band, 0 for Gaussian
      noise: the decision's impulsive-band check); ``shaft_hz`` (Hz), ``band_low_hz``, ``band_high_hz``
      (demodulation band, Hz), ``data_age_s`` (clock minus the window's last sample, s).

``monitor/envelope_spectrum`` -- ``sensor_msgs/msg/PointCloud2`` table
    The "stamped table" encoding above (height 1, width = bins, FLOAT64 fields, little-endian, dense): fields
    ``frequency_hz`` (Hz) and ``amplitude`` (squared-envelope spectrum of the band-passed acceleration,
    (m/s^2)^2), one row per bin, so the frequency axis travels with the values (``sensor_msgs_py.point_cloud2.
    read_points`` or :func:`table_from_msg` read it).

``/diagnostics`` -- ``diagnostic_msgs/msg/DiagnosticArray``
    One status per monitor, ``name`` = ``<node's fully qualified name>: bearing <preset>`` (e.g.
    ``/line1/b3/bearing_monitor: bearing 6204``), ``hardware_id`` = the ``hardware_id`` parameter or, when it is
    empty, ``bearing_sim`` followed by the namespace (``bearing_sim/line1/b3``; ``bearing_sim`` at the root).
    Level and message from :mod:`bearing_sim_ros.analysis.health`; key-values: the indicators above, the
    decision by name (``decision``: a kind, ``none`` or ``unclear``; ``candidate``, and ``unclear_reasons`` when
    unclear), stream counters and ``bad_messages`` / ``last_bad_message``.

Malformed input: :func:`batch_from_msg` and :func:`shaft_hz_from_msg` raise :class:`MessageError` (a
``ValueError``) naming what is wrong.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

GRAVITY = 9.80665  # m/s^2, standard gravity (REP 145 specific force at rest)

FLOAT64 = 8  # sensor_msgs/PointField.FLOAT64
BATCH_FIELDS = ("accel_z", "t", "index")
BATCH_DTYPE = np.dtype([(name, "<f8") for name in BATCH_FIELDS])
SPECTRUM_FIELDS = ("frequency_hz", "amplitude")
LINE_KEYS = ("bpfo", "bpfi", "bsf", "2bsf", "ftf")  # fault lines reported in monitor/indicators

TOPIC_BATCH = "accel/batch"
TOPIC_IMU = "imu"
TOPIC_SPEED = "speed"
TOPIC_SPECTRUM = "monitor/envelope_spectrum"
TOPIC_INDICATORS = "monitor/indicators"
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


class MessageError(ValueError):
    """A received message that does not follow the encoding documented in this module."""


_DATATYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
_MAX_INDEX = float(2**53)


def _fields_dtype(fields: Sequence[Any], point_step: int, bigendian: bool) -> np.dtype:
    names, formats, offsets = [], [], []
    for f in fields:
        name = str(f.name)
        if int(f.count) != 1:
            raise MessageError(f"field {name!r}: count {f.count} not supported (1 expected)")
        code = _DATATYPES.get(int(f.datatype))
        if code is None:
            raise MessageError(f"field {name!r}: unknown PointField datatype {int(f.datatype)}")
        size = int(code[1])
        if int(f.offset) < 0 or int(f.offset) + size > int(point_step):
            raise MessageError(f"field {name!r}: offset {f.offset} + {size} bytes outside point_step {point_step}")
        if name in names:
            raise MessageError(f"field {name!r} appears twice")
        names.append(name)
        formats.append((">" if bigendian else "<") + code)
        offsets.append(int(f.offset))
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": int(point_step)})


def table_from_msg(msg: Any) -> tuple[int, np.ndarray]:
    """A PointCloud2 table -> (header stamp in ns, structured numpy array of its rows). Zero-copy view.

    Raises :class:`MessageError` when the layout is inconsistent (unknown datatype, a field outside
    ``point_step``, ``data`` shorter than ``width * height * point_step``)."""
    point_step = int(msg.point_step)
    if point_step <= 0:
        raise MessageError(f"point_step {point_step} must be > 0")
    dtype = _fields_dtype(msg.fields, point_step, bool(msg.is_bigendian))
    n = int(msg.width) * int(msg.height)
    data = msg.data
    if isinstance(data, (list, tuple)):
        data = np.asarray(data, dtype=np.uint8)
    size = len(data)
    if size < n * point_step:
        raise MessageError(
            f"data holds {size} bytes, width {msg.width} x height {msg.height} x point_step "
            f"{point_step} needs {n * point_step}"
        )
    rows = np.frombuffer(data, dtype=dtype, count=n)
    return stamp_ns(msg.header.stamp), rows


def batch_from_msg(msg: Any) -> Batch:
    """Decode an ``accel/batch`` PointCloud2 (rclpy, rosbags or mcap_ros2 object).

    Raises :class:`MessageError` naming the problem when the message does not follow the batch encoding:
    layout (see :func:`table_from_msg`), a missing field, fewer than 2 samples, ``t`` not increasing (e.g. all
    equal: no sample rate), non-finite accelerations, an index that is not a non-negative whole number."""
    stamp, rows = table_from_msg(msg)
    names = rows.dtype.names or ()
    for name in BATCH_FIELDS:
        if name not in names:
            raise MessageError(f"no field {name!r} (a batch has fields {', '.join(BATCH_FIELDS)})")
    n = rows.size
    if n < 2:
        raise MessageError(f"batch with {n} samples (at least 2 carry the sample rate)")
    t = rows["t"].astype(np.float64)
    span = float(t[-1] - t[0])
    if not (np.isfinite(span) and span > 0 and np.all(np.diff(t) > 0)):
        raise MessageError(f"field 't' not increasing (from {t[0]:g} to {t[-1]:g} s): no sample rate")
    fs = (n - 1) / span
    # Rates are set in the sensor as a decimal number; remove the float round-off of (N-1)/t.
    fs = float(np.round(fs, 6))
    if not (np.isfinite(fs) and fs > 0):
        raise MessageError(f"sample rate {fs:g} Hz from field 't' is not a positive number")
    first = float(rows["index"][0])
    if not (np.isfinite(first) and 0 <= first < _MAX_INDEX and first == int(first)):
        raise MessageError(f"field 'index' starts at {first:g}, not a whole number in [0, 2^53)")
    accel = np.ascontiguousarray(rows["accel_z"], dtype=np.float64)
    bad = int(np.count_nonzero(~np.isfinite(accel)))
    if bad:
        raise MessageError(f"field 'accel_z' holds {bad} non-finite values")
    return Batch(stamp, int(first), fs, accel, str(getattr(msg.header, "frame_id", "")))


# ------------------------------------------------------------------------------------- decoders
def speed_from_msg(msg: Any) -> float | None:
    """Shaft speed in Hz from a tachometer JointState (None when it carries no 'shaft' velocity)."""
    names = list(msg.name)
    if "shaft" not in names:
        return None
    k = names.index("shaft")
    if len(msg.velocity) <= k:
        return None
    return float(msg.velocity[k]) / (2.0 * np.pi)


def shaft_hz_from_msg(msg: Any) -> float:
    """Shaft speed in Hz (>= 0, the sign of the rotation dropped) from a tachometer JointState.

    Raises :class:`MessageError` when there is no 'shaft' entry with a finite velocity."""
    names = list(msg.name)
    if "shaft" not in names:
        raise MessageError(f"speed message without a 'shaft' entry (names {names[:5]})")
    k = names.index("shaft")
    if len(msg.velocity) <= k:
        raise MessageError(f"speed message: 'shaft' is name {k} but velocity has {len(msg.velocity)} entries")
    omega = float(msg.velocity[k])
    if not math.isfinite(omega):
        raise MessageError(f"speed message: shaft velocity {omega} rad/s")
    return abs(omega) / (2.0 * math.pi)


def indicators_from_msg(msg: Any) -> dict[str, float]:
    """``monitor/indicators`` message -> {name: value}."""
    names, values = list(msg.name), list(msg.position)
    if len(names) != len(values):
        raise MessageError(f"indicators: {len(names)} names but {len(values)} values")
    return {str(k): float(v) for k, v in zip(names, values, strict=True)}


def level_of(status: Any) -> int:
    """DiagnosticStatus.level as int (rclpy gives bytes)."""
    lv = status.level
    return lv[0] if isinstance(lv, (bytes, bytearray)) else int(lv)
