"""The ``ray`` executor: one Ray Core task per item, results fetched in input order.

Ray is an optional extra (``pip install 'gesturedata[ray]'``). The executor attaches to the
cluster named by ``address`` (``"auto"``: the one ``ray start`` runs on this machine;
``ray://host:10001``: a remote one), else by the ``GESTUREDATA_RAY_ADDRESS`` environment
variable, else starts a local instance for the life of the executor. When Ray is already
initialised in this process (``ray.init`` by the caller), that connection is used and left open.

A task whose worker process dies is resubmitted by Ray (``max_retries``); an exception in a task
is not retried (it is returned as a :class:`~gesturedata.executors.TaskError`). Each task asks for
one CPU. The module defining the mapped function, and gesturedata itself, must be importable on
every node, and the tasks' input paths readable there (a shared file system).
"""

from __future__ import annotations

import logging
import os
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any, TypeVar

from gesturedata.executors._base import (
    WORKER_DIED,
    Executor,
    ExecutorError,
    Outcome,
    TaskError,
    TaskStream,
    as_list,
    run_task,
)

__all__ = ["ADDRESS_ENV", "RayExecutor", "import_ray"]

ADDRESS_ENV = "GESTUREDATA_RAY_ADDRESS"
"""Environment variable naming the Ray cluster to attach to (as ``--ray-address``)."""

_POLL_S = 0.2
T = TypeVar("T")
R = TypeVar("R")


def import_ray() -> Any:
    """The ``ray`` module, or an :class:`ExecutorError` that names the extra to install."""
    try:
        import ray
    except ImportError as err:
        raise ExecutorError(
            "the ray executor needs Ray, which is not installed; install the extra with "
            "pip install 'gesturedata[ray]' (or use --executor local)",
            field="executor",
            value="ray",
        ) from err
    return ray


class RayExecutor(Executor):
    """Tasks on a Ray cluster (or a local Ray instance).

    Parameters
    ----------
    address
        Cluster address (``"auto"``, ``"HOST:PORT"``, ``"ray://HOST:10001"``); default the
        ``GESTUREDATA_RAY_ADDRESS`` environment variable, else a new local instance.
    num_cpus
        CPUs of a new local instance (default: all); ignored when attaching to a cluster.
    max_retries
        Times Ray reruns a task whose worker process died.

    Raises
    ------
    ExecutorError
        When Ray is not installed or the cluster cannot be reached.
    """

    name = "ray"

    def __init__(
        self, address: str | None = None, *, num_cpus: int | None = None, max_retries: int = 3
    ) -> None:
        ray = import_ray()
        self._ray = ray
        self.max_retries = max_retries
        self.address = address or os.environ.get(ADDRESS_ENV) or None
        self._owned = False
        if not ray.is_initialized():
            try:
                ray.init(
                    address=self.address,
                    num_cpus=num_cpus if self.address is None else None,
                    include_dashboard=False,
                    logging_level=logging.WARNING,
                    configure_logging=True,
                    log_to_driver=True,
                )
            except (ConnectionError, RuntimeError, ValueError) as err:
                where = self.address or "a new local instance"
                raise ExecutorError(
                    f"cannot start or reach the Ray cluster at {where}: {err}; start one with "
                    "`ray start --head` or check --ray-address / GESTUREDATA_RAY_ADDRESS",
                    field="ray_address",
                    value=self.address,
                ) from err
            self._owned = True
        self._remote = ray.remote(num_cpus=1, max_retries=max_retries)(run_task)

    @property
    def workers(self) -> int:
        return max(1, int(self._ray.cluster_resources().get("CPU", 1)))

    def map_ordered(
        self, fn: Callable[[T], R], tasks: Iterable[T], *, window: int | None = None
    ) -> TaskStream[R]:
        items = as_list(tasks)
        return TaskStream(self._stream(fn, items, window or 2 * self.workers))

    def _stream(
        self, fn: Callable[[Any], Any], items: Sequence[Any], window: int
    ) -> Iterator[Outcome[Any]]:
        ray = self._ray
        fn_ref = ray.put(fn)
        refs: deque[tuple[int, Any]] = deque()
        nxt = 0
        try:
            while refs or nxt < len(items):
                while nxt < len(items) and len(refs) < window:
                    refs.append((nxt, self._remote.remote(fn_ref, nxt, items[nxt])))
                    nxt += 1
                i, ref = refs[0]
                while not ray.wait([ref], timeout=_POLL_S)[0]:
                    pass  # short waits keep Ctrl-C prompt
                try:
                    out: Outcome[Any] = ray.get(ref)
                except ray.exceptions.RayError as err:
                    out = Outcome(index=i, error=self._task_error(err))
                refs.popleft()
                yield out
        finally:
            for _, ref in refs:
                ray.cancel(ref, force=True)

    def _task_error(self, err: Exception) -> TaskError:
        ray = self._ray
        died = (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError)
        if isinstance(err, died):
            return TaskError(
                kind=WORKER_DIED,
                message=(
                    f"the worker process running it died in each of {self.max_retries + 1} "
                    f"attempts ({type(err).__name__})"
                ),
                attempts=self.max_retries + 1,
            )
        return TaskError(kind=type(err).__name__, message=str(err))

    def close(self) -> None:
        if self._owned and self._ray.is_initialized():
            self._ray.shutdown()
        self._owned = False
