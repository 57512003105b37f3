"""Fixtures of the fuzz tests: the seed inputs of every kind and the worker processes."""

from __future__ import annotations

from typing import Any

import pytest
from fuzz_harness import WORKERS, Worker
from fuzz_seeds import Seed, build_seeds


@pytest.fixture(scope="module")
def seeds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Seed]:
    return build_seeds(tmp_path_factory.mktemp("fuzz_seeds"))


@pytest.fixture(scope="module")
def workers(tmp_path_factory: pytest.TempPathFactory) -> Any:
    logs = tmp_path_factory.mktemp("fuzz_logs")
    ws = [Worker(logs / f"worker{i}.log") for i in range(WORKERS)]
    yield ws
    for w in ws:
        w.stop()
