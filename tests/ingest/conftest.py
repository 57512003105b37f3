"""Fixtures of the ingest tests (builders live in ``ingest_builders``)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from ingest_builders import (
    OP,
    make_people,
    openpose_msgs,
    serialize,
    write_bag1,
    write_bag2,
    write_mcap,
)

SHARED_DATA = Path(__file__).resolve().parents[2].parent / "shared" / "data"
"""``../shared/data`` as ``tests/conftest.py`` resolves it, for modules that list its files at
collection time (``from conftest import SHARED_DATA``); their tests still take the ``shared_data``
fixture, which skips (or fails in CI) when the folder is absent."""


@pytest.fixture(scope="module")
def bvh_dir(shared_data: Path) -> Path:
    """``../shared/data/bvh`` (skip when it is absent)."""
    d = shared_data / "bvh"
    if not d.is_dir():
        pytest.skip(f"no BVH data at {d}")
    return d


@pytest.fixture
def openpose_recording(tmp_path: Path) -> Callable[..., tuple[Path, np.ndarray, list[int]]]:
    """Factory: (container, n, people) -> (path, stored values, stamps)."""

    def build(
        kind: str = "mcap", n: int = 40, people: list[int] | None = None, **kw: Any
    ) -> tuple[Path, np.ndarray, list[int]]:
        people = people or [1, 2, 1, 0, 3]
        stored = make_people(n, people)
        stamps = [1_700_000_000_000_000_000 + i * 33_333_333 for i in range(n)]
        ros = 1 if kind == "bag1" else 2
        datas = serialize(openpose_msgs(stored, stamps, ros), OP, ros)
        logs = [s + 5_000_000 for s in stamps]
        topics = {"/openpose/humans": (OP, datas, logs)}
        if kind == "mcap":
            path = write_mcap(tmp_path / "op.mcap", topics, **kw)
        elif kind == "bag1":
            path = write_bag1(tmp_path / "op.bag", topics)
        else:
            path = write_bag2(tmp_path / f"op_{kind}", topics, kind.split("_")[1])
        return path, stored, stamps

    return build
