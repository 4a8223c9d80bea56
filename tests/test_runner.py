"""The shared task runner with real worker processes and a real Dask cluster: transient
failures are retried, never returned; dead workers are replaced; no silent hang; one-line
scheduler errors."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from lcpersona.errors import DatasetError, SolverInterruptedError
from lcpersona.runner import TaskRunner


def flaky_square(payload: tuple[str, int, int]) -> int:
    """Fails transiently ``fails`` times per payload (counted in marker files), then answers."""
    folder, x, fails = payload
    marker = Path(folder) / f"{x}.count"
    n = int(marker.read_text()) if marker.exists() else 0
    marker.write_text(str(n + 1))
    if n < fails:
        raise SolverInterruptedError("OSQP was interrupted by a signal after 12 iterations.")
    return x * x


def die_once(payload: tuple[str, int]) -> int:
    """Kills its own worker process the first time it sees a payload."""
    folder, x = payload
    marker = Path(folder) / f"{x}.died"
    if x == 2 and not marker.exists():
        marker.write_text("1")
        os._exit(9)
    return x + 100


def sleepy(x: int) -> int:
    time.sleep(x)
    return x


def test_transient_failures_are_retried_in_worker_processes(tmp_path: Path) -> None:
    runner: TaskRunner[tuple[str, int, int], int] = TaskRunner(flaky_square, workers=2, retries=2)
    got = dict(runner.run([(str(tmp_path), x, 1 if x % 2 else 0) for x in range(6)]))
    assert got == {i: i * i for i in range(6)}
    assert runner.outcome.retried == 3 and runner.outcome.pending == {}


def test_a_task_that_keeps_failing_is_left_pending_not_returned(tmp_path: Path) -> None:
    runner: TaskRunner[tuple[str, int, int], int] = TaskRunner(flaky_square, workers=2, retries=1)
    got = dict(runner.run([(str(tmp_path), 0, 0), (str(tmp_path), 1, 5)]))
    assert got == {0: 0}
    assert runner.outcome.pending == {
        1: "SolverInterruptedError: OSQP was interrupted by a signal after 12 iterations."
    }
    assert (tmp_path / "1.count").read_text() == "2"  # the first try and one retry


def test_a_dead_worker_is_replaced_and_its_task_rerun_once(tmp_path: Path) -> None:
    runner: TaskRunner[tuple[str, int], int] = TaskRunner(die_once, workers=2)
    got = sorted(runner.run([(str(tmp_path), x) for x in range(6)]))
    assert got == [(i, i + 100) for i in range(6)]  # every task exactly once
    assert runner.outcome.pool_restarts == 1


def test_no_progress_is_an_error_not_a_hang() -> None:
    runner: TaskRunner[int, int] = TaskRunner(sleepy, workers=2, stall_timeout=1.0)
    t0 = time.perf_counter()
    with pytest.raises(DatasetError) as info:
        list(runner.run([30, 30]))
    assert time.perf_counter() - t0 < 10
    assert str(info.value) == (
        "no worker process finished a task in 1 s; finished tasks are stored, re-run with --resume once "
        "the workers are back."
    )


def test_dask_scheduler_without_workers_times_out_with_a_message() -> None:
    pytest.importorskip("distributed")
    from distributed import LocalCluster

    with LocalCluster(n_workers=0, dashboard_address=None, processes=False) as cluster:
        runner: TaskRunner[int, int] = TaskRunner(
            sleepy, executor="dask", scheduler=cluster.scheduler_address, stall_timeout=2.0
        )
        with pytest.raises(DatasetError, match=r"^no Dask worker finished a task in 2 s"):
            list(runner.run([0, 0]))


def test_dask_worker_death_is_survived(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    runner: TaskRunner[tuple[str, int], int] = TaskRunner(die_once, executor="dask", workers=2)
    got = sorted(runner.run([(str(tmp_path), x) for x in range(4)]))
    assert got == [(i, i + 100) for i in range(4)]


@pytest.mark.parametrize(
    ("address", "message"),
    [
        ("tcp://127.0.0.1:1", "cannot reach the Dask scheduler 'tcp://127.0.0.1:1'"),
        ("not an address::", "bad Dask scheduler address 'not an address::'"),
    ],
)
def test_bad_dask_schedulers_are_one_line(address: str, message: str) -> None:
    pytest.importorskip("distributed")
    runner: TaskRunner[int, int] = TaskRunner(sleepy, executor="dask", scheduler=address)
    with pytest.raises(DatasetError) as info:
        list(runner.run([0]))
    assert str(info.value).startswith(message) and "\n" not in str(info.value)
