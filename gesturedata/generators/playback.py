"""Playback of units of movement as continuous robot motion: the one function every unit-based
system goes through (generators, the shuffled-units control row, the random baseline).

The seed plays units of movement one after the other: the length of the speech decides how many
units are needed, and their execution in sequence is the whole movement. Here the N units (L poses
each) become one trajectory at the dataset's frame rate, with the robot's position limits (coupled
ones included) and velocity limits applied together
(:meth:`~gesturedata.robots.RobotModel.enforce_limits`; the clip mask is kept).

``transition`` says what happens between the last pose of one unit and the first pose of the next:

``"none"``
    Back to back (the seed): the step between units is one frame, whatever its size; the velocity
    limits then cut it down and the error carries into the next unit.
``"minjerk"``
    A robot controller interpolating between consecutive commands (what NAOqi's
    ``angleInterpolation`` does between key frames): the step is spread over ``m`` frames with the
    minimum-jerk profile ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` (Flash & Hogan 1985), ``m`` the fewest
    frames whose peak speed ``1.875 |Δq_j| / (m / rate)`` stays within every joint's velocity
    limit. ``m = 1`` (a step already within the limits) inserts nothing.

The report and ``evaluate`` use ``"minjerk"`` by default: a real robot cannot execute a
one-frame jump, so back-to-back playback measures the playback, not the generator (3 of every 4
third differences of a 4-pose stream cross a boundary). ``"none"`` stays available to reproduce
the seed.

References
----------
Zabala U. et al. "Modeling and evaluating beat gestures for social robots", section 4.
Flash T., Hogan N. "The coordination of arm movements", J. Neurosci. 5(7), 1985 (minimum jerk).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Final, Literal

import numpy as np
import numpy.typing as npt

from gesturedata.errors import ModelError
from gesturedata.types import JointTrajectory, Provenance

__all__ = ["TRANSITIONS", "PlayedUnits", "play_units_smoothly", "units_to_trajectory"]

Transition = Literal["none", "minjerk"]
TRANSITIONS: Final = ("none", "minjerk")
#: Peak speed of a minimum-jerk move over its average speed (15/8).
_MINJERK_PEAK: Final = 1.875


@dataclass(frozen=True)
class PlayedUnits:
    """Units played back, with which frame came from which unit.

    Attributes
    ----------
    trajectory
        The played motion (one segment, within the robot's limits).
    unit_of_frame
        (T,) int64: index of the unit each frame belongs to, ``-1`` for transition frames.
    transition
        The transition used.
    """

    trajectory: JointTrajectory
    unit_of_frame: npt.NDArray[np.int64]
    transition: str


def _check_units(
    units: npt.ArrayLike, rate_hz: float, joints: tuple[str, ...]
) -> npt.NDArray[np.float64]:
    arr = np.asarray(units, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[2] != len(joints):
        raise ModelError(
            f"generated units must have shape (N, L, {len(joints)}) for joints {list(joints)}; "
            f"got {arr.shape}",
            field="units",
            value=arr.shape,
        )
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.all(np.isfinite(arr), axis=(1, 2))))
        raise ModelError(
            f"{bad} of {arr.shape[0]} generated units hold NaN or infinite values; the model is "
            "broken (train it again, e.g. with a lower learning rate)",
            field="units",
            value=bad,
        )
    if not (np.isfinite(rate_hz) and rate_hz > 0):
        raise ModelError(
            f"playback rate must be a positive number of frames per second, got {rate_hz!r}",
            field="rate_hz",
            value=rate_hz,
        )
    return arr


def _minjerk_frames(
    arr: npt.NDArray[np.float64], rate_hz: float, vmax: npt.NDArray[np.float64]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Frames (T, J) of units joined by minimum-jerk transitions, and the unit of each frame."""
    n, length, n_j = arr.shape
    if n < 2:
        return arr.reshape(n * length, n_j), np.repeat(np.arange(n, dtype=np.int64), length)
    start, end = arr[:-1, -1, :], arr[1:, 0, :]  # (N-1, J) each boundary: last pose → first pose
    need = _MINJERK_PEAK * np.abs(end - start) / vmax[None, :] * rate_hz  # frames per boundary
    m = np.maximum(1, np.ceil(np.max(need, axis=1) - 1e-9)).astype(np.int64)  # (N-1,)
    inserted = m - 1
    # frame layout: unit 0, blend 0, unit 1, blend 1, ...; built without a loop over frames
    seg_len = np.empty(2 * n - 1, dtype=np.int64)
    seg_len[0::2], seg_len[1::2] = length, inserted
    total = int(seg_len.sum())
    owner = np.repeat(np.arange(2 * n - 1), seg_len)  # piece index per frame
    offset = np.arange(total) - np.repeat(np.cumsum(seg_len) - seg_len, seg_len)
    is_unit = owner % 2 == 0
    q = np.empty((total, n_j))
    u = owner[is_unit] // 2
    q[is_unit] = arr[u, offset[is_unit]]
    b = owner[~is_unit] // 2
    tau = (offset[~is_unit] + 1) / m[b]
    s = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    q[~is_unit] = start[b] + s[:, None] * (end[b] - start[b])
    unit_of_frame = np.where(is_unit, owner // 2, -1).astype(np.int64)
    return q, unit_of_frame


def play_units_smoothly(
    units: npt.ArrayLike,
    *,
    rate_hz: float,
    joints: tuple[str, ...],
    robot: str,
    transition: str = "minjerk",
    provenance: Provenance | None = None,
    velocity_limits: bool = True,
) -> PlayedUnits:
    """Play units one after another with the given ``transition``, within the robot's limits.

    Parameters
    ----------
    units
        (N, L, J) joint values (radians; hands 0..1), in ``joints`` order.
    rate_hz
        Frame rate of the poses, Hz (the training dataset's rate).
    joints
        J joint names.
    robot
        Robot name for :func:`gesturedata.robots.get_robot` (position and velocity limits).
    transition
        ``"none"`` or ``"minjerk"`` (module docstring).
    provenance
        Provenance to extend (the playback step is appended).
    velocity_limits
        Also limit the speed (what a robot plays). False clips positions only: the frames then
        cut back into exactly the units (within the position limits), as a generated dataset
        stores its samples for the one playback that scores and shows them.

    Returns
    -------
    PlayedUnits
        The trajectory (frames at ``k / rate_hz`` s, one segment; ``clipped`` True where a
        position or velocity limit changed a value) and the unit of every frame.
    """
    from gesturedata.robots import get_robot

    if transition not in TRANSITIONS:
        raise ModelError(
            f"transition={transition!r} is unknown; use one of {', '.join(TRANSITIONS)}",
            field="transition",
            value=transition,
        )
    arr = _check_units(units, rate_hz, joints)
    n, length, n_j = arr.shape
    model = get_robot(robot)
    if transition == "none":
        q = arr.reshape(n * length, n_j)
        unit_of_frame = np.repeat(np.arange(n, dtype=np.int64), length)
    else:
        _, _, vmax = model.limits(joints)
        q, unit_of_frame = _minjerk_frames(arr, float(rate_hz), vmax)
    times = np.arange(q.shape[0], dtype=np.float64) / float(rate_hz)
    if velocity_limits:
        limited, clipped = model.enforce_limits(q, times, joints)
    else:
        limited, clipped = model.clip(q, joints)
    prov = (provenance or Provenance()).with_step(
        "playback",
        units=n,
        unit_length=length,
        rate_hz=float(rate_hz),
        transition=transition,
        transition_frames=int(np.count_nonzero(unit_of_frame < 0)),
        limits="position+coupled+velocity" if velocity_limits else "position+coupled",
        clipped_values=int(np.count_nonzero(clipped)),
    )
    traj = JointTrajectory(
        times=times,
        q=np.asarray(limited, dtype=np.float64),
        joints=tuple(joints),
        robot=robot,
        segments=np.zeros(q.shape[0], dtype=np.int32),
        clipped=np.asarray(clipped, dtype=bool),
        provenance=prov,
    )
    return PlayedUnits(traj, unit_of_frame, transition)


def units_to_trajectory(
    units: npt.ArrayLike,
    *,
    rate_hz: float,
    joints: tuple[str, ...],
    robot: str,
    provenance: Provenance | None = None,
    transition: str = "none",
    velocity_limits: bool = True,
) -> JointTrajectory:
    """Concatenate units one after another and play them at ``rate_hz`` within the robot's limits.

    :func:`play_units_smoothly` without the unit of each frame. ``transition="none"`` (the
    default here) plays them back to back; with ``velocity_limits=False`` as well the frames cut
    back into exactly the units (clipped to the position limits): how ``generate`` stores samples.

    Returns
    -------
    JointTrajectory
        Frames at times ``k / rate_hz`` s, one segment; ``clipped`` (T, J) is True where a
        position limit or a velocity limit changed the value.
    """
    played = play_units_smoothly(
        units,
        rate_hz=rate_hz,
        joints=joints,
        robot=robot,
        transition=transition,
        provenance=provenance,
        velocity_limits=velocity_limits,
    )
    return replace(played.trajectory)
