"""The CPython process-pool internals the local executor reads, pinned to the interpreter range
they were checked on (see :mod:`gesturedata.executors._cpython_pool`).

When this fails on a new interpreter, read that version's ``concurrent/futures/process.py``:
if ``_processes`` and ``_result_queue._writer`` are unchanged, widen ``CHECKED_VERSIONS``; if
not, change the adapter (or replace the pool) before the kill sweeps in ``test_local.py`` hang.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import sys
import time
from multiprocessing.connection import Connection
from multiprocessing.process import BaseProcess
from multiprocessing.queues import SimpleQueue

import pytest

from gesturedata.executors._cpython_pool import (
    CHECKED_VERSIONS,
    close_result_writer,
    pool_processes,
)


def test_running_interpreter_is_in_the_checked_range():
    first, last = CHECKED_VERSIONS
    assert sys.implementation.name == "cpython", "the pool internals are CPython's"
    assert first <= sys.version_info[:2] <= last, (
        f"Python {sys.version_info[0]}.{sys.version_info[1]} is outside the checked range "
        f"{first[0]}.{first[1]}-{last[0]}.{last[1]} of gesturedata/executors/_cpython_pool.py"
    )


@pytest.fixture
def pool():
    with cf.ProcessPoolExecutor(max_workers=2) as pool:
        assert pool.submit(os.getpid).result(timeout=60) > 0  # the workers are started
        yield pool


def test_private_attributes_have_the_expected_types(pool):
    procs = pool._processes  # type: ignore[attr-defined]
    assert isinstance(procs, dict) and procs
    assert all(isinstance(pid, int) and isinstance(p, BaseProcess) for pid, p in procs.items())
    assert all(p.pid == pid for pid, p in procs.items())
    queue = pool._result_queue  # type: ignore[attr-defined]
    assert isinstance(queue, SimpleQueue)
    assert isinstance(queue._writer, Connection)


def test_adapter_sees_the_workers_and_closes_the_writer(pool):
    procs = pool_processes(pool)
    assert procs and all(p.exitcode is None and p.is_alive() for p in procs)
    assert sorted(p.pid for p in procs) == sorted(pool._processes)  # type: ignore[attr-defined]
    for p in procs:
        p.kill()
        p.join()
    close_result_writer(pool)
    assert pool._result_queue._writer.closed  # type: ignore[attr-defined]
    # the pool's manager thread may reap a killed worker before this thread's join does, and the
    # exit code is set once its waitpid returns: wait for it (a hang guard, not a timing check)
    deadline = time.monotonic() + 60.0
    while any(p.exitcode is None for p in procs) and time.monotonic() < deadline:
        time.sleep(0.01)
    assert all(p.exitcode is not None for p in procs)


def test_adapter_after_shutdown_has_nothing():
    pool = cf.ProcessPoolExecutor(max_workers=1)
    pool.submit(os.getpid).result(timeout=60)
    pool.shutdown(wait=True)
    assert pool_processes(pool) == []
    close_result_writer(pool)  # no pipe left: nothing to do, no error
