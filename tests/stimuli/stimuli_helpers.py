"""Factories of the stimuli tests: systems' motion written with the real writers."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gesturedata.dataset import DatasetRecording, write_dataset
from gesturedata.dataset.trajectory_io import write_trajectory
from gesturedata.robots import UNIT_JOINTS, get_robot
from gesturedata.types import JointTrajectory

RATE_HZ = 25.0


def beat_trajectory(
    seconds: float, *, amplitude: float = 0.5, freq_hz: float = 0.7, robot: str = "pepper"
) -> JointTrajectory:
    """Arms, head and hands swinging about the neutral pose, clipped to the robot's limits.

    ``amplitude`` 0 gives a robot that stands still."""
    model = get_robot("pepper" if robot not in ("pepper", "nao") else robot)
    n = round(seconds * RATE_HZ)
    t = np.arange(n) / RATE_HZ
    q = np.tile([model.neutral[j] for j in UNIT_JOINTS], (n, 1))
    for k, j in enumerate(UNIT_JOINTS):
        q[:, k] += (
            amplitude * np.sin(2 * np.pi * freq_hz * t + 0.7 * k) * (0.3 if "Hand" in j else 1.0)
        )
    q, _ = model.clip(q)
    return JointTrajectory(times=t, q=q, joints=UNIT_JOINTS, robot=robot, sample_rate_hz=RATE_HZ)


def write_system_dataset(out: Path, seconds: float, **kw: float | str) -> Path:
    """A dataset folder of two recordings of ``seconds / 2`` each."""
    recs = [
        DatasetRecording(
            name=f"r{i}", speaker=f"s{i}", trajectory=beat_trajectory(seconds / 2, **kw)
        )  # type: ignore[arg-type]
        for i in range(2)
    ]
    return write_dataset(out, recs, unit_length=4, stride=4, params={"rate_hz": RATE_HZ})


def write_system_trajectory(out: Path, seconds: float, **kw: float | str) -> Path:
    """A trajectory parquet file."""
    return write_trajectory(beat_trajectory(seconds, **kw), out)  # type: ignore[arg-type]
