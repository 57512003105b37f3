"""Operations on :class:`~gesturedata.types.JointTrajectory` shared by the stages."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt

from gesturedata.errors import GestureDataError
from gesturedata.types import JointTrajectory

__all__ = ["resample_trajectory", "select_joints"]


def resample_trajectory(traj: JointTrajectory, rate_hz: float) -> JointTrajectory:
    """Resample a trajectory onto a uniform time grid, segment by segment.

    Each segment ``[t_first, t_last]`` gets the grid ``t_first + k / rate_hz`` for every ``k`` whose
    time does not pass ``t_last``; joint values are linearly interpolated from the real timestamps
    (no extrapolation). A segment with a single frame keeps that frame. The clip mask, when present,
    takes the value of the nearest original frame.

    Parameters
    ----------
    traj
        Trajectory with strictly increasing ``times`` (s).
    rate_hz
        Output frame rate, Hz (> 0).

    Returns
    -------
    JointTrajectory
        New trajectory with the same joints and segment ids; the step is recorded in provenance.
    """
    if not np.isfinite(rate_hz) or rate_hz <= 0:
        raise GestureDataError(
            f"rate must be a positive number of frames per second, got {rate_hz!r}",
            field="rate",
            value=rate_hz,
        )
    seg = traj.segment_ids()
    times_out: list[npt.NDArray[np.float64]] = []
    q_out: list[npt.NDArray[np.float64]] = []
    seg_out: list[npt.NDArray[np.int32]] = []
    clip_out: list[npt.NDArray[np.bool_]] = []
    boundaries = np.flatnonzero(np.diff(seg) != 0) + 1
    for lo, hi in zip(np.r_[0, boundaries], np.r_[boundaries, traj.n_frames], strict=True):
        t = traj.times[lo:hi]
        n = int(np.floor((t[-1] - t[0]) * rate_hz + 1e-9)) + 1
        grid = t[0] + np.arange(n, dtype=np.float64) / rate_hz
        q = traj.q[lo:hi]
        if hi - lo == 1:
            qi = q.copy()
        else:
            qi = np.empty((n, q.shape[1]), dtype=np.float64)
            for j in range(q.shape[1]):
                qi[:, j] = np.interp(grid, t, q[:, j])
        times_out.append(grid)
        q_out.append(qi)
        seg_out.append(np.full(n, seg[lo], dtype=np.int32))
        if traj.clipped is not None:
            nearest = np.clip(np.searchsorted(t, grid), 0, len(t) - 1)
            left = np.clip(nearest - 1, 0, len(t) - 1)
            pick = np.where(np.abs(t[left] - grid) <= np.abs(t[nearest] - grid), left, nearest)
            clip_out.append(traj.clipped[lo:hi][pick])
    return replace(
        traj,
        times=np.concatenate(times_out) if times_out else np.zeros(0),
        q=np.concatenate(q_out) if q_out else np.zeros((0, len(traj.joints))),
        segments=np.concatenate(seg_out) if seg_out else np.zeros(0, dtype=np.int32),
        clipped=np.concatenate(clip_out) if traj.clipped is not None and clip_out else None,
        provenance=traj.provenance.with_step("resample", rate_hz=float(rate_hz)),
        sample_rate_hz=float(rate_hz),
    )


def select_joints(
    traj: JointTrajectory, joints: tuple[str, ...], *, fill: dict[str, float] | None = None
) -> JointTrajectory:
    """Return the trajectory restricted to (and ordered as) ``joints``.

    Parameters
    ----------
    traj
        Source trajectory.
    joints
        Wanted joint names, in order.
    fill
        Constant values for wanted joints the trajectory lacks (e.g. a Choregraphe animation that
        does not move the head). Without a value, a missing joint is an error naming it.
    """
    fill = fill or {}
    missing = [j for j in joints if j not in traj.joints and j not in fill]
    if missing:
        raise GestureDataError(
            f"trajectory from {traj.provenance.file or 'memory'} lacks joints {missing}; it has "
            f"{list(traj.joints)}",
            path=traj.provenance.file or None,
            field="joints",
            value=missing,
        )
    cols = [
        traj.q[:, traj.joints.index(j)] if j in traj.joints else np.full(traj.n_frames, fill[j])
        for j in joints
    ]
    clipped = None
    if traj.clipped is not None:
        clipped = np.stack(
            [
                traj.clipped[:, traj.joints.index(j)]
                if j in traj.joints
                else np.zeros(traj.n_frames, dtype=bool)
                for j in joints
            ],
            axis=1,
        )
    return replace(
        traj,
        q=np.stack(cols, axis=1).astype(np.float64) if cols else np.zeros((traj.n_frames, 0)),
        joints=tuple(joints),
        clipped=clipped,
    )
