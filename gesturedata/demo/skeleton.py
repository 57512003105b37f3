"""A human skeleton with fingers: forward kinematics from joint angles to BODY_25+HANDS points.

Segment lengths are fractions of the body height (anthropometric tables in the style of Drillis
and Contini, as summarised by Winter, *Biomechanics and Motor Control of Human Movement*). Angles
are given per frame as arrays, so a whole recording is posed in one vectorised call.

Body frame (REP-103): origin on the floor between the feet, x forward (out of the chest), y to the
person's left, z up; metres. Angle channels (radians unless said otherwise; ``s`` is ``l`` or
``r``):

- ``pelvis_yaw`` (+ turns left), ``sway_x_m``/``sway_y_m`` (pelvis shift, metres),
  ``torso_pitch`` (+ leans forward), ``torso_roll`` (+ leans to the right);
- ``head_yaw`` (+ turns left), ``head_pitch`` (+ looks down), ``head_roll``;
- ``s_sh_flex`` (+ raises the arm forward), ``s_sh_abd`` (+ raises it sideways),
  ``s_sh_rot`` (+ internal rotation), ``s_elbow`` (+ flexes), ``s_pron`` (+ turns the palm down),
  ``s_wrist_flex`` (+ bends toward the palm), ``s_close`` (hand closure, 0 open .. 1 fist);
- ``s_hip_flex`` (+ swings the leg forward), ``s_knee`` (+ flexes).

Missing channels are zero.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gesturedata.layouts import BODY_25, HAND_21

F64 = npt.NDArray[np.float64]

__all__ = ["LAYOUT", "N_POINTS", "Proportions", "pose_points", "rot_x", "rot_y", "rot_z"]

LAYOUT = "BODY_25+HANDS"
"""Point order of :func:`pose_points`: BODY_25, the left hand's 21, then the right hand's 21."""
N_POINTS = len(BODY_25) + 2 * len(HAND_21)

_B = {name: i for i, name in enumerate(BODY_25)}
_L_HAND = len(BODY_25)
_R_HAND = len(BODY_25) + len(HAND_21)

# per finger: x offset of the knuckle across the palm (fraction of palm width, thumb side +),
# knuckle depth (fraction of palm length), phalanx lengths (fraction of hand length), fan angle
# (degrees)
_FINGERS = (
    ("Index", 0.36, 1.00, (0.23, 0.14, 0.10), -7.0),
    ("Middle", 0.11, 1.02, (0.25, 0.16, 0.10), -1.5),
    ("Ring", -0.13, 0.98, (0.23, 0.15, 0.10), 4.0),
    ("Pinky", -0.35, 0.90, (0.18, 0.11, 0.09), 10.0),
)
_CURL_DEG = (80.0, 95.0, 60.0)  # MCP, PIP, DIP flexion of a closed fist


@dataclass(frozen=True)
class Proportions:
    """Body dimensions of one person.

    Parameters
    ----------
    height_m
        Standing height, metres; every length scales with it.
    shoulder_scale, arm_scale, hand_scale, hip_scale
        Multipliers on the table's shoulder width, arm segment lengths, hand size and hip width,
        to make people differ beyond their height.
    """

    height_m: float = 1.75
    shoulder_scale: float = 1.0
    arm_scale: float = 1.0
    hand_scale: float = 1.0
    hip_scale: float = 1.0

    @property
    def hip_height_m(self) -> float:
        """Height of the hip joints above the floor."""
        return 0.53 * self.height_m

    @property
    def torso_m(self) -> float:
        """MidHip to Neck."""
        return 0.288 * self.height_m

    @property
    def shoulder_half_m(self) -> float:
        """Neck to each shoulder joint."""
        return 0.112 * self.height_m * self.shoulder_scale

    @property
    def hip_half_m(self) -> float:
        """MidHip to each hip joint."""
        return 0.052 * self.height_m * self.hip_scale

    @property
    def upper_arm_m(self) -> float:
        """Shoulder to elbow."""
        return 0.186 * self.height_m * self.arm_scale

    @property
    def forearm_m(self) -> float:
        """Elbow to wrist."""
        return 0.146 * self.height_m * self.arm_scale

    @property
    def hand_m(self) -> float:
        """Wrist to middle fingertip (open hand)."""
        return 0.108 * self.height_m * self.hand_scale

    @property
    def thigh_m(self) -> float:
        """Hip to knee."""
        return 0.245 * self.height_m

    @property
    def shin_m(self) -> float:
        """Knee to ankle."""
        return 0.246 * self.height_m


def rot_x(a: F64) -> F64:
    """(T, 3, 3) rotations about x by angles ``a`` (T,) in radians."""
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([o, z, z, z, c, -s, z, s, c], axis=-1).reshape(*np.shape(a), 3, 3)


def rot_y(a: F64) -> F64:
    """(T, 3, 3) rotations about y by angles ``a`` (T,) in radians."""
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, z, s, z, o, z, -s, z, c], axis=-1).reshape(*np.shape(a), 3, 3)


def rot_z(a: F64) -> F64:
    """(T, 3, 3) rotations about z by angles ``a`` (T,) in radians."""
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape(*np.shape(a), 3, 3)


def _mm(a: F64, b: F64) -> F64:
    out: F64 = np.einsum("tij,tjk->tik", a, b)
    return out


def _apply(r: F64, v: F64) -> F64:
    """Rotate (T, 3) or constant (3,) vectors by (T, 3, 3) rotations."""
    if v.ndim == 1:
        out: F64 = r @ v
        return out
    out = np.asarray(np.einsum("tij,tj->ti", r, v), dtype=np.float64)
    return out


def _hand_local(p: Proportions, close: F64) -> F64:
    """Hand points of a left hand in its own frame (fingers along -z, thumb +x, palm -y).

    Returns (T, 21, 3), wrist at the origin.
    """
    t = close.shape[0]
    hl = p.hand_m
    palm_len, palm_w = 0.44 * hl, 0.46 * hl
    out = np.zeros((t, 21, 3))
    curl = [np.deg2rad(d) * close for d in _CURL_DEG]
    for f, (_, x_frac, depth_frac, lengths, fan_deg) in enumerate(_FINGERS):
        base = np.array([x_frac * palm_w, 0.0, -depth_frac * palm_len])
        fan = rot_y(np.full(t, np.deg2rad(fan_deg)) * (1.0 - 0.6 * close))
        r = fan
        pos = np.broadcast_to(base, (t, 3)).copy()
        k0 = 5 + 4 * f
        out[:, k0] = pos
        for j, length in enumerate(lengths):
            # each joint curls the finger toward the palm (-y): rotation about x by -angle
            r = _mm(r, rot_x(-curl[j]))
            pos = pos + _apply(r, np.array([0.0, 0.0, -length * hl]))
            out[:, k0 + 1 + j] = pos
    # thumb: from the carpometacarpal joint toward the index side, sweeping across the palm as the
    # hand closes
    open_dir = np.array([0.62, -0.30, -0.72])
    shut_dir = np.array([-0.15, -0.80, -0.58])
    pos = np.broadcast_to(np.array([0.20 * palm_w, -0.05 * hl, -0.16 * hl]), (t, 3)).copy()
    out[:, 1] = pos
    for j, length in enumerate((0.20, 0.16, 0.13)):
        mix = np.clip(close * (0.8 + 0.25 * j), 0.0, 1.0)[:, None]
        d = (1.0 - mix) * open_dir + mix * shut_dir
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        pos = pos + length * hl * d
        out[:, 2 + j] = pos
    return out


def _arm_local(p: Proportions, ch: Mapping[str, F64], s: str, t: int) -> F64:
    """Elbow, then the 21 hand points (wrist first) of the ``s`` arm, written as a LEFT arm in the
    torso frame with the shoulder at the origin. Returns (T, 22, 3)."""

    def g(name: str) -> F64:
        return ch.get(f"{s}_{name}", np.zeros(t))

    r_up = _mm(_mm(rot_y(-g("sh_flex")), rot_x(g("sh_abd"))), rot_z(-g("sh_rot")))
    elbow = _apply(r_up, np.array([0.0, 0.0, -p.upper_arm_m]))
    r_fore = _mm(r_up, rot_y(-g("elbow")))
    wrist = elbow + _apply(r_fore, np.array([0.0, 0.0, -p.forearm_m]))
    r_hand = _mm(_mm(r_fore, rot_z(-g("pron"))), rot_x(-g("wrist_flex")))
    hand = np.einsum("tij,tkj->tki", r_hand, _hand_local(p, np.clip(g("close"), 0.0, 1.0)))
    return np.concatenate([elbow[:, None], wrist[:, None] + hand], axis=1)


def pose_points(p: Proportions, channels: Mapping[str, F64]) -> F64:
    """Pose the skeleton.

    Parameters
    ----------
    p
        The person's proportions.
    channels
        Angle channels (see the module docstring), each (T,) float64; at least one must be given.

    Returns
    -------
    (T, 67, 3) float64 points in the body frame, metres, in :data:`LAYOUT` order.
    """
    t = len(next(iter(channels.values())))

    def g(name: str) -> F64:
        return np.asarray(channels.get(name, np.zeros(t)), dtype=np.float64)

    h = p.height_m
    out = np.zeros((t, N_POINTS, 3))
    mid_hip = np.stack([g("sway_x_m"), g("sway_y_m"), np.full(t, p.hip_height_m)], axis=1)
    r_pelvis = rot_z(g("pelvis_yaw"))
    r_torso = _mm(_mm(r_pelvis, rot_y(g("torso_pitch"))), rot_x(g("torso_roll")))
    neck = mid_hip + _apply(r_torso, np.array([0.0, 0.0, p.torso_m]))
    out[:, _B["MidHip"]] = mid_hip
    out[:, _B["Neck"]] = neck
    # head: nose, eyes and ears on a head that turns about the neck
    r_head = _mm(
        _mm(_mm(r_torso, rot_z(g("head_yaw"))), rot_y(g("head_pitch"))), rot_x(g("head_roll"))
    )
    head_pts = {
        "Nose": (0.055, 0.0, 0.092),
        "REye": (0.046, -0.018, 0.104),
        "LEye": (0.046, 0.018, 0.104),
        "REar": (0.002, -0.041, 0.097),
        "LEar": (0.002, 0.041, 0.097),
    }
    for name, (x, y, z) in head_pts.items():
        out[:, _B[name]] = neck + _apply(r_head, np.array([x, y, z]) * h)
    for s, side, hand0 in (("l", 1.0, _L_HAND), ("r", -1.0, _R_HAND)):
        cap = "L" if s == "l" else "R"
        shoulder = neck + _apply(r_torso, np.array([0.0, side * p.shoulder_half_m, -0.012 * h]))
        arm = _arm_local(p, channels, s, t)
        arm[..., 1] *= side  # a right arm is the mirror image of a left one
        arm_w = shoulder[:, None] + np.einsum("tij,tkj->tki", r_torso, arm)
        out[:, _B[f"{cap}Shoulder"]] = shoulder
        out[:, _B[f"{cap}Elbow"]] = arm_w[:, 0]
        out[:, _B[f"{cap}Wrist"]] = arm_w[:, 1]
        out[:, hand0 : hand0 + 21] = arm_w[:, 1:]
        # leg
        hip = mid_hip + _apply(r_pelvis, np.array([0.0, side * p.hip_half_m, 0.0]))
        r_thigh = _mm(r_pelvis, rot_y(-g(f"{s}_hip_flex")))
        knee = hip + _apply(r_thigh, np.array([0.0, 0.0, -p.thigh_m]))
        r_shin = _mm(r_thigh, rot_y(g(f"{s}_knee")))
        ankle = knee + _apply(r_shin, np.array([0.0, 0.0, -p.shin_m]))
        out[:, _B[f"{cap}Hip"]] = hip
        out[:, _B[f"{cap}Knee"]] = knee
        out[:, _B[f"{cap}Ankle"]] = ankle
        for name, (x, y, z) in {
            "Heel": (-0.035, 0.0, -0.035),
            "BigToe": (0.085, -0.012, -0.038),
            "SmallToe": (0.072, 0.02, -0.038),
        }.items():
            out[:, _B[f"{cap}{name}"]] = ankle + _apply(r_pelvis, np.array([x, side * y, z]) * h)
    return out
