"""The output rate is one typed field carried by the data (``JointTrajectory.sample_rate_hz``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gesturedata.dataset.folder import DatasetRecording, read_dataset, write_dataset
from gesturedata.errors import DatasetError
from gesturedata.robots import UNIT_JOINTS
from gesturedata.types import DEFAULT_RATE_HZ, JointTrajectory
from gesturedata.util.trajectory import resample_trajectory


def _traj(rate: float, n: int = 60, jitter: float = 0.0) -> JointTrajectory:
    rng = np.random.default_rng(1)
    t = np.arange(n) / rate + jitter * rng.uniform(-1, 1, n) / rate
    q = 0.1 * np.sin(np.arange(n)[:, None] * 0.2 + np.arange(len(UNIT_JOINTS)))
    return JointTrajectory(times=np.sort(t), q=q, joints=tuple(UNIT_JOINTS), robot="pepper")


def test_resampling_carries_the_rate_to_the_dataset_and_back(tmp_path: Path) -> None:
    # jittered 30 Hz timestamps: their median step is not 1/12.5 s, the carried rate is
    traj = resample_trajectory(_traj(30.0, jitter=0.2), 12.5)
    assert traj.sample_rate_hz == 12.5
    out = write_dataset(
        tmp_path / "ds", [DatasetRecording("a", "s", traj)], unit_length=4, stride=4
    )
    ds = read_dataset(out)
    assert ds.rate_hz == 12.5 and ds.units.rate_hz == 12.5
    assert ds.trajectory("a").sample_rate_hz == 12.5
    assert DEFAULT_RATE_HZ == 15.0


def test_a_stated_rate_never_overrides_the_data(tmp_path: Path) -> None:
    traj = resample_trajectory(_traj(30.0), 15.0)
    rec = [DatasetRecording("a", "s", traj)]
    with pytest.raises(
        DatasetError, match="params say rate_hz = 20 Hz but the recordings are at 15"
    ):
        write_dataset(tmp_path / "x", rec, unit_length=4, stride=4, params={"rate_hz": 20.0})
    ok = write_dataset(tmp_path / "y", rec, unit_length=4, stride=4, params={"rate_hz": 15.0})
    assert read_dataset(ok).rate_hz == 15.0
    other = resample_trajectory(_traj(30.0), 10.0)
    with pytest.raises(DatasetError, match="different rates"):
        write_dataset(
            tmp_path / "z",
            [*rec, DatasetRecording("b", "s", other)],
            unit_length=4,
            stride=4,
        )
