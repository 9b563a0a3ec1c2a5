"""Readers for measured (or simulated) vibration recordings.

``read_recording(path)`` understands

* ``.mat`` in the CWRU layout (``X???_DE_time``, ``X???_FE_time``, ``X???_BA_time``, ``X???RPM``;
  stored in g) and the MFPT layout (struct ``bearing`` with ``gs`` in g, ``sr`` in Hz,
  ``rate`` = shaft speed in Hz);
* ``.npz`` written by the simulator (``t``, ``accel`` in m/s^2, scalar ``sample_rate_hz``,
  ``metadata`` JSON string with ``speed_rpm`` and ``bearing``);
* ``.csv`` with a header and columns ``t`` (s) and ``accel`` (m/s^2), after optional ``#`` comment
  lines (``bearing-sim simulate`` writes ``# ... metadata={json}``, read for rpm and bearing);
* ``.mcap`` files and rosbag2 bag *directories* (``metadata.yaml`` + ``*.mcap``, as ``bearing_recorder`` and
  ``ros2 bag record`` write them) via ``bearing_sim_ros.io.rosbag.read_acceleration_mcap``: the ``accel/batch``
  stream (``channel`` is the topic); rpm from the recorded ``speed`` topic (``sensor_msgs/JointState``
  ``shaft``, rad/s, median) or else the ``bearing_sim`` metadata record; bearing from that record. A bag cut
  off by a crash (no footer) is read up to its last complete chunk, with a ``warning:`` line on stderr saying
  what was recovered; a stream that restarts (sensor restarted, sample index back to 0) is split into
  segments and the longest is used, with a warning.

Every problem is reported as a one-line :class:`RecordingError` (a ``ValueError``).
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass, field

import numpy as np

__all__ = ["G0", "Recording", "RecordingError", "read_recording", "check_recording"]

G0 = 9.80665  # standard gravity, m/s^2 per g

CWRU_DEFAULT_FS = 12000.0
CWRU_NORMAL_FS = 48000.0


class RecordingError(ValueError):
    """A recording cannot be read or used; the message is one line."""


@dataclass
class Recording:
    """One acceleration channel.

    Attributes
    ----------
    signal : acceleration in m/s^2, shape (n,), float64.
    sample_rate_hz : sampling rate (Hz).
    rpm : shaft speed in r/min if known, else None.
    channel : channel name as stored in the file.
    source : path of the file read.
    bearing_hint : suggested geometry preset ('6205', '6203', 'mfpt') or None.
    channels : all channel names available in the file.
    metadata : anything else worth keeping (file-level fault frequencies, load, ...).
    """

    signal: np.ndarray
    sample_rate_hz: float
    rpm: float | None
    channel: str
    source: str
    bearing_hint: str | None = None
    channels: list = field(default_factory=list)
    metadata: dict = field(default_factory=dict)

    @property
    def shaft_hz(self) -> float | None:
        """Shaft speed in Hz (rpm / 60) or None."""
        return None if self.rpm is None else self.rpm / 60.0

    @property
    def duration_s(self) -> float:
        return self.signal.size / self.sample_rate_hz


def _finish(rec: Recording, fs: float | None, rpm: float | None) -> Recording:
    if fs is not None:
        if not (np.isfinite(fs) and fs > 0):
            raise RecordingError(f"{rec.source}: sampling rate must be > 0 Hz, got {fs}")
        rec.sample_rate_hz = float(fs)
    if rpm is not None:
        if not (np.isfinite(rpm) and rpm > 0):
            raise RecordingError(f"{rec.source}: rpm must be > 0, got {rpm}")
        rec.rpm = float(rpm)
    sig = np.asarray(rec.signal, dtype=float).ravel()
    if sig.size == 0:
        raise RecordingError(f"{rec.source}: channel {rec.channel!r} is empty")
    bad = ~np.isfinite(sig)
    if bad.any():
        raise RecordingError(
            f"{rec.source}: channel {rec.channel!r} has {int(bad.sum())} NaN/inf samples "
            f"(first at index {int(np.flatnonzero(bad)[0])})"
        )
    rec.signal = sig
    if not (np.isfinite(rec.sample_rate_hz) and rec.sample_rate_hz > 0):
        raise RecordingError(f"{rec.source}: sampling rate unknown or invalid; give fs")
    return rec


def _pick(names: list[str], channel: str | None, default: str | None, source: str) -> str:
    if channel is None:
        if default is None:
            raise RecordingError(f"{source}: no default channel; choose one of: {', '.join(names)}")
        return default
    for nm in names:
        if nm == channel:
            return nm
    # shorthand: 'DE', 'FE', 'BA' for CWRU files, case-insensitive full names
    for nm in names:
        if nm.lower() == channel.lower() or nm.lower().endswith(f"_{channel.lower()}_time"):
            return nm
    raise RecordingError(f"{source}: unknown channel {channel!r}; available: {', '.join(names)}")


def _read_mat(path: str, channel: str | None) -> Recording:
    try:
        from scipy.io import loadmat

        m = loadmat(path, squeeze_me=True, struct_as_record=False)
    except Exception as exc:  # noqa: BLE001 - scipy raises many types for bad files
        raise RecordingError(f"{path}: cannot read as MATLAB file ({type(exc).__name__}: {exc})") from None
    keys = [k for k in m if not k.startswith("__")]
    base = os.path.basename(path)
    if "bearing" in m and hasattr(m["bearing"], "_fieldnames"):  # MFPT layout
        b = m["bearing"]
        fields = list(b._fieldnames)
        sig_names = [f for f in fields if isinstance(getattr(b, f), np.ndarray) and getattr(b, f).size > 1]
        name = _pick(sig_names, channel, "gs" if "gs" in sig_names else None, path)
        meta = {k: float(m[k]) for k in ("BPFO", "BPFI", "BSF", "FTF") if k in m and np.size(m[k]) == 1}
        if "load" in fields:
            meta["load"] = float(np.squeeze(b.load))
        rate = float(np.squeeze(b.rate)) if "rate" in fields else None
        fs = float(np.squeeze(b.sr)) if "sr" in fields else float("nan")
        return Recording(
            signal=np.asarray(getattr(b, name), dtype=float) * G0,
            sample_rate_hz=fs,
            rpm=None if rate is None else rate * 60.0,
            channel=name,
            source=path,
            bearing_hint="mfpt",
            channels=sig_names,
            metadata=meta,
        )
    sig_names = [k for k in keys if isinstance(m[k], np.ndarray) and m[k].size > 1 and m[k].dtype.kind in "fiu"]
    if not sig_names:
        raise RecordingError(f"{path}: no signal arrays found (keys: {', '.join(keys)})")
    de = [k for k in sig_names if re.fullmatch(r"X\d+_DE_time", k)]
    name = _pick(sig_names, channel, de[0] if de else (sig_names[0] if len(sig_names) == 1 else None), path)
    rpm_keys = [k for k in keys if re.fullmatch(r"X\d+RPM", k)]
    # prefer the RPM variable with the same record number as the channel
    num = re.match(r"X(\d+)_", name)
    rpm = None
    for k in rpm_keys:
        if num is None or k == f"X{num.group(1)}RPM":
            rpm = float(np.squeeze(m[k]))
            break
    if rpm is None and rpm_keys:
        rpm = float(np.squeeze(m[rpm_keys[0]]))
    # CWRU: the normal_* baselines were sampled at 48 kHz, the 12k_* fault files at 12 kHz,
    # 48k_* files at 48 kHz.
    if base.lower().startswith("normal") or base.lower().startswith("48k"):
        fs = CWRU_NORMAL_FS
    else:
        fs = CWRU_DEFAULT_FS
    hint = "6203" if "_FE_" in name else ("6205" if ("_DE_" in name or "_BA_" in name) else None)
    return Recording(
        signal=np.asarray(m[name], dtype=float) * G0,
        sample_rate_hz=fs,
        rpm=rpm,
        channel=name,
        source=path,
        bearing_hint=hint,
        channels=sig_names,
        metadata={"layout": "cwru", "unit_in_file": "g"},
    )


def _read_npz(path: str, channel: str | None) -> Recording:
    try:
        z = np.load(path, allow_pickle=False)
    except Exception as exc:  # noqa: BLE001
        raise RecordingError(f"{path}: cannot read as .npz ({type(exc).__name__}: {exc})") from None
    with z:
        names = [k for k in z.files if z[k].ndim >= 1 and z[k].size > 1 and k != "t"]
        name = _pick(names, channel, "accel" if "accel" in names else None, path)
        sig = np.asarray(z[name], dtype=float)
        if sig.ndim > 1:
            raise RecordingError(f"{path}: array {name!r} has shape {sig.shape}; expected 1-D")
        meta: dict = {}
        if "metadata" in z.files:
            try:
                meta = json.loads(str(z["metadata"]))
            except (json.JSONDecodeError, TypeError):
                raise RecordingError(f"{path}: 'metadata' is not a JSON string") from None
        if "sample_rate_hz" in z.files:
            fs = float(z["sample_rate_hz"])
        elif "t" in z.files and z["t"].size > 1:
            fs = 1.0 / float(np.median(np.diff(z["t"])))
        else:
            fs = float(meta.get("sample_rate_hz", float("nan")))
    rpm, bearing = _rpm_bearing(meta)
    return Recording(
        signal=sig,
        sample_rate_hz=fs,
        rpm=rpm,
        channel=name,
        source=path,
        bearing_hint=bearing,
        channels=names,
        metadata=meta,
    )


_CSV_META = re.compile(r"metadata=(\{.*\})\s*$")


def _read_csv(path: str, channel: str | None) -> Recording:
    meta: dict = {}
    try:
        # Lines starting with '#' are comments (``bearing-sim simulate`` writes its metadata in one,
        # as ``... metadata={json}``).
        with open(path, encoding="utf-8") as fh:
            header = fh.readline().strip()
            skip = 1
            while header.startswith("#"):
                mm = _CSV_META.search(header)
                if mm:
                    try:
                        meta = json.loads(mm.group(1))
                    except json.JSONDecodeError:
                        raise RecordingError(f"{path}: metadata comment line is not valid JSON") from None
                header = fh.readline().strip()
                skip += 1
        cols = [c.strip() for c in header.split(",")]
        data = np.loadtxt(path, delimiter=",", skiprows=skip, ndmin=2, comments="#")
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        raise RecordingError(f"{path}: cannot read as CSV with a header line ({exc})") from None
    if data.shape[1] != len(cols):
        raise RecordingError(f"{path}: header has {len(cols)} columns, data has {data.shape[1]}")
    names = [c for c in cols if c != "t"]
    name = _pick(names, channel, "accel" if "accel" in names else (names[0] if len(names) == 1 else None), path)
    fs = float("nan")
    if "t" in cols and data.shape[0] > 1:
        dt = np.diff(data[:, cols.index("t")])
        if np.all(dt > 0):
            t_col = data[:, cols.index("t")]
            fs = (t_col.size - 1) / float(t_col[-1] - t_col[0])  # more exact than one rounded step
    if not np.isfinite(fs) and "sample_rate_hz" in meta:
        fs = float(meta["sample_rate_hz"])
    rpm, hint = _rpm_bearing(meta)
    return Recording(
        signal=data[:, cols.index(name)],
        sample_rate_hz=fs,
        rpm=rpm,
        channel=name,
        source=path,
        bearing_hint=hint,
        channels=names,
        metadata=meta,
    )


def _rpm_bearing(meta: dict) -> tuple[float | None, str | None]:
    """``speed_rpm`` and bearing preset name from simulator metadata (either may be missing)."""
    rpm = meta.get("speed_rpm")
    try:
        rpm = None if rpm is None else float(rpm)
    except (TypeError, ValueError):
        rpm = None
    bearing = meta.get("bearing")
    if isinstance(bearing, dict):
        bearing = bearing.get("name")
    return rpm, None if bearing is None else str(bearing)


def _read_mcap(path: str, channel: str | None) -> Recording:
    """An ``accel/batch`` stream from a ``.mcap`` file or bag directory (``channel``: the topic, default
    ``accel/batch``), via :func:`bearing_sim_ros.io.rosbag.read_acceleration_mcap` and its one return shape
    ``(accel, sample_rate_hz, metadata)``; shaft speed and bearing from the metadata."""
    from bearing_sim_ros.io.rosbag import read_acceleration_mcap

    try:
        sig, fs, meta = read_acceleration_mcap(path, channel) if channel is not None else read_acceleration_mcap(path)
    except RecordingError:
        raise
    except ValueError as exc:  # BagReadError and the like: already one line naming the file
        raise RecordingError(str(exc).splitlines()[0]) from None
    except Exception as exc:  # noqa: BLE001 -- any reader failure is one line naming the file, not a traceback
        raise RecordingError(f"{path}: mcap reading failed ({type(exc).__name__}: {exc})") from None
    rpm, hint = _rpm_bearing(meta)
    return Recording(
        signal=np.asarray(sig),
        sample_rate_hz=float(fs),
        rpm=rpm,
        channel=channel or "accel",
        source=path,
        bearing_hint=hint,
        channels=[channel or "accel"],
        metadata=meta,
    )


def read_recording(
    path: str | os.PathLike,
    channel: str | None = None,
    fs: float | None = None,
    rpm: float | None = None,
) -> Recording:
    """Read one acceleration channel from ``path`` (.mat, .npz, .csv, .mcap, or a bag directory).

    ``channel`` selects the array (default: CWRU drive end ``X???_DE_time``, MFPT ``gs``,
    ``accel`` otherwise; CWRU shorthands ``DE``/``FE``/``BA`` work). ``fs`` (Hz) and ``rpm``
    override what the file says. Signals stored in g are converted to m/s^2.
    Raises :class:`RecordingError` with a one-line message on any problem.
    """
    path = os.fspath(path)
    if not os.path.exists(path):
        raise RecordingError(f"{path}: no such file")
    if os.path.isdir(path):
        if not (
            os.path.isfile(os.path.join(path, "metadata.yaml")) or any(n.endswith(".mcap") for n in os.listdir(path))
        ):
            raise RecordingError(f"{path}: is a directory but not a bag (no metadata.yaml, no .mcap file)")
        return _finish(_read_mcap(path, channel), fs, rpm)
    ext = os.path.splitext(path)[1].lower()
    readers = {".mat": _read_mat, ".npz": _read_npz, ".csv": _read_csv, ".mcap": _read_mcap}
    if ext not in readers:
        raise RecordingError(f"{path}: unknown file type {ext!r}; expected one of {', '.join(readers)}")
    return _finish(readers[ext](path, channel), fs, rpm)


def check_recording(
    rec: Recording,
    band_hz: tuple[float, float] | None = None,
    resolution_hz: float | None = None,
    min_samples: int = 1024,
) -> None:
    """Check that ``rec`` can support an analysis; raise :class:`RecordingError` otherwise.

    ``band_hz`` must lie below the Nyquist frequency; ``resolution_hz`` (frequency resolution
    asked for) needs at least ``1 / resolution_hz`` seconds of data.
    """
    n = rec.signal.size
    if n < min_samples:
        raise RecordingError(f"{rec.source}: only {n} samples; need at least {min_samples}")
    # (a relative tolerance, since a sample rate read off rounded CSV times is not exact)
    if resolution_hz is not None and rec.duration_s < (1.0 - 1e-6) / resolution_hz:
        raise RecordingError(
            f"{rec.source}: {rec.duration_s:.3g} s of data is too short for {resolution_hz:g} Hz resolution "
            f"(need {1.0 / resolution_hz:.3g} s)"
        )
    if band_hz is not None and band_hz[1] > 0.5 * rec.sample_rate_hz * (1 + 1e-9):
        raise RecordingError(
            f"{rec.source}: band up to {band_hz[1]:g} Hz needs a sampling rate above {2 * band_hz[1]:g} Hz "
            f"(have {rec.sample_rate_hz:g} Hz)"
        )
