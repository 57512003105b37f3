"""The absolute single-threshold segmenter and the pieces every segmenter shares.

:class:`Segment` (a half-open detected gesture), :func:`joint_speeds` (central differences within
gap-free stretches) and :func:`segment_speeds`: a gesture starts when any channel's speed exceeds
a fixed threshold and ends when every channel stays below it for ``min_rest_s``; it never spans a
gap. This was the project's only segmenter before the rest-relative one of
:mod:`~gesturedata.recognition.motion`; it stays for explicit absolute thresholds (and for models
that recorded one).
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gesturedata.errors import RecognitionError
from gesturedata.types import F64, I32

__all__ = [
    "DEFAULT_MIN_LENGTH_S",
    "DEFAULT_MIN_REST_S",
    "DEFAULT_THRESHOLD_M_S",
    "DEFAULT_THRESHOLD_RAD_S",
    "Segment",
    "joint_speeds",
    "segment_speeds",
]


DEFAULT_THRESHOLD_RAD_S = 0.8
"""Absolute segmenter: joint speed above which a gesture is moving, rad/s (docs/recognition.md)."""
DEFAULT_THRESHOLD_M_S = 0.15
"""Absolute segmenter: keypoint speed above which a gesture is moving, m/s."""
DEFAULT_MIN_REST_S = 1.5
"""Absolute segmenter: time every speed must stay below the threshold to end a gesture, s."""
DEFAULT_MIN_LENGTH_S = 0.2
"""Absolute segmenter: moving stretches shorter than this are noise, not gestures, s."""


@dataclass(frozen=True)
class Segment:
    """One detected gesture, a half-open time interval ``[start_s, stop_s)``.

    Attributes
    ----------
    start_s, stop_s
        Seconds from the recording start (the input's ``times`` frame).
    start_index, stop_index
        Frames ``[start_index, stop_index)`` of the input.
    peak_speed
        Highest speed inside the segment (rad/s for joints, m/s for keypoints).
    peak_channel
        The joint or point that reached it.
    """

    start_s: float
    stop_s: float
    start_index: int
    stop_index: int
    peak_speed: float
    peak_channel: str

    @property
    def duration_s(self) -> float:
        """``stop_s − start_s``, seconds."""
        return self.stop_s - self.start_s

    def as_dict(self) -> dict[str, float | int | str]:
        """JSON-ready fields."""
        return {
            "start_s": self.start_s,
            "stop_s": self.stop_s,
            "start_index": self.start_index,
            "stop_index": self.stop_index,
            "peak_speed": self.peak_speed,
            "peak_channel": self.peak_channel,
        }


def _check_params(threshold: float, min_rest_s: float, min_length_s: float) -> None:
    for name, v, ok in (
        ("threshold", threshold, threshold > 0),
        ("min_rest_s", min_rest_s, min_rest_s >= 0),
        ("min_length_s", min_length_s, min_length_s >= 0),
    ):
        if not (np.isfinite(v) and ok):
            raise RecognitionError(
                f"segmentation parameter {name} must be a finite positive number, got {v!r}",
                field=name,
                value=v,
            )


def _runs(ids: I32) -> list[tuple[int, int]]:
    """[start, stop) frame ranges of constant segment id."""
    if ids.size == 0:
        return []
    cut = np.flatnonzero(np.diff(ids) != 0) + 1
    edges = np.concatenate([[0], cut, [ids.size]])
    return [(int(a), int(b)) for a, b in itertools.pairwise(edges)]


def joint_speeds(times: F64, values: F64, segments: I32 | None = None) -> F64:
    """Speed of every channel at every frame, central differences within gap-free stretches.

    Parameters
    ----------
    times
        (T,) seconds, strictly increasing.
    values
        (T, C) channels (radians, or metres), or (T, C, D) points (speed = norm over D).
    segments
        (T,) int segment ids (a change of id is a gap), or None.

    Returns
    -------
    ndarray
        (T, C) float64 speeds in units/s; 0 in stretches of a single frame; NaN where a value is.
    """
    t = np.asarray(times, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    ids = np.zeros(t.shape[0], np.int32) if segments is None else np.asarray(segments)
    out = np.zeros(v.shape[:2])
    for a, b in _runs(ids):
        if b - a < 2:
            continue
        d = np.gradient(v[a:b], t[a:b], axis=0)
        out[a:b] = np.linalg.norm(d, axis=2) if d.ndim == 3 else np.abs(d)
    return out


def segment_speeds(
    times: F64,
    speeds: F64,
    *,
    threshold: float,
    min_rest_s: float = DEFAULT_MIN_REST_S,
    min_length_s: float = DEFAULT_MIN_LENGTH_S,
    channels: Sequence[str] | None = None,
    segments: I32 | None = None,
) -> list[Segment]:
    """Gestures from per-frame channel speeds.

    Parameters
    ----------
    times
        (T,) seconds, strictly increasing.
    speeds
        (T, C) speeds (units/s); NaN counts as still.
    threshold
        A frame moves when any channel's speed exceeds this (units/s).
    min_rest_s
        A gesture ends once every speed has stayed at or below the threshold this long (s);
        shorter still stretches inside a gesture are kept in it.
    min_length_s
        Moving stretches shorter than this (s) are dropped.
    channels
        C channel names (for ``peak_channel``); default ``"0"``, ``"1"``, ...
    segments
        (T,) int gap ids: a gesture never spans a change of id.

    Returns
    -------
    list of Segment
        In time order; empty when nothing moves above the threshold.
    """
    _check_params(threshold, min_rest_s, min_length_s)
    t = np.asarray(times, dtype=np.float64)
    s = np.nan_to_num(np.asarray(speeds, dtype=np.float64), nan=0.0)
    names = list(channels) if channels is not None else [str(i) for i in range(s.shape[1])]
    n = t.shape[0]
    if n == 0:
        return []
    dt = float(np.median(np.diff(t))) if n > 1 else 0.0
    end_time = np.append(t[1:], t[-1] + dt)  # time of the frame after each frame
    moving: npt.NDArray[np.bool_] = np.asarray((s > threshold).any(axis=1))
    ids = np.zeros(n, np.int32) if segments is None else np.asarray(segments, dtype=np.int32)
    out: list[Segment] = []
    for a, b in _runs(ids):
        idx = np.flatnonzero(moving[a:b]) + a
        if idx.size == 0:
            continue
        # split where the still time between two moving frames reaches min_rest_s
        still = t[idx[1:]] - end_time[idx[:-1]]
        cut = np.flatnonzero(still >= min_rest_s - 1e-9)
        starts = np.concatenate([[idx[0]], idx[cut + 1]])
        stops = np.concatenate([idx[cut], [idx[-1]]]) + 1
        for i0, i1 in zip(starts.tolist(), stops.tolist(), strict=True):
            start_s, stop_s = float(t[i0]), float(end_time[i1 - 1])
            if stop_s - start_s < min_length_s:
                continue
            block = s[i0:i1]
            k = int(np.argmax(block.max(axis=0)))
            out.append(Segment(start_s, stop_s, i0, i1, float(block[:, k].max()), names[k]))
    return out
