"""What a real machine and its measurement chain add to the bearing's housing acceleration (ROS-free).

Three catalogue effects (:mod:`.effects`), applied in this order to the simulator's output (housing vertical
acceleration after the transmission gain, m/s^2) by :meth:`BearingSimulator.advance`:

1. ``background``: the machine's own vibration added at the housing: white noise through a Butterworth
   band-pass (``order`` per edge, corners ``low_hz``-``high_hz``) scaled to ``broadband_rms``, plus sinusoids at
   1x..Nx shaft speed and at the mains frequency's harmonics (2x line frequency: ``mains_amplitude``).
2. ``transfer_path``: the structure between bearing and accelerometer: ``y = a + sum_k g_k B_k(a)`` with
   ``B_k(s) = 2 zeta_k w_k s / (s^2 + 2 zeta_k w_k s + w_k^2)`` (unit peak gain at ``f_k``; -3 dB width
   ``2 zeta_k f_k``), each section discretised by pole matching (the ring-down's frequency and damping exact).
3. ``acquisition``: the sensor's high-pass and the anti-alias low-pass (Butterworth, bilinear).

Every filter runs with carried state (:func:`scipy.signal.sosfilt` ``zi``), the line phases are accumulated
per sample and the noise has its own generator seeded from ``seed``, so that output produced in chunks equals
the output produced at once (the filters bit for bit; the lines to rounding), and the same seed gives the
same signal. With all three effects off :func:`from_config` returns ``None`` and the simulator's output is
untouched (bit-identical to before these effects existed).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from scipy.signal import butter, sosfilt

from .params_schema import ConfigError

__all__ = ["MeasurementChain", "from_config", "mode_sos", "CHAIN_EFFECTS", "MAX_MODE_FRACTION"]

#: The effects this module implements (the others are physics inside the kernel).
CHAIN_EFFECTS = ("background", "transfer_path", "acquisition")

#: Highest mode / corner frequency allowed, as a fraction of the output sampling rate.
MAX_MODE_FRACTION = 0.49

#: Stream id mixed into the seed of the background noise (keeps it apart from the sensor-noise stream).
_BACKGROUND_STREAM = 14


def mode_sos(f_hz: float, zeta: float, gain: float, fs_hz: float) -> np.ndarray:
    """Second-order section of the modal band-pass ``gain * 2 zeta w s / (s^2 + 2 zeta w s + w^2)`` at
    ``fs_hz``, discretised by pole matching: the poles are ``exp(s_p / fs)`` of the analog poles, so that
    the ring-down has exactly the mode's frequency and damping ratio (the bilinear transform compresses the
    bandwidth near Nyquist: 0.66 x at 0.24 fs); zeros at DC and Nyquist; peak gain ``gain`` at ``f_hz``."""
    w = 2.0 * math.pi * f_hz
    r = math.exp(-zeta * w / fs_hz)
    theta = w * math.sqrt(1.0 - zeta * zeta) / fs_hz
    a = np.array([1.0, -2.0 * r * math.cos(theta), r * r])
    z = np.exp(-1j * w / fs_hz)  # z^-1 at f_hz
    h0 = abs((1.0 - z * z) / (a[0] + a[1] * z + a[2] * z * z))
    return np.array([[gain / h0, 0.0, -gain / h0, *a]])


def _check_below_nyquist(name: str, f_hz: float, fs_hz: float) -> None:
    if f_hz >= MAX_MODE_FRACTION * fs_hz:
        raise ConfigError(
            f"{name}: {f_hz:g} Hz is not below {MAX_MODE_FRACTION:g} x sample_rate_hz "
            f"({MAX_MODE_FRACTION * fs_hz:g} Hz); lower it or raise sample_rate_hz"
        )


class _Filter:
    """A cascade of second-order sections with carried state."""

    def __init__(self, sos: np.ndarray):
        self.sos = np.ascontiguousarray(sos, dtype=float)
        self.zi = np.zeros((self.sos.shape[0], 2))

    def __call__(self, x: np.ndarray) -> np.ndarray:
        y, self.zi = sosfilt(self.sos, x, zi=self.zi)
        return y


class MeasurementChain:
    """The background, transfer path and acquisition of one sensor, streaming.

    ``config`` is a mapping with the ``effects.*``, ``sample_rate_hz`` and ``seed`` entries of a
    :class:`~.config.SimConfig`. Raises :class:`ConfigError` for a mode or corner at or above 0.49 fs.
    """

    def __init__(self, config: Mapping[str, Any]):
        fs = float(config["sample_rate_hz"])
        self.sample_rate_hz = fs
        self.background_on = bool(config["effects.background.enabled"])
        self.transfer_on = bool(config["effects.transfer_path.enabled"])
        self.acquisition_on = bool(config["effects.acquisition.enabled"])
        self._modes: list[_Filter] = []
        self._acq: _Filter | None = None
        self._bb: _Filter | None = None
        if self.background_on:
            self._init_background(config, fs)
        if self.transfer_on:
            for k in range(1, int(config["effects.transfer_path.n_modes"]) + 1):
                key = f"effects.transfer_path.mode{k}"
                f_k = float(config[f"{key}_hz"])
                _check_below_nyquist(f"{key}_hz", f_k, fs)
                self._modes.append(_Filter(mode_sos(f_k, config[f"{key}_zeta"], config[f"{key}_gain"], fs)))
        if self.acquisition_on:
            f_hp = float(config["effects.acquisition.highpass_hz"])
            frac = float(config["effects.acquisition.antialias_fraction"])
            _check_below_nyquist("effects.acquisition.highpass_hz", f_hp, fs)
            hp = butter(int(config["effects.acquisition.highpass_order"]), f_hp, "highpass", fs=fs, output="sos")
            lp = butter(int(config["effects.acquisition.antialias_order"]), frac * fs, "lowpass", fs=fs, output="sos")
            self._acq = _Filter(np.vstack([hp, lp]))

    # ------------------------------------------------------------------ background
    def _init_background(self, c: Mapping[str, Any], fs: float) -> None:
        key = "effects.background."
        self._rng = np.random.default_rng([int(c["seed"]), _BACKGROUND_STREAM])
        self._bb_rms = float(c[key + "broadband_rms"])
        lo, hi = float(c[key + "low_hz"]), float(c[key + "high_hz"])
        _check_below_nyquist(key + "high_hz", hi, fs)
        if not lo < hi:
            raise ConfigError(f"{key}low_hz: {lo:g} Hz must be below {key}high_hz ({hi:g} Hz)")
        if self._bb_rms > 0.0:
            sos = butter(int(c[key + "order"]), [lo, hi], "bandpass", fs=fs, output="sos")
            # RMS of the band-passed unit white noise = the impulse response's energy (long enough to decay)
            n_imp = int(min(2**20, max(2**14, 40.0 * fs / lo)))
            impulse = np.zeros(n_imp)
            impulse[0] = 1.0
            norm = math.sqrt(float(np.sum(sosfilt(sos, impulse) ** 2)))
            sos = sos.copy()
            sos[0, :3] *= self._bb_rms / norm
            self._bb = _Filter(sos)
        # lines: (kind, harmonic number, amplitude); shaft lines follow the running speed
        lines: list[tuple[str, int, float]] = []
        a1, roll = float(c[key + "shaft_amplitude"]), float(c[key + "shaft_rolloff"])
        lines += [("shaft", k, a1 * roll ** (k - 1)) for k in range(1, int(c[key + "shaft_harmonics"]) + 1)]
        a2, mroll = float(c[key + "mains_amplitude"]), float(c[key + "mains_rolloff"])
        lines += [("mains", k, a2 if k == 2 else a2 * mroll) for k in range(1, int(c[key + "mains_harmonics"]) + 1)]
        self._lines = [(kind, k, amp) for kind, k, amp in lines if amp > 0.0]
        self._mains_hz = float(c[key + "mains_hz"])
        self._line_phase = self._rng.uniform(0.0, 2.0 * math.pi, len(self._lines))

    def _background(self, n: int, shaft_hz: float) -> np.ndarray:
        out = np.zeros(n)
        if self._bb is not None:
            out += self._bb(self._rng.standard_normal(n))
        if self._lines:
            steps = np.arange(n, dtype=float)
            fs = self.sample_rate_hz
            for i, (kind, k, amp) in enumerate(self._lines):
                f = k * (shaft_hz if kind == "shaft" else self._mains_hz)
                if f >= 0.5 * fs:
                    continue
                dphi = 2.0 * math.pi * f / fs
                out += amp * np.cos(self._line_phase[i] + dphi * steps)
                self._line_phase[i] = math.fmod(self._line_phase[i] + dphi * n, 2.0 * math.pi)
        return out

    # ------------------------------------------------------------------ streaming
    def process(self, accel: np.ndarray, shaft_hz: float) -> np.ndarray:
        """The sensor's reading (m/s^2) for the next chunk of housing acceleration ``accel`` (m/s^2), with the
        shaft at ``shaft_hz`` (Hz) during the chunk (it may change between chunks)."""
        x = np.asarray(accel, dtype=float)
        if self.background_on:
            x = x + self._background(x.shape[0], float(shaft_hz))
        if self._modes:
            y = x.copy()
            for mode in self._modes:
                y += mode(x)
            x = y
        if self._acq is not None:
            x = self._acq(x)
        return x


def from_config(config: Mapping[str, Any]) -> MeasurementChain | None:
    """The chain of ``config``, or ``None`` when none of :data:`CHAIN_EFFECTS` is switched on."""
    if not any(config[f"effects.{name}.enabled"] for name in CHAIN_EFFECTS):
        return None
    return MeasurementChain(config)
