"""Playback of generated units as continuous robot motion.

The seed plays units of movement one after the other: the length of the speech decides how many
units are needed, and their execution in sequence is the whole movement. Here the N generated
units (L poses each) become one trajectory of N·L frames at the dataset's frame rate, with the
robot's position limits (coupled ones included) and velocity limits applied together
(:meth:`~gesturedata.robots.RobotModel.enforce_limits`; the clip mask is kept).

References
----------
Zabala U. et al. "Modeling and evaluating beat gestures for social robots", section 4 (seed 000).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt

from gesturedata.errors import ModelError
from gesturedata.types import JointTrajectory, Provenance

__all__ = ["units_to_trajectory"]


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


def units_to_trajectory(
    units: npt.ArrayLike,
    *,
    rate_hz: float,
    joints: tuple[str, ...],
    robot: str,
    provenance: Provenance | None = None,
) -> JointTrajectory:
    """Concatenate units one after another and play them at ``rate_hz`` within the robot's limits.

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
    provenance
        Provenance to extend (the playback step is appended).

    Returns
    -------
    JointTrajectory
        N·L frames at times ``k / rate_hz`` s, one segment; ``clipped`` (N·L, J) is True where a
        position limit or a velocity limit changed the value.
    """
    from gesturedata.dataset import play_units
    from gesturedata.robots import get_robot

    arr = _check_units(units, rate_hz, joints)
    n, length, _ = arr.shape
    played: JointTrajectory = play_units(arr, rate_hz=rate_hz, joints=joints, robot=robot)
    q, clipped = get_robot(robot).enforce_limits(played.q, played.times, joints)
    prov = (provenance or Provenance()).with_step(
        "playback",
        units=n,
        unit_length=length,
        rate_hz=float(rate_hz),
        limits="position+coupled+velocity",
        clipped_values=int(np.count_nonzero(clipped)),
    )
    return replace(
        played,
        q=np.asarray(q, dtype=np.float64),
        clipped=np.asarray(clipped, dtype=bool),
        provenance=prov,
    )
