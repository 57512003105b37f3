"""Fixtures of the stimuli tests."""

from __future__ import annotations

from pathlib import Path

import pytest
from stimuli_helpers import write_system_dataset, write_system_trajectory


@pytest.fixture
def two_systems(tmp_path: Path) -> dict[str, Path]:
    """A moving system (dataset) and a calmer one (trajectory), 6 s each."""
    return {
        "lively": write_system_dataset(tmp_path / "lively", 6.0, amplitude=0.6),
        "calm": write_system_trajectory(tmp_path / "calm.parquet", 6.0, amplitude=0.15),
    }
