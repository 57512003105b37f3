"""Skeletons as rerun points and bones, logged columnar (one ``send_columns`` per entity).

Every function takes the :class:`rerun.RecordingStream` to log to: there is no global rerun state.
Missing points (NaN) are left out of a frame, and bones with a missing end are too; each point
keeps its layout index as ``keypoint_id`` so it can be told apart in the viewer.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import rerun as rr

from gesturedata.types import F64

__all__ = [
    "ROBOT_BONES",
    "ROBOT_POINTS",
    "SkeletonStyle",
    "confidence_colors",
    "log_skeleton_2d",
    "log_skeleton_3d",
    "robot_skeleton",
    "time_columns",
]


ROBOT_POINTS: tuple[str, ...] = (
    "Torso", "Neck", "Head", "LShoulder", "LElbow", "LWrist", "LHand", "RShoulder", "RElbow",
    "RWrist", "RHand",
)  # fmt: skip
"""Points of the robot stick figure: the torso origin, the shoulders' midpoint (neck), and the
forward-kinematics points of :meth:`RobotModel.forward_kinematics`."""

ROBOT_BONES: tuple[tuple[int, int], ...] = (
    (0, 1), (1, 2), (1, 3), (3, 4), (4, 5), (5, 6), (1, 7), (7, 8), (8, 9), (9, 10),
)  # fmt: skip


@dataclass(frozen=True)
class SkeletonStyle:
    """How :func:`log_skeleton_3d` draws a skeleton.

    Attributes
    ----------
    color
        One sRGB colour (0 … 255) for points and bones; None colours them by confidence (red
        low, green high) where a confidence is given, else grey.
    offset_m
        (3,) translation added to every point, m (to place two skeletons side by side).
    radius_m
        Point radius, m.
    """

    color: tuple[int, int, int] | None = None
    offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    radius_m: float = 0.015


def time_columns(times_s: F64, frames: npt.ArrayLike) -> list[rr.TimeColumn]:
    """The two timelines of an audit: ``time`` (duration, s) and ``frame`` (sequence)."""
    return [
        rr.TimeColumn("time", duration=np.asarray(times_s, dtype=np.float64)),
        rr.TimeColumn("frame", sequence=np.asarray(frames, dtype=np.int64)),
    ]


def confidence_colors(conf: npt.ArrayLike) -> npt.NDArray[np.uint8]:
    """(..., 3) uint8 sRGB colours for confidences in [0, 1]: red (0) through amber to green (1)."""
    c = np.clip(np.nan_to_num(np.asarray(conf, dtype=np.float32)), 0.0, 1.0)[..., None]
    low = np.array([220, 40, 30], dtype=np.float32)
    mid = np.array([240, 190, 40], dtype=np.float32)
    high = np.array([40, 190, 70], dtype=np.float32)
    rgb = np.where(c < 0.5, low + (mid - low) * (c / 0.5), mid + (high - mid) * ((c - 0.5) / 0.5))
    out: npt.NDArray[np.uint8] = np.round(rgb).astype(np.uint8)
    return out


def _bone_arrays(
    points: npt.NDArray[Any], bones: Sequence[tuple[int, int]]
) -> tuple[npt.NDArray[Any], npt.NDArray[np.bool_]]:
    """(T, B, 2, D) bone end points and (T, B) mask of bones with both ends present."""
    pairs = np.asarray(bones, dtype=np.int64).reshape(-1, 2)
    strips = np.stack([points[:, pairs[:, 0]], points[:, pairs[:, 1]]], axis=2)
    ok = np.isfinite(strips).all(axis=(-1, -2))
    return strips, ok


def _log_skeleton(
    rec: rr.RecordingStream,
    entity: str,
    points: npt.NDArray[Any],
    confidence: npt.NDArray[Any] | None,
    bones: Sequence[tuple[int, int]],
    indexes: list[rr.TimeColumn],
    *,
    color: tuple[int, int, int] | None,
    radius: float,
    labels: Sequence[str] | None,
) -> None:
    n_frames, n_points = points.shape[:2]
    dims = points.shape[2]
    valid = np.isfinite(points).all(axis=-1)
    ids = np.broadcast_to(np.arange(n_points, dtype=np.uint16), (n_frames, n_points))[valid]
    point_conf = None if confidence is None else confidence[valid]
    archetype = rr.Points3D if dims == 3 else rr.Points2D
    cols = archetype.columns(
        positions=points[valid].astype(np.float32),
        colors=_colors(color, point_conf, ids.shape[0]),
        keypoint_ids=ids,
        radii=np.full(ids.shape[0], radius, dtype=np.float32),
    )
    _send_per_frame(rec, f"{entity}/points", indexes, cols, valid)
    if labels is not None:
        rr.log(
            f"{entity}/points",
            rr.AnnotationContext(
                [
                    rr.ClassDescription(
                        info=rr.AnnotationInfo(id=0, label=entity.rsplit("/", 1)[-1]),
                        keypoint_annotations=[
                            rr.AnnotationInfo(id=i, label=n) for i, n in enumerate(labels)
                        ],
                    )
                ]
            ),
            static=True,
            recording=rec,
            strict=True,
        )
    if not bones:
        return
    strips, ok = _bone_arrays(points, bones)
    bone_conf = None
    if confidence is not None and color is None:
        pairs = np.asarray(bones, dtype=np.int64).reshape(-1, 2)
        bone_conf = np.minimum(confidence[:, pairs[:, 0]], confidence[:, pairs[:, 1]])[ok]
    strip_type = rr.LineStrips3D if dims == 3 else rr.LineStrips2D
    bone_cols = strip_type.columns(
        strips=strips[ok].astype(np.float32), colors=_colors(color, bone_conf, int(ok.sum()))
    )
    _send_per_frame(rec, f"{entity}/bones", indexes, bone_cols, ok)


def _colors(
    color: tuple[int, int, int] | None, confidence: npt.NDArray[Any] | None, n: int
) -> npt.NDArray[np.uint8]:
    """(n, 3) colours of ``n`` items: by their ``confidence`` (n,) when no ``color`` is given,
    else ``color`` (grey when None)."""
    if color is None and confidence is not None:
        return confidence_colors(confidence)
    return np.tile(np.asarray(color or (200, 200, 200), dtype=np.uint8), (n, 1))


def _send_per_frame(
    rec: rr.RecordingStream,
    entity: str,
    indexes: list[rr.TimeColumn],
    cols: Any,
    present: npt.NDArray[np.bool_],
) -> None:
    """Send the columns ``cols`` of the items ``present`` (T, M) marks, each frame's own."""
    rr.send_columns(
        entity,
        indexes=indexes,
        columns=cols.partition(present.sum(axis=1)),
        recording=rec,
        strict=True,
    )


def log_skeleton_3d(
    rec: rr.RecordingStream,
    entity: str,
    points_m: npt.NDArray[Any],
    bones: Sequence[tuple[int, int]],
    indexes: list[rr.TimeColumn],
    *,
    confidence: npt.NDArray[Any] | None = None,
    labels: Sequence[str] | None = None,
    style: SkeletonStyle | None = None,
) -> None:
    """Log a 3-D skeleton: ``{entity}/points`` (Points3D) and ``{entity}/bones`` (LineStrips3D).

    Parameters
    ----------
    rec
        Recording stream to log to.
    entity
        Entity path prefix.
    points_m
        (T, K, 3) positions, m, in the view's frame (body frame: X forward, Y left, Z up); NaN
        where missing.
    bones
        Pairs of point indices.
    indexes
        Time columns of length T (see :func:`time_columns`).
    confidence
        (T, K) in [0, 1]: colours points and bones (red low, green high) unless
        ``style.color``.
    labels
        K point names, logged once as an annotation context.
    style
        Colour, offset (m) and point radius (m) (:class:`SkeletonStyle`; default its defaults).
    """
    st = style if style is not None else SkeletonStyle()
    pts = np.asarray(points_m, dtype=np.float32) + np.asarray(st.offset_m, dtype=np.float32)
    conf = None if confidence is None else np.asarray(confidence, dtype=np.float32)
    _log_skeleton(
        rec, entity, pts, conf, bones, indexes, color=st.color, radius=st.radius_m, labels=labels
    )


def log_skeleton_2d(
    rec: rr.RecordingStream,
    entity: str,
    points_px: npt.NDArray[Any],
    confidence: npt.NDArray[Any],
    bones: Sequence[tuple[int, int]],
    indexes: list[rr.TimeColumn],
    *,
    radius_px: float = 3.0,
) -> None:
    """Log raw 2-D skeletons of every detected person in image coordinates.

    Parameters
    ----------
    rec
        Recording stream.
    entity
        Entity path prefix; person slot ``p`` goes to ``{entity}/person{p}``.
    points_px
        (T, P, K, 2) image coordinates (pixels, or [0, 1] for normalised readers; y down), NaN
        where missing.
    confidence
        (T, P, K) in [0, 1] (colours).
    bones
        Pairs of point indices.
    indexes
        Time columns of length T.
    radius_px
        Point radius in image units.
    """
    pts = np.asarray(points_px, dtype=np.float32)
    conf = np.asarray(confidence, dtype=np.float32)
    for p in range(pts.shape[1]):
        if not np.isfinite(pts[:, p]).any():
            continue
        _log_skeleton(
            rec,
            f"{entity}/person{p}",
            pts[:, p],
            conf[:, p],
            bones,
            indexes,
            color=None,
            radius=radius_px,
            labels=None,
        )


def robot_skeleton(fk: dict[str, F64]) -> F64:
    """(T, 11, 3) stick-figure points from forward kinematics (torso frame, m), in the order of
    :data:`ROBOT_POINTS`; the torso origin and the shoulders' midpoint are added."""
    some = next(iter(fk.values()))
    torso = np.zeros_like(some)
    neck = 0.5 * (fk["LShoulder"] + fk["RShoulder"])
    named = {"Torso": torso, "Neck": neck, **fk}
    return np.stack([named[n] for n in ROBOT_POINTS], axis=1)
