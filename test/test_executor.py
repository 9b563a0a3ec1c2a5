"""The batch executor (bearing_sim_ros.batch): the same results with 1 worker, 2 local worker processes and a
Dask LocalCluster of 2 real worker processes; a task's error names its index; progress; bad scheduler addresses."""

from __future__ import annotations

import numpy as np
import pytest

from bearing_sim_ros.batch import SchedulerError, TaskError, make_executor, simulate_task
from bearing_sim_ros.batch import executor as executor_module

N = 600  # samples per task (50 ms at 12 kHz)


def _tasks() -> list:
    """Tasks whose results depend on both generators: sensor noise (numpy) and ball slip (numba's)."""
    base = {"sample_rate_hz": 12000.0, "noise_stddev": 0.2, "effects.slip.enabled": True, "solver.settle_s": 0.01}
    return [({**base, "seed": seed}, N) for seed in (3, 4, 3, 5)]


@pytest.fixture(scope="module")
def serial_results() -> list:
    with make_executor(1) as ex:
        assert ex.kind == "serial" and ex.n_workers == 1
        return ex.map(simulate_task, _tasks())


def _check_same(results: list, reference: list) -> None:
    assert len(results) == len(reference)
    for a, b in zip(results, reference, strict=True):
        np.testing.assert_array_equal(a, b)


def test_serial_results_depend_on_the_seed_only(serial_results):
    # tasks 0 and 2 carry the same seed, 1 another one: the check below would pass trivially otherwise
    np.testing.assert_array_equal(serial_results[0], serial_results[2])
    assert not np.array_equal(serial_results[0], serial_results[1])


def test_two_local_processes_give_the_serial_results(serial_results):
    with make_executor(2) as ex:
        assert ex.kind == "processes" and ex.n_workers == 2
        _check_same(ex.map(simulate_task, _tasks()), serial_results)
        got = dict(ex.as_completed(simulate_task, _tasks()))
        assert sorted(got) == [0, 1, 2, 3]
        _check_same([got[i] for i in range(4)], serial_results)


def test_dask_local_cluster_gives_the_serial_results(serial_results):
    pytest.importorskip("distributed")
    with make_executor(2, scheduler="local") as ex:
        assert ex.kind == "dask" and ex.n_workers == 2
        assert ex._cluster.processes  # real worker processes, not threads
        _check_same(ex.map(simulate_task, _tasks()), serial_results)


@pytest.mark.parametrize("workers", [1, 2])
def test_task_error_is_reraised_with_its_index(workers):
    tasks = _tasks()[:3]
    tasks[1] = ({"load_n": -5.0}, N)  # invalid: ConfigError in the task
    with make_executor(workers) as ex, pytest.raises(TaskError, match=r"^sims: task 1 failed: ConfigError") as info:
        ex.map(simulate_task, tasks, desc="sims")
    assert info.value.index == 1
    assert "load_n" in str(info.value.__cause__)


def test_progress_bar_counts_the_tasks(capsys):
    with make_executor(1) as ex:
        ex.map(simulate_task, _tasks()[:2], desc="warm sims", progress=True)
        err = capsys.readouterr().err
        assert "warm sims" in err and "2/2" in err
        ex.map(simulate_task, _tasks()[:2], desc="quiet sims")
        assert "quiet sims" not in capsys.readouterr().err


@pytest.mark.parametrize("address", ["nonsense", "tcp://host-without-port", "http://127.0.0.1:8786", "tcp://h:99999"])
def test_malformed_scheduler_address_fails_in_one_line(address):
    with pytest.raises(SchedulerError) as info:
        make_executor(scheduler=address)
    msg = str(info.value)
    assert "\n" not in msg and address in msg


def test_unreachable_scheduler_fails_in_one_line(monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(executor_module, "DASK_CONNECT_TIMEOUT_S", 1.0)
    with pytest.raises(SchedulerError) as info:
        make_executor(scheduler="tcp://127.0.0.1:9")  # the discard port: nothing listens
    msg = str(info.value)
    assert "\n" not in msg and msg.startswith("no Dask scheduler answers at tcp://127.0.0.1:9")


def test_workers_must_be_positive():
    with pytest.raises(ValueError, match="workers must be >= 1"):
        make_executor(0)


# ------------------------------------------------------------------ the workflows on the executor
@pytest.fixture(scope="module")
def two_workers():
    with make_executor(2) as ex:
        yield ex


def _screening(executor) -> tuple:
    """One screening of two candidates (coarse grids in one batch, the two refines side by side)."""
    from bearing_sim_ros.discrepancy.generator import cwru_like_base, generate
    from bearing_sim_ros.discrepancy.search import Path, Problem, screen_candidates
    from bearing_sim_ros.model.config import SimConfig

    x, _ = generate(["unbalance"], np.random.default_rng(3), duration_s=0.5)
    problem = Problem.build(x, SimConfig(cwru_like_base()), n_segments=4, executor=executor)
    base = problem.evaluate({})
    path = Path({}, [], 0, base)
    table = screen_candidates(problem, path, ("unbalance", "clearance"), 2, 3, False, lambda s: None)
    return {e: (t["parameters"], t["delta_bic"], t["gap_after"], t["n_evals"]) for e, t in table.items()}, problem


@pytest.mark.slow
def test_discrepancy_screening_is_the_same_on_two_workers(two_workers):
    serial, p1 = _screening(None)
    parallel, p2 = _screening(two_workers)
    assert set(serial) == {"unbalance", "clearance"}
    assert parallel == serial  # fitted values, evidence and gaps: exactly equal
    assert p2.n_evals == p1.n_evals and set(p2._cache) == set(p1._cache)  # the same simulations, none twice
    # the parallel paths were taken: grids in batches, the two refines side by side
    assert p1.n_batched == p1.n_side_by_side == 0
    assert p2.n_batched >= 14 and p2.n_side_by_side > 0


def test_calibration_is_the_same_on_two_workers(two_workers):
    from bearing_sim_ros.model.config import SimConfig
    from bearing_sim_ros.workflows.calibration import calibrate_damping

    cfg = SimConfig({"sample_rate_hz": 12000.0})
    serial = calibrate_damping(0.06, cfg, duration_s=0.15, rtol=0.05)
    parallel = calibrate_damping(0.06, cfg, duration_s=0.15, rtol=0.05, executor=two_workers)
    assert len(serial.history) >= 3  # the bracketing took steps: the speculative path was used
    assert parallel.history == serial.history
    assert parallel.damping_ns_per_m == serial.damping_ns_per_m and parallel.zeta_reached == serial.zeta_reached


@pytest.mark.parametrize(
    "argv",
    [
        ["discrepancy", "--measured", "m.npz", "--out", "out", "--scheduler", "localhost:8786"],
        ["calibrate-damping", "--target-zeta", "0.03", "--scheduler", "tcp://:8786"],
    ],
)
def test_cli_bad_scheduler_is_one_line_exit_2(argv, tmp_path, monkeypatch, capsys):
    from bearing_sim_ros.cli.main import main

    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--scheduler: bad scheduler address" in err
    assert not (tmp_path / "out" / "report.json").exists()


def test_cli_workers_must_be_positive(capsys):
    from bearing_sim_ros.cli.main import main

    assert main(["calibrate-damping", "--target-zeta", "0.03", "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "--workers: 0 is out of range" in err


def _blas_threads(_task) -> list:
    from threadpoolctl import threadpool_info

    return sorted({int(i["num_threads"]) for i in threadpool_info()})


def test_blas_single_threaded_in_workers_and_while_open():
    pytest.importorskip("threadpoolctl")
    import numpy  # noqa: F401  (its BLAS is loaded)

    before = _blas_threads(None)
    with make_executor(2) as ex:
        assert _blas_threads(None) == [1]
        assert ex.map(_blas_threads, [0, 1]) == [[1], [1]]
    assert _blas_threads(None) == before
