"""Timing helpers shared by the benchmarks: wall and CPU time of one call with the load average,
and the raw-message baseline (iterating an MCAP file with the ``mcap`` library's own reader).

The machines are shared: every figure carries the 1-minute load average at its end, and CPU time
(``time.process_time``, all threads of this process) next to the wall time, so that a run on a
busy machine can still be judged.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Generic, TypeVar

__all__ = ["Timed", "prepared_recording", "raw_mcap_payloads", "timed"]

T = TypeVar("T")


@dataclass(frozen=True)
class Timed(Generic[T]):
    """One timed call: its result, wall and CPU seconds, and the load average afterwards."""

    value: T
    wall_s: float
    cpu_s: float
    load: float

    def show(self) -> str:
        """``1.23 s (cpu 1.20 s, load 0.4)``."""
        return f"{self.wall_s:.2f} s (cpu {self.cpu_s:.2f} s, load {self.load:.1f})"


def timed(fn: Callable[[], T]) -> Timed[T]:
    """Call ``fn()`` once and time it."""
    t, c = time.perf_counter(), time.process_time()
    value = fn()
    wall, cpu = time.perf_counter() - t, time.process_time() - c
    return Timed(value, wall, cpu, os.getloadavg()[0])


def raw_mcap_payloads(path: Path, *, keep: bool = True) -> Timed[tuple[int, list[bytes]]]:
    """Iterate every message of ``path`` with ``mcap.reader.make_reader(...).iter_messages()``
    (log-time order, the library's default): the baseline a reader is compared with. The
    value is the message count and, when ``keep``, the payloads (else an empty list)."""
    from mcap.reader import make_reader

    def scan() -> tuple[int, list[bytes]]:
        out: list[bytes] = []
        n = 0
        with path.open("rb") as fh:
            for _, _, msg in make_reader(fh).iter_messages():
                n += 1
                if keep:
                    out.append(msg.data)
        return n, out

    return timed(scan)


def prepared_recording(bench: str, make: Callable[[], Path], n_messages: int) -> Path:
    """``make()``: a benchmark's input recording, written or found in the cache; prints its path,
    size and message count and how long it took to be ready, after the benchmark's name."""
    t = time.perf_counter()
    path = make()
    print(
        f"{bench}: recording {path} ({path.stat().st_size / 1e6:.0f} MB, {n_messages} messages), "
        f"ready in {time.perf_counter() - t:.1f} s"
    )
    return path
