"""One long JSON keypoint channel of an indexed MCAP file read by two processes.

Decoding JSON holds the GIL (simdjson and the checks around it take ~15 µs per message), so a
second thread cannot help; a second *process* can. For a single-file, indexed MCAP channel of at
least :data:`MIN_MESSAGES` messages, read outside an executor's worker on a machine with two cores
or more and with no other thread running in this process (the thread computing the input's
digest starts after the fork), the file's indexed chunks are cut into two runs: a forked
child decodes the second while this process decodes the first, and the child sends its arrays
back through a pipe. Both halves run the very code of the one-process read
(:func:`gesturedata.ingest._read._read_topic`) on the same memory-mapped file; their results
are joined in file order, which is what one process gives, bit for bit (tested).

Whenever anything is out of the ordinary the two-process read gives up and the caller reads the
channel in one process, which then raises the reader's usual errors and warnings: an exception
or a warning in either half, a half without messages, halves that disagree on layout, space or
dimension, a child that dies or sends nothing.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np

from gesturedata.ingest._assemble import Stacked
from gesturedata.ingest._common import KEYPOINTS_SCHEMA, Source, TopicStats
from gesturedata.util.threads import stage_threads

__all__ = ["MIN_MESSAGES", "may_split", "read_in_two"]

MIN_MESSAGES = 20_000
"""Channels with fewer messages (about 11 min at 30 Hz) are read in one process: below that the
fork and the pipe cost more than half the decoding saves."""

MIN_CHUNKS = 4
"""Fewer indexed chunks than this: one process (the halves would be too uneven)."""

Half = tuple[Stacked | None, dict[str, Any], int, int]
"""What :func:`gesturedata.ingest._read._read_topic` returns for one run of chunks."""


def may_split(source: Source, topics: list[TopicStats], salvage: bool) -> bool:
    """Whether the keypoint ``topics`` of ``source`` are read in two processes (one JSON
    keypoint channel of one indexed MCAP file, long enough, outside an executor's worker)."""
    from gesturedata.ingest._mcap import McapSource

    return (
        len(topics) == 1
        and not salvage
        and topics[0].msgtype == KEYPOINTS_SCHEMA
        and isinstance(source, McapSource)
        and topics[0].count >= MIN_MESSAGES
        and source.indexed_chunks(topics[0].name) >= MIN_CHUNKS
        and stage_threads() > 1
        and "fork" in multiprocessing.get_all_start_methods()
    )


def read_in_two(
    source: Source,
    st: TopicStats,
    read_part: Callable[[tuple[int, int]], Half],
    after_fork: Callable[[], None],
) -> Half | None:
    """``read_part((0, 2))`` here and ``read_part((1, 2))`` in a forked child, joined; None when
    the two-process read gave up (see the module) or another thread is running (a fork could
    deadlock its child). ``after_fork`` runs here once the child exists (the caller's own
    threads start there). Call only where :func:`may_split` holds."""
    if threading.active_count() > 1:
        return None
    ctx = multiprocessing.get_context("fork")
    receive, send = ctx.Pipe(duplex=False)
    child = ctx.Process(target=_child, args=(send, read_part, os.getpid()), daemon=True)
    child.start()
    send.close()
    after_fork()
    first = second = None
    try:
        first = _quietly(read_part, (0, 2))
        second = receive.recv() if first is not None else None
    except (EOFError, OSError):  # the child died without an answer
        second = None
    finally:
        receive.close()
        if child.is_alive() and (first is None or second is None):
            child.kill()
        child.join()
    if first is None or second is None:
        return None
    return _join(first, second)


def _quietly(read_part: Callable[[tuple[int, int]], Half], part: tuple[int, int]) -> Half | None:
    """``read_part(part)``, or None when it raised or warned (the one-process read then reports
    it, once, as usual)."""
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            out = read_part(part)
    except Exception:  # reported by the one-process read that follows
        return None
    return None if caught or out[0] is None else out


def _child(send: Any, read_part: Callable[[tuple[int, int]], Half], parent: int) -> None:
    """The forked child: the second half, sent back (None when it gave up)."""
    from gesturedata.util.processes import die_with_parent

    die_with_parent(parent)
    out = _quietly(read_part, (1, 2))
    try:
        send.send(out)
    finally:
        send.close()


def _join(first: Half, second: Half) -> Half | None:
    """The two halves in file order; None when they disagree on what the channel holds."""
    a, meta, k, empty_a = first
    b, meta_b, k_b, empty_b = second
    assert a is not None and b is not None
    same = ("layout", "space", "d")
    if k != k_b or any(meta.get(key) != meta_b.get(key) for key in same):
        return None
    p = max(a.points.shape[1], b.points.shape[1])
    points = np.full((a.points.shape[0] + b.points.shape[0], p, *a.points.shape[2:]), np.nan,
                     np.float32)  # fmt: skip
    conf = np.zeros(points.shape[:3], np.float32)
    n = a.points.shape[0]
    points[:n, : a.points.shape[1]] = a.points
    points[n:, : b.points.shape[1]] = b.points
    conf[:n, : a.confidence.shape[1]] = a.confidence
    conf[n:, : b.confidence.shape[1]] = b.confidence
    joined = Stacked(
        points,
        conf,
        np.concatenate([a.stamps, b.stamps]),
        np.concatenate([a.log_ns, b.log_ns]),
        a.nonfinite + b.nonfinite,
    )
    return joined, meta, k, empty_a + empty_b
