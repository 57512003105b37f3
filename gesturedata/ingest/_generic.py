"""Converters from decoded message objects (rosbags or mcap_ros2) to arrays.

Both libraries give objects with the message's field names as attributes, so one converter serves
both. These are the reference ("generic") path: the batch decoders in ``_fastdecode`` must agree
with them exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gesturedata.types import F64

__all__ = ["WrongPointCountError", "openpose_from_msg", "skeleton_from_msg", "stamp_ns"]


class WrongPointCountError(ValueError):
    """A message array has another number of points than its layout needs."""

    def __init__(self, field: str, got: int, want: int) -> None:
        super().__init__(f"{field} has {got} points, the layout needs {want}")
        self.field, self.got, self.want = field, got, want


def stamp_ns(msg: Any) -> int:
    """Header stamp of a message in ns since the Unix epoch (0 when unset)."""
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _points(points: Any, field: str, want: int) -> F64:
    pts = list(points)
    if len(pts) != want:
        raise WrongPointCountError(field, len(pts), want)
    return np.array([(p.x, p.y, p.prob) for p in pts], dtype=np.float64).reshape(want, 3)


def openpose_from_msg(msg: Any) -> tuple[F64, int]:
    """(P, 67, 3) float64 x, y (pixels), probability of an ``OpenPoseHumanList``; and its stamp.

    Order per person: BODY_25 body, left hand (21), right hand (21). Face points are dropped.
    """
    humans = list(msg.human_list)
    out = np.full((len(humans), 67, 3), np.nan)
    for j, h in enumerate(humans):
        out[j, :25] = _points(h.body_key_points_with_prob, "body_key_points_with_prob", 25)
        out[j, 25:46] = _points(
            h.left_hand_key_points_with_prob, "left_hand_key_points_with_prob", 21
        )
        out[j, 46:] = _points(
            h.right_hand_key_points_with_prob, "right_hand_key_points_with_prob", 21
        )
    return out, stamp_ns(msg)


def skeleton_from_msg(msg: Any) -> tuple[F64, int]:
    """(1, 18, 3) float64 x, y (normalised image coordinates), confidence of a ``Skeleton2D``."""
    pts = list(msg.skeleton)
    if len(pts) != 18:
        raise WrongPointCountError("skeleton", len(pts), 18)
    vals = np.array([(p.x, p.y, p.c) for p in pts], dtype=np.float32).astype(np.float64)
    return vals.reshape(1, 18, 3), stamp_ns(msg)
