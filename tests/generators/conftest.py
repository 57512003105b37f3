"""Fixtures of the generator tests: a real dataset folder of beat-like Pepper motion."""

from __future__ import annotations

from pathlib import Path

import pytest
from generator_helpers import make_dataset

from gesturedata.types import UnitSet


@pytest.fixture(scope="session")
def dataset_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 600-unit Pepper dataset (2 recordings × 1200 frames at 25 Hz, units of 4 poses)."""
    return make_dataset(tmp_path_factory.mktemp("gen_dataset") / "beats")


@pytest.fixture(scope="session")
def unit_set(dataset_path: Path) -> UnitSet:
    """The units of :func:`dataset_path`."""
    from gesturedata.dataset import read_dataset

    return read_dataset(dataset_path).units
