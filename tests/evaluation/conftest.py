"""Fixtures of the evaluation tests: a beat-motion human dataset and a reference dataset."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "generators"))

from generator_helpers import make_dataset


@pytest.fixture(scope="module")
def human_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """2 recordings × 1200 frames at 25 Hz, 4-pose units (a by-time split)."""
    return make_dataset(tmp_path_factory.mktemp("eval_human") / "human", recordings=2)


@pytest.fixture(scope="module")
def reference_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Independent motion (other seeds) as the reference set."""
    return make_dataset(tmp_path_factory.mktemp("eval_ref") / "ref", recordings=2, first_seed=20)
