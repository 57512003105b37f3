"""Helpers of the generator tests: beat-like Pepper motion, dataset folders, small unit sets."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from gesturedata.dataset import DatasetRecording, write_dataset
from gesturedata.robots import UNIT_JOINTS, get_robot
from gesturedata.types import JointTrajectory, Provenance, UnitSet

RATE_HZ = 25.0


def beat_motion(n_frames: int, seed: int, *, rate_hz: float = RATE_HZ) -> JointTrajectory:
    """Pepper joint motion: the neutral pose plus a few sinusoidal beats per joint, within limits.

    Parameters
    ----------
    n_frames
        Frames T.
    seed
        Seed of the amplitudes, frequencies (0.5-2 Hz) and phases.
    """
    robot = get_robot("pepper")
    rng = np.random.default_rng(seed)
    lower, upper, _ = robot.limits(UNIT_JOINTS)
    neutral = np.array([robot.neutral[j] for j in UNIT_JOINTS])
    times = np.arange(n_frames) / rate_hz
    amp = 0.15 * (upper - lower) * rng.uniform(0.2, 1.0, size=(3, len(UNIT_JOINTS)))
    freq = rng.uniform(0.5, 2.0, size=(3, len(UNIT_JOINTS)))
    phase = rng.uniform(0, 2 * np.pi, size=(3, len(UNIT_JOINTS)))
    waves = amp[None] * np.sin(2 * np.pi * freq[None] * times[:, None, None] + phase[None])
    q = neutral + waves.sum(axis=1) + 0.01 * rng.standard_normal((n_frames, len(UNIT_JOINTS)))
    q, clipped = robot.enforce_limits(q, times, UNIT_JOINTS)
    return JointTrajectory(
        times=times,
        q=q,
        joints=UNIT_JOINTS,
        robot="pepper",
        segments=np.zeros(n_frames, dtype=np.int32),
        clipped=clipped,
        provenance=Provenance(file=f"synthetic-{seed}"),
    )


def make_dataset(
    out: Path, *, frames_per_recording: int = 1200, recordings: int = 2, first_seed: int = 0
) -> Path:
    """Write a dataset folder of ``recordings`` beat-motion recordings with the real writer."""
    recs = [
        DatasetRecording(
            name=f"speaker{i}",
            speaker=f"speaker{i}",
            trajectory=beat_motion(frames_per_recording, first_seed + i),
        )
        for i in range(recordings)
    ]
    return write_dataset(out, recs, unit_length=4, stride=4, params={"rate_hz": RATE_HZ})


def small_units(n: int = 64, seed: int = 0) -> UnitSet:
    """A small in-memory unit set (n units × 4 poses × Pepper's 14 joints)."""
    traj = beat_motion(4 * n, seed)
    units = traj.q.reshape(n, 4, len(UNIT_JOINTS)).astype(np.float32)
    index = pl.DataFrame({"unit_id": np.arange(n)})
    return UnitSet(units=units, joints=UNIT_JOINTS, robot="pepper", rate_hz=RATE_HZ, index=index)
