"""The ``ray`` executor: one Ray Core task per item, results fetched in input order.

Ray is an optional extra (``pip install 'gesturedata[ray]'``). Which Ray (:func:`resolve_address`):

- ``address`` given (``"auto"``: the cluster ``ray start`` runs on this machine;
  ``"HOST:PORT"``; ``ray://host:10001`` from outside the cluster), else the
  ``GESTUREDATA_RAY_ADDRESS`` environment variable, else Ray's own ``RAY_ADDRESS`` (which
  ``ray job submit`` sets for its entrypoint): the executor attaches to that cluster;
- none of them: it starts **its own** local instance (``ray.init(address="local")``, sized
  by ``num_cpus``) for the life of the executor — never a cluster that happens to run on the
  machine (a bare ``ray.init()`` attaches to the last ``ray start`` of this machine, perhaps
  someone else's, and then refuses ``num_cpus``);
- Ray already initialised in this process (``ray.init`` by the caller): that connection,
  left open.

A task whose worker process dies is resubmitted by Ray (``max_retries``); an exception in a task
is not retried (it is returned as a :class:`~gesturedata.executors.TaskError`). Each task asks for
one CPU. At most ``window`` tasks are submitted and not yet handed out: by default twice the
cluster's CPUs, re-read while submitting (at most once a second), so the window follows nodes
that join or leave (an autoscaler sees the demand; a 0-CPU head still gets two tasks queued,
which is what asks an autoscaler for the first worker). The module defining the mapped function,
and gesturedata itself, must be importable on every node; what a task reads, readable there
(or shipped: :meth:`RayExecutor.put`).
"""

from __future__ import annotations

import logging
import os
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any, TypeVar

from gesturedata.executors._base import (
    WORKER_DIED,
    Blob,
    Executor,
    ExecutorError,
    Outcome,
    TaskError,
    TaskStream,
    as_list,
    run_task,
)

__all__ = ["ADDRESS_ENV", "RAY_ADDRESS_ENV", "RayExecutor", "import_ray", "resolve_address"]

ADDRESS_ENV = "GESTUREDATA_RAY_ADDRESS"
"""Environment variable naming the Ray cluster to attach to (as ``--ray-address``)."""

RAY_ADDRESS_ENV = "RAY_ADDRESS"
"""Ray's own variable for the cluster to attach to (set by ``ray job submit``), read after
:data:`ADDRESS_ENV`."""

_POLL_S = 0.2
_RESOURCES_S = 1.0  # the window's CPU count is re-read at most this often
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


def resolve_address(address: str | None) -> str | None:
    """The Ray cluster to attach to: ``address``, else ``$GESTUREDATA_RAY_ADDRESS``, else
    ``$RAY_ADDRESS``; None (start a new local instance) when none is set or each is empty."""
    for value in (address, os.environ.get(ADDRESS_ENV), os.environ.get(RAY_ADDRESS_ENV)):
        if value is not None and value.strip():
            return value.strip()
    return None


class RayExecutor(Executor):
    """Tasks on a Ray cluster (or a local Ray instance of their own).

    Parameters
    ----------
    address
        Cluster to attach to (``"auto"``, ``"HOST:PORT"``, ``"ray://HOST:10001"``); default
        ``$GESTUREDATA_RAY_ADDRESS``, else ``$RAY_ADDRESS``, else a new local instance
        (:func:`resolve_address`; never an already running cluster unless named).
    num_cpus
        CPUs of a new local instance (default: all); ignored when attaching to a cluster (its
        nodes have the CPUs they were started with).
    max_retries
        Times Ray reruns a task whose worker process died.
    temp_dir
        Ray's temporary folder for a new local instance (default Ray's, ``/tmp/ray``).

    Raises
    ------
    ExecutorError
        When Ray is not installed, the cluster cannot be reached, or a local instance cannot
        start.
    """

    name = "ray"

    def __init__(
        self,
        address: str | None = None,
        *,
        num_cpus: int | None = None,
        max_retries: int = 3,
        temp_dir: str | None = None,
    ) -> None:
        ray = import_ray()
        self._ray = ray
        self.max_retries = max_retries
        self.address = resolve_address(address)
        self._owned = False
        self.windows: list[int] = []
        """The windows of the last map, in the order they were used (they follow the CPUs)."""
        if not ray.is_initialized():
            try:
                if self.address is None:
                    ray.init(
                        address="local",
                        num_cpus=num_cpus,
                        include_dashboard=False,
                        _temp_dir=temp_dir,
                        logging_level=logging.WARNING,
                        configure_logging=True,
                        log_to_driver=True,
                    )
                else:
                    ray.init(
                        address=self.address,
                        logging_level=logging.WARNING,
                        configure_logging=True,
                        log_to_driver=True,
                    )
            except (ConnectionError, RuntimeError, ValueError) as err:
                raise ExecutorError(self._init_message(err), field="ray_address") from err
            except Exception as err:  # e.g. ray.exceptions.AuthenticationError: reworded here
                if type(err).__module__.split(".")[0] != "ray":
                    raise
                raise ExecutorError(self._init_message(err), field="ray_address") from err
            self._owned = True
        self._remote = ray.remote(num_cpus=1, max_retries=max_retries)(run_task)
        self._probe = ray.remote(num_cpus=0, max_retries=max_retries)(_on_node)

    def _init_message(self, err: BaseException) -> str:
        if self.address is None:
            return f"cannot start a local Ray instance: {err}"
        hint = ""
        if "token" in str(err).lower() or "authentication" in str(err).lower():
            hint = (
                " (the cluster uses token authentication: copy the head's `ray get-auth-token` "
                "into ~/.ray/auth_token here, or set RAY_AUTH_TOKEN)"
            )
        return (
            f"cannot reach the Ray cluster at {self.address}: {err}{hint}; start one with "
            "`ray start --head` or check --ray-address / GESTUREDATA_RAY_ADDRESS / RAY_ADDRESS"
        )

    @property
    def workers(self) -> int:
        return max(1, self._cpus())

    def _cpus(self) -> int:
        return int(self._ray.cluster_resources().get("CPU", 0))

    def put(self, data: bytes) -> Blob:
        return _RayBlob(self._ray.put(data))

    def each_node(self, fn: Callable[[T], R], arg: T) -> dict[str, R]:
        from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

        ray = self._ray
        nodes = [
            n["NodeID"]
            for n in ray.nodes()
            if n.get("Alive") and float(n.get("Resources", {}).get("CPU", 0)) > 0
        ]
        refs = [
            self._probe.options(
                scheduling_strategy=NodeAffinitySchedulingStrategy(node, soft=False)
            ).remote(fn, arg)
            for node in nodes
        ]
        return dict(ray.get(refs))

    def map_ordered(
        self, fn: Callable[[T], R], tasks: Iterable[T], *, window: int | None = None
    ) -> TaskStream[R]:
        items = as_list(tasks)
        return TaskStream(self._stream(fn, items, window))

    def _window(self) -> int:
        """Tasks in flight: twice the cluster's CPUs now, at least 2."""
        return max(2, 2 * self._cpus())

    def _stream(
        self, fn: Callable[[Any], Any], items: Sequence[Any], fixed: int | None
    ) -> Iterator[Outcome[Any]]:
        ray = self._ray
        fn_ref = ray.put(fn)
        refs: deque[tuple[int, Any]] = deque()
        nxt = 0
        self.windows = [fixed or self._window()]
        read_at = time.monotonic()

        def top_up() -> None:
            """Submit tasks up to the window, re-reading the cluster's CPUs now and then."""
            nonlocal nxt, read_at
            if fixed is None and time.monotonic() - read_at >= _RESOURCES_S:
                read_at = time.monotonic()
                if (window := self._window()) != self.windows[-1]:
                    self.windows.append(window)
            while nxt < len(items) and len(refs) < self.windows[-1]:
                refs.append((nxt, self._remote.remote(fn_ref, nxt, items[nxt])))
                nxt += 1

        try:
            while refs or nxt < len(items):
                top_up()
                i, ref = refs[0]
                while not ray.wait([ref], timeout=_POLL_S)[0]:
                    top_up()  # short waits keep Ctrl-C prompt; nodes that joined get tasks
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


class _RayBlob(Blob):
    """Bytes in Ray's object store: fetched by the task that needs them, on its node."""

    def __init__(self, ref: Any) -> None:
        self._ref = ref

    def get(self) -> bytes:
        import ray

        data: bytes = ray.get(self._ref)
        return data


def _on_node(fn: Callable[[Any], Any], arg: Any) -> tuple[str, Any]:
    """``(node name, fn(arg))``: a probe run on one node (:meth:`RayExecutor.each_node`)."""
    from gesturedata.executors._base import node_name

    return node_name(), fn(arg)
