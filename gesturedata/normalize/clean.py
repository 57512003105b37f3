"""Masking of unreliable points and filling of short gaps, splitting at long ones."""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np

from gesturedata import layouts
from gesturedata.errors import DroppedFramesWarning, NormalizeError
from gesturedata.normalize._arrays import fill_values, point_missing
from gesturedata.types import BoolArr, KeypointSequence, Provenance

__all__ = ["CORE_POINTS", "core_indices", "fill_gaps", "mask_low_confidence"]

CORE_POINTS: tuple[str, ...] = (
    "LShoulder",
    "RShoulder",
    "LElbow",
    "RElbow",
    "LWrist",
    "RWrist",
)
"""Points without which a frame cannot be retargeted (both arms); a frame missing any of them
after gap filling is dropped. The torso points the body frame needs are implied: a frame without
them has no body frame and all its points are missing."""


def core_indices(layout: str, core: tuple[str, ...] | None = None) -> list[int]:
    """Indices of the core points a layout has (all points for a layout with none of them)."""
    names = CORE_POINTS if core is None else core
    try:
        pts = layouts.layout_points(layout)
    except KeyError as err:
        raise NormalizeError(str(err), field="layout", value=layout) from err
    idx = [i for i, n in enumerate(pts) if n in names]
    if core is not None and len(idx) != len(core):
        unknown = [n for n in core if n not in pts]
        raise NormalizeError(
            f"core points {unknown} are not in layout {layout}; its points are {list(pts)}",
            field="core",
            value=unknown,
        )
    return idx or list(range(len(pts)))


def mask_low_confidence(seq: KeypointSequence, threshold: float = 0.3) -> KeypointSequence:
    """Mark points whose detection confidence is below a threshold as missing (NaN).

    Parameters
    ----------
    seq
        Keypoints (T, K, D) with confidence (T, K) in [0, 1]; a NaN confidence counts as 0.
    threshold
        Points with ``confidence < threshold`` are masked. OpenPose scores of 0.3 and above are
        usually reliable body points; MediaPipe visibility is near 1 for visible landmarks.

    Returns
    -------
    KeypointSequence
        Copy with masked points NaN (confidence kept); the step records ``threshold`` and
        ``masked_points`` (points newly masked).
    """
    low, provenance = low_confidence(seq, threshold)
    points = seq.points.copy()
    points.reshape(-1, points.shape[2])[np.flatnonzero(low)] = np.nan  # flat rows: fastest
    return replace(seq, points=points, provenance=provenance)


def low_confidence(seq: KeypointSequence, threshold: float) -> tuple[BoolArr, Provenance]:
    """The (T, K) points :func:`mask_low_confidence` masks and its provenance, without copying
    the points (:func:`~gesturedata.normalize.normalize` masks them in the body-frame step)."""
    if not (np.isfinite(threshold) and 0.0 <= threshold <= 1.0):
        raise NormalizeError(
            f"confidence threshold must lie in [0, 1], got {threshold!r}",
            field="confidence_threshold",
            value=threshold,
        )
    low: BoolArr = ~(seq.confidence >= threshold)  # NaN confidence counts as low
    # only the low points are checked for being missing already
    newly = int(low.sum()) - int(point_missing(seq.points[low]).sum())
    return low, seq.provenance.with_step(
        "mask_low_confidence", threshold=float(threshold), masked_points=newly
    )


def fill_gaps(
    seq: KeypointSequence,
    max_gap_s: float = 0.2,
    *,
    core: tuple[str, ...] | None = None,
) -> KeypointSequence:
    """Interpolate short gaps per point; split at long gaps of the core points.

    A gap of a point is a run of frames where it is missing; its length is the time between the
    valid samples either side. Gaps up to ``max_gap_s`` are filled by linear interpolation in
    time, never across an existing segment boundary and never at the ends of a segment (no
    extrapolation). Then every frame still missing a core point (see :data:`CORE_POINTS`) is
    dropped, and a new segment starts after each run of dropped frames and wherever consecutive
    timestamps lie more than ``max_gap_s`` apart. Non-core points (face, hands) may stay NaN.

    Parameters
    ----------
    seq
        Keypoints (T, K, D).
    max_gap_s
        Longest gap filled, s (>= 0).
    core
        Point names a kept frame must have (default :data:`CORE_POINTS`).

    Returns
    -------
    KeypointSequence
        Frames kept, with ``segments`` renumbered 0, 1, ...; the step records ``max_gap_s``,
        ``filled_points``, ``dropped_frames`` and ``segments``.

    Raises
    ------
    NormalizeError
        When no frame has all core points.
    """
    if not (np.isfinite(max_gap_s) and max_gap_s >= 0):
        raise NormalizeError(
            f"max_gap_s must be a non-negative number of seconds, got {max_gap_s!r}",
            field="max_gap_s",
            value=max_gap_s,
        )
    seg_in = seq.segment_ids()
    frames, cols, values = fill_values(
        seq.points, seq.times, seg_in, point_missing(seq.points), max_span_s=max_gap_s
    )
    ci = core_indices(seq.layout, core)
    # the first coordinate of the core points after filling decides which frames are kept
    core0 = seq.points[:, ci, 0]  # a copy (fancy index)
    pos = np.full(seq.points.shape[1], -1, dtype=np.intp)
    pos[ci] = np.arange(len(ci))
    in_core = pos[cols] >= 0
    core0[frames[in_core], pos[cols[in_core]]] = values[in_core, 0]
    keep = ~np.isnan(core0.sum(axis=1))
    n_keep = int(keep.sum())
    src = seq.provenance.file or "the keypoint sequence"
    if n_keep == 0:
        names = [layouts.layout_points(seq.layout)[i] for i in ci]
        raise NormalizeError(
            f"{src}: no frame has all of {names} after filling gaps up to {max_gap_s} s "
            f"({seq.n_frames} frames); the speaker's arms or torso were never tracked — check "
            "the topic, the confidence threshold, or pass a longer max_gap_s",
            path=seq.provenance.file or None,
            field="core points",
        )
    kept_idx = np.flatnonzero(keep)
    times = seq.times[kept_idx]
    # a break before a kept frame when frames were dropped, the segment changed, or time jumped
    brk = np.zeros(n_keep, dtype=bool)
    if n_keep > 1:
        brk[1:] = (
            (np.diff(kept_idx) > 1)
            | (np.diff(seg_in[kept_idx]) != 0)
            | (np.diff(times) > max_gap_s + 1e-9)
        )
    segments = np.cumsum(brk, dtype=np.int64).astype(np.int32)
    dropped = seq.n_frames - n_keep
    if dropped:
        warnings.warn(
            f"{src}: dropped {dropped} of {seq.n_frames} frames missing core points for more "
            f"than {max_gap_s} s; {int(segments[-1]) + 1} segments remain",
            DroppedFramesWarning,
            stacklevel=2,
        )
    conf = seq.confidence if n_keep == seq.n_frames else seq.confidence[kept_idx]
    # one copy of the kept frames, the filled values of kept frames written into it
    points = seq.points.copy() if n_keep == seq.n_frames else seq.points[kept_idx]
    row = np.cumsum(keep, dtype=np.intp) - 1  # frame -> its row among the kept ones
    kept = keep[frames]
    n_pts = points.shape[1]
    points.reshape(-1, points.shape[2])[row[frames[kept]] * n_pts + cols[kept]] = values[kept]
    return replace(
        seq,
        times=times,
        points=points,
        confidence=conf,
        segments=segments,
        provenance=seq.provenance.with_step(
            "fill_gaps",
            max_gap_s=float(max_gap_s),
            filled_points=int(kept.sum()),
            dropped_frames=int(dropped),
            segments=int(segments[-1]) + 1,
        ),
    )
