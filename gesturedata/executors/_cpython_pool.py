"""The one place that reads :class:`concurrent.futures.ProcessPoolExecutor`'s private state.

The local executor needs two things the public API of a process pool does not give:

- **its worker processes** (``ProcessPoolExecutor._processes``, a ``dict`` from process id to
  :class:`multiprocessing.process.BaseProcess`): to see that a worker died while the pool has
  not noticed it (it died while sending a result, and the pool's manager thread waits for the
  rest of the message forever), and to kill the workers when a map is cancelled;
- **the write end of its result pipe** (``ProcessPoolExecutor._result_queue._writer``, the
  :class:`multiprocessing.connection.Connection` of a :class:`multiprocessing.queues.SimpleQueue`):
  a worker killed while it sends leaves half a message in that pipe; once the workers are gone,
  closing this process's copy of the write end lets the manager thread's read end at end of file,
  so the pool shuts down instead of hanging.

Run on CPython 3.11 (the executor tests); for 3.12 and 3.13 only read, in published copies of
``concurrent/futures/process.py``, which create both attributes the same way
(``self._processes = {}``, ``self._result_queue = mp_context.SimpleQueue()``; ``SimpleQueue``
keeps its write end as ``_writer``). :data:`CHECKED_VERSIONS` names that range;
``tests/executors/test_cpython_pool.py`` checks the attributes on the running interpreter and
fails on one outside the range, so that an interpreter change shows in that one test rather than
as a hang in a kill sweep. Every accessor here degrades to "nothing" (no processes, no pipe)
when an attribute is missing, as after ``shutdown``, where the pool sets both to ``None``.
"""

from __future__ import annotations

import concurrent.futures as cf
from multiprocessing.process import BaseProcess
from typing import Any

__all__ = ["CHECKED_VERSIONS", "close_result_writer", "pool_processes"]

CHECKED_VERSIONS: tuple[tuple[int, int], tuple[int, int]] = ((3, 11), (3, 13))
"""The first and last CPython ``(major, minor)`` whose pool internals this module was checked on."""


def pool_processes(pool: cf.ProcessPoolExecutor) -> list[BaseProcess]:
    """The pool's worker processes (empty when it has none, or has been shut down).

    Parameters
    ----------
    pool
        A process pool.

    Returns
    -------
    list of multiprocessing.process.BaseProcess
        A snapshot of ``pool._processes.values()``.
    """
    procs: dict[int, BaseProcess] | None = getattr(pool, "_processes", None)
    return list((procs or {}).values())


def close_result_writer(pool: cf.ProcessPoolExecutor) -> None:
    """Close this process's copy of the write end of the pool's result pipe, if it has one.

    Parameters
    ----------
    pool
        A process pool whose workers are all dead (a live worker would lose its pipe).
    """
    writer: Any = getattr(getattr(pool, "_result_queue", None), "_writer", None)
    if writer is not None:
        writer.close()
