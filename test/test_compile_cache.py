"""model/compile_cache.py: the kernels' cache warm-up that scripts/setup-venv.sh runs."""

from __future__ import annotations

import pytest

from bearing_sim_ros.model.compile_cache import GROUPS, compile_kernels


def test_every_entry_point_runs_once_and_bad_jobs_are_refused() -> None:
    seconds = compile_kernels(jobs=1)
    assert list(seconds) == [name for group in GROUPS for name in group]
    assert all(s >= 0.0 for s in seconds.values())
    with pytest.raises(ValueError, match="jobs must be >= 1"):
        compile_kernels(jobs=0)
