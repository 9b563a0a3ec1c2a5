"""The sensor node's scenario hook: ``bearing_sensor`` follows a scenario file in real time.

``scenario_file`` (string, read-only: set at start-up with ``-p scenario_file:=FILE``; empty = no scenario) names
a scenario file (:mod:`bearing_sim_ros.workflows.scenario`, the same file ``bearing-sim simulate --scenario``
runs). It is validated completely at start-up against the node's configuration; a bad file stops the node with
one line ``bearing_sensor: invalid parameter: FILE:LINE: ...`` (exit 2).

Along the stream the scenario time is the stream's sample time, ``t = n / sample_rate_hz`` (``n`` the index of
the batch's first sample, so after a skip-ahead the scenario jumps with the stream). At the start of each batch
the values at the latest scenario boundary (a chunk start, every ``chunk_s``, or a keyframe time) are applied
to the model if that boundary is new -- the same values, at the same boundaries, as offline, but taking effect
at the batch that contains the boundary (at most ``samples_per_message / sample_rate_hz`` late, 50 ms at the
defaults). After ``duration_s`` the last values hold.

Parameters and current values: the node's ROS parameters keep their base values (what was set at start-up
or with ``ros2 param set``); the scenario's current values are in ``/diagnostics`` (``scenario.<name>`` keys, with
``scenario.time_s``; the model's ``model.speed_rpm`` / ``model.load_n`` / ``model.grease`` show them too) and the
shaft speed on the ``speed`` topic. Why: a ROS parameter is a setting a user (or a launch file) owns; a node that
rewrites its own parameters every 0.1 s floods ``/parameter_events`` and races with ``ros2 param set``, while
the operating state is what topics report. A parameter the scenario controls is therefore refused at run time
(``ros2 param set`` answers why); the others change as usual.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from ..model.config import ConfigError, SimConfig
from ..model.scenario import Scenario, load_scenario
from ..model.simulator import BearingSimulator
from .params import node_spec

#: The sensor's ``scenario_file`` parameter.
SCENARIO_PARAM = node_spec(
    "scenario_file",
    str,
    "",
    "Scenario file (YAML: load, speed, grease, defect growth over time) the stream follows in real time; "
    "empty = none; read-only (README, 'Scenario files')",
    runtime=False,
)


class ScenarioDriver:
    """Applies a :class:`Scenario` to a simulator at batch starts (see the module docstring)."""

    def __init__(self, scenario: Scenario, sample_rate_hz: float, path: str = ""):
        self.scenario = scenario
        self.path = path
        self.fs = float(sample_rate_hz)
        self._chunk = max(1, int(round(scenario.chunk_s * self.fs)))
        self._keys = sorted({int(round(kf.t_s * self.fs)) for kf in scenario.keyframes})
        self._end = int(round(scenario.duration_s * self.fs))
        self._boundary: int | None = None
        # the simulator's values (the base configuration's) until the first batch applies the scenario's
        self._current: dict[str, Any] = {name: scenario.base[name] for name in scenario.controlled}
        # before the first batch (e.g. while the sensor waits for a subscriber) /diagnostics already report the
        # values the stream starts from, not the base configuration's
        self._diag: dict[str, Any] = self._diagnostics(0, scenario.values_at_sample(0, self.fs))
        self.changes_applied = 0

    @classmethod
    def create(cls, path: str, base: SimConfig, sample_rate_hz: float) -> ScenarioDriver | None:
        """A driver for the scenario file ``path`` on ``base``; None for an empty path; :class:`ConfigError`
        (one line) for a bad file."""
        if not path:
            return None
        return cls(load_scenario(path, base, option="scenario_file"), sample_rate_hz, os.fspath(path))

    def boundary(self, index: int) -> int:
        """The latest scenario boundary at or before sample ``index`` (within the scenario's duration)."""
        i = min(int(index), self._end)
        b = (i // self._chunk) * self._chunk
        for k in self._keys:
            if b < k <= i:
                b = k
        return b

    def apply(self, sim: BearingSimulator, index: int) -> dict[str, Any]:
        """Before the batch starting at sample ``index``: apply the values of a new boundary (only those that
        changed); returns the changes applied."""
        b = self.boundary(index)
        if b == self._boundary:
            return {}
        self._boundary = b
        values = self.scenario.values_at_sample(b, self.fs)
        changes = {k: v for k, v in values.items() if v != self._current[k]}
        if changes:
            sim.update(changes)  # validated with the file; ConfigError changes nothing
            self._current.update(changes)
            self.changes_applied += 1
        self._diag = self._diagnostics(index)
        return changes

    def check_user_changes(self, changes: Mapping[str, Any]) -> None:
        """Refuse a run-time parameter change of a parameter the scenario controls (:class:`ConfigError`)."""
        for name in changes:
            if name in self._current:
                raise ConfigError(
                    f"{name}: controlled by the scenario file {self.path} (its current value is in /diagnostics, "
                    f"scenario.{name}); restart without scenario_file to set it"
                )

    def _diagnostics(self, index: int, current: Mapping[str, Any] | None = None) -> dict[str, Any]:
        current = self._current if current is None else current
        values: dict[str, Any] = {
            "scenario.file": self.path,
            "scenario.time_s": round(index / self.fs, 6),
            "scenario.duration_s": self.scenario.duration_s,
        }
        values.update({f"scenario.{k}": (round(v, 6) if isinstance(v, float) else v) for k, v in current.items()})
        return values

    def diagnostics(self) -> dict[str, Any]:
        """``scenario.*`` key-values for ``/diagnostics`` (a snapshot; safe to read from another thread)."""
        return self._diag
