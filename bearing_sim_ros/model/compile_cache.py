"""Compile the simulator's numba kernels once, into numba's on-disk cache (``python -m
bearing_sim_ros.model.compile_cache``; ``scripts/setup-venv.sh`` runs it).

Every kernel of :mod:`~bearing_sim_ros.model.kernel` is compiled with ``cache=True``, so a process loads what
an earlier one compiled. On a fresh install nothing is cached yet: then every process that starts before the
first compile has finished compiles the same kernels itself (the exponential loop alone takes one to two minutes
of a 2 GHz core), as parallel test workers, CLI subprocesses or several nodes started at once do. Compiling them
here, once, before anything else runs, leaves each later process only the load (about a second). With a warm
cache this module only loads.
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

from .config import SimConfig
from .fleet import FleetSimulator
from .simulator import BearingSimulator

__all__ = ["compile_kernels"]


#: The entry points, in two groups that compile independently (the fleet's drivers compile their own
#: specialisations of both step loops): with two processes the cold compile takes the longer group's time.
GROUPS: tuple[tuple[str, ...], ...] = (("rk4", "krogstad_rk4"), ("fleet", "fleet (parallel)"))


def _run(name: str) -> None:
    pair = {"a": SimConfig(), "b": SimConfig()}
    if name == "rk4":
        BearingSimulator(SimConfig()).advance(4)
    elif name == "krogstad_rk4":
        BearingSimulator(SimConfig({"solver.scheme": "krogstad_rk4"})).advance(4)
    elif name == "fleet":
        FleetSimulator(pair).advance(4)
    elif name == "fleet (parallel)":
        FleetSimulator(pair, parallel=True).advance(4)
    else:
        raise ValueError(f"compile_cache: unknown entry point {name!r}")


def _run_group(names: tuple[str, ...], verbose: bool) -> dict[str, float]:
    seconds: dict[str, float] = {}
    for name in names:
        t0 = time.perf_counter()
        _run(name)
        seconds[name] = time.perf_counter() - t0
        if verbose:
            print(f"compile_cache: {name}: {seconds[name]:.1f} s", flush=True)
    return seconds


def compile_kernels(jobs: int = 2, verbose: bool = False) -> dict[str, float]:
    """Run each compiled entry point once on a few samples, so that numba compiles (or loads from its cache)
    what it needs: the reference RK4 loop, the exponential loop, the fleet's serial and parallel drivers.
    ``jobs`` > 1 compiles the :data:`GROUPS` in that many processes. Returns the seconds each entry took
    (compile or load time)."""
    if jobs < 1:
        raise ValueError(f"compile_cache: jobs must be >= 1, got {jobs}")
    seconds: dict[str, float] = {}
    if jobs == 1:
        for names in GROUPS:
            seconds.update(_run_group(names, verbose))
        return seconds
    with ProcessPoolExecutor(max_workers=min(jobs, len(GROUPS)), mp_context=get_context("spawn")) as pool:
        for result in pool.map(_run_group, GROUPS, [verbose] * len(GROUPS)):
            seconds.update(result)
    return seconds


if __name__ == "__main__":
    import argparse

    parser = argparse.ArgumentParser(prog="python -m bearing_sim_ros.model.compile_cache", description=__doc__)
    parser.add_argument("--jobs", type=int, default=2, help="processes compiling at once (default 2)")
    args = parser.parse_args()
    t0 = time.perf_counter()
    compile_kernels(args.jobs, verbose=True)
    print(f"compile_cache: kernels ready in {time.perf_counter() - t0:.1f} s", flush=True)
