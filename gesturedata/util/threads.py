"""How many threads a stage may use for work that releases the GIL (BLAS products, numpy loops)."""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

__all__ = ["MAX_THREADS", "map_in_threads", "stage_threads"]

T = TypeVar("T")
R = TypeVar("R")

MAX_THREADS = 2
"""At most this many: the per-segment work is short, and more threads buy little here."""


def stage_threads() -> int:
    """Threads for a stage's GIL-free work in this process: 1 in an executor's worker process
    (a local pool's forked worker or a Ray worker: the executor already runs one task per core),
    else up to :data:`MAX_THREADS`, no more than the cores this process may run on.

    Threads are started and joined inside the stage, so none exists when an executor forks."""
    if multiprocessing.parent_process() is not None:
        return 1
    ray = sys.modules.get("ray")
    if ray is not None and getattr(ray, "is_initialized", lambda: False)():
        return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(MAX_THREADS, cores))


def map_in_threads(fn: Callable[[T], R], tasks: Sequence[T], threads: int) -> list[R]:
    """``[fn(t) for t in tasks]``, on up to ``threads`` threads when there are several tasks.

    The threads are started and joined here (see :func:`stage_threads`); results are in task
    order. Give it work that releases the GIL and writes disjoint outputs.
    """
    if threads > 1 and len(tasks) > 1:
        with ThreadPoolExecutor(min(threads, len(tasks))) as pool:
            return list(pool.map(fn, tasks))
    return [fn(t) for t in tasks]
