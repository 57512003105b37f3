"""Progress inside the report's long stages as plain lines on stderr.

The report runs its folds in worker processes; a tqdm bar per process would overwrite the
others' on one terminal, so a worker reports with lines instead:
``[report]   train gan (fold 2/4: test speaker_b): 40/80``, at most one every
:data:`EVERY_S` seconds per task and always the last. The report asks for them only when its
caller asked for progress (``gesturedata report`` on a terminal, without ``--quiet`` or
``--json``); otherwise workers print nothing while they run.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TextIO

__all__ = ["EVERY_S", "LineProgress", "print_line"]

EVERY_S = 5.0
"""Seconds between two progress lines of one task."""


def print_line(line: str) -> None:
    """Print ``line`` on stderr at once (a worker's stage lines, as they happen)."""
    print(line, file=sys.stderr, flush=True)


@dataclass(frozen=True)
class LineProgress:
    """A progress factory, ``factory(description, total)`` → ``callback(done, total)``, that
    prints throttled lines.

    Parameters
    ----------
    tag
        Appended to the description (the fold, e.g. ``" (fold 2/4: test speaker_b)"``).
    every_s
        Least seconds between two lines of one task (the last line always prints).
    stream, clock
        Where lines go (default: ``sys.stderr`` at call time) and the time source (tests).
    """

    tag: str = ""
    every_s: float = EVERY_S
    stream: TextIO | None = None
    clock: Callable[[], float] = time.monotonic

    def __call__(self, desc: str, total: int) -> Callable[[int, int], None]:
        last = [self.clock()]

        def update(done: int, total_now: int) -> None:
            n = total_now or total
            now = self.clock()
            final = bool(n) and done >= n
            if not final and now - last[0] < self.every_s:
                return
            last[0] = now
            of = f"/{n}" if n else ""
            out = self.stream if self.stream is not None else sys.stderr
            print(f"[report]   {desc}{self.tag}: {done}{of}", file=out, flush=True)

        return update
