"""The robot's body as capsules and ellipsoids, placed by the robot model's kinematic chain.

Every moving part hangs on a link of :class:`gesturedata.robots.RobotModel`: upper arms from the
shoulder (ShoulderPitch origin) to the elbow (ElbowYaw origin), forearms to the wrist (WristYaw
origin), hands (palm, fingers and thumb, opening with the ``LHand``/``RHand`` value) on the
gripper frame, and the head (skull, eyes) on the ``Head`` link, which turns with HeadYaw and
HeadPitch. The torso, legs and base never move in these videos (the 14 unit joints are arms,
head and hands), so they are built once per clip from the same chain with the leg joints at 0.

Camera (the same for every system of a robot): from the front (on the robot's +X axis),
``CAMERA_ELEVATION_DEG`` = 8° above the horizontal through the aim point, vertical field of view
``CAMERA_VFOV_DEG`` = 30°, at a distance that frames the whole standing robot (Pepper 2.8 m,
NAO 1.35 m, see :data:`FRAMING`). Sizes are approximate (metres), chosen to read as the robot.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from gesturedata.robots import RobotModel
from gesturedata.robots.model import UNIT_JOINTS
from gesturedata.stimuli.raster import Camera, Capsule, Ellipsoid
from gesturedata.types import F64

__all__ = [
    "CAMERA_ELEVATION_DEG",
    "CAMERA_VFOV_DEG",
    "FRAMING",
    "BodyFrames",
    "body_frames",
    "camera_for",
    "static_body",
]


CAMERA_ELEVATION_DEG = 8.0
"""Camera elevation above the horizontal through the aim point, degrees."""
CAMERA_VFOV_DEG = 30.0
"""Vertical field of view, degrees."""

FRAMING: dict[str, tuple[float, float]] = {"pepper": (2.8, -0.2), "nao": (1.35, -0.05)}
"""Robot → (camera distance m, aim height m in ``torso``): the whole robot, floor to head."""

_WHITE = (0.93, 0.93, 0.91)
_GREY = (0.42, 0.43, 0.46)
_DARK = (0.16, 0.17, 0.20)
_EYE = (0.10, 0.35, 0.75)
_ACCENT = {"pepper": (0.80, 0.82, 0.86), "nao": (0.93, 0.55, 0.20)}

# per robot: limb radii (upper arm, forearm, hand) m, head radius m and centre in ``Head`` (m)
_SIZES: dict[str, dict[str, float]] = {
    "pepper": {"upper": 0.045, "fore": 0.037, "hand": 0.030, "finger": 0.013, "head": 0.115,
               "head_z": 0.10, "scale": 1.0},
    "nao": {"upper": 0.028, "fore": 0.024, "hand": 0.020, "finger": 0.008, "head": 0.068,
            "head_z": 0.055, "scale": 0.5},
}  # fmt: skip


def camera_for(robot: str, width_px: int, height_px: int) -> Camera:
    """The fixed camera of ``robot`` (see the module docstring) for an image of this size."""
    dist, aim_z = FRAMING[robot]
    el = np.radians(CAMERA_ELEVATION_DEG)
    eye = (dist * float(np.cos(el)), 0.0, aim_z + dist * float(np.sin(el)))
    return Camera(eye, (0.0, 0.0, aim_z), CAMERA_VFOV_DEG, width_px, height_px)


def _points_model(model: RobotModel) -> RobotModel:
    """``model`` with the effector points the body needs (links of the kinematic chain): the
    model's own arm points (the hands at the gripper frames), the head at its link's origin
    instead of the camera, and the leg links the model has."""
    zero = (0.0, 0.0, 0.0)
    pts = {**model.points, "Head": ("Head", zero)}
    links = {j.child for j in model.table}
    for name in ("Hip", "Tibia", "LThigh", "LTibia", "l_ankle", "RThigh", "RTibia", "r_ankle"):
        if name in links:
            pts[name] = (name, zero)
    return dataclasses.replace(model, points=pts)


@dataclass(frozen=True)
class BodyFrames:
    """The moving parts of a robot for T frames.

    Attributes
    ----------
    capsule_a_m, capsule_b_m
        (T, P, 3) end points of the capsules (arms, fingers), metres in ``torso``.
    capsule_radius_m
        (P,) radii, metres.
    capsule_color
        (P, 3) albedo RGB 0 … 1.
    ellipsoid_center_m
        (T, E, 3) centres (head, eyes, palms), metres in ``torso``.
    ellipsoid_rotation
        (T, E, 3, 3) axes (columns) in ``torso``.
    ellipsoid_radii_m
        (E, 3) semi-axes, metres.
    ellipsoid_color
        (E, 3) albedo RGB 0 … 1.
    """

    capsule_a_m: F64
    capsule_b_m: F64
    capsule_radius_m: F64
    capsule_color: F64
    ellipsoid_center_m: F64
    ellipsoid_rotation: F64
    ellipsoid_radii_m: F64
    ellipsoid_color: F64

    @property
    def n_frames(self) -> int:
        """Number of frames T."""
        return int(self.capsule_a_m.shape[0])

    def frame(self, t: int) -> tuple[Capsule, Ellipsoid]:
        """The primitives of frame ``t``."""
        return (
            Capsule(
                self.capsule_a_m[t], self.capsule_b_m[t], self.capsule_radius_m, self.capsule_color
            ),
            Ellipsoid(
                self.ellipsoid_center_m[t],
                self.ellipsoid_rotation[t],
                self.ellipsoid_radii_m,
                self.ellipsoid_color,
            ),
        )


def body_frames(model: RobotModel, q: F64) -> BodyFrames:
    """Place the moving parts of ``model`` for joint values ``q``.

    Parameters
    ----------
    model
        The robot (Pepper or NAO).
    q
        (T, 14) joint values in :data:`~gesturedata.robots.UNIT_JOINTS` order: radians, hands
        0 (closed) … 1 (open).

    Returns
    -------
    BodyFrames
        Arms, hands and head per frame, in the ``torso`` frame.
    """
    s = _SIZES[model.name]
    poses = _points_model(model).link_poses(np.asarray(q, dtype=np.float64), UNIT_JOINTS)
    n = q.shape[0]
    a_list: list[F64] = []
    b_list: list[F64] = []
    radius: list[float] = []
    color: list[tuple[float, float, float]] = []
    centers: list[F64] = []
    rots: list[F64] = []
    radii: list[tuple[float, float, float]] = []
    ecolor: list[tuple[float, float, float]] = []
    accent = _ACCENT[model.name]
    sc = s["scale"]
    for side, sign in (("L", 1.0), ("R", -1.0)):
        shoulder, elbow = poses[f"{side}Shoulder"][1], poses[f"{side}Elbow"][1]
        wrist = poses[f"{side}Wrist"][1]
        r_grip, grip = poses[f"{side}Hand"]
        a_list += [shoulder, elbow, wrist]
        b_list += [elbow, wrist, grip]
        radius += [s["upper"], s["fore"], s["fore"] * 0.8]
        color += [_WHITE, _WHITE, _WHITE]
        if model.name == "nao":  # NAO's orange shoulder caps
            centers.append(shoulder)
            rots.append(np.broadcast_to(np.eye(3), (n, 3, 3)))
            radii.append((s["upper"] * 1.25,) * 3)
            ecolor.append(accent)
        # the palm on the gripper frame, fingers and thumb spreading with the hand opening
        opening = np.clip(q[:, UNIT_JOINTS.index(f"{side}Hand")], 0.0, 1.0)
        palm = grip + 0.035 * sc * r_grip[:, :, 0]
        centers.append(palm)
        rots.append(r_grip)
        radii.append((0.040 * sc, 0.030 * sc, 0.018 * sc))
        ecolor.append(_GREY)
        spread = 0.15 + 0.75 * opening  # rad
        for finger_dir, length in ((-1.0, 0.075), (1.0, 0.045)):
            tip_local = np.stack(
                [
                    np.cos(spread) * length * sc,
                    np.full(n, 0.012 * sc * sign * finger_dir),
                    finger_dir * np.sin(spread) * length * sc,
                ],
                axis=1,
            )
            base = palm + 0.02 * sc * r_grip[:, :, 0]
            a_list.append(base)
            b_list.append(base + np.einsum("tij,tj->ti", r_grip, tip_local))
            radius.append(s["finger"])
            color.append(_GREY)
    r_head, head = poses["Head"]
    centers.append(head + s["head_z"] * r_head[:, :, 2])
    rots.append(r_head)
    radii.append((s["head"],) * 3)
    ecolor.append(_WHITE)
    for eye_y in (0.042, -0.042):
        local = np.array([s["head"] * 0.86, eye_y * sc * 2.0 if sc < 1 else eye_y, 0.0])
        local[2] = s["head_z"] + 0.012 * sc
        centers.append(head + np.einsum("tij,j->ti", r_head, local))
        rots.append(r_head)
        radii.append((0.017 * sc,) * 3)
        ecolor.append(_EYE)
    return BodyFrames(
        capsule_a_m=np.stack(a_list, axis=1),
        capsule_b_m=np.stack(b_list, axis=1),
        capsule_radius_m=np.array(radius),
        capsule_color=np.array(color),
        ellipsoid_center_m=np.stack(centers, axis=1),
        ellipsoid_rotation=np.stack([np.asarray(r) for r in rots], axis=1),
        ellipsoid_radii_m=np.array(radii),
        ellipsoid_color=np.array(ecolor),
    )


def static_body(model: RobotModel) -> tuple[Capsule, Ellipsoid]:
    """The parts that do not move (torso, neck, legs, base or feet) of ``model``, in ``torso``."""
    pm = _points_model(model)
    q0 = np.zeros((1, len(UNIT_JOINTS)))
    p = {k: v[1][0] for k, v in pm.link_poses(q0, UNIT_JOINTS).items()}
    eye3 = np.eye(3)
    caps_a: list[F64] = []
    caps_b: list[F64] = []
    caps_r: list[float] = []
    caps_c: list[tuple[float, float, float]] = []
    ell: list[tuple[F64, tuple[float, float, float], tuple[float, float, float]]] = []
    neck = p["Head"]
    caps_a.append(neck - np.array([0.0, 0.0, 0.06 if model.name == "pepper" else 0.03]))
    caps_b.append(neck + np.array([0.0, 0.0, 0.01]))
    caps_r.append(0.04 if model.name == "pepper" else 0.022)
    caps_c.append(_GREY)
    if model.name == "pepper":
        ell.append((np.array([-0.03, 0.0, 0.0]), (0.115, 0.15, 0.175), _WHITE))
        ell.append((np.array([0.075, 0.0, -0.005]), (0.012, 0.085, 0.062), _DARK))  # tablet
        hip, tibia = p["Hip"], p["Tibia"]
        caps_a.append(hip)
        caps_b.append(tibia)
        caps_r.append(0.085)
        caps_c.append(_WHITE)
        ell.append((tibia + np.array([0.0, 0.0, -0.17]), (0.22, 0.20, 0.17), _WHITE))  # base
        ell.append((tibia + np.array([0.01, 0.0, -0.31]), (0.235, 0.215, 0.03), _GREY))
    else:
        ell.append((np.array([0.0, 0.0, 0.02]), (0.052, 0.072, 0.085), _WHITE))
        ell.append((np.array([0.048, 0.0, 0.03]), (0.008, 0.03, 0.03), _ACCENT["nao"]))
        for side in ("L", "R"):
            low = side.lower()
            thigh, tibia, ankle = p[f"{side}Thigh"], p[f"{side}Tibia"], p[f"{low}_ankle"]
            caps_a += [thigh, tibia]
            caps_b += [tibia, ankle]
            caps_r += [0.03, 0.027]
            caps_c += [_WHITE, _WHITE]
            ell.append((ankle + np.array([0.02, 0.0, -0.03]), (0.075, 0.042, 0.018), _GREY))
        ell.append((np.array([0.0, 0.0, -0.075]), (0.045, 0.07, 0.03), _GREY))  # hips
    return (
        Capsule(np.array(caps_a), np.array(caps_b), np.array(caps_r), np.array(caps_c)),
        Ellipsoid(
            np.array([c for c, _, _ in ell]),
            np.repeat(eye3[None], len(ell), axis=0),
            np.array([r for _, r, _ in ell]),
            np.array([c for _, _, c in ell]),
        ),
    )
