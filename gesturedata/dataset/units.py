"""Units of movement: short windows of consecutive robot poses, and their playback.

A unit is ``L`` consecutive poses (default 4 at 15 Hz, i.e. 0.27 s of motion) of ``J`` joints
(Pepper: 14). Units are cut inside one segment only: a gap in the recording (a segment boundary of
the trajectory) is never bridged. Windows start every ``stride`` frames from the first frame of a
segment; the frames at the end of a segment that no window covers (the tail) are dropped and
counted.

References
----------
The unit of movement (4 poses x 14 Pepper joints = 56 numbers) is the data representation of the
seed's GMM/GAN gesture generators (``../shared/seeds``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import numpy.typing as npt
import polars as pl

from gesturedata.errors import DatasetError
from gesturedata.types import JointTrajectory, Provenance, UnitSet
from gesturedata.util.trajectory import select_joints

__all__ = ["INDEX_SCHEMA", "cut_units", "empty_units", "play_units", "unit_starts"]

INDEX_SCHEMA: dict[str, pl.DataType] = {
    "unit_id": pl.Int64(),
    "recording": pl.String(),
    "speaker": pl.String(),
    "segment": pl.Int32(),
    "start_s": pl.Float64(),
}
"""Columns of :attr:`UnitSet.index` (one row per unit), in order."""


def _check_window(length: int, stride: int) -> tuple[int, int]:
    for name, value in (("unit length", length), ("stride", stride)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise DatasetError(
                f"{name} must be a whole number of frames >= 1, got {value!r}",
                field=name.replace(" ", "_"),
                value=value,
            )
    return int(length), int(stride)


def unit_starts(
    segments: npt.NDArray[np.int32], *, length: int = 4, stride: int = 4
) -> tuple[npt.NDArray[np.int64], int]:
    """First frame of every unit, and the number of tail frames dropped.

    Parameters
    ----------
    segments
        (T,) segment id per frame; a change of id between consecutive frames is a gap.
    length
        Poses per unit L (frames).
    stride
        Frames between the starts of consecutive units of one segment.

    Returns
    -------
    starts
        (N,) int64 frame indices; unit ``n`` covers frames ``[starts[n], starts[n] + length)``,
        all in one segment.
    dropped
        Frames at the end of a segment that no unit covers (summed over segments; a segment shorter
        than ``length`` is dropped whole).
    """
    length, stride = _check_window(length, stride)
    seg = np.asarray(segments)
    n_frames = int(seg.shape[0])
    if n_frames == 0:
        return np.zeros(0, dtype=np.int64), 0
    bounds = np.flatnonzero(np.diff(seg) != 0) + 1
    lo = np.r_[0, bounds].astype(np.int64)
    hi = np.r_[bounds, n_frames].astype(np.int64)
    size = hi - lo
    count = np.where(size >= length, (size - length) // stride + 1, 0)
    covered = np.where(count > 0, (count - 1) * stride + length, 0)
    dropped = int(np.sum(size - covered))
    # start of unit k of segment s: lo[s] + k * stride, built without a Python loop
    seg_of_unit = np.repeat(np.arange(lo.shape[0]), count)
    first_of_seg = np.cumsum(count) - count
    k = np.arange(int(count.sum()), dtype=np.int64) - np.repeat(first_of_seg, count)
    return lo[seg_of_unit] + k * stride, dropped


def cut_units(
    traj: JointTrajectory,
    *,
    length: int = 4,
    stride: int = 4,
    joints: Sequence[str] | None = None,
    recording: str | None = None,
    speaker: str | None = None,
) -> tuple[UnitSet, int]:
    """Cut a joint trajectory into units of movement that never cross a segment boundary.

    Parameters
    ----------
    traj
        (T, J) joint trajectory at a uniform rate, radians (hands 0..1); see
        :func:`gesturedata.util.trajectory.resample_trajectory`.
    length
        Poses per unit L (frames; 4 at 15 Hz is 0.27 s).
    stride
        Frames between consecutive unit starts (``stride == length``: units tile the segment;
        smaller: they overlap).
    joints
        Joints of the units, in order (default: the trajectory's own).
    recording, speaker
        Labels for the index table (default: the provenance file's stem, and the recording).

    Returns
    -------
    units
        :class:`UnitSet` of (N, L, J') float32 values; its index has one row per unit with
        ``unit_id`` (0..N-1), ``recording``, ``speaker``, ``segment`` and ``start_s`` (s).
    dropped
        Tail frames no unit covers (see :func:`unit_starts`).

    Raises
    ------
    DatasetError
        For a bad length or stride, a missing joint, or non-finite joint values.
    """
    if joints is not None:
        traj = select_joints(traj, tuple(joints))
    finite = np.isfinite(traj.q)
    if not finite.all():
        bad = [traj.joints[j] for j in np.flatnonzero(~finite.all(axis=0))]
        raise DatasetError(
            f"trajectory from {traj.provenance.file or 'memory'} has {int((~finite).sum())} "
            f"non-finite joint values (joints {bad}); fill or drop those frames before cutting "
            "units",
            path=traj.provenance.file or None,
            field="q",
            value=bad,
        )
    starts, dropped = unit_starts(traj.segment_ids(), length=length, stride=stride)
    window = starts[:, None] + np.arange(length)[None, :]
    values = (
        traj.q[window].astype(np.float32)
        if starts.size
        else np.zeros((0, length, len(traj.joints)), dtype=np.float32)
    )
    name = recording if recording is not None else _default_name(traj.provenance)
    index = pl.DataFrame(
        {
            "unit_id": np.arange(starts.shape[0], dtype=np.int64),
            "recording": [name] * starts.shape[0],
            "speaker": [speaker if speaker is not None else name] * starts.shape[0],
            "segment": traj.segment_ids()[starts].astype(np.int32),
            "start_s": traj.times[starts].astype(np.float64),
        },
        schema=INDEX_SCHEMA,
    )
    rate = traj.rate_hz()
    return (
        UnitSet(
            units=np.ascontiguousarray(values),
            joints=tuple(traj.joints),
            robot=traj.robot,
            rate_hz=rate,
            index=index,
        ),
        dropped,
    )


def empty_units(joints: Sequence[str], robot: str, rate_hz: float, length: int) -> UnitSet:
    """A :class:`UnitSet` with no units (N = 0) of the given shape."""
    return UnitSet(
        units=np.zeros((0, length, len(joints)), dtype=np.float32),
        joints=tuple(joints),
        robot=robot,
        rate_hz=float(rate_hz),
        index=pl.DataFrame(schema=INDEX_SCHEMA),
    )


def play_units(
    units: npt.ArrayLike,
    *,
    rate_hz: float,
    joints: Sequence[str],
    robot: str,
    start_s: float = 0.0,
) -> JointTrajectory:
    """Concatenate units one after another as one continuous trajectory (no limits, no
    transitions).

    The raw layout step only: systems are played for evaluation by
    :func:`gesturedata.generators.playback.play_units_smoothly` (the one playback function, with
    the robot's limits and a ``transition`` between units).

    Parameters
    ----------
    units
        (N, L, J) joint values (radians; hands 0..1).
    rate_hz
        Frame rate of the poses, Hz.
    joints
        The J joint names.
    robot
        Robot name.
    start_s
        Time of the first pose, s.

    Returns
    -------
    JointTrajectory
        (N*L, J) float64 values at ``start_s + k / rate_hz``, one segment.
    """
    arr = np.asarray(units, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[2] != len(joints):
        raise DatasetError(
            f"units must have shape (N, L, {len(joints)}) for {len(joints)} joints, got "
            f"{arr.shape}",
            field="units",
            value=arr.shape,
        )
    if not np.isfinite(rate_hz) or rate_hz <= 0:
        raise DatasetError(f"rate must be > 0 Hz, got {rate_hz!r}", field="rate", value=rate_hz)
    n = arr.shape[0] * arr.shape[1]
    return JointTrajectory(
        times=float(start_s) + np.arange(n, dtype=np.float64) / float(rate_hz),
        q=arr.reshape(n, arr.shape[2]).copy(),
        joints=tuple(joints),
        robot=robot,
        segments=np.zeros(n, dtype=np.int32),
        provenance=Provenance().with_step(
            "play_units",
            n_units=int(arr.shape[0]),
            unit_length=int(arr.shape[1]),
            rate_hz=float(rate_hz),
        ),
    )


def _default_name(prov: Provenance) -> str:
    if not prov.file:
        return "recording"
    p = Path(prov.file.rstrip("/"))
    return p.stem if p.suffix else p.name
