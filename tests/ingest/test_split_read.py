"""The two-process read of a long JSON keypoint channel against the one-process read.

The oracle is ``read()`` with the two-process read switched off: on written MCAP files whose
halves differ (people per message, null points, repeated and out-of-order stamps), whose second
half holds an error, or whose child process dies, both must give the same arrays, provenance,
counts and warnings, or the same error. The thresholds are lowered so that small files split.
"""

from __future__ import annotations

import os
import random
import threading
from pathlib import Path
from typing import Any

import pytest
from test_json_fast import CASES, _clean, _read_both, _swap, _write_json_mcap

from gesturedata.ingest import _split_read


@pytest.fixture
def splits(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Small files split (any message count, two chunks); returns a list that grows by one
    for every two-process read that joined its halves. Threads an earlier test left finishing
    (a digest after an early error) are waited for: the read forks only with none running."""
    import gesturedata.ingest._mcap as mcap_module

    for thread in threading.enumerate():
        if thread is not threading.current_thread():
            thread.join(timeout=10.0)
    others = [t.name for t in threading.enumerate() if t is not threading.current_thread()]
    assert not others, f"threads still running before the test: {others}"

    monkeypatch.setattr(mcap_module, "BATCH_BYTES", 4096)
    monkeypatch.setattr(_split_read, "MIN_MESSAGES", 1)
    monkeypatch.setattr(_split_read, "MIN_CHUNKS", 2)
    monkeypatch.setattr(_split_read, "stage_threads", lambda: 2)
    joined: list[int] = []
    join = _split_read._join

    def counting(first: Any, second: Any) -> Any:
        joined.append(1)
        return join(first, second)

    monkeypatch.setattr(_split_read, "_join", counting)
    return joined


def _one_process(path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[Any, Any]:
    """(two-process read, one-process read) summaries, as ``_read_both`` gives them."""
    with monkeypatch.context() as m:
        m.setattr(_split_read, "may_split", lambda *a: False)
        _, one = _read_both(path, m)  # fast path on and off agree (tested there): keep one
    two, _ = _read_both(path, monkeypatch)
    return two, one


def _messages(n: int, seed: int, *, second_half_people: int = 2) -> list[bytes]:
    rng = random.Random(seed)
    msgs = []
    for i in range(n):
        people = rng.choice([0, 1, 1]) if i < n // 2 else second_half_people
        msg = _clean(i, people=people, layout="HAND_21", nulls=2 if i % 37 == 5 else 0)
        if i % 50 == 7:  # a repeated stamp, then one out of order
            msg = _swap(msg, b'"stamp_ns": ', b'"stamp_ns": 1' + b"0" * 3 + b', "x": ')
        msgs.append(msg)
    return msgs


@pytest.mark.parametrize("compression", ["zstd", ""])
def test_two_processes_give_the_one_process_result(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, splits: list[int], compression: str
) -> None:
    path = _write_json_mcap(tmp_path / "a.mcap", _messages(400, 3), compression, 2048)
    two, one = _one_process(path, monkeypatch)
    assert len(splits) == 2  # both reads (fast path on, off) joined two halves
    assert two == one and two[0] != "error"


@pytest.mark.parametrize(
    "bad",
    [
        CASES["bad number"](1),
        _clean(1, layout="COCO_18"),  # another layout from here on
        b"",  # an empty message
    ],
)
def test_an_error_in_the_second_half_is_the_one_process_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, splits: list[int], bad: bytes
) -> None:
    msgs = _messages(400, 4)
    msgs.insert(300, bad)
    path = _write_json_mcap(tmp_path / "b.mcap", msgs, "zstd", 2048)
    two, one = _one_process(path, monkeypatch)
    assert two == one and two[0] == "error" and not splits


def test_a_child_that_dies_leaves_the_one_process_read(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, splits: list[int]
) -> None:
    path = _write_json_mcap(tmp_path / "c.mcap", _messages(300, 5), "zstd", 2048)
    monkeypatch.setattr(_split_read, "_child", lambda *a: os._exit(3))
    two, one = _one_process(path, monkeypatch)
    assert two == one and two[0] != "error" and not splits


def test_not_split_with_another_thread_running(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, splits: list[int]
) -> None:
    """A fork with other threads alive could deadlock the child: one process then."""
    import threading

    path = _write_json_mcap(tmp_path / "d.mcap", _messages(300, 6), "zstd", 2048)
    stop = threading.Event()
    other = threading.Thread(target=stop.wait)
    other.start()
    try:
        two, one = _one_process(path, monkeypatch)
    finally:
        stop.set()
        other.join()
    assert two == one and not splits
