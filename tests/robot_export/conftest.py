"""Small datasets for the robot-export tests, written with the real dataset writer."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from _data import in_limits_trajectory

from gesturedata.dataset.folder import DatasetRecording, write_dataset


@pytest.fixture
def dataset(tmp_path: Path) -> Path:
    """Two recordings at 15 Hz: r0 with two segments (21 and 10 frames, a 1 s gap), r1 with one
    (17 frames); every value inside Pepper's joint and velocity limits."""
    recs = [
        DatasetRecording("r0", "anna", in_limits_trajectory([21, 10], seed=0)),
        DatasetRecording("r1", "ben", in_limits_trajectory([17], seed=1)),
    ]
    return write_dataset(tmp_path / "ds", recs, params={"rate_hz": 15.0})
