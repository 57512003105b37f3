"""What a robot export reads: a dataset folder (converted or generated) or a trajectory parquet,
as recordings of joint values at one rate, cut into unit sequences; checked once, here.

A **unit sequence** is one segment of one recording (a run of frames without a gap, the frames
units are cut from; a generated dataset's playback is one). A trajectory file (``gesturedata
retarget -o X.parquet``) is one recording named after the file, its segments its sequences.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gesturedata.dataset.folder import Dataset, read_dataset
from gesturedata.dataset.trajectory_io import read_trajectory
from gesturedata.errors import DatasetError
from gesturedata.robots import KNOWN_ROBOTS
from gesturedata.types import F64, I32, JointTrajectory
from gesturedata.util.files import sha256_path

__all__ = ["PER", "ExportSource", "Piece", "SourceRecording", "load_source", "pieces"]


PER: tuple[str, ...] = ("sequence", "recording")
"""What one animation (qianim file, NAOqi motion) holds: a unit sequence or a whole recording."""


@dataclass(frozen=True, eq=False)
class SourceRecording:
    """One recording of the source.

    Attributes
    ----------
    name
        Recording name (the dataset's, or the trajectory file's stem).
    times_s
        (T,) float64 seconds from the recording start, strictly increasing.
    q
        (T, J) float64 joint values: radians, hands 0 (closed) … 1 (open).
    segments
        (T,) int32 segment id per frame (a new id after each gap).
    start_ns
        Absolute time of ``times_s == 0``, ns since the Unix epoch (0 when unknown).
    """

    name: str
    times_s: F64
    q: F64
    segments: I32
    start_ns: int


@dataclass(frozen=True, eq=False)
class ExportSource:
    """A checked export source.

    Attributes
    ----------
    path
        The dataset folder or trajectory file, as given.
    kind
        ``"dataset"`` or ``"trajectory"``.
    sha256
        Content hash of ``path`` (a folder: the digest of its files' names and digests).
    robot
        Robot the joint values are for (one of :data:`gesturedata.robots.KNOWN_ROBOTS`).
    joints
        J joint names (NAOqi naming), in column order.
    rate_hz
        Frame rate of the data, Hz (a dataset's manifest rate; a trajectory's median step).
    recordings
        The recordings, in source order.
    """

    path: Path
    kind: str
    sha256: str
    robot: str
    joints: tuple[str, ...]
    rate_hz: float
    recordings: tuple[SourceRecording, ...]

    def metadata(self) -> dict[str, object]:
        """``{"path", "kind", "sha256"}`` of the source, for an export's metadata."""
        return {"path": str(self.path), "kind": self.kind, "sha256": self.sha256}


@dataclass(frozen=True, eq=False)
class Piece:
    """What one animation or trajectory message holds: a unit sequence or a recording.

    Attributes
    ----------
    name
        A file-safe name, unique within the export: ``RECORDING_SEG`` (segment number, three
        digits) for a sequence, ``RECORDING`` for a recording.
    recording
        Recording name.
    segment
        Segment id, or -1 for a whole recording.
    times_s
        (T,) float64 seconds from the recording start.
    q
        (T, J) float64 joint values, radians (hands 0 … 1).
    segments
        (T,) int32 segment ids (one value for a sequence).
    """

    name: str
    recording: str
    segment: int
    times_s: F64
    q: F64
    segments: I32


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name).strip("._") or "recording"


def pieces(source: ExportSource, per: str) -> list[Piece]:
    """The source cut into unit sequences (``per="sequence"``) or whole recordings.

    Parameters
    ----------
    source
        The checked source.
    per
        One of :data:`PER`.

    Returns
    -------
    list of Piece
        In source order (recording, then segment); names unique.
    """
    if per not in PER:
        raise DatasetError(
            f"per must be one of {', '.join(PER)}, not {per!r}", field="per", value=per
        )
    out: list[Piece] = []
    used: set[str] = set()
    for rec in source.recordings:
        if per == "recording":
            parts = [(-1, np.ones(rec.times_s.shape[0], dtype=bool))]
        else:
            parts = [(int(s), rec.segments == s) for s in dict.fromkeys(rec.segments.tolist())]
        for seg, rows in parts:
            base = _safe(rec.name) if seg < 0 else f"{_safe(rec.name)}_{seg:03d}"
            name, k = base, 1
            while name in used:
                k += 1
                name = f"{base}-{k}"
            used.add(name)
            out.append(
                Piece(name, rec.name, seg, rec.times_s[rows], rec.q[rows], rec.segments[rows])
            )
    return out


def _check_robot(path: Path, found: str, robot: str | None) -> str:
    if robot is not None and robot.lower() not in KNOWN_ROBOTS:
        raise DatasetError(
            f"unknown robot {robot!r}; known robots: {', '.join(KNOWN_ROBOTS)}",
            field="robot",
            value=robot,
        )
    found = found.lower()
    if robot is None:
        if found not in KNOWN_ROBOTS:
            raise DatasetError(
                f"{path} does not say which robot it is for (robot {found!r}); pass --robot "
                f"({' or '.join(KNOWN_ROBOTS)})",
                path=path,
                field="robot",
                value=found,
            )
        return found
    robot = robot.lower()
    if found in KNOWN_ROBOTS and found != robot:
        raise DatasetError(
            f"{path} holds joint values of robot {found!r}, not {robot!r}: the export target's "
            f"joint limits and motion differ; retarget the recordings onto {robot} "
            f"(gesturedata convert --robot {robot}) or leave --robot out to export for {found}",
            path=path,
            field="robot",
            value=robot,
        )
    return robot


def _check_values(path: Path, rec: SourceRecording, joints: tuple[str, ...]) -> None:
    if rec.times_s.shape[0] == 0:
        raise DatasetError(f"{path}: recording {rec.name!r} has no frames", path=path)
    bad = ~np.isfinite(rec.q)
    if bad.any():
        t, j = np.argwhere(bad)[0]
        raise DatasetError(
            f"{path}: recording {rec.name!r} has a non-finite {joints[j]} at "
            f"{rec.times_s[t]:.3f} s ({int(bad.sum())} such values); a robot cannot play them — "
            "convert or generate the data again",
            path=path,
            field=joints[j],
            value=float(rec.q[t, j]),
        )
    if np.any(np.diff(rec.times_s) <= 0) or not np.all(np.isfinite(rec.times_s)):
        raise DatasetError(
            f"{path}: recording {rec.name!r} has times that do not increase strictly",
            path=path,
            field="time_s",
        )


def _from_dataset(ds: Dataset) -> tuple[list[SourceRecording], float]:
    recs = []
    for name in ds.recording_names():
        t = ds.trajectory(name)
        recs.append(SourceRecording(name, t.times, t.q, t.segment_ids(), int(t.start_ns)))
    return recs, ds.rate_hz


def _from_trajectory(path: Path, traj: JointTrajectory) -> tuple[list[SourceRecording], float]:
    rate = traj.sample_rate_hz or traj.rate_hz()
    if not np.isfinite(rate) or rate <= 0:
        raise DatasetError(
            f"{path} has no two consecutive frames, so no frame rate; export a longer trajectory",
            path=path,
            field="time_s",
        )
    rec = SourceRecording(path.stem, traj.times, traj.q, traj.segment_ids(), int(traj.start_ns))
    return [rec], float(rate)


def load_source(source: str | Path | Dataset, *, robot: str | None = None) -> ExportSource:
    """Read and check what a robot export writes.

    Parameters
    ----------
    source
        A dataset folder (``gesturedata convert`` or ``generate``), a :class:`Dataset` read
        already, or a trajectory parquet file (``gesturedata retarget``).
    robot
        The export target; None takes the data's robot.

    Returns
    -------
    ExportSource
        Recordings with finite values and strictly increasing times.

    Raises
    ------
    DatasetError
        Not a dataset or trajectory, another robot's data than ``robot``, no frames,
        non-finite values.
    """
    if isinstance(source, Dataset):
        path, ds = source.path, source
        recs, rate = _from_dataset(ds)
        kind, found, joints = "dataset", str(ds.manifest["robot"]), ds.joints
    else:
        path = Path(source)
        if path.is_dir():
            ds = read_dataset(path)
            recs, rate = _from_dataset(ds)
            kind, found, joints = "dataset", str(ds.manifest["robot"]), ds.joints
        elif path.is_file() and path.suffix.lower() == ".parquet":
            traj = read_trajectory(path)
            recs, rate = _from_trajectory(path, traj)
            kind, found, joints = "trajectory", traj.robot, traj.joints
        else:
            raise DatasetError(
                f"{path} is neither a dataset folder nor a trajectory .parquet file; export a "
                "folder written by `gesturedata convert`/`generate` or a file written by "
                "`gesturedata retarget -o FILE.parquet`",
                path=path,
            )
    target = _check_robot(path, found, robot)
    if not recs:
        raise DatasetError(f"{path} holds no recordings", path=path)
    for rec in recs:
        _check_values(path, rec, tuple(joints))
    return ExportSource(
        path=path,
        kind=kind,
        sha256=sha256_path(path),
        robot=target,
        joints=tuple(joints),
        rate_hz=float(rate),
        recordings=tuple(recs),
    )
