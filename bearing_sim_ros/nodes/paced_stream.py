"""The stream thread shared by ``bearing_sensor`` and ``bearing_fleet``: pacing against the wall clock,
late-batch accounting and the skip-ahead lag policy.

A node mixes :class:`PacedStream` into its ``rclpy`` node class, calls :meth:`PacedStream.init_stream_counters`
in its constructor and starts a thread on :meth:`PacedStream.run_stream`. It provides:

* ``self.fs`` (Hz), ``self._values`` (the node's stream parameters: ``samples_per_message``, ``realtime``,
  ``max_lag_s``, ``late_tolerance_s``, ``wait_for_subscribers``, ``wait_timeout_s``), ``self._stop``
  (a ``threading.Event``);
* ``_apply_pending()`` (run-time changes, between batches), ``_subscriber_count()``,
  ``_prepare_stream()`` (in the stream thread, before the first batch), ``_compute_batch(first, n)`` (the
  next ``n`` samples, whatever the node publishes) and ``_publish_batch(batch, first, stamp_ns)``.

Timing: sample ``k`` is stamped ``start + k / fs`` exactly; with ``realtime`` each batch is published once the
wall-clock time of its last sample has passed; a batch later than ``late_tolerance_s`` is counted and logged
(throttled); when the batch about to be computed would already be more than ``max_lag_s`` behind, the sample
index jumps to where the wall clock is (a gap subscribers count as lost samples).
"""

from __future__ import annotations

import math
import time
from typing import Any

from . import messages as M


class PacedStream:
    """Mixin for a node that streams batches in real time (see the module docstring)."""

    #: What one skip skips, in its log line ("" for one bearing, " of every bearing" for a fleet).
    SKIP_SCOPE = ""
    #: The name of the model in the late-batch log line.
    MODEL_NAME = "model"

    def init_stream_counters(self) -> None:
        """Statistics written by the stream thread and read by the diagnostics timer."""
        self.start_ns = 0
        self.samples_published = 0
        self.messages_published = 0
        self.messages_late = 0
        self.skips = 0
        self.samples_skipped = 0
        self.max_lag_s = 0.0
        self.last_lag_s = 0.0
        self.compute_s = 0.0
        self.changes_committed = 0  # accepted parameter requests that changed something
        self.changes_applied = 0  # batch boundaries at which the stream applied them (coalesced)
        self.wall_start: float | None = None
        self._late_in_period = 0
        self._skips_in_period = 0
        self._fatal = ""

    # ---------------------------------------------------------------- hooks (the node's own)
    def _prepare_stream(self) -> None:
        """In the stream thread, before the first batch."""

    def _compute_batch(self, first: int, n: int) -> Any:
        raise NotImplementedError

    def _publish_batch(self, batch: Any, first: int, stamp_ns: int) -> None:
        raise NotImplementedError

    def _subscriber_count(self) -> int:
        raise NotImplementedError

    # ---------------------------------------------------------------- the stream thread
    def run_stream(self) -> None:
        """The stream thread's body: stream until stopped; an exception (a diverged model, ...) is logged as
        FATAL and kept in ``_fatal`` (the diagnostics report it) and ends the stream."""
        try:
            self._stream()
        except Exception as exc:
            self.get_logger().fatal(f"stream stopped: {type(exc).__name__}: {exc}")
            self._fatal = f"{type(exc).__name__}: {exc}"

    def _wait_for_subscribers(self) -> bool:
        """Wait for ``wait_for_subscribers`` subscribers (at most ``wait_timeout_s``); False when stopped."""
        want = self._values["wait_for_subscribers"]
        if want <= 0:
            return True
        deadline = time.monotonic() + self._values["wait_timeout_s"]
        while self._subscriber_count() < want and time.monotonic() < deadline:
            if self._stop.wait(0.05):
                return False
        self.get_logger().info(f"{self._subscriber_count()} subscribers; streaming")
        return not self._stop.wait(0.5)  # let the subscribers' side of discovery complete as well

    def _stream(self) -> None:
        fs = self.fs
        realtime = self._values["realtime"]
        self._prepare_stream()
        if not self._wait_for_subscribers():
            return
        self.start_ns = time.time_ns()
        self.wall_start = time.monotonic()
        n_next = 0
        while not self._stop.is_set():
            self._apply_pending()
            v = self._values
            n = int(v["samples_per_message"])
            if realtime:
                n_next = self._skip_if_behind(n_next, n, v["max_lag_s"])
            c0 = time.perf_counter()
            batch = self._compute_batch(n_next, n)
            self.compute_s += time.perf_counter() - c0
            first = n_next
            n_next += n
            stamp = M.sample_time_ns(self.start_ns, first, fs)
            due = M.sample_time_ns(self.start_ns, first + n - 1, fs)
            if realtime:
                now = time.time_ns()
                if now < due:
                    if self._stop.wait((due - now) * 1e-9):
                        break
                    now = time.time_ns()
                lag = (now - due) * 1e-9
                self.last_lag_s = lag
                self.max_lag_s = max(self.max_lag_s, lag)
                if lag > v["late_tolerance_s"]:
                    self.messages_late += 1
                    self._late_in_period += 1
                    self.get_logger().warn(
                        f"cannot keep up: batch at sample {first} published {lag * 1e3:.1f} ms after its "
                        f"last sample's time ({self.MODEL_NAME} real-time factor {self.real_time_factor():.2f})",
                        throttle_duration_sec=5.0,
                    )
            self._publish_batch(batch, first, stamp)
            self.samples_published += n
            self.messages_published += 1

    def _skip_if_behind(self, n_next: int, n: int, max_lag_s: float) -> int:
        """The lag policy: if the batch ``n_next .. n_next + n - 1`` is already more than ``max_lag_s`` behind
        the wall clock, return the first index of a batch whose last sample is due now (the samples in
        between are skipped: a gap in the index, counted, logged); else ``n_next``."""
        now = time.time_ns()
        behind_s = (now - M.sample_time_ns(self.start_ns, n_next + n - 1, self.fs)) * 1e-9
        if behind_s <= max_lag_s:
            return n_next
        landing = math.ceil((now - self.start_ns) * 1e-9 * self.fs) - (n - 1)
        skipped = max(0, landing - n_next)
        if skipped == 0:
            return n_next
        self.skips += 1
        self._skips_in_period += 1
        self.samples_skipped += skipped
        self.get_logger().warn(
            f"{behind_s:.2f} s behind the wall clock (max_lag_s {max_lag_s:g}): skipped {skipped} samples"
            f"{self.SKIP_SCOPE} ({skipped / self.fs:.3f} s), index {n_next} -> {landing}; {self.skips} skips, "
            f"{self.samples_skipped} samples skipped so far"
        )
        return landing

    def stream_statistics(self) -> dict[str, Any]:
        """The stream's figures for ``/diagnostics`` key-values (counts, rates, lags, parameter changes)."""
        wall = time.monotonic() - self.wall_start if self.wall_start else 0.0
        return {
            "samples_published": self.samples_published,
            "messages_published": self.messages_published,
            "messages_late": self.messages_late,
            "skips": self.skips,
            "samples_skipped": self.samples_skipped,
            "sample_rate_hz": self.fs,
            "samples_per_message": self._values["samples_per_message"],
            "real_time_factor": self.real_time_factor(),
            "stream_rate_ratio": (self.samples_published / self.fs) / wall if wall > 0 else float("nan"),
            "last_lag_s": self.last_lag_s,
            "max_lag_s": self.max_lag_s,
            "max_lag_bound_s": self._values["max_lag_s"],
            "parameter_changes": self.changes_committed,
            "parameter_change_batches": self.changes_applied,
            "realtime": self._values["realtime"],
            "stream_start_ns": self.start_ns,
        }

    def stream_health(self) -> tuple[int, str]:
        """The diagnostic level (0 OK, 1 WARN, 2 ERROR) and message of the period since the last call (which
        it starts anew): stopped, fell behind (skips), late batches, or streaming."""
        rtf = self.real_time_factor()
        if self._fatal:
            level, text = 2, "stream stopped: " + self._fatal
        elif self._skips_in_period:
            level, text = (
                1,
                f"fell behind: {self._skips_in_period} skips ahead this period{self.SKIP_SCOPE}, "
                f"{self.samples_skipped} samples skipped in all (real-time factor {rtf:.2f})",
            )
        elif self._late_in_period:
            level, text = 1, f"cannot keep up: {self._late_in_period} late batches (real-time factor {rtf:.2f})"
        else:
            level, text = 0, "streaming"
        self._late_in_period = 0
        self._skips_in_period = 0
        return level, text

    def real_time_factor(self) -> float:
        """Simulated seconds per second of model computation (> 1: faster than real time)."""
        return (self.samples_published / self.fs) / self.compute_s if self.compute_s > 0 else float("nan")
