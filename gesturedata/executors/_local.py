"""The ``local`` executor: tasks in this process (one worker) or a local process pool.

Workers are forked (``spawn`` where there is no ``fork``), ignore SIGINT (Ctrl-C is the
driver's to handle: it kills them) and die with the driver: on Linux through
``PR_SET_PDEATHSIG`` (the kernel sends SIGKILL when the driver dies, even by SIGKILL), elsewhere
through a thread that watches the parent process id.

A worker that dies (killed, out of memory, a crash in native code) breaks a
:class:`concurrent.futures.ProcessPoolExecutor`; this executor then starts a new pool and
resubmits every unfinished task. The tasks that were running when the pool broke are suspects:
each is run again **alone**, so a task that kills its worker is identified and, after
``max_retries`` more deaths, reported as a ``WorkerDied`` failure while the others complete —
the same contract as Ray's task retries.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

from gesturedata.executors._base import (
    WORKER_DIED,
    Executor,
    Outcome,
    TaskError,
    TaskStream,
    as_list,
    run_task,
)
from gesturedata.executors._cpython_pool import close_result_writer, pool_processes
from gesturedata.util.processes import die_with_parent

__all__ = ["LocalExecutor"]

T = TypeVar("T")
R = TypeVar("R")

_POLL_S = 0.2
_STUCK_S = 2.0  # a dead worker that its pool has not noticed after this long: see _StuckWatch
_state: Any = None  # in a worker: the shared per-task state array of the current map


def _context(start_method: str | None = None) -> Any:
    """The pool's multiprocessing context: ``start_method``, else ``fork`` where there is one,
    else ``spawn``."""
    if start_method is not None:
        return multiprocessing.get_context(start_method)
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("fork" if "fork" in methods else "spawn")


def _init_worker(parent_pid: int, state: Any) -> None:
    global _state
    _state = state
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(parent_pid)


def _pool_task(fn: Callable[[Any], Any], index: int, task: Any) -> Outcome[Any]:
    _state[index] = 1  # running: charged if the pool breaks now
    out = run_task(fn, index, task)
    _state[index] = 2
    return out


class LocalExecutor(Executor):
    """Tasks on this machine: in this process (``workers=1``) or a process pool.

    Parameters
    ----------
    workers
        Processes (default: the CPU count); 1 runs every task in this process, in order.
    max_retries
        Times a task whose worker process died is run again before it is reported as failed.
    start_method
        ``"spawn"`` for tasks that run threaded libraries (torch, polars) after this process
        has started their threads: a forked child can inherit a lock some thread held and hang.
        Default: ``fork`` where there is one (fast to start), else ``spawn``.
    """

    name = "local"

    def __init__(
        self, workers: int | None = None, *, max_retries: int = 3, start_method: str | None = None
    ) -> None:
        self._workers = max(1, workers or os.cpu_count() or 1)
        self.max_retries = max_retries
        self.start_method = start_method
        self.pool_starts = 0  # pools started over this executor's life (1 per map, +1 per crash)

    @property
    def workers(self) -> int:
        return self._workers

    def map_ordered(
        self, fn: Callable[[T], R], tasks: Iterable[T], *, window: int | None = None
    ) -> TaskStream[R]:
        items = as_list(tasks)
        if self._workers == 1 or len(items) <= 1:
            return TaskStream(run_task(fn, i, t) for i, t in enumerate(items))
        return TaskStream(self._pooled(fn, items, window or 2 * self._workers))

    def _new_pool(self, state: Any) -> cf.ProcessPoolExecutor:
        self.pool_starts += 1
        return cf.ProcessPoolExecutor(
            max_workers=self._workers,
            mp_context=_context(self.start_method),
            initializer=_init_worker,
            initargs=(os.getpid(), state),
        )

    def _pooled(
        self, fn: Callable[[Any], Any], items: Sequence[Any], window: int
    ) -> Iterator[Outcome[Any]]:
        n = len(items)
        # per task: 0 waiting, 1 running, 2 run (its result being sent)
        state = _context(self.start_method).Array("b", n, lock=False)
        deaths = [0] * n
        pending: deque[int] = deque(range(n))
        done: dict[int, Outcome[Any]] = {}
        in_flight: dict[cf.Future[Outcome[Any]], int] = {}
        next_out = 0
        pool = self._new_pool(state)
        stuck = _StuckWatch()
        try:
            while next_out < n:
                while next_out in done:
                    yield done.pop(next_out)
                    next_out += 1
                if next_out >= n:
                    break
                alone = len(in_flight) == 1 and deaths[next(iter(in_flight.values()))] > 0
                broken = False
                while pending and not alone and pending[0] < next_out + window:
                    i = pending[0]
                    if deaths[i] > 0 and in_flight:
                        break  # a suspect runs alone: wait for the others to finish
                    try:
                        fut = pool.submit(_pool_task, fn, i, items[i])
                    except BrokenProcessPool:
                        # a worker died since the last wait: ``i`` never started (it stays
                        # first in line, uncharged), and the tasks in flight are sorted out below
                        broken = True
                        break
                    pending.popleft()
                    in_flight[fut] = i
                    if deaths[i] > 0:
                        break
                # short waits: a signal (Ctrl-C) may land on a pool thread, and the main thread
                # raises KeyboardInterrupt only when it runs Python code again
                finished, _ = cf.wait(in_flight, timeout=_POLL_S, return_when=cf.FIRST_COMPLETED)
                if not finished and not broken and stuck.expired(pool):
                    _kill_workers(pool)  # the pool then breaks, and the loop below restarts it
                for fut in finished:
                    i = in_flight.pop(fut)
                    try:
                        done[i] = fut.result()
                    except BrokenProcessPool:
                        broken = True
                        self._requeue(i, state, deaths, pending, done)
                if broken:
                    for fut, i in list(in_flight.items()):
                        if fut.done() and fut.exception() is None:
                            done[i] = fut.result()
                        else:
                            self._requeue(i, state, deaths, pending, done)
                    in_flight.clear()
                    pool.shutdown(wait=True)
                    pool = self._new_pool(state)
                    stuck = _StuckWatch()
        finally:
            for fut in in_flight:
                fut.cancel()
            _kill_workers(pool)
            pool.shutdown(wait=True, cancel_futures=True)

    def _requeue(
        self,
        i: int,
        state: Any,
        deaths: list[int],
        pending: deque[int],
        done: dict[int, Outcome[Any]],
    ) -> None:
        """Task ``i`` did not finish because the pool broke: run it again, or give up on it."""
        # it was running, or it had run and its result never arrived (its worker died while
        # sending it, perhaps of the result's size): a suspect either way, or a task that kills
        # its worker as it sends would be retried forever
        if state[i] in (1, 2):
            deaths[i] += 1
        state[i] = 0
        if deaths[i] > self.max_retries:
            done[i] = Outcome(
                index=i,
                error=TaskError(
                    kind=WORKER_DIED,
                    message=(
                        f"the worker process running it died in each of {deaths[i]} attempts "
                        "(killed, out of memory, or a crash in native code)"
                    ),
                    attempts=deaths[i],
                ),
            )
            return
        pending.append(i)
        ordered = sorted(pending)
        pending.clear()
        pending.extend(ordered)


class _StuckWatch:
    """Whether a pool with a dead worker has failed to notice it for :data:`_STUCK_S`.

    A pool notices a worker's death at once and breaks, except when the worker died while it
    sent a result: the pool's manager thread then waits for the rest of the message, which the
    live workers' copies of the pipe keep from ever ending, and the map would hang. After
    :data:`_STUCK_S` with a dead worker and an unbroken pool, the map kills the workers (see
    :func:`_kill_workers`): the pool breaks, and the tasks are retried as after any death."""

    def __init__(self) -> None:
        self._since: float | None = None

    def expired(self, pool: cf.ProcessPoolExecutor) -> bool:
        if not any(p.exitcode is not None for p in pool_processes(pool)):
            self._since = None
            return False
        now = time.monotonic()
        if self._since is None:
            self._since = now
        return now - self._since > _STUCK_S


def _kill_workers(pool: cf.ProcessPoolExecutor) -> None:
    """Kill the pool's processes (a cancelled map must not leave tasks running).

    A worker killed while it sends a result leaves part of a message in the result pipe, and
    the pool's manager thread would wait for the rest forever (so would ``shutdown``, which
    joins it): once the killed workers are gone, this process's copy of the pipe's write end
    is closed too, so the manager thread's read ends (end of file) and the pool shuts down."""
    procs = pool_processes(pool)
    for proc in procs:
        if proc.is_alive():
            proc.kill()
    for proc in procs:
        proc.join()
    close_result_writer(pool)
