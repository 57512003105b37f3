"""Joint-angle time series for the audit: one panel per joint group, with limits, clipping
markers and unit boundaries, logged columnar.

Entity layout under ``{prefix}/joints/{group}``: ``{joint}`` (Scalars, every frame; radians,
hands 0..1), ``limits/{joint}_lower`` and ``limits/{joint}_upper`` (Scalars at the first and last
frame, drawn as lines), ``clipped/{joint}`` (SeriesPoints at the frames where retargeting clipped
the joint), ``unit_start`` (SeriesPoints at the first frame of each unit of movement, at the
group's lowest limit).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
import rerun as rr

from gesturedata.audit.skeleton import time_columns
from gesturedata.types import F64, JointTrajectory

__all__ = ["GROUP_TITLES", "joint_groups", "log_joint_series"]

GROUP_TITLES = {
    "head": "Head",
    "left_arm": "Left arm",
    "right_arm": "Right arm",
    "hands": "Hands",
    "legs": "Hip and legs",
}

_PALETTE = np.array(
    [
        [31, 119, 180],
        [255, 127, 14],
        [44, 160, 44],
        [214, 39, 40],
        [148, 103, 189],
        [140, 86, 75],
        [227, 119, 194],
    ],
    dtype=np.uint8,
)


def joint_groups(joints: Sequence[str]) -> dict[str, list[str]]:
    """Joints by group (``head``, ``left_arm``, ``right_arm``, ``hands``, ``legs``), in the
    trajectory's order; groups without joints are left out."""
    groups: dict[str, list[str]] = {g: [] for g in GROUP_TITLES}
    for j in joints:
        if j.startswith("Head"):
            groups["head"].append(j)
        elif j.endswith("Hand"):
            groups["hands"].append(j)
        elif j.startswith("L"):
            groups["left_arm"].append(j)
        elif j.startswith("R"):
            groups["right_arm"].append(j)
        else:
            groups["legs"].append(j)
    return {g: js for g, js in groups.items() if js}


def log_joint_series(
    rec: rr.RecordingStream,
    prefix: str,
    traj: JointTrajectory,
    *,
    lower: npt.NDArray[np.float64],
    upper: npt.NDArray[np.float64],
    unit_starts: npt.NDArray[np.int64] | None = None,
) -> dict[str, list[str]]:
    """Log every joint of a trajectory as a time series, grouped (see the module docstring).

    Parameters
    ----------
    rec
        Recording stream.
    prefix
        Entity path prefix of this recording.
    traj
        (T, J) trajectory; ``times`` feed the ``time`` timeline, frame indices ``frame``.
    lower, upper
        (J,) joint limits, radians (hands 0..1).
    unit_starts
        Frame indices where units of movement start, or None.

    Returns
    -------
    dict
        The groups logged (group -> joints), for the blueprint.
    """
    frames = np.arange(traj.n_frames, dtype=np.int64)
    idx = time_columns(traj.times, frames)
    ends = np.array([0, max(traj.n_frames - 1, 0)], dtype=np.int64)
    idx_ends = time_columns(traj.times[ends], ends)
    groups = joint_groups(traj.joints)
    for group, joints in groups.items():
        base = f"{prefix}/joints/{group}"
        for k, joint in enumerate(joints):
            j = traj.joints.index(joint)
            color = _PALETTE[k % len(_PALETTE)]
            rr.log(
                f"{base}/{joint}",
                rr.SeriesLines(colors=color, names=joint, widths=1.5),
                static=True,
                recording=rec,
                strict=True,
            )
            rr.send_columns(
                f"{base}/{joint}",
                indexes=idx,
                columns=rr.Scalars.columns(scalars=traj.q[:, j]),
                recording=rec,
                strict=True,
            )
            for side, value in (("lower", lower[j]), ("upper", upper[j])):
                path = f"{base}/limits/{joint}_{side}"
                rr.log(
                    path,
                    rr.SeriesLines(colors=color // 2 + 100, names=f"{joint} {side}", widths=0.75),
                    static=True,
                    recording=rec,
                    strict=True,
                )
                rr.send_columns(
                    path,
                    indexes=idx_ends,
                    columns=rr.Scalars.columns(scalars=np.full(2, value)),
                    recording=rec,
                    strict=True,
                )
            if traj.clipped is not None and traj.clipped[:, j].any():
                at = np.flatnonzero(traj.clipped[:, j])
                style = rr.SeriesPoints(
                    colors=[230, 30, 30],
                    markers="cross",
                    names=f"{joint} clipped",
                    marker_sizes=4.0,
                )
                _marks(rec, f"{base}/clipped/{joint}", style, traj.times[at], at, traj.q[at, j])
        if unit_starts is not None and unit_starts.size:
            floor = float(np.min([lower[traj.joints.index(j)] for j in joints]))
            style = rr.SeriesPoints(
                colors=[120, 120, 120], markers="up", names="unit start", marker_sizes=3.0
            )
            values = np.full(unit_starts.size, floor)
            _marks(rec, f"{base}/unit_start", style, traj.times[unit_starts], unit_starts, values)
    return groups


def _marks(
    rec: rr.RecordingStream,
    path: str,
    style: rr.SeriesPoints,
    times_s: F64,
    frames: npt.ArrayLike,
    values: F64,
) -> None:
    """Markers of ``style`` (logged static at ``path``) with the scalar ``values`` at ``frames``
    (``times_s``)."""
    rr.log(path, style, static=True, recording=rec, strict=True)
    rr.send_columns(
        path,
        indexes=time_columns(times_s, frames),
        columns=rr.Scalars.columns(scalars=values),
        recording=rec,
        strict=True,
    )
