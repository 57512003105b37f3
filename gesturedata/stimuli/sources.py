"""What a system's robot does: the motion of a dataset folder or a trajectory parquet file.

A dataset (``gesturedata convert`` or ``gesturedata generate``) is read with
:func:`gesturedata.dataset.read_dataset`; its recordings, in dataset order, are laid end to end
into one timeline (each recording starts where the previous one ended, one frame period later).
A trajectory parquet file (``gesturedata retarget``) is read with
:func:`gesturedata.dataset.trajectory_io.read_trajectory`. Joints of the 14 unit joints the source
lacks stay at the robot's neutral pose; other columns (legs, wheels) are ignored.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gesturedata.errors import DatasetError
from gesturedata.robots import KNOWN_ROBOTS, get_robot
from gesturedata.robots.model import UNIT_JOINTS
from gesturedata.types import F64, JointTrajectory
from gesturedata.util.files import sha256_path

__all__ = ["SystemMotion", "read_system"]


@dataclass(frozen=True, eq=False)
class SystemMotion:
    """One system's robot motion on a single timeline.

    Attributes
    ----------
    name
        The system's name (hidden from participants).
    robot
        ``"pepper"`` or ``"nao"``.
    times_s
        (T,) seconds from the start of the timeline, strictly increasing.
    q
        (T, 14) joint values in :data:`~gesturedata.robots.UNIT_JOINTS` order (rad; hands 0 … 1).
    source
        The dataset folder or trajectory file.
    sha256
        sha256 of the trajectory file, or of the dataset's ``frames.parquet``.
    """

    name: str
    robot: str
    times_s: F64
    q: F64
    source: str
    sha256: str

    @property
    def duration_s(self) -> float:
        """Seconds of motion: from the first frame to one frame period after the last."""
        if len(self.times_s) < 2:
            return 0.0
        step = float(np.median(np.diff(self.times_s)))
        return float(self.times_s[-1] - self.times_s[0] + step)

    def sample(self, times_s: F64) -> F64:
        """(N, 14) joint values at ``times_s`` (N,) seconds, linearly interpolated."""
        t = np.asarray(times_s, dtype=np.float64)
        return np.stack([np.interp(t, self.times_s, self.q[:, j]) for j in range(14)], axis=1)


def _unit_columns(traj: JointTrajectory, robot: str) -> F64:
    neutral = get_robot(robot).neutral
    col = {j: i for i, j in enumerate(traj.joints)}
    out = np.empty((traj.q.shape[0], len(UNIT_JOINTS)))
    for k, j in enumerate(UNIT_JOINTS):
        out[:, k] = traj.q[:, col[j]] if j in col else neutral[j]
    return out


def _check_robot(robot: str, where: Path, what: str) -> str:
    key = robot.strip().lower()
    if key not in KNOWN_ROBOTS:
        raise DatasetError(
            f"{where}: {what} is for robot {robot!r}, which has no kinematic model in gesturedata "
            f"(models: {', '.join(KNOWN_ROBOTS)}), so its motion cannot be rendered; convert or "
            "generate the motion for one of these robots",
            path=where,
            field="robot",
            value=robot,
        )
    return key


def read_system(name: str, path: str | Path) -> SystemMotion:
    """Read one system's motion.

    Parameters
    ----------
    name
        The system's name.
    path
        A dataset folder or a trajectory ``.parquet`` file.

    Raises
    ------
    DatasetError
        Neither a dataset nor a trajectory, a robot without a model, or no frames.
    """
    path = Path(path)
    if path.is_dir():
        from gesturedata.dataset import read_dataset

        ds = read_dataset(path, check_sources=False)
        robot = _check_robot(
            str(ds.manifest.get("robot", "")), path / "manifest.json", "the dataset"
        )
        times: list[F64] = []
        qs: list[F64] = []
        offset = 0.0
        for rec in ds.recording_names():
            traj = ds.trajectory(rec)
            if traj.n_frames == 0:
                continue
            t = traj.times - traj.times[0] + offset
            times.append(t)
            qs.append(_unit_columns(traj, robot))
            offset = float(t[-1]) + 1.0 / ds.rate_hz
        digest = sha256_path(path / "frames.parquet")
    elif path.is_file() and path.suffix == ".parquet":
        from gesturedata.dataset.trajectory_io import read_trajectory

        traj = read_trajectory(path)
        robot = _check_robot(traj.robot, path, "the trajectory")
        times = [traj.times - traj.times[0]] if traj.n_frames else []
        qs = [_unit_columns(traj, robot)] if traj.n_frames else []
        digest = sha256_path(path)
    else:
        raise DatasetError(
            f"system {name!r}: {path} is neither a dataset folder nor a trajectory .parquet file; "
            "give a folder written by `gesturedata convert`/`generate` or a file written by "
            "`gesturedata retarget`",
            path=path,
            field="system",
            value=name,
        )
    if not times or sum(len(t) for t in times) < 2:
        raise DatasetError(
            f"system {name!r}: {path} holds fewer than two frames of motion", path=path
        )
    q = np.concatenate(qs)
    bad = ~np.isfinite(q)
    if bad.any():
        frames, cols = np.nonzero(bad)
        raise DatasetError(
            f"system {name!r}: {path} has {int(bad.sum())} joint values that are not finite "
            f"(first: frame {int(frames[0])}, joint {UNIT_JOINTS[int(cols[0])]}); a robot cannot "
            "play them: convert or generate the motion again",
            path=path,
            field=UNIT_JOINTS[int(cols[0])],
        )
    return SystemMotion(
        name=name,
        robot=robot,
        times_s=np.concatenate(times),
        q=q,
        source=str(path),
        sha256=digest,
    )
