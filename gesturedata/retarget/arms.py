"""Closed-form arm inverse: shoulder, elbow and wrist points → ShoulderPitch/Roll, ElbowYaw/Roll.

Each arm of Pepper and NAO is ``R_y(SP) · R_z(SR) · [offset d, fixed pitch τ] · R_x(EY) · R_z(ER)``
(``d`` the ElbowYaw origin in the upper-arm frame, ``τ`` its fixed pitch: −0.157079 rad on Pepper,
0 on NAO; the forearm runs along x). Given the upper-arm direction ``u`` and the forearm direction
``f`` in the body frame (X forward, Y left, Z up, the orientation of the robot's ``torso``):

- ``sin(SR + δ) = u_y · |d| / r`` with ``r = |(d_x, d_y)|``, ``δ = atan2(d_y, d_x)`` (Pepper
  ±4.73°, NAO ±8.13°; L +, R −), and ``SP = atan2(−u_z, u_x) − atan2(−d_z, r·cos(SR + δ))``.
  This keeps the small vertical offset ``d_z`` that the textbook two-link inverse drops, so the
  inverse is exact for both robots.
- ``f' = (R_y(SP) R_z(SR) R_y(τ))ᵀ f = (cos ER, sin ER cos EY, sin ER sin EY)``; left:
  ``ER = −acos f'_x, EY = atan2(−f'_z, −f'_y)``; right: ``ER = acos f'_x, EY = atan2(f'_z, f'_y)``.

Branches and continuity: ``SR + δ`` has two solutions (``α`` and ``±π − α``, the second with
``SP`` shifted by π); the one inside the ShoulderRoll limits is taken, and where both are, the one
whose ShoulderPitch is closer to the previous unambiguous frame. Where the upper arm points along
the shoulder axis (ShoulderPitch undefined) or the elbow is straight (ElbowYaw undefined) the
previous defined value is held. ShoulderPitch and ElbowYaw are unwrapped over time (no 2π jumps).

References
----------
docs/retarget.md, "Retargeting" (the closed-form inverse that respects Pepper's geometry; derived
there and checked against the URDF); Zabala et al. (2022), section 3.2.1 (angles between upper-body
link vectors).
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from gesturedata.errors import RetargetError
from gesturedata.retarget._fill import finite_rows, hold_last, norm_rows
from gesturedata.robots import RobotModel
from gesturedata.types import F64

__all__ = ["arm_angles", "arm_geometry"]

Side = Literal["L", "R"]

_EPS = 1e-9


def arm_geometry(robot: RobotModel, side: Side) -> tuple[F64, float]:
    """Elbow offset ``d`` (3,) m in the upper-arm frame and fixed elbow pitch ``τ`` rad."""
    spec = robot.spec(f"{side}ElbowYaw")
    if spec.rpy[0] != 0.0 or spec.rpy[2] != 0.0:
        raise RetargetError(
            f"robot {robot.name!r}: {spec.name} origin has roll/yaw {spec.rpy}; the closed-form "
            "inverse supports a fixed pitch only",
            field=spec.name,
            value=spec.rpy,
        )
    return np.asarray(spec.xyz, dtype=np.float64), float(spec.rpy[1])


def _unit(v: F64) -> tuple[F64, F64]:
    n = norm_rows(v)
    with np.errstate(invalid="ignore", divide="ignore"):
        return v / n[:, None], n


def _continuous(a: F64, lower: float, upper: float) -> F64:
    """Pick, per frame, the 2πk representative of an angle series (rad) without 2π jumps.

    A frame whose wrapped value lies inside ``[lower, upper]`` (a span under 2π, so at most one
    representative does) keeps it; a stretch outside the limits continues the unwrapped series
    from the nearest in-limit frame before it (after it at the start), so that clipping later
    holds the limit it left through instead of jumping to the opposite one.
    """
    if a.shape[0] == 0:
        return a
    wrapped = _wrap(a)
    unwrapped = np.unwrap(wrapped)
    inside = (wrapped >= lower) & (wrapped <= upper)
    k = np.round((wrapped - unwrapped) / (2 * np.pi))
    k = hold_last(k, inside, float(np.round(-np.median(unwrapped) / (2 * np.pi))))
    return unwrapped + 2 * np.pi * k


def _rot_y_inv(a: F64 | float, v: F64) -> F64:
    """``R_y(a)ᵀ v`` for (T,) or scalar angles and (T, 3) vectors."""
    c, s = np.cos(a), np.sin(a)
    return np.stack([c * v[:, 0] - s * v[:, 2], v[:, 1], s * v[:, 0] + c * v[:, 2]], axis=1)


def _rot_z_inv(a: F64, v: F64) -> F64:
    """``R_z(a)ᵀ v`` for (T,) angles and (T, 3) vectors."""
    c, s = np.cos(a), np.sin(a)
    return np.stack([c * v[:, 0] + s * v[:, 1], c * v[:, 1] - s * v[:, 0], v[:, 2]], axis=1)


def _wrap(a: F64) -> F64:
    return (a + np.pi) % (2 * np.pi) - np.pi


def _shoulder(u: F64, robot: RobotModel, side: Side, singular_rad: float) -> tuple[F64, F64]:
    """ShoulderPitch and ShoulderRoll (T,) from unit upper-arm directions ``u`` (T, 3)."""
    d, _ = arm_geometry(robot, side)
    r = float(np.hypot(d[0], d[1]))
    delta = float(np.arctan2(d[1], d[0]))
    s = np.clip(u[:, 1] * np.linalg.norm(d) / r, -1.0, 1.0)
    alpha1 = np.arcsin(s)
    alpha2 = np.where(s >= 0, np.pi, -np.pi) - alpha1
    phi_u = np.arctan2(-u[:, 2], u[:, 0])
    lo, hi, _ = robot.limits((f"{side}ShoulderPitch", f"{side}ShoulderRoll"))
    cands = []
    for alpha in (alpha1, alpha2):
        sr = alpha - delta
        sp = _wrap(phi_u - np.arctan2(-d[2], r * np.cos(alpha)))
        # distance outside the limits (0 inside), ShoulderRoll weighted first
        viol = np.maximum(lo[1] - sr, 0) + np.maximum(sr - hi[1], 0)
        viol_sp = np.maximum(lo[0] - sp, 0) + np.maximum(sp - hi[0], 0)
        cands.append((sp, sr, viol + viol_sp))
    (sp1, sr1, v1), (sp2, sr2, v2) = cands
    both = (v1 == 0) & (v2 == 0)
    pick2 = v2 < v1
    if both.any():
        # ambiguous frames: follow the branch's ShoulderPitch of the previous decided frame
        decided = ~both
        sp_dec = np.where(pick2, sp2, sp1)
        ref = hold_last(sp_dec, decided, float(robot.neutral.get(f"{side}ShoulderPitch", 0.0)))
        closer2 = np.abs(_wrap(sp2 - ref)) < np.abs(_wrap(sp1 - ref))
        pick2 = np.where(both, closer2, pick2)
    sp = np.where(pick2, sp2, sp1)
    sr = np.where(pick2, sr2, sr1)
    # ShoulderPitch is undefined when the upper arm lies along the shoulder (y) axis
    defined = np.hypot(u[:, 0], u[:, 2]) > np.sin(singular_rad)
    sp = hold_last(sp, defined, float(robot.neutral.get(f"{side}ShoulderPitch", 0.0)))
    return sp, sr


def arm_angles(
    shoulder: F64,
    elbow: F64,
    wrist: F64,
    *,
    side: Side,
    robot: RobotModel,
    singular_deg: float = 0.5,
    straight_elbow_deg: float = 1.5,
) -> F64:
    """Joint angles of one arm from body-frame shoulder, elbow and wrist points.

    Parameters
    ----------
    shoulder, elbow, wrist
        (T, 3) points in the body frame (X forward out of the chest, Y to the person's left, Z
        up; metres, though only directions matter). Must be finite: the caller fills missing
        frames (see :func:`gesturedata.retarget.retarget`).
    side
        ``"L"`` or ``"R"``: the robot arm to solve for.
    robot
        Robot model (its ElbowYaw origin gives the elbow offset and tilt; its limits choose the
        branch).
    singular_deg
        Upper arm within this angle (deg) of the shoulder axis: ShoulderPitch is held.
    straight_elbow_deg
        ElbowRoll within this angle (deg) of straight: ElbowYaw is held.

    Returns
    -------
    ndarray
        (T, 4) float64 radians: ShoulderPitch, ShoulderRoll, ElbowYaw, ElbowRoll, not yet clipped
        to the limits (ShoulderPitch and ElbowYaw unwrapped, so they may pass ±π).
    """
    if side not in ("L", "R"):
        raise RetargetError(f"side must be 'L' or 'R', got {side!r}", field="side", value=side)
    shoulder, elbow, wrist = (np.asarray(a, dtype=np.float64) for a in (shoulder, elbow, wrist))
    if not (shoulder.shape == elbow.shape == wrist.shape) or shoulder.ndim != 2:
        raise RetargetError(
            f"shoulder, elbow and wrist must be (T, 3) arrays of equal shape; got "
            f"{shoulder.shape}, {elbow.shape}, {wrist.shape}",
            field="points",
        )
    u, _ = _unit(elbow - shoulder)
    f, _ = _unit(wrist - elbow)
    ok = finite_rows(u) & finite_rows(f)
    if not ok.all():
        raise RetargetError(
            f"{side} arm: non-finite or zero-length upper arm or forearm in "
            f"{int((~ok).sum())} frames; fill or mask "
            "them before calling arm_angles",
            field=f"{side}arm",
        )
    lo, hi, _ = robot.limits((f"{side}ShoulderPitch", f"{side}ElbowYaw"))
    sp, sr = _shoulder(u, robot, side, np.radians(singular_deg))
    sp = _continuous(sp, lo[0], hi[0])
    _, tau = arm_geometry(robot, side)
    fp = _rot_y_inv(tau, _rot_z_inv(sr, _rot_y_inv(sp, f)))  # (R_y(SP) R_z(SR) R_y(τ))ᵀ f
    if side == "L":
        er = -np.arccos(np.clip(fp[:, 0], -1.0, 1.0))
        ey = np.arctan2(-fp[:, 2], -fp[:, 1])
    else:
        er = np.arccos(np.clip(fp[:, 0], -1.0, 1.0))
        ey = np.arctan2(fp[:, 2], fp[:, 1])
    bent = np.abs(er) > np.radians(straight_elbow_deg)
    ey = hold_last(ey, bent, float(robot.neutral.get(f"{side}ElbowYaw", 0.0)))
    ey = _continuous(ey, lo[1], hi[1])
    return np.stack([sp, sr, ey, er], axis=1)
