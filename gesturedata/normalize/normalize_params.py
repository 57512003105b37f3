"""``NormalizeParams``: the parameters of :func:`gesturedata.normalize.normalize` besides the
output rate, as one frozen value (the pipeline and ``convert`` pass it on unchanged)."""

from __future__ import annotations

from dataclasses import dataclass

from gesturedata.normalize.body_frame import Convention

__all__ = ["DEFAULT_CONFIDENCE", "NormalizeParams"]

DEFAULT_CONFIDENCE = 0.3
"""Default confidence threshold (OpenPose part scores; MediaPipe visibility)."""


@dataclass(frozen=True)
class NormalizeParams:
    """How :func:`~gesturedata.normalize.normalize` cleans a recording's keypoints.

    Attributes
    ----------
    person
        Track index of the speaker; None picks the most consistently present, central one.
    confidence_threshold
        Points below it are missing, [0, 1] (dimensionless score).
    max_gap_s
        Longest gap interpolated, s; longer gaps of the arms or torso split segments.
    cutoff_hz
        Low-pass cutoff, Hz; None: :func:`~gesturedata.normalize.default_cutoff_hz` of the
        output rate (4 Hz at 15 Hz), lowered to 40 % of the input rate when the input is slower.
    window_px
        Depth window side for lifting 2-D points, pixels (odd).
    convention
        Source frame convention (:data:`~gesturedata.normalize.CONVENTIONS`); None: from the
        layout.
    core
        The points whose long gaps split segments (None: the arms and torso,
        :data:`~gesturedata.normalize.CORE_POINTS`).
    body_frame
        Express the points in the body frame (origin neck, X forward, Y left, Z up, m); False
        keeps the source frame's metric points (e.g. for speeds when there is no torso).
    """

    person: int | None = None
    confidence_threshold: float = DEFAULT_CONFIDENCE
    max_gap_s: float = 0.2
    cutoff_hz: float | None = None
    window_px: int = 5
    convention: Convention | None = None
    core: tuple[str, ...] | None = None
    body_frame: bool = True
