"""Running a scenario offline (:func:`run_scenario`): the simulator advanced in chunks, the scenario's changes
applied between them. The scenario format, its semantics and its validation are in
:mod:`bearing_sim_ros.model.scenario` (re-exported here)."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..model.scenario import (
    CHUNK_S_DEFAULT,
    GROWTH_LOCATIONS,
    MAX_DURATION_S,
    DefectGrowth,
    Keyframe,
    Scenario,
    ScenarioError,
    load_scenario,
    parse_scenario,
)
from ..model.simulator import BearingSimulator

__all__ = [
    "CHUNK_S_DEFAULT",
    "GROWTH_LOCATIONS",
    "MAX_DURATION_S",
    "DefectGrowth",
    "Keyframe",
    "Scenario",
    "ScenarioError",
    "ScenarioRun",
    "load_scenario",
    "parse_scenario",
    "run_scenario",
]


# ------------------------------------------------------------------------------------------------ running
@dataclass
class ScenarioRun:
    """The result of :func:`run_scenario`.

    accel : housing acceleration (m/s^2) of the recorded samples; index : their sample indices (time =
    index / sample_rate_hz; contiguous unless recorded in snapshots); conditions : one row per change
    (``t_s``, ``index`` and every controlled parameter's value after it); timings : ``build_s``, ``run_s``
    (wall), ``cpu_s`` (process CPU time of the run), ``simulated_s``.
    """

    accel: np.ndarray
    index: np.ndarray
    sample_rate_hz: float
    conditions: list[dict[str, Any]] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)


def run_scenario(
    scenario: Scenario,
    duration_s: float | None = None,
    progress: bool = False,
    record_every_s: float | None = None,
    record_length_s: float = 1.0,
) -> ScenarioRun:
    """Simulate ``scenario`` on its base configuration for ``duration_s`` (default: the scenario's) seconds.

    Changes are applied between ``advance()`` chunks (see the module docstring). With ``record_every_s`` only a
    snapshot of ``record_length_s`` seconds is kept at the start of every ``record_every_s`` seconds (the model
    still runs through every sample); otherwise every sample is kept. ``progress`` shows a tqdm bar."""
    from tqdm import tqdm

    t0 = time.perf_counter()
    sim = BearingSimulator(scenario.base)
    fs = sim.sample_rate_hz
    t1, c1 = time.perf_counter(), time.process_time()
    total = int(round((scenario.duration_s if duration_s is None else duration_s) * fs))
    if record_every_s is None:
        every = length = max(total, 1)
    else:
        every = max(1, int(round(record_every_s * fs)))
        length = min(every, max(1, int(round(record_length_s * fs))))
    n_keep = (total // every) * length + min(total % every, length)
    accel = np.empty(n_keep)
    index = np.empty(n_keep, dtype=np.int64)
    events = list(scenario.schedule(fs, total))
    marks = [i for i, _ in events] + [total]
    chunk = max(1, int(round(scenario.chunk_s * fs)))
    conditions: list[dict[str, Any]] = []
    current = {name: scenario.base[name] for name in scenario.controlled}
    filled = 0
    with tqdm(total=total, unit="sample", unit_scale=True, disable=not progress, desc="scenario") as bar:
        for (start, changes), stop in zip(events, marks[1:], strict=True):
            if changes:
                sim.update(changes)
            current.update(changes)
            conditions.append({"t_s": start / fs, "index": start, **current})
            pos = start
            while pos < stop:
                n = min(chunk, stop - pos)
                x = sim.advance(n)
                keep = ((np.arange(pos, pos + n) % every) < length) if record_every_s is not None else None
                if keep is None:
                    accel[filled : filled + n] = x
                    index[filled : filled + n] = np.arange(pos, pos + n)
                    filled += n
                else:
                    k = int(np.count_nonzero(keep))
                    accel[filled : filled + k] = x[keep]
                    index[filled : filled + k] = np.arange(pos, pos + n)[keep]
                    filled += k
                pos += n
                bar.update(n)
    timings = {
        "build_s": t1 - t0,
        "run_s": time.perf_counter() - t1,
        "cpu_s": time.process_time() - c1,
        "simulated_s": total / fs,
    }
    return ScenarioRun(accel[:filled], index[:filled], fs, conditions, timings)
