"""Kinematic tables of Pepper and NAO, written out as facts (SI units: metres, radians, rad/s).

Each joint: its parent and child link, the fixed origin of the child frame in the parent frame
(``xyz`` m, ``rpy`` rad, URDF convention ``R = Rz(yaw) Ry(pitch) Rx(roll)``), the rotation axis in
the child frame, position limits and the maximum velocity. The values agree with the public
Aldebaran/SoftBank robot descriptions (ros-naoqi ``pepper_description`` 1.0 and ``nao_description``
V5.0); ``tests/robots/test_urdf.py`` checks every number against ``../shared/robots/*.urdf``. Hands
are 0 (closed) … 1 (open), not angles; their "origin" places the gripper frame.

Points (``POINTS``) name a link and an offset in it: the elbow is the ElbowYaw joint origin, the
wrist the WristYaw origin, the hand the gripper frame origin (the LHand/RHand joint origin of the
URDF: 0.025 m past Pepper's wrist), the head the forehead camera (``CameraTop_frame``).
"""

from __future__ import annotations

from typing import NamedTuple

X = (1.0, 0.0, 0.0)
Y = (0.0, 1.0, 0.0)
Z = (0.0, 0.0, 1.0)
_NO_RPY = (0.0, 0.0, 0.0)


class JointSpec(NamedTuple):
    """One revolute joint (or hand actuator) of a robot table."""

    name: str
    parent: str
    child: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float
    upper: float
    velocity: float


class CoupledLimit(NamedTuple):
    """Range of ``joint`` as a piecewise-linear function of ``depends_on`` (radians).

    ``breakpoints`` are values of ``depends_on``; ``lower``/``upper`` the range of ``joint`` there.
    Outside the breakpoints the end values hold.
    """

    joint: str
    depends_on: str
    breakpoints: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]


def _deg(values: tuple[float, ...]) -> tuple[float, ...]:
    from math import radians

    return tuple(radians(v) for v in values)


# ---------------------------------------------------------------------------------------- Pepper
PEPPER_JOINTS: tuple[JointSpec, ...] = (
    JointSpec("HeadYaw", "torso", "Neck", (-0.038, 0.0, 0.1699), _NO_RPY, Z,
              -2.08567, 2.08567, 7.33998),
    JointSpec("HeadPitch", "Neck", "Head", (0.0, 0.0, 0.0), _NO_RPY, Y,
              -0.706858, 0.637045, 9.22756),
    JointSpec("HipRoll", "torso", "Hip", (2e-05, 0.0, -0.139), _NO_RPY, X,
              -0.514872, 0.514872, 2.27032),
    JointSpec("HipPitch", "Hip", "Pelvis", (0.0, 0.0, -0.079), _NO_RPY, Y,
              -1.03847, 1.03847, 2.93276),
    JointSpec("KneePitch", "Pelvis", "Tibia", (0.0, 0.0, -0.268), _NO_RPY, Y,
              -0.514872, 0.514872, 2.93276),
    JointSpec("LShoulderPitch", "torso", "LShoulder", (-0.057, 0.14974, 0.08682), _NO_RPY, Y,
              -2.08567, 2.08567, 7.33998),
    JointSpec("LShoulderRoll", "LShoulder", "LBicep", (0.0, 0.0, 0.0), _NO_RPY, Z,
              0.00872665, 1.56207, 9.22756),
    JointSpec("LElbowYaw", "LBicep", "LElbow", (0.1812, 0.015, 0.00013), (0.0, -0.157079, 0.0), X,
              -2.08567, 2.08567, 7.33998),
    JointSpec("LElbowRoll", "LElbow", "LForeArm", (0.0, 0.0, 0.0), _NO_RPY, Z,
              -1.56207, -0.00872665, 9.22756),
    JointSpec("LWristYaw", "LForeArm", "l_wrist", (0.15, 0.0, 0.0), _NO_RPY, X,
              -1.82387, 1.82387, 17.3835),
    JointSpec("LHand", "l_wrist", "l_gripper", (0.025, 0.0, 0.0), _NO_RPY, X,
              0.02, 0.98, 12.56),
    JointSpec("RShoulderPitch", "torso", "RShoulder", (-0.057, -0.14974, 0.08682), _NO_RPY, Y,
              -2.08567, 2.08567, 7.33998),
    JointSpec("RShoulderRoll", "RShoulder", "RBicep", (0.0, 0.0, 0.0), _NO_RPY, Z,
              -1.56207, -0.00872665, 9.22756),
    JointSpec("RElbowYaw", "RBicep", "RElbow", (0.1812, -0.015, 0.00013), (0.0, -0.157079, 0.0), X,
              -2.08567, 2.08567, 7.33998),
    JointSpec("RElbowRoll", "RElbow", "RForeArm", (0.0, 0.0, 0.0), _NO_RPY, Z,
              0.00872665, 1.56207, 9.22756),
    JointSpec("RWristYaw", "RForeArm", "r_wrist", (0.15, 0.0, 0.0), _NO_RPY, X,
              -1.82387, 1.82387, 17.3835),
    JointSpec("RHand", "r_wrist", "r_gripper", (0.025, 0.0, 0.0), _NO_RPY, X,
              0.02, 0.98, 12.56),
)  # fmt: skip

PEPPER_HEAD_CAMERA = (0.08601, 0.0, 0.16284)
"""CameraTop_frame origin in the Head link (m)."""

# Pepper "Joints" documentation: HeadPitch range at |HeadYaw| (deg); ElbowRoll range at ElbowYaw.
PEPPER_COUPLED: tuple[CoupledLimit, ...] = (
    CoupledLimit(
        "HeadPitch",
        "HeadYaw",
        _deg((-119.5, -91.4, -61.6, -33.3, 33.3, 61.6, 91.4, 119.5)),
        _deg((-35.0, -35.1, -35.2, -40.5, -40.5, -35.2, -35.1, -35.0)),
        _deg((13.5, 13.5, 20.9, 25.5, 25.5, 20.9, 13.5, 13.5)),
    ),
    CoupledLimit(
        "LElbowRoll",
        "LElbowYaw",
        _deg((-119.5, -60.0, 0.0, 99.5, 119.5)),
        _deg((-78.0, -78.0, -89.5, -89.5, -83.0)),
        _deg((-0.5, -0.5, -0.5, -0.5, -0.5)),
    ),
    CoupledLimit(
        "RElbowRoll",
        "RElbowYaw",
        _deg((-119.5, -99.5, 0.0, 60.0, 119.5)),
        _deg((0.5, 0.5, 0.5, 0.5, 0.5)),
        _deg((83.0, 89.5, 89.5, 78.0, 78.0)),
    ),
)

# ------------------------------------------------------------------------------------------- NAO
NAO_JOINTS: tuple[JointSpec, ...] = (
    JointSpec("HeadYaw", "torso", "Neck", (0.0, 0.0, 0.1265), _NO_RPY, Z,
              -2.08567, 2.08567, 8.26797),
    JointSpec("HeadPitch", "Neck", "Head", (0.0, 0.0, 0.0), _NO_RPY, Y,
              -0.671952, 0.514872, 7.19407),
    JointSpec("LHipYawPitch", "torso", "LPelvis", (0.0, 0.05, -0.085), _NO_RPY,
              (0.0, 0.707106, -0.707106), -1.14529, 0.740718, 4.16174),
    JointSpec("LHipRoll", "LPelvis", "LHip", (0.0, 0.0, 0.0), _NO_RPY, X,
              -0.379435, 0.79046, 4.16174),
    JointSpec("LHipPitch", "LHip", "LThigh", (0.0, 0.0, 0.0), _NO_RPY, Y,
              -1.53589, 0.48398, 6.40239),
    JointSpec("LKneePitch", "LThigh", "LTibia", (0.0, 0.0, -0.1), _NO_RPY, Y,
              -0.0923279, 2.11255, 6.40239),
    JointSpec("LAnklePitch", "LTibia", "LAnklePitch", (0.0, 0.0, -0.1029), _NO_RPY, Y,
              -1.18944, 0.922581, 6.40239),
    JointSpec("LAnkleRoll", "LAnklePitch", "l_ankle", (0.0, 0.0, 0.0), _NO_RPY, X,
              -0.397761, 0.768992, 4.16174),
    # RHipYawPitch mimics LHipYawPitch on the real robot (one motor); kept as its own column.
    JointSpec("RHipYawPitch", "torso", "RPelvis", (0.0, -0.05, -0.085), _NO_RPY,
              (0.0, 0.707106, 0.707106), -1.14529, 0.740718, 4.16174),
    JointSpec("RHipRoll", "RPelvis", "RHip", (0.0, 0.0, 0.0), _NO_RPY, X,
              -0.79046, 0.379435, 4.16174),
    JointSpec("RHipPitch", "RHip", "RThigh", (0.0, 0.0, 0.0), _NO_RPY, Y,
              -1.53589, 0.48398, 6.40239),
    JointSpec("RKneePitch", "RThigh", "RTibia", (0.0, 0.0, -0.1), _NO_RPY, Y,
              -0.0923279, 2.11255, 6.40239),
    JointSpec("RAnklePitch", "RTibia", "RAnklePitch", (0.0, 0.0, -0.1029), _NO_RPY, Y,
              -1.1863, 0.932006, 6.40239),
    JointSpec("RAnkleRoll", "RAnklePitch", "r_ankle", (0.0, 0.0, 0.0), _NO_RPY, X,
              -0.768992, 0.397761, 4.16174),
    JointSpec("LShoulderPitch", "torso", "LShoulder", (0.0, 0.098, 0.1), _NO_RPY, Y,
              -2.08567, 2.08567, 8.26797),
    JointSpec("LShoulderRoll", "LShoulder", "LBicep", (0.0, 0.0, 0.0), _NO_RPY, Z,
              -0.314159, 1.32645, 7.19407),
    JointSpec("LElbowYaw", "LBicep", "LElbow", (0.105, 0.015, 0.0), _NO_RPY, X,
              -2.08567, 2.08567, 8.26797),
    JointSpec("LElbowRoll", "LElbow", "LForeArm", (0.0, 0.0, 0.0), _NO_RPY, Z,
              -1.54462, -0.0349066, 7.19407),
    JointSpec("LWristYaw", "LForeArm", "l_wrist", (0.05595, 0.0, 0.0), _NO_RPY, X,
              -1.82387, 1.82387, 24.6229),
    JointSpec("LHand", "l_wrist", "l_gripper", (0.05775, 0.0, -0.01231), _NO_RPY, X,
              0.0, 1.0, 8.33),
    JointSpec("RShoulderPitch", "torso", "RShoulder", (0.0, -0.098, 0.1), _NO_RPY, Y,
              -2.08567, 2.08567, 8.26797),
    JointSpec("RShoulderRoll", "RShoulder", "RBicep", (0.0, 0.0, 0.0), _NO_RPY, Z,
              -1.32645, 0.314159, 7.19407),
    JointSpec("RElbowYaw", "RBicep", "RElbow", (0.105, -0.015, 0.0), _NO_RPY, X,
              -2.08567, 2.08567, 8.26797),
    JointSpec("RElbowRoll", "RElbow", "RForeArm", (0.0, 0.0, 0.0), _NO_RPY, Z,
              0.0349066, 1.54462, 7.19407),
    JointSpec("RWristYaw", "RForeArm", "r_wrist", (0.05595, 0.0, 0.0), _NO_RPY, X,
              -1.82387, 1.82387, 24.6229),
    JointSpec("RHand", "r_wrist", "r_gripper", (0.05775, 0.0, -0.01213), _NO_RPY, X,
              0.0, 1.0, 8.33),
)  # fmt: skip

NAO_HEAD_CAMERA = (0.05871, 0.0, 0.06364)
"""CameraTop_frame origin in the Head link (m)."""


def points_table(
    head_camera: tuple[float, float, float],
) -> dict[str, tuple[str, tuple[float, ...]]]:
    """Effector points of the arm and head chains: name → (link, offset in that link, m)."""
    zero = (0.0, 0.0, 0.0)
    return {
        "LShoulder": ("LShoulder", zero),
        "LElbow": ("LElbow", zero),
        "LWrist": ("l_wrist", zero),
        "LHand": ("l_gripper", zero),
        "RShoulder": ("RShoulder", zero),
        "RElbow": ("RElbow", zero),
        "RWrist": ("r_wrist", zero),
        "RHand": ("r_gripper", zero),
        "Head": ("Head", head_camera),
    }
