"""Robot models: kinematic tables, joint limits and forward kinematics of Pepper and NAO.

The tables (:mod:`gesturedata.robots._joint_tables`) are the project's own statement of the joint
origins, axes, position limits, coupled limits and velocity limits; a test checks them against the
public URDF files. :class:`RobotModel` clips joint trajectories to the limits, caps their speeds,
and computes the positions (and orientations) of the shoulders, elbows, wrists, hands and head in
the ``torso`` frame for a whole trajectory at once.

Public names: ``KNOWN_ROBOTS``, ``UNIT_JOINTS``, ``RobotModel``, ``get_robot``.
"""

from __future__ import annotations

from functools import cache

from gesturedata.errors import RetargetError
from gesturedata.robots import _joint_tables
from gesturedata.robots.model import UNIT_JOINTS, RobotModel

__all__ = ["KNOWN_ROBOTS", "UNIT_JOINTS", "RobotModel", "get_robot"]

KNOWN_ROBOTS: tuple[str, ...] = ("pepper", "nao")

_NEUTRAL = {
    # arms hanging with the elbows a little bent, palms inward, head straight, hands half open
    "HeadYaw": 0.0,
    "HeadPitch": 0.0,
    "LShoulderPitch": 1.5,
    "LShoulderRoll": 0.12,
    "LElbowYaw": -1.2,
    "LElbowRoll": -0.4,
    "LWristYaw": 0.0,
    "LHand": 0.5,
    "RShoulderPitch": 1.5,
    "RShoulderRoll": -0.12,
    "RElbowYaw": 1.2,
    "RElbowRoll": 0.4,
    "RWristYaw": 0.0,
    "RHand": 0.5,
}


@cache
def get_robot(name: str) -> RobotModel:
    """The kinematic model of a robot by name.

    Parameters
    ----------
    name
        One of :data:`KNOWN_ROBOTS` (case-insensitive).

    Raises
    ------
    RetargetError
        For an unknown name; the message lists the known robots.
    """
    key = str(name).lower()
    if key == "pepper":
        return RobotModel(
            "pepper",
            _joint_tables.PEPPER_JOINTS,
            _joint_tables.PEPPER_COUPLED,
            _joint_tables.points_table(_joint_tables.PEPPER_HEAD_CAMERA),
            dict(_NEUTRAL),
        )
    if key == "nao":
        return RobotModel(
            "nao",
            _joint_tables.NAO_JOINTS,
            (),
            _joint_tables.points_table(_joint_tables.NAO_HEAD_CAMERA),
            dict(_NEUTRAL),
        )
    raise RetargetError(
        f"unknown robot {name!r}; known robots: {', '.join(KNOWN_ROBOTS)}",
        field="robot",
        value=name,
    )
