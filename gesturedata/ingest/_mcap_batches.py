"""Batches of an MCAP reader: chunks loaded one ahead in a thread, messages cut into batches.

Both keep the order and the batch boundaries of a plain loop (one chunk after the other, a batch
closed after the message that brings its payloads to the batch size).
"""

from __future__ import annotations

from bisect import bisect_left
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from functools import partial
from itertools import accumulate
from typing import TypeVar

from gesturedata.ingest._common import RawBatch

__all__ = ["ahead", "fill"]

T = TypeVar("T")
R = TypeVar("R")


def ahead(items: list[T], load: Callable[[T], R]) -> Iterator[tuple[T, Callable[[], R]]]:
    """``(item, get)`` for each item in order, ``get()`` returning ``load(item)`` or raising
    what it raised; while the caller works on one item, the next one is loaded in a worker
    thread (zstd and lz4 decompression, CRC and file reads release the GIL, so on a second core
    reading chunks costs no wall time). At most one item is loaded ahead; the thread lives only
    while the iteration does (it is joined when the iteration ends, also early), so nothing of
    it survives into a forked worker. A single item is loaded in the calling thread."""
    if len(items) < 2:
        for item in items:
            yield item, partial(load, item)
        return
    with ThreadPoolExecutor(1, thread_name_prefix="gesturedata-mcap-chunks") as pool:
        pending = pool.submit(load, items[0])
        for i, item in enumerate(items):
            current = pending
            if i + 1 < len(items):
                pending = pool.submit(load, items[i + 1])
            yield item, current.result


def fill(
    batch: RawBatch, times: list[int], datas: list[bytes], limit: int
) -> tuple[list[RawBatch], RawBatch]:
    """Append messages to ``batch``: the batches that their payloads filled to
    ``limit`` bytes (each cut after the message that crosses the mark, as a
    message-by-message loop would) and the batch still open. The cut points are found by
    bisection over the cumulative sizes, not message by message."""
    full: list[RawBatch] = []
    sizes = list(accumulate(map(len, datas)))
    start, n = 0, len(datas)
    while start < n:
        before = sizes[start - 1] if start else 0
        j = bisect_left(sizes, before + limit - batch.nbytes, lo=start)
        stop = min(j + 1, n)
        batch.log_ns.extend(times[start:stop])
        batch.data.extend(datas[start:stop])
        batch.nbytes += sizes[stop - 1] - before
        if j >= n:
            break
        full.append(batch)
        batch = RawBatch()
        start = stop
    return full, batch
