"""One executor for batches of independent simulations: serial, local worker processes, or Dask.

``make_executor(workers, scheduler)`` returns an :class:`Executor` with two ways to run ``fn`` over a list of
tasks (``fn(task)`` per task; ``fn`` and the tasks must pickle: a module-level function and plain data):

* ``map(fn, tasks)``: the results in task order;
* ``as_completed(fn, tasks)``: ``(index, result)`` pairs as they finish.

Back ends:

* ``workers == 1`` (no scheduler): serial, in this process (no pickling, the reference);
* ``workers > 1`` or ``None`` (all cores this process may use): a ``concurrent.futures.ProcessPoolExecutor``
  with the ``forkserver`` start method (``spawn`` where there is none). Not ``fork``: the parent may already
  run threads (numba's threading layer, BLAS pools, tqdm's monitor, an rclpy executor) and a forked child
  inherits their locks in whatever state they were in (a deadlock, at random); ``forkserver`` forks every
  worker from a clean single-threaded server process, cheaper than ``spawn``, which re-imports ``__main__``.
* ``scheduler="local"``: a ``dask.distributed.LocalCluster`` with ``workers`` real worker processes
  (``processes=True``, one thread each);
* ``scheduler="tcp://host:8786"``: a ``dask.distributed.Client`` on a running scheduler (its workers,
  ``workers`` is ignored).

Every worker process (local or Dask) runs :func:`warm_up` once when it starts: a tiny simulation that loads
(or compiles) the numba kernels, so that the first task does not pay for it. A task's exception is re-raised
in the caller as :class:`TaskError` naming the task's index (the original exception is its ``__cause__``).

Results do not depend on the back end or the number of workers as long as each task carries its own seeds
(the simulator seeds both its generators from ``config["seed"]`` when it is built: ``BearingSimulator``).

BLAS runs single-threaded in every worker and, while an executor is open, in this process too (threadpoolctl;
Dask's nanny also sets ``OPENBLAS_NUM_THREADS=1``): the executor already runs one task per core, and a
multi-threaded BLAS inside each task only oversubscribes the cores. Measured on this 2-core machine under load:
the discrepancy features of a 1 s record took 0.77 s CPU with OpenBLAS's two threads and 0.053 s with one
(bit-identical values), the threads spinning while they wait.
"""

from __future__ import annotations

import importlib
import multiprocessing
import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent import futures as cf
from typing import Any

__all__ = [
    "Executor",
    "SchedulerError",
    "TaskError",
    "available_cores",
    "limit_blas_threads",
    "make_executor",
    "warm_up",
]

DASK_CONNECT_TIMEOUT_S = 10.0


class TaskError(RuntimeError):
    """A task raised: ``index`` is its position in the task list, ``__cause__`` the original exception."""

    def __init__(self, index: int, cause: BaseException, desc: str | None = None):
        self.index = index
        what = f"{desc}: " if desc else ""
        super().__init__(f"{what}task {index} failed: {type(cause).__name__}: {cause}")


class SchedulerError(ValueError):
    """The scheduler address is malformed or no scheduler answers there (one-line message)."""


def available_cores() -> int:
    """Cores this process may run on (``sched_getaffinity`` where there is one, else ``os.cpu_count``)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def limit_blas_threads() -> Any:
    """Limit the BLAS/OpenMP pools of this process to one thread (threadpoolctl); returns the limiter (its
    ``restore_original_limits()`` undoes it) or ``None`` without threadpoolctl."""
    try:  # imported by name: optional, and it ships no type information
        threadpoolctl = importlib.import_module("threadpoolctl")
    except ImportError:  # without it the pools keep their size
        return None
    return threadpoolctl.threadpool_limits(limits=1)


def warm_up(schemes: Sequence[str] = ("rk4",)) -> None:
    """Worker set-up: BLAS single-threaded (:func:`limit_blas_threads`), and the numba kernels the simulator
    uses for ``schemes`` loaded (or compiled): one tiny simulation each."""
    from bearing_sim_ros.model.simulator import BearingSimulator

    limit_blas_threads()

    for scheme in schemes:
        BearingSimulator({"solver.scheme": scheme, "solver.settle_s": 0.0}).advance(8)


def _start_method() -> str:
    methods = multiprocessing.get_all_start_methods()
    return "forkserver" if "forkserver" in methods else "spawn"


def _progress_bar(total: int, desc: str | None, enabled: bool):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled, unit="task", dynamic_ncols=True, leave=True)


class Executor:
    """Runs ``fn(task)`` for every task of a batch; a context manager (``close()`` on exit).

    ``kind`` is ``"serial"``, ``"processes"`` or ``"dask"``; ``n_workers`` the number of tasks run at once."""

    kind = "serial"

    def __init__(self) -> None:
        self.n_workers = 1
        self._blas = limit_blas_threads()  # while open, this process's sequential work too

    # ------------------------------------------------------------------ back-end hooks
    def _submit(self, fn: Callable[[Any], Any], task: Any) -> Any:  # pragma: no cover - overridden
        raise NotImplementedError

    def _iter_done(self, handles: list) -> Iterator[Any]:  # pragma: no cover - overridden
        raise NotImplementedError

    def _cancel(self, handles: list) -> None:
        for h in handles:
            h.cancel()

    # ------------------------------------------------------------------ public
    def as_completed(
        self, fn: Callable[[Any], Any], tasks: Iterable[Any], *, desc: str | None = None, progress: bool = False
    ) -> Iterator[tuple[int, Any]]:
        """Yield ``(index, fn(tasks[index]))`` as tasks finish (any order). A failing task raises
        :class:`TaskError` (the tasks not yet started are cancelled)."""
        tasks = list(tasks)
        if not tasks:
            return
        bar = _progress_bar(len(tasks), desc, progress)
        try:
            if self.kind == "serial":
                for i, task in enumerate(tasks):
                    try:
                        result = fn(task)
                    except Exception as exc:
                        raise TaskError(i, exc, desc) from exc
                    bar.update(1)
                    yield i, result
                return
            handles = [self._submit(fn, task) for task in tasks]
            index = {id(h): i for i, h in enumerate(handles)}
            try:
                for h in self._iter_done(handles):
                    i = index[id(h)]
                    try:
                        result = h.result()
                    except Exception as exc:
                        raise TaskError(i, exc, desc) from exc
                    bar.update(1)
                    yield i, result
            finally:
                self._cancel(handles)
        finally:
            bar.close()

    def map(
        self, fn: Callable[[Any], Any], tasks: Iterable[Any], *, desc: str | None = None, progress: bool = False
    ) -> list:
        """``[fn(t) for t in tasks]``, run on the workers; results in task order."""
        tasks = list(tasks)
        out: list = [None] * len(tasks)
        for i, result in self.as_completed(fn, tasks, desc=desc, progress=progress):
            out[i] = result
        return out

    def close(self) -> None:
        """Release the workers and this process's BLAS thread limit (idempotent)."""
        self._release_blas()

    def _release_blas(self) -> None:
        blas, self._blas = getattr(self, "_blas", None), None
        if blas is not None:
            blas.restore_original_limits()

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.kind}, {self.n_workers} worker(s)>"


class SerialExecutor(Executor):
    """Every task in this process, in order (the reference)."""

    kind = "serial"


class ProcessExecutor(Executor):
    """Local worker processes (``forkserver``, see the module docstring), each warmed up once."""

    kind = "processes"

    def __init__(self, workers: int, warm_schemes: Sequence[str] = ("rk4",)):
        super().__init__()
        self.n_workers = int(workers)
        ctx = multiprocessing.get_context(_start_method())
        self._pool: cf.ProcessPoolExecutor | None = cf.ProcessPoolExecutor(
            max_workers=self.n_workers, mp_context=ctx, initializer=warm_up, initargs=(tuple(warm_schemes),)
        )

    def _submit(self, fn: Callable[[Any], Any], task: Any) -> Any:
        if self._pool is None:
            raise RuntimeError("the executor is closed")
        return self._pool.submit(fn, task)

    def _iter_done(self, handles: list) -> Iterator[Any]:
        return cf.as_completed(handles)

    def close(self) -> None:
        pool, self._pool = getattr(self, "_pool", None), None
        if pool is not None:
            pool.shutdown(wait=True, cancel_futures=True)
        self._release_blas()


class _WarmUpPlugin:
    """Dask worker plugin: :func:`warm_up` once per worker process (``Client.register_plugin``)."""

    name = "bearing-sim-warm-up"

    def __init__(self, schemes: Sequence[str]):
        self.schemes = tuple(schemes)

    def setup(self, worker: Any) -> None:
        warm_up(self.schemes)

    def teardown(self, worker: Any) -> None:
        pass


class DaskExecutor(Executor):
    """Tasks on a Dask cluster: a ``LocalCluster`` (``scheduler="local"``) or a running scheduler's workers."""

    kind = "dask"

    def __init__(self, scheduler: str, workers: int | None, warm_schemes: Sequence[str] = ("rk4",)):
        super().__init__()
        try:
            try:
                from distributed import Client, LocalCluster
                from distributed.diagnostics.plugin import WorkerPlugin
            except ImportError as exc:  # pragma: no cover - dependency missing
                raise SchedulerError(
                    f"--scheduler needs dask distributed (pip install 'dask[distributed]'): {exc}"
                ) from exc
            self._cluster: Any = None
            self._client: Any = None
            if scheduler == "local":
                n = int(workers or available_cores())
                self._cluster = LocalCluster(
                    n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=50
                )
                self._client = Client(self._cluster)
            else:
                _check_address(scheduler)
                try:
                    self._client = Client(scheduler, timeout=DASK_CONNECT_TIMEOUT_S)
                except Exception as exc:
                    raise SchedulerError(
                        f"no Dask scheduler answers at {scheduler} ({type(exc).__name__}: {str(exc).splitlines()[0]})"
                    ) from None
            plugin = type("WarmUp", (_WarmUpPlugin, WorkerPlugin), {})(warm_schemes)
            self._client.register_plugin(plugin, name=_WarmUpPlugin.name)
            if self._cluster is not None:
                self._client.wait_for_workers(n)
            self.n_workers = max(1, len(self._client.scheduler_info().get("workers", {})))
        except BaseException:
            self.close()
            raise

    def _submit(self, fn: Callable[[Any], Any], task: Any) -> Any:
        return self._client.submit(fn, task, pure=False)

    def _iter_done(self, handles: list) -> Iterator[Any]:
        from distributed import as_completed

        return iter(as_completed(handles))

    def close(self) -> None:
        client, self._client = getattr(self, "_client", None), None
        cluster, self._cluster = getattr(self, "_cluster", None), None
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
        self._release_blas()


def _check_address(address: str) -> None:
    """A scheduler address is ``scheme://host:port`` (tcp, tls, ws, wss, inproc) or ``local``."""
    scheme, sep, rest = address.partition("://")
    if not sep or scheme not in ("tcp", "tls", "ws", "wss", "inproc") or not rest:
        raise SchedulerError(f"bad scheduler address {address!r}: expected tcp://host:port or 'local'")
    if scheme != "inproc":
        host, colon, port = rest.rpartition(":")
        if not colon or not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise SchedulerError(f"bad scheduler address {address!r}: expected tcp://host:port or 'local'")


def make_executor(
    workers: int | None = None, scheduler: str | None = None, warm_schemes: Sequence[str] = ("rk4",)
) -> Executor:
    """An executor: ``workers`` processes (``None``: all available cores; ``1``: serial in this process), or
    the Dask ``scheduler`` (``"local"`` for a LocalCluster of ``workers`` processes, or ``tcp://host:port``).

    ``warm_schemes``: the ``solver.scheme`` values whose kernels each worker loads when it starts.
    Raises :class:`SchedulerError` (one line) for a bad or unreachable scheduler, ``ValueError`` for
    ``workers < 1``."""
    if workers is not None and int(workers) < 1:
        raise ValueError(f"workers must be >= 1 (got {workers})")
    if scheduler:
        return DaskExecutor(scheduler, workers, warm_schemes)
    n = available_cores() if workers is None else int(workers)
    if n == 1:
        return SerialExecutor()
    return ProcessExecutor(n, warm_schemes)
