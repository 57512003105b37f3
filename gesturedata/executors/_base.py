"""The executor API: an ordered, streaming map of a picklable function over tasks.

An :class:`Executor` runs ``fn(task)`` for every task of a sequence, somewhere (this process, a
local process pool, a Ray cluster), and hands back one :class:`Outcome` per task **in input
order**, as soon as that task and every task before it have finished. A task that raises is not
an exception of the map: its outcome carries a :class:`TaskError` (type, message, traceback), so
one bad input never stops the others. Warnings a task emits are captured in its outcome, never
printed by the process that ran it.
"""

from __future__ import annotations

import abc
import dataclasses
import pickle
import time
import traceback
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, field
from types import TracebackType
from typing import Any, Generic, Self, TypeVar

from gesturedata.errors import GestureDataError

__all__ = [
    "Blob",
    "CapturedCall",
    "CapturedWarning",
    "Executor",
    "ExecutorError",
    "Outcome",
    "TaskError",
    "TaskFailedError",
    "TaskStream",
    "call_captured",
    "node_name",
]

T = TypeVar("T")
R = TypeVar("R")

WORKER_DIED = "WorkerDied"
""":attr:`TaskError.kind` of a task whose process died in every attempt (killed, crashed)."""


class ExecutorError(GestureDataError):
    """An executor cannot be used: its engine is not installed, or the cluster is unreachable."""


@dataclass(frozen=True)
class CapturedWarning:
    """A warning a task emitted: the category's class name and the message."""

    kind: str
    message: str


@dataclass(frozen=True)
class TaskError:
    """Why a task produced no value.

    Attributes
    ----------
    kind
        The exception's class name, or ``"WorkerDied"`` when the process running the task died
        (in every one of ``attempts`` tries).
    message
        The exception's message.
    user_error
        True for a :class:`~gesturedata.errors.GestureDataError` (a problem with the task's
        input, reported to the user as it is; anything else is a bug or a crash).
    field
        The error's ``field`` (a GestureDataError's parameter name), when it has one.
    traceback
        The formatted traceback from the process that ran the task ("" for a dead worker).
    attempts
        Times the task was started.
    exception
        The exception itself, when it survives pickling (None for a dead worker).
    """

    kind: str
    message: str
    user_error: bool = False
    field: str | None = None
    traceback: str = ""
    attempts: int = 1
    exception: BaseException | None = dataclasses.field(default=None, compare=False, repr=False)

    def __str__(self) -> str:
        return f"{self.kind}: {self.message}"


class TaskFailedError(GestureDataError):
    """Raised by :meth:`Executor.map` (not :meth:`~Executor.map_ordered`) for a failed task."""

    def __init__(self, index: int, error: TaskError) -> None:
        super().__init__(f"task {index} failed: {error}", field="task", value=index)
        self.index = index
        self.error = error


@dataclass(frozen=True)
class Outcome(Generic[R]):
    """One task's result.

    Attributes
    ----------
    index
        The task's position in the input sequence.
    value
        ``fn(task)``; None when the task failed.
    error
        Why the task failed; None when it succeeded.
    warnings
        Warnings the task emitted, in order.
    cpu_s
        CPU seconds of the process that ran the task, spent on it (s).
    wall_s
        Wall seconds the task ran, in the process that ran it (s).
    """

    index: int
    value: R | None = None
    error: TaskError | None = None
    warnings: tuple[CapturedWarning, ...] = field(default=())
    cpu_s: float = 0.0
    wall_s: float = 0.0

    @property
    def ok(self) -> bool:
        """True when the task returned a value."""
        return self.error is None

    def result(self) -> R:
        """The value; for a failed task, its exception raised again here (as the built-in
        ``map`` would), or :class:`TaskFailedError` when there is none to raise (a dead worker,
        an exception that does not pickle)."""
        if self.error is not None:
            if self.error.exception is not None:
                raise self.error.exception
            raise TaskFailedError(self.index, self.error)
        return self.value  # type: ignore[return-value]


@dataclass(frozen=True)
class CapturedCall(Generic[R]):
    """What :func:`call_captured` saw of one call.

    Attributes
    ----------
    value
        What the function returned; None when it raised.
    error
        The exception it raised (with its traceback); None when it returned.
    caught
        Every warning it emitted, in order, as :func:`warnings.catch_warnings` records them
        (category, message, file and line, so they can be emitted again as they were).
    """

    value: R | None
    error: Exception | None
    caught: tuple[warnings.WarningMessage, ...]


def call_captured(fn: Callable[[T], R], arg: T) -> CapturedCall[R]:
    """Run ``fn(arg)`` recording every warning it emits and catching the exception it raises.

    Warnings are recorded whatever the filters say (``"always"``), none is printed; an
    :class:`Exception` is returned, not raised (``KeyboardInterrupt`` and other
    ``BaseException`` go through). :func:`run_task` builds an :class:`Outcome` from it; code that
    wraps a task's work (e.g. to rewrite its messages) uses it to see the work's warnings and
    error before the executor does.
    """
    error: Exception | None = None
    value: R | None = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            value = fn(arg)
        except Exception as err:
            error = err
    return CapturedCall(value, error, tuple(caught))


def run_task(fn: Callable[[Any], Any], index: int, task: Any) -> Outcome[Any]:
    """Run ``fn(task)`` capturing its warnings, its time, and any exception as data.

    This is what every executor runs in its worker; it is a plain module-level function, so it
    pickles by reference.
    """
    cpu0, wall0 = time.process_time(), time.perf_counter()
    call = call_captured(fn, task)
    err = call.error
    error = None
    if err is not None:
        error = TaskError(
            kind=type(err).__name__,
            message=str(err),
            user_error=isinstance(err, GestureDataError),
            field=getattr(err, "field", None) if isinstance(err, GestureDataError) else None,
            traceback="".join(traceback.format_exception(err)),
            exception=_picklable(err),
        )
    return Outcome(
        index=index,
        value=call.value,
        error=error,
        warnings=tuple(CapturedWarning(w.category.__name__, str(w.message)) for w in call.caught),
        cpu_s=time.process_time() - cpu0,
        wall_s=time.perf_counter() - wall0,
    )


def _picklable(err: BaseException) -> BaseException | None:
    """``err`` when it survives a pickle round trip (to travel back from a worker), else None."""
    try:
        pickle.loads(pickle.dumps(err))
    except Exception:
        return None
    return err


class _ReleasedOnExit(abc.ABC):
    """A context manager that is its own ``with`` value and releases what it holds on leaving
    the block (:meth:`_release`), whether the block raised or not; an exception goes on."""

    @abc.abstractmethod
    def _release(self) -> None:
        """What leaving the ``with`` block does."""

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._release()


class TaskStream(Iterator[Outcome[R]], _ReleasedOnExit):
    """The outcomes of a map, in input order; :meth:`cancel` (or leaving a ``with`` block, or
    an exception such as ``KeyboardInterrupt`` while waiting) stops every task not yet done."""

    def __init__(self, gen: Iterator[Outcome[R]]) -> None:
        self._gen = gen

    def __iter__(self) -> TaskStream[R]:
        return self

    def __next__(self) -> Outcome[R]:
        return next(self._gen)

    def cancel(self) -> None:
        """Cancel the tasks not yet finished (kill the processes running them)."""
        close = getattr(self._gen, "close", None)
        if close is not None:
            close()

    def _release(self) -> None:
        self.cancel()


class Executor(_ReleasedOnExit):
    """Runs a picklable function over tasks, in parallel, with ordered streaming results.

    Use as a context manager (``close`` releases the workers or the cluster connection)::

        with get_executor("ray") as ex:
            for out in ex.map_ordered(fn, tasks):
                ...  # out.index == 0, 1, 2, ...; out.value or out.error

    ``fn`` and the tasks must pickle (a module-level function, a picklable callable object);
    with Ray, the module defining ``fn`` must be importable on every node.

    An executor is also a plain map function, ``executor(fn, tasks) -> list`` (raising the
    first failed task's exception), so code that takes an injectable
    ``map_fn(fn, tasks)`` runs on any executor unchanged.
    """

    name: str = ""

    @property
    @abc.abstractmethod
    def workers(self) -> int:
        """Tasks that can run at once."""

    @abc.abstractmethod
    def map_ordered(
        self, fn: Callable[[T], R], tasks: Iterable[T], *, window: int | None = None
    ) -> TaskStream[R]:
        """Run ``fn`` on every task; outcomes in input order as they become available.

        Parameters
        ----------
        fn
            Picklable function of one task.
        tasks
            The tasks (each picklable).
        window
            At most this many tasks submitted and not yet handed out (default: twice
            :attr:`workers`); it bounds the finished results waiting for an earlier one.

        Returns
        -------
        TaskStream
            One :class:`Outcome` per task, in input order.
        """

    def map(self, fn: Callable[[T], R], tasks: Iterable[T]) -> Iterator[R]:
        """``fn(task)`` for every task, in order, like the built-in ``map``: the first failed
        task's exception is raised here (:class:`TaskFailedError` when it cannot be), and the
        tasks not yet finished are cancelled."""
        with self.map_ordered(fn, tasks) as stream:
            for out in stream:
                yield out.result()

    def __call__(self, fn: Callable[[T], R], tasks: Iterable[T]) -> list[R]:
        return list(self.map(fn, tasks))

    def put(self, data: bytes) -> Blob:
        """``data`` as a :class:`Blob` a task can fetch wherever it runs (a Ray executor puts it
        in the object store, so it travels once to each node that needs it, apart from the
        task's arguments; locally it travels with the task)."""
        return Blob(data)

    def each_node(self, fn: Callable[[T], R], arg: T) -> dict[str, R]:
        """``fn(arg)`` once on every machine that runs this executor's tasks, by
        :func:`node_name` (locally: this machine, in this process). ``fn`` must be cheap: it
        asks for no CPU of its own."""
        return {node_name(): fn(arg)}

    def close(self) -> None:  # empty: most executors hold nothing between maps
        """Release what the executor holds (worker processes, a cluster connection)."""

    def _release(self) -> None:
        self.close()


def as_list(tasks: Iterable[T]) -> Sequence[T]:
    """The tasks as a sequence (executors need to resubmit a task after a crash)."""
    return tasks if isinstance(tasks, Sequence) else list(tasks)


class Blob:
    """Bytes a task fetches with :meth:`get`, wherever it runs (see :meth:`Executor.put`)."""

    def __init__(self, data: bytes) -> None:
        self._data = data

    def get(self) -> bytes:
        """The bytes."""
        return self._data


def node_name() -> str:
    """The machine this code runs on, as messages name it: in a Ray task the node's IP and Ray
    node id (two nodes of one machine share the IP), elsewhere the host name."""
    import socket
    import sys

    ray = sys.modules.get("ray")
    if ray is not None and ray.is_initialized():
        ctx = ray.get_runtime_context()
        ip = ray.util.get_node_ip_address()
        return f"{ip} (Ray node {ctx.get_node_id()[:12]})"
    return socket.gethostname()
