"""Shape error: how far the robot's arm directions are from the person's, per frame and summed up.

The shape error of a frame is the angle (degrees) between the robot's upper-arm direction
(shoulder → elbow, ShoulderPitch origin → ElbowYaw origin) and the person's, and the same for
the forearm (elbow → wrist), both in the body frame. A frame is *at a limit* when one of the
four arm joints lies within ``tol`` (rad) of its position limit (ElbowRoll: of its coupled range
at the frame's ElbowYaw).

:func:`summary` gives, per arm, the median and 95th percentile of both errors over the frames
with valid arm points, the same over the frames at a limit, the fraction of frames at a limit,
and the error the velocity limits added.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gesturedata.retarget import _armfk as fk
from gesturedata.robots import RobotModel
from gesturedata.types import F64, BoolArr

__all__ = ["arm_errors_deg", "at_bounds", "at_limit", "summary"]


def arm_errors_deg(q: F64, u_t: F64, f_t: F64, robot: RobotModel, side: str) -> tuple[F64, F64]:
    """Upper-arm and forearm direction errors (T,) in degrees of (T, 4) arm joints (rad).

    ``u_t``, ``f_t``: (T, 3) unit directions of the person's upper arm and forearm (body frame).
    """
    u, f = fk.directions(q, fk.geometry(robot, side))
    return (
        np.degrees(fk.angle_between(u, fk.as_vec(u_t))),
        np.degrees(fk.angle_between(f, fk.as_vec(f_t))),
    )


def at_bounds(q: F64, robot: RobotModel, side: str, tol: float = 1e-6) -> BoolArr:
    """(T, 4) True where each of the (T, 4) arm joints (rad) is within ``tol`` rad of a bound
    (ElbowRoll: of its coupled range at the frame's ElbowYaw)."""
    names = tuple(f"{side}{j}" for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll"))
    lo, hi, _ = robot.limits(names)
    blo, bhi = robot.coupled_bounds(names[3], q[:, 2])
    out: BoolArr = np.asarray((q <= lo + tol) | (q >= hi - tol))
    out[:, 3] = (q[:, 3] <= blo + tol) | (q[:, 3] >= bhi - tol)
    return out


def at_limit(q: F64, robot: RobotModel, side: str, tol: float = 1e-6) -> BoolArr:
    """(T,) True where one of the (T, 4) arm joints is within ``tol`` rad of a limit."""
    out: BoolArr = np.asarray(at_bounds(q, robot, side, tol).any(axis=1))
    return out


def _stats(e: F64) -> dict[str, float | None]:
    if e.size == 0:
        return {"median": None, "p95": None}
    med, p95 = np.percentile(e, [50.0, 95.0])
    return {"median": round(float(med), 4), "p95": round(float(p95), 4)}


def summary(
    errors: tuple[F64, F64],
    errors_position_only: tuple[F64, F64],
    limited: BoolArr,
    n_missing: int,
) -> dict[str, Any]:
    """JSON-ready shape error of one arm.

    Parameters
    ----------
    errors
        Upper-arm and forearm errors (N,) deg of the final joints (position and velocity limits),
        over the N frames with valid arm points.
    errors_position_only
        The same before the velocity limits.
    limited
        (N,) True where a joint is at a position limit (:func:`at_limit`, before the velocity
        limits).
    n_missing
        Frames whose arm points were missing or degenerate (held, not measured).

    Returns
    -------
    dict
        ``frames``, ``missing_frames``, ``at_limit_fraction``, ``upper_arm_deg`` and
        ``forearm_deg`` (``median``, ``p95``), ``at_limit`` (the same two over the frames at a
        limit), ``final_deg`` (``median``, ``p95``, ``max`` of the larger of the two errors of what
        is played) and ``velocity_added_deg`` (``median``, ``p95`` and ``max`` over all frames of
        the increase of the larger of the two errors caused by the velocity stage). Empty sets
        give None.
    """
    eu, ef = errors
    n = int(eu.shape[0])
    final = np.maximum(eu, ef)
    added = final - np.maximum(*errors_position_only)

    def three(e: F64) -> dict[str, float | None]:
        if not n:
            return {"median": None, "p95": None, "max": None}
        med, p95 = np.percentile(e, [50.0, 95.0])
        return {
            "median": round(float(med), 4),
            "p95": round(float(p95), 4),
            "max": round(float(e.max()), 4),
        }

    return {
        "frames": n,
        "missing_frames": int(n_missing),
        "at_limit_fraction": round(float(limited.mean()), 4) if n else None,
        "upper_arm_deg": _stats(eu),
        "forearm_deg": _stats(ef),
        "at_limit": {"upper_arm_deg": _stats(eu[limited]), "forearm_deg": _stats(ef[limited])},
        "final_deg": three(final),
        "velocity_added_deg": three(added),
    }
