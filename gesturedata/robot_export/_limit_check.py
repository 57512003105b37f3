"""The robot's joint and velocity limits on what an export writes: values beyond a limit are
clipped (positions, the coupled limits included) or slowed (a causal rate limiter at the joint's
maximum speed), counted per joint, and announced in one :class:`GestureDataWarning` — never
silently."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from gesturedata.errors import GestureDataWarning
from gesturedata.robots import get_robot
from gesturedata.types import F64, I32

__all__ = ["LimitCounts", "enforce", "warn_counts"]


@dataclass
class LimitCounts:
    """Values changed by the limits, per joint, over a whole export.

    Attributes
    ----------
    position
        Joint -> values clipped to a position limit (plain or coupled).
    velocity
        Joint -> values moved by the velocity limiter (and not already clipped).
    """

    position: dict[str, int] = field(default_factory=dict)
    velocity: dict[str, int] = field(default_factory=dict)

    @property
    def total(self) -> int:
        """All values changed."""
        return sum(self.position.values()) + sum(self.velocity.values())

    def as_dict(self) -> dict[str, object]:
        """``{"position_clipped", "velocity_limited", "total"}`` for metadata (joints with none
        left out)."""
        return {
            "position_clipped": {j: n for j, n in self.position.items() if n},
            "velocity_limited": {j: n for j, n in self.velocity.items() if n},
            "total": self.total,
        }


def enforce(
    robot: str,
    joints: tuple[str, ...],
    times_s: F64,
    q: F64,
    segments: I32 | None,
    counts: LimitCounts,
) -> F64:
    """Joint values within the robot's position and velocity limits.

    Parameters
    ----------
    robot
        Robot name (:func:`gesturedata.robots.get_robot`).
    joints
        J joint names of the columns; each must be a joint of the robot.
    times_s
        (T,) seconds, strictly increasing.
    q
        (T, J) radians (hands 0 … 1); not modified.
    segments
        (T,) segment ids (no speed limit across a change), or None for one continuous motion.
    counts
        Added to: the values changed, per joint.

    Returns
    -------
    numpy.ndarray
        (T, J) float64 limited copy: positions within the limits, every step between
        consecutive frames of a segment at most the joint's maximum speed times the time step.
    """
    model = get_robot(robot)
    q = np.asarray(q, dtype=np.float64)
    _, pos_mask = model.clip(q, joints)
    out, mask = model.enforce_limits(q, times_s, joints, segments=segments)
    vel_mask = mask & ~pos_mask
    for j, name in enumerate(joints):
        counts.position[name] = counts.position.get(name, 0) + int(pos_mask[:, j].sum())
        counts.velocity[name] = counts.velocity.get(name, 0) + int(vel_mask[:, j].sum())
    return out


def warn_counts(counts: LimitCounts, robot: str, fmt: str, total_values: int) -> None:
    """One :class:`GestureDataWarning` saying how many values the limits changed (none: silent).

    Parameters
    ----------
    counts
        The export's counts.
    robot, fmt
        Robot and export format, for the message.
    total_values
        Joint values written (frames x joints), for the message.
    """
    if counts.total == 0:
        return

    def listing(d: dict[str, int]) -> str:
        items = sorted(((n, j) for j, n in d.items() if n), reverse=True)
        return ", ".join(f"{j} {n}" for n, j in items) or "none"

    warnings.warn(
        f"{counts.total} of {total_values} joint values of the {fmt} export were beyond "
        f"{robot}'s limits and were changed: clipped to a position limit: "
        f"{listing(counts.position)}; slowed to a velocity limit: {listing(counts.velocity)} "
        "(the export holds the limited values; its metadata counts them under 'limits')",
        GestureDataWarning,
        stacklevel=3,
    )
