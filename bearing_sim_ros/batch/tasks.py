"""Task functions for :class:`~bearing_sim_ros.batch.executor.Executor` (module level, so that they pickle)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from bearing_sim_ros.model.config import SimConfig
from bearing_sim_ros.model.simulator import BearingSimulator, StepTooLarge

__all__ = ["simulate", "simulate_task"]


def simulate(config: SimConfig | Mapping[str, Any], n_samples: int) -> np.ndarray:
    """``n_samples`` of housing acceleration (m/s^2) for ``config`` (its ``seed`` fixes every random draw).

    When the configuration needs a smaller stable step (e.g. a large damping factor) the active scheme's step
    parameter is reduced to 0.9 x the limit :class:`StepTooLarge` names, up to four times."""
    cfg = config if isinstance(config, SimConfig) else SimConfig(dict(config))
    for _ in range(4):
        try:
            return BearingSimulator(cfg).advance(int(n_samples))
        except StepTooLarge as exc:
            cfg = cfg.replace({exc.parameter: 0.9 * exc.max_step_s})
    return BearingSimulator(cfg).advance(int(n_samples))


def simulate_task(task: tuple[SimConfig | Mapping[str, Any], int]) -> np.ndarray:
    """:func:`simulate` on ``task = (config, n_samples)`` (the one-argument form ``Executor.map`` calls)."""
    config, n_samples = task
    return simulate(config, n_samples)
