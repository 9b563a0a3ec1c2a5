"""Batches of independent simulations on local worker processes or a Dask cluster (:mod:`.executor`)."""

from .executor import Executor, SchedulerError, TaskError, available_cores, make_executor, warm_up
from .tasks import simulate, simulate_task

__all__ = [
    "Executor",
    "SchedulerError",
    "TaskError",
    "available_cores",
    "make_executor",
    "simulate",
    "simulate_task",
    "warm_up",
]
