"""How many threads a stage may use for work that releases the GIL (BLAS products, numpy loops)."""

from __future__ import annotations

import multiprocessing
import os
import sys

__all__ = ["MAX_THREADS", "stage_threads"]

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
