"""Executors: where the per-item work of a stage runs (this machine or a Ray cluster).

Every executor offers the same small API (:class:`Executor`):

``executor.map_ordered(fn, tasks, window=None) -> TaskStream``
    Runs the picklable ``fn`` on every task in parallel and yields one :class:`Outcome` per
    task, **in input order**, as soon as it and every earlier task are done (so a consumer can
    stream results to a writer and the output does not depend on scheduling). A task that
    raises gives an outcome with a :class:`TaskError` (never an exception of the map); its
    warnings are captured in :attr:`Outcome.warnings`. ``stream.cancel()``, leaving a ``with``
    block, or an exception (Ctrl-C) while waiting stops the tasks not yet done.
``executor.map(fn, tasks)`` / ``executor(fn, tasks)``
    The same as a plain ``map``: values in order, the first failed task's exception raised
    (:class:`TaskFailedError` for a dead worker). An
    executor is therefore an injectable ``map_fn(fn, tasks)`` for any stage whose work is a pure
    function of (task, seed) — put the seed in the task.

``executor.put(data) -> Blob`` / ``executor.each_node(fn, arg)``
    Bytes a task fetches wherever it runs (Ray's object store), and a cheap probe run once on
    every machine with CPUs: how ``convert`` gets its inputs to nodes that cannot see them.

Implementations: ``local`` (:class:`LocalExecutor`, the default: this process or a process
pool) and ``ray`` (:class:`RayExecutor`, Ray Core tasks; optional extra ``gesturedata[ray]``).
:func:`get_executor` picks one by name.
"""

from __future__ import annotations

from gesturedata.executors._base import (
    WORKER_DIED,
    Blob,
    CapturedCall,
    CapturedWarning,
    Executor,
    ExecutorError,
    Outcome,
    TaskError,
    TaskFailedError,
    TaskStream,
    call_captured,
    node_name,
)
from gesturedata.executors._local import LocalExecutor

__all__ = [
    "EXECUTORS",
    "WORKER_DIED",
    "Blob",
    "CapturedCall",
    "CapturedWarning",
    "Executor",
    "ExecutorError",
    "LocalExecutor",
    "Outcome",
    "TaskError",
    "TaskFailedError",
    "TaskStream",
    "call_captured",
    "get_executor",
    "node_name",
]

EXECUTORS = ("local", "ray")
"""Names :func:`get_executor` accepts."""


def get_executor(
    name: str = "local", *, workers: int | None = None, address: str | None = None
) -> Executor:
    """An executor by name.

    Parameters
    ----------
    name
        ``"local"`` or ``"ray"``.
    workers
        Local processes (``local``); CPUs of a new local Ray instance (``ray``, ignored when
        attaching to a cluster).
    address
        Ray cluster address (``ray`` only; default ``$GESTUREDATA_RAY_ADDRESS``, else
        ``$RAY_ADDRESS``, else a new local instance of its own — never a cluster that merely
        runs on this machine).

    Raises
    ------
    ExecutorError
        For an unknown name, Ray not installed, or a cluster that cannot be reached.
    """
    if name == "local":
        if address is not None:
            raise ExecutorError(
                "--ray-address is for --executor ray; drop it or add --executor ray",
                field="ray_address",
                value=address,
            )
        return LocalExecutor(workers)
    if name == "ray":
        from gesturedata.executors._ray import RayExecutor

        return RayExecutor(address, num_cpus=workers)
    raise ExecutorError(
        f"unknown executor {name!r}; pick one of {', '.join(EXECUTORS)}",
        field="executor",
        value=name,
    )
