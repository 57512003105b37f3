"""Test hooks for the executor API (never in the package): picklable task wrappers that make a
task's process exit, or slow a task down, and an executor that applies one to every map.

They pass through the public executor API only (:class:`WrappedExecutor` wraps the mapped
function), so production code holds no test switch. Also a small command line for subprocess
tests: ``python hooks.py convert OUT SECONDS JOBS FILE...`` converts with every task slowed by
SECONDS on a local pool, printing ``workers PID...`` once the first task runs.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from gesturedata.executors import Executor, TaskStream


def _path_of(task: Any) -> str:
    return str(task[0] if isinstance(task, tuple) else task)


class CrashOnce:
    """Run ``fn``; but the first time a task whose path contains ``victim`` runs (anywhere: the
    marker file is the memory), exit its process at once, as a kill or a segfault would."""

    def __init__(self, fn: Callable[[Any], Any], victim: str, marker: str) -> None:
        self.fn, self.victim, self.marker = fn, victim, marker

    def __call__(self, task: Any) -> Any:
        if self.victim in _path_of(task):
            try:
                fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                pass
            else:
                os.write(fd, str(os.getpid()).encode())
                os.close(fd)
                os._exit(3)
        return self.fn(task)


class AlwaysCrash:
    """Run ``fn``, except that a task whose path contains ``victim`` always exits its process."""

    def __init__(self, fn: Callable[[Any], Any], victim: str) -> None:
        self.fn, self.victim = fn, victim

    def __call__(self, task: Any) -> Any:
        if self.victim in _path_of(task):
            os._exit(4)
        return self.fn(task)


class Slow:
    """Run ``fn`` after ``seconds`` of sleep; writes the worker's pid to ``pid_dir`` first."""

    def __init__(self, fn: Callable[[Any], Any], seconds: float, pid_dir: str | None) -> None:
        self.fn, self.seconds, self.pid_dir = fn, seconds, pid_dir

    def __call__(self, task: Any) -> Any:
        if self.pid_dir:
            Path(self.pid_dir, str(os.getpid())).touch()
        time.sleep(self.seconds)
        return self.fn(task)


class WrappedExecutor(Executor):
    """``inner`` with every mapped function passed through ``wrap`` first."""

    def __init__(self, inner: Executor, wrap: Callable[[Callable[[Any], Any]], Any]) -> None:
        self.inner, self.wrap = inner, wrap
        self.name = inner.name

    @property
    def workers(self) -> int:
        return self.inner.workers

    def map_ordered(
        self, fn: Callable[[Any], Any], tasks: Iterable[Any], *, window: int | None = None
    ) -> TaskStream[Any]:
        return self.inner.map_ordered(self.wrap(fn), tasks, window=window)


def _convert_main(argv: list[str]) -> int:
    from gesturedata.dataset.conversion import convert
    from gesturedata.errors import GestureDataError
    from gesturedata.executors import LocalExecutor

    out, seconds, jobs, pid_dir, *files = argv
    ex = WrappedExecutor(LocalExecutor(int(jobs)), lambda fn: Slow(fn, float(seconds), pid_dir))
    try:
        summary = convert(files, out, executor=ex)
    except GestureDataError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("aborted", file=sys.stderr)
        return 130
    print(json.dumps({"files": summary.files}))
    return 0


if __name__ == "__main__":
    if sys.argv[1] == "convert":
        sys.exit(_convert_main(sys.argv[2:]))


def where(x: Any) -> tuple[Any, str]:
    """``(x, the node it ran on)``: which node a task landed on."""
    from gesturedata.executors._base import node_name

    return x, node_name()
