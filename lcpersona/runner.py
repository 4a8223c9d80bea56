"""Running many independent tasks on worker processes or on Dask: written once, used by
``sweep`` (and every later batch command).

What a task runner here guarantees:

- **The parent owns Ctrl-C.** Local worker processes block SIGINT (so OSQP's own SIGINT handler,
  which would print to stdout and return an "interrupted" status, never fires in them), send
  their stdout to stderr (stdout carries only the command's output), and die with their parent
  (``PR_SET_PDEATHSIG`` on Linux), so a ``kill -9`` of the sweep leaves no orphans.
- **No silent corruption.** A task that raises a *transient* error (:class:`SolverInterruptedError`:
  a signal stopped the solver, so the result means nothing) is resubmitted, up to ``retries``
  times, then left pending (reported in :attr:`RunOutcome.pending`): it is never returned as a
  result. A worker process that dies (killed, out of memory) breaks the pool; the pool is rebuilt
  and the unfinished tasks are resubmitted, each still counted once.
- **No silent hang.** If no task finishes for ``stall_timeout`` seconds, :class:`DatasetError`
  says so (every Dask worker dead, a scheduler with no workers, a hung task).
- **One-line errors.** An unreachable, malformed or vanished Dask scheduler is a
  :class:`DatasetError`, never a traceback.

:class:`Progress` is the ``(done, total)`` callback every batch command and benchmark shows its
progress with: a bar on a terminal, plain lines in a log.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from typing import Any, Generic, TextIO, TypeVar

from lcpersona.errors import DatasetError, SolverInterruptedError

__all__ = ["TRANSIENT_ERRORS", "Progress", "RunOutcome", "TaskRunner", "worker_init"]

P = TypeVar("P")
R = TypeVar("R")

#: Errors after which a task is run again instead of being reported.
TRANSIENT_ERRORS: tuple[type[BaseException], ...] = (SolverInterruptedError,)
_PR_SET_PDEATHSIG = 1


def worker_init(parent_pid: int) -> None:
    """Set up a local worker process: block SIGINT, stdout -> stderr, die with the parent."""
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError, ValueError):
        sys.stdout.flush()
        os.dup2(2, 1)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)


@dataclass
class RunOutcome:
    """What a run left undone: task indices (into the payload list) that kept failing
    transiently, with the last error of each."""

    pending: dict[int, str] = field(default_factory=dict)
    retried: int = 0
    pool_restarts: int = 0


class TaskRunner(Generic[P, R]):
    """Runs ``fn`` over payloads, yielding ``(index, result)`` as tasks finish.

    Args:
        fn: a picklable top-level function of one payload.
        workers: worker processes (1 = in this process, no pool).
        executor: ``"local"`` (a process pool) or ``"dask"`` (``scheduler``, or a local Dask
            cluster of ``workers`` processes when ``scheduler`` is None).
        scheduler: a Dask scheduler address (tcp://HOST:PORT).
        stall_timeout: seconds without a finished task before giving up [s].
        retries: resubmissions of a task after a transient error or a worker death.
    """

    def __init__(
        self,
        fn: Callable[[P], R],
        *,
        workers: int = 1,
        executor: str = "local",
        scheduler: str | None = None,
        stall_timeout: float = 600.0,
        retries: int = 2,
    ) -> None:
        if workers < 1:
            raise DatasetError(f"The number of workers must be an int in the range [1, inf). Got {workers} instead.")
        if executor not in ("local", "dask"):
            raise DatasetError(f"Unknown executor {executor!r}; allowed: local, dask.")
        if not stall_timeout > 0:
            raise DatasetError(f"stall_timeout must be > 0 s. Got {stall_timeout!r} instead.")
        self.fn = fn
        self.workers = workers
        self.executor = executor
        self.scheduler = scheduler
        self.stall_timeout = stall_timeout
        self.retries = retries
        self.outcome = RunOutcome()

    def run(self, payloads: Sequence[P]) -> Iterator[tuple[int, R]]:
        """Yield ``(i, fn(payloads[i]))`` for every task that finished; see :attr:`outcome` for the rest."""
        self.outcome = RunOutcome()
        if self.executor == "dask":
            yield from self._dask(payloads)
        elif self.workers == 1:
            yield from self._inline(payloads)
        else:
            yield from self._local(payloads)

    # ----------------------------------------------------------------- shared
    def _transient(self, i: int, exc: BaseException, attempts: dict[int, int]) -> bool:
        """Count a transient failure of task i; True when it should run again."""
        attempts[i] = attempts.get(i, 0) + 1
        if attempts[i] > self.retries:
            self.outcome.pending[i] = f"{type(exc).__name__}: {exc}"
            return False
        self.outcome.retried += 1
        return True

    def _stalled(self) -> DatasetError:
        where = "Dask worker" if self.executor == "dask" else "worker process"
        return DatasetError(
            f"no {where} finished a task in {self.stall_timeout:g} s; finished tasks are stored, "
            "re-run with --resume once the workers are back."
        )

    # ----------------------------------------------------------------- inline
    def _inline(self, payloads: Sequence[P]) -> Iterator[tuple[int, R]]:
        attempts: dict[int, int] = {}
        for i, p in enumerate(payloads):
            while True:
                try:
                    result = self.fn(p)
                except SolverInterruptedError:
                    # in this process a SIGINT is the user's Ctrl-C (OSQP caught it first)
                    raise KeyboardInterrupt from None
                except TRANSIENT_ERRORS as exc:
                    if self._transient(i, exc, attempts):
                        continue
                    break
                yield i, result
                break

    # ------------------------------------------------------------------ local
    def _pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=self.workers, initializer=worker_init, initargs=(os.getpid(),))

    def _local(self, payloads: Sequence[P]) -> Iterator[tuple[int, R]]:
        attempts: dict[int, int] = {}
        todo = list(range(len(payloads)))
        pool = self._pool()
        try:
            while todo:
                futures: dict[Future[R], int] = {pool.submit(self.fn, payloads[i]): i for i in todo}
                todo = []
                broken = False
                while futures:
                    done, _ = wait(futures, timeout=self.stall_timeout, return_when=FIRST_COMPLETED)
                    if not done:
                        raise self._stalled()
                    for f in done:
                        i = futures.pop(f)
                        try:
                            result = f.result()
                        except BrokenProcessPool:
                            broken = True
                            todo.append(i)  # a worker died: the task never finished; run it again
                            continue
                        except TRANSIENT_ERRORS as exc:
                            if self._transient(i, exc, attempts):
                                if broken:
                                    todo.append(i)
                                else:
                                    futures[pool.submit(self.fn, payloads[i])] = i
                            continue
                        yield i, result
                    if broken:
                        # every other future of a broken pool fails too: keep what finished, resubmit the rest
                        for f, i in futures.items():
                            if f.done() and not f.cancelled() and f.exception() is None:
                                yield i, f.result()
                            else:
                                todo.append(i)
                        futures = {}
                if broken:
                    pool.shutdown(wait=False, cancel_futures=True)
                    self.outcome.pool_restarts += 1
                    if self.outcome.pool_restarts > max(self.retries, 1) * 4:
                        raise DatasetError(
                            f"the worker processes died {self.outcome.pool_restarts} times; "
                            "finished tasks are stored, re-run with --resume."
                        )
                    pool = self._pool()
        finally:
            pool.shutdown(wait=False, cancel_futures=True)

    # ------------------------------------------------------------------- dask
    def _client(self) -> tuple[Any, Any]:
        from distributed import Client, LocalCluster

        if self.scheduler:
            try:
                return Client(self.scheduler, timeout="10s"), None
            except (OSError, TimeoutError) as exc:
                raise DatasetError(
                    f"cannot reach the Dask scheduler {self.scheduler!r} ({_first_line(exc)}); "
                    "expected a running scheduler at tcp://HOST:PORT."
                ) from None
            except (ValueError, TypeError) as exc:
                # Dask repeats the address without its scheme: its user-info is masked here
                detail = _first_line(exc)
                userinfo = self.scheduler.rpartition("@")[0].rpartition("//")[2]
                if userinfo:
                    detail = detail.replace(userinfo, "***")
                raise DatasetError(
                    f"bad Dask scheduler address {self.scheduler!r} ({detail}); expected tcp://HOST:PORT."
                ) from None
        cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True, dashboard_address=None)
        return Client(cluster), cluster

    def _dask(self, payloads: Sequence[P]) -> Iterator[tuple[int, R]]:
        from distributed import wait as dask_wait
        from distributed.client import FutureCancelledError
        from distributed.scheduler import KilledWorker

        client, cluster = self._client()
        attempts: dict[int, int] = {}
        try:
            try:
                futures = {f: i for i, f in enumerate(client.map(self.fn, list(payloads), pure=False))}
            except (OSError, TimeoutError) as exc:
                raise DatasetError(f"lost the Dask scheduler ({_first_line(exc)}).") from None
            last_progress = time.monotonic()
            while futures:
                try:
                    res = dask_wait(list(futures), timeout=min(5.0, self.stall_timeout), return_when="FIRST_COMPLETED")
                    done = res.done
                except TimeoutError:
                    done = set()
                except OSError as exc:
                    raise DatasetError(f"lost the Dask scheduler ({_first_line(exc)}).") from None
                if not done:
                    if client.status in ("closed", "closing"):
                        raise DatasetError("lost the Dask scheduler (the connection closed).")
                    if time.monotonic() - last_progress > self.stall_timeout:
                        raise self._stalled()
                    continue
                last_progress = time.monotonic()
                for f in done:
                    i = futures.pop(f)
                    try:
                        result = f.result()
                    except (KilledWorker, FutureCancelledError) as exc:
                        # the workers that ran it died: resubmit (Dask's own retries are spent)
                        if self._transient(i, exc, attempts):
                            futures[client.submit(self.fn, payloads[i], pure=False)] = i
                        continue
                    except TRANSIENT_ERRORS as exc:
                        if self._transient(i, exc, attempts):
                            futures[client.submit(self.fn, payloads[i], pure=False)] = i
                        continue
                    except OSError as exc:
                        raise DatasetError(f"lost the Dask scheduler ({_first_line(exc)}).") from None
                    yield i, result
        finally:
            with contextlib.suppress(Exception):
                client.close(timeout=5)
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close(timeout=5)


class Progress:
    """A batch's progress on stderr, as the ``(done, total)`` callback the runners call.

    On a terminal it is a tqdm bar. Anywhere else (a log file, a pipe, CI), where a bar would show
    nothing, it prints plain lines::

        sweep: 120/465 samples (26 %), 3.1 min elapsed, ~8.9 min left

    one whenever another ``step`` of the work (a tenth) is done or ``interval`` seconds have passed
    since the last line, whichever comes first, and always one when the last task is done (that
    line has no time left). The first call gives the starting point: tasks a resumed run already
    holds are said once (``sweep: 120/465 samples already done``) and left out of the rate the
    time left is estimated from.

    Args:
        desc: the command's name, the start of every line.
        unit: what a task is (``sample``); lines count it in the plural.
        total: the number of tasks, if known before the first call (each call says it again).
        stream: where it goes (default: ``sys.stderr``).
        step: fraction of the work between two lines, in (0, 1].
        interval: seconds between two lines when the work goes slower than ``step`` per interval [s].
        clock: seconds from any fixed origin (tests pass their own) [s].
    """

    def __init__(
        self,
        desc: str,
        unit: str,
        total: int = 0,
        *,
        stream: TextIO | None = None,
        step: float = 0.1,
        interval: float = 10.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not 0.0 < step <= 1.0:
            raise ValueError(f"step must be in (0, 1]. Got {step!r} instead.")
        if not interval > 0:
            raise ValueError(f"interval must be > 0 s. Got {interval!r} instead.")
        self.desc = desc
        self.unit = unit
        self.stream = stream if stream is not None else sys.stderr
        self.step = step
        self.interval = interval
        self.clock = clock
        self.t0 = clock()
        self._bar: Any = None
        if _isatty(self.stream):
            from tqdm import tqdm

            self._bar = tqdm(total=total, unit=unit, desc=desc, file=self.stream)
        self._start: tuple[int, float] | None = None  # (done, time) at the first call
        self._last: tuple[int, float] = (0, self.t0)  # (done, time) at the last line
        self._closed = False

    @property
    def lines(self) -> bool:
        """Whether it prints lines (no terminal) rather than a bar."""
        return self._bar is None

    def __call__(self, done: int, total: int) -> None:
        now = self.clock()
        if self._bar is not None:
            self._bar.total = total
            self._bar.n = done
            self._bar.refresh()
        if self._start is None:
            self._start = (done, now)
            self._last = (done, now)
            if self.lines and done > 0:
                self._print(f"{self.desc}: {done}/{total} {self.unit}s already done")
            return
        last_done, last_t = self._last
        if not self.lines or done <= last_done:
            return
        if done >= total or done - last_done >= self.step * total - 1e-9 or now - last_t >= self.interval:
            self._print(self.line(done, total, now))
            self._last = (done, now)

    def line(self, done: int, total: int, now: float) -> str:
        """The progress line for ``done`` of ``total`` tasks at time ``now`` [s]."""
        pct = 100 if done >= total else min(round(100 * done / total), 99)  # 100 % only at the end
        text = f"{self.desc}: {done}/{total} {self.unit}s ({pct} %), {_duration(now - self.t0)} elapsed"
        start_done, start_t = self._start if self._start is not None else (0, self.t0)
        if done < total and done > start_done and now > start_t:
            left = (total - done) * (now - start_t) / (done - start_done)
            text += f", ~{_duration(left)} left"
        return text

    def _print(self, text: str) -> None:
        with contextlib.suppress(OSError, ValueError):  # a closed or broken stderr does not stop the work
            print(text, file=self.stream, flush=True)

    def close(self) -> None:
        """End the bar (nothing to do for lines); safe to call again."""
        if self._bar is not None and not self._closed:
            self._bar.close()
        self._closed = True

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _isatty(stream: TextIO) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, OSError, ValueError):
        return False


def _duration(seconds: float) -> str:
    """``42 s``, ``3.1 min`` or ``1.7 h``."""
    if seconds < 59.5:
        return f"{max(seconds, 0.0):.0f} s"
    if seconds < 3600 - 3:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0][:200] if text else type(exc).__name__
