"""Building the systems the evaluation scores: played unit streams and continuous recordings.

Every unit-based system (a generator's output, the ``human (units shuffled)`` control, the random
baseline) is turned into motion by the same function,
:func:`~gesturedata.generators.playback.play_units_smoothly`, with the protocol's transition;
continuous recordings (the human train part, the recorded robot) are used as recorded.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from gesturedata.evaluation.motion_scores import SystemMotion, unit_grid
from gesturedata.evaluation.split import Split
from gesturedata.types import JointTrajectory, Provenance, UnitSet

__all__ = [
    "continuous_system",
    "is_played_dataset",
    "played_system",
    "random_units",
    "shuffled_units",
    "system_from_dataset",
    "write_units_dataset",
]


def continuous_system(
    name: str, kind: str, trajectories: Mapping[str, JointTrajectory], units: UnitSet
) -> SystemMotion:
    """A recorded system: its trajectories as they are, units on the dataset's grid."""
    length = units.unit_length
    trajs = tuple(t for t in trajectories.values() if t.n_frames)
    owners, offset = [], 0
    for t in trajs:
        g = unit_grid(t.segment_ids(), length)
        owners.append(np.where(g >= 0, g + offset, -1))
        offset += int(g.max()) + 1 if (g >= 0).any() else 0
    return SystemMotion(
        name, kind, trajs, tuple(owners), units.units.astype(np.float64), played=False,
        info={"motion": "as recorded"},
    )  # fmt: skip


def played_system(
    name: str,
    kind: str,
    units: NDArray[Any],
    *,
    rate_hz: float,
    joints: tuple[str, ...],
    robot: str,
    transition: str,
) -> SystemMotion:
    """A unit-based system played with ``transition`` (see
    :func:`~gesturedata.generators.playback.play_units_smoothly`)."""
    from gesturedata.generators.playback import play_units_smoothly

    arr = np.asarray(units, dtype=np.float64)
    played = play_units_smoothly(
        arr, rate_hz=rate_hz, joints=joints, robot=robot, transition=transition
    )
    step = played.trajectory.provenance.steps[-1]
    return SystemMotion(
        name, kind, (played.trajectory,), (played.unit_of_frame,), arr, played=True,
        info={"motion": "played units", "transition": transition,
              "transition_frames": step.get("transition_frames"),
              "clipped_values": step.get("clipped_values")},
    )  # fmt: skip


def is_played_dataset(ds: Any) -> bool:
    """Whether a dataset holds played units (generated, baseline, shuffled) rather than a
    recording: its manifest's parameters say how it was made."""
    params = ds.manifest.get("params", {}) or {}
    return any(k in params for k in ("generate", "baseline", "played_units"))


def system_from_dataset(name: str, kind: str, ds: Any, *, transition: str) -> SystemMotion:
    """A dataset as a system: played units (generated datasets) or a continuous recording."""
    if is_played_dataset(ds):
        u = ds.units
        return played_system(
            name, kind, u.units, rate_hz=u.rate_hz, joints=u.joints, robot=u.robot,
            transition=transition,
        )  # fmt: skip
    return continuous_system(name, kind, ds.trajectories(), ds.units)


def shuffled_units(split: Split, seed: int) -> NDArray[np.float32]:
    """The human train units in the order ``numpy.random.default_rng(seed).permutation(N)``:
    the ``human (units shuffled)`` control row, human motion played like a generator's."""
    u = split.train_units.units
    return u[np.random.default_rng(seed).permutation(u.shape[0])]


def random_units(like: UnitSet, n: int, seed: int) -> NDArray[np.float32]:
    """``n`` units of values uniform within the robot's position limits (the random baseline)."""
    from gesturedata.robots import get_robot

    lower, upper, _ = get_robot(like.robot).limits(like.joints)
    rng = np.random.default_rng(seed)
    values = rng.uniform(lower, upper, size=(n, like.unit_length, len(like.joints)))
    return values.astype(np.float32)


def write_units_dataset(
    out: Path,
    units: NDArray[Any],
    *,
    name: str,
    rate_hz: float,
    joints: tuple[str, ...],
    robot: str,
    params: Mapping[str, Any],
) -> Path:
    """Write units as a dataset exactly as ``generate`` writes a generator's samples (back to
    back, clipped to the position limits, so the dataset's units are ``units``)."""
    from gesturedata.dataset import DatasetRecording, write_dataset
    from gesturedata.generators.playback import units_to_trajectory

    arr = np.asarray(units)
    prov = Provenance(file="", sha256="").with_step("units", name=name, **dict(params))
    traj = units_to_trajectory(
        arr, rate_hz=rate_hz, joints=joints, robot=robot, provenance=prov, velocity_limits=False
    )
    rec = DatasetRecording(
        name=name, speaker=name, trajectory=traj, keypoints=None,
        source={"path": "", "sha256": "", "format": "generated", "frames": traj.n_frames},
    )  # fmt: skip
    written: Path = write_dataset(
        out, [rec], unit_length=arr.shape[1], stride=arr.shape[1],
        params={"rate_hz": rate_hz, "played_units": dict(params)}, force=True,
    )  # fmt: skip
    return written
