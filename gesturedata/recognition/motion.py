"""Rest-relative, hysteresis gesture segmentation with gap bridging and hold detection.

A recording is still most of the time at its own noise level, which depends on the sensor (a
marker system's hands jitter by a millimetre, a Kinect's by centimetres) far more than on the
person. So the thresholds are set relative to the recording:

1. the speed of a frame is the fastest channel's speed (central differences within stretches
   without long gaps), smoothed by a centred moving average of ``smooth_s``;
2. the *rest level* is the ``rest_quantile`` quantile of that smoothed speed over the whole
   recording, floored at 2 % of its 99th percentile and at ``min_rest_level`` (so a perfectly
   still rest does not make numerical noise a movement) and capped at ``max_rest_level`` (a
   recording that never rests would otherwise put its "rest" inside the motion and cut it at
   every slower moment);
3. hysteresis: a moving stretch is a run of frames above ``leave × rest`` that somewhere exceeds
   ``enter × rest`` (with :attr:`SegmentParams.threshold` set, ``enter`` and ``leave`` are
   replaced by an absolute speed: a movement starts above it and lasts while the speed stays
   above ``threshold × leave / enter``);
4. consecutive moving stretches join into one gesture when the still time between them is
   shorter than ``min_rest_s`` — counted in observed frames, so a timestamp gap adds nothing —
   or when it is a *hold*: the tracked points stay farther than ``hold_distance`` from the
   recording's rest pose (the median pose of the still frames before the first and after the last
   movement) and for less than ``max_hold_s``;
5. gestures shorter than ``min_length_s`` are dropped.

Gaps in the input (a change of segment id, or a time step over ``max_gap_s``) up to
``max_gap_s`` are bridged: speeds are differenced across them and a gesture continues over them;
a gesture never spans a longer gap.

The defaults were chosen on real labelled recordings; ``docs/recognition.md`` gives the data and
the numbers.
"""

from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata.errors import RecognitionError
from gesturedata.types import F64, I32

__all__ = [
    "DEFAULT_PARAMS",
    "SegmentParams",
    "bridge_gaps",
    "motion_intervals",
    "rest_pose_distance",
    "smooth",
]

B = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class SegmentParams:
    """Parameters of :func:`motion_intervals` (see the module docstring).

    Attributes
    ----------
    threshold
        None (default): thresholds relative to the recording's rest level; a number: the absolute
        speed (units/s: rad/s or m/s) above which a movement starts.
    enter, leave
        Hysteresis: a movement starts above ``enter × rest level`` and lasts while the speed
        stays above ``leave × rest level`` (``0 < leave <= enter``); with ``threshold`` set, it
        lasts while the speed stays above ``threshold × leave / enter``.
    rest_quantile
        Quantile of the smoothed speed taken as the rest level, (0, 1).
    max_rest_level
        Highest rest level believed, units/s (None: no cap); the sensor noise at rest stays
        below it, the motion of a recording without rest does not.
    min_rest_level
        Lowest rest level, units/s: speeds a few times this are never movement.
    smooth_s
        Width of the centred moving average on the speed, s (0: none).
    min_rest_s
        Still time that ends a gesture, s.
    min_length_s
        Shortest gesture kept, s.
    max_gap_s
        Longest timestamp gap bridged, s.
    hold_distance
        A still stretch whose points stay farther than this from the rest pose (units of the
        positions: m or rad) is a hold inside the gesture; None: no hold detection.
    max_hold_s
        Longest hold; a longer still stretch is a rest wherever the points are, s.
    """

    threshold: float | None = None
    enter: float = 5.0
    leave: float = 2.5
    rest_quantile: float = 0.1
    max_rest_level: float | None = None
    min_rest_level: float = 0.0
    smooth_s: float = 0.1
    min_rest_s: float = 1.0
    min_length_s: float = 0.5
    max_gap_s: float = 0.5
    hold_distance: float | None = None
    max_hold_s: float = 3.0

    def __post_init__(self) -> None:
        checks: list[tuple[str, float | None, bool]] = [
            ("threshold", self.threshold, self.threshold is None or self.threshold > 0),
            ("enter", self.enter, self.enter > 0),
            ("leave", self.leave, 0 < self.leave <= self.enter),
            ("rest_quantile", self.rest_quantile, 0 < self.rest_quantile < 1),
            ("max_rest_level", self.max_rest_level, (self.max_rest_level or 1.0) > 0),
            ("min_rest_level", self.min_rest_level, self.min_rest_level >= 0),
            ("smooth_s", self.smooth_s, self.smooth_s >= 0),
            ("min_rest_s", self.min_rest_s, self.min_rest_s >= 0),
            ("min_length_s", self.min_length_s, self.min_length_s >= 0),
            ("max_gap_s", self.max_gap_s, self.max_gap_s >= 0),
            ("hold_distance", self.hold_distance, (self.hold_distance or 1.0) > 0),
            ("max_hold_s", self.max_hold_s, self.max_hold_s >= 0),
        ]
        for name, v, ok in checks:
            if not ok or (v is not None and not np.isfinite(v)):
                raise RecognitionError(
                    f"segmentation parameter {name} = {v!r} is out of range (thresholds and "
                    "times must be finite and positive, 0 < leave <= enter, 0 < rest_quantile "
                    "< 1)",
                    field=name,
                    value=v,
                )

    def with_(self, **changes: Any) -> SegmentParams:
        """A copy with ``changes`` (None values are ignored, so CLI options pass through)."""
        return replace(self, **{k: v for k, v in changes.items() if v is not None})

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields (recorded in provenance and outputs)."""
        return asdict(self)


DEFAULT_PARAMS = SegmentParams()
"""Relative thresholds (5× / 2.5× the 10 % speed quantile), 1 s rest, 0.5 s length, 0.5 s gaps."""


def bridge_gaps(times: F64, segments: I32 | None, max_gap_s: float) -> I32:
    """Stretch ids after bridging gaps up to ``max_gap_s``.

    Parameters
    ----------
    times
        (T,) seconds, strictly increasing.
    segments
        (T,) input segment ids (a change of id is a gap), or None.
    max_gap_s
        Longest time step (s) across which a stretch continues.

    Returns
    -------
    ndarray
        (T,) int32 ids 0, 1, ...: a new stretch starts where the time step exceeds ``max_gap_s``.
    """
    t = np.asarray(times, dtype=np.float64)
    if t.size == 0:
        return np.zeros(0, np.int32)
    del segments  # a change of id only matters through the time it skips
    brk = np.concatenate([[False], np.diff(t) > max_gap_s + 1e-9])
    return np.cumsum(brk).astype(np.int32)


def smooth(values: F64, stretch: I32, width: int) -> F64:
    """Centred moving average of ``width`` frames within each stretch (edges: shorter windows).

    Parameters
    ----------
    values
        (T,) values.
    stretch
        (T,) stretch ids (non-decreasing); windows never cross a change of id.
    width
        Window in frames (<= 1: no smoothing).
    """
    v = np.asarray(values, dtype=np.float64)
    if width <= 1 or v.size == 0:
        return v.copy()
    half = width // 2
    n = v.size
    idx = np.arange(n)
    first = np.searchsorted(stretch, stretch, side="left")
    last = np.searchsorted(stretch, stretch, side="right") - 1
    lo = np.maximum(idx - half, first)
    hi = np.minimum(idx + half, last)
    c = np.concatenate([[0.0], np.cumsum(v)])
    out: F64 = (c[hi + 1] - c[lo]) / (hi - lo + 1)
    return out


def rest_pose_distance(positions: F64, rest_frames: B) -> F64:
    """Per frame, the largest distance of a channel from its rest pose.

    Parameters
    ----------
    positions
        (T, C, D) positions (m, or rad with D = 1); NaN where unknown.
    rest_frames
        (T,) frames whose median is the rest pose.

    Returns
    -------
    ndarray
        (T,) distances in the units of ``positions``; 0 where nothing is known.
    """
    p = np.asarray(positions, dtype=np.float64)
    if not rest_frames.any():
        return np.zeros(p.shape[0])
    with warnings.catch_warnings():  # an untracked channel is simply unknown (all-NaN)
        warnings.simplefilter("ignore", RuntimeWarning)
        rest = np.nanmedian(p[rest_frames], axis=0)  # (C, D)
        d = np.linalg.norm(p - rest[None], axis=2)
    d = np.where(np.isnan(d), 0.0, d)
    out: F64 = d.max(axis=1) if d.shape[1] else np.zeros(p.shape[0])
    return out


def _runs(mask: B, stretch: I32) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """[start, stop) of runs of True that never cross a change of stretch."""
    m = mask.astype(np.int8)
    edge = np.diff(np.concatenate([[0], m, [0]]))
    cut = np.concatenate([[False], np.diff(stretch) != 0])
    # a stretch change inside a run ends it and starts another
    inside = cut & mask & np.concatenate([[False], mask[:-1]])
    starts = np.sort(np.concatenate([np.flatnonzero(edge[:-1] == 1), np.flatnonzero(inside)]))
    stops = np.sort(np.concatenate([np.flatnonzero(edge[1:] == -1) + 1, np.flatnonzero(inside)]))
    return starts, stops


def motion_intervals(
    times: F64,
    speed: F64,
    params: SegmentParams = DEFAULT_PARAMS,
    *,
    segments: I32 | None = None,
    positions: F64 | None = None,
) -> tuple[list[tuple[int, int]], dict[str, float]]:
    """Gesture frame ranges from a per-frame speed (see the module docstring).

    Parameters
    ----------
    times
        (T,) seconds, strictly increasing.
    speed
        (T,) speed of the fastest channel (units/s), NaN counts as still.
    params
        Thresholds and durations.
    segments
        (T,) input segment ids, or None.
    positions
        (T, C, D) positions for hold detection (units of ``params.hold_distance``), or None.

    Returns
    -------
    intervals, levels
        Half-open frame ranges ``[start, stop)`` in time order; ``levels``: ``rest_level``,
        ``enter`` and ``leave`` (units/s) actually used.
    """
    t = np.asarray(times, dtype=np.float64)
    n = t.size
    if n == 0:
        return [], {"rest_level": 0.0, "enter": 0.0, "leave": 0.0}
    stretch = bridge_gaps(t, segments, params.max_gap_s)
    same = np.diff(stretch) == 0
    dt = float(np.median(np.diff(t)[same])) if same.any() else 1.0
    width = round(params.smooth_s / dt) if params.smooth_s > 0 else 1
    s = smooth(np.nan_to_num(np.asarray(speed, dtype=np.float64), nan=0.0), stretch, width)
    rest = max(float(np.quantile(s, params.rest_quantile)), 0.02 * float(np.quantile(s, 0.99)))
    if params.max_rest_level is not None:
        rest = min(rest, params.max_rest_level)
    rest = max(rest, params.min_rest_level)
    if params.threshold is None:
        enter, leave = params.enter * rest, params.leave * rest
    else:  # absolute: the threshold starts a movement, the same ratio ends it
        enter = float(params.threshold)
        leave = enter * params.leave / params.enter
    levels = {"rest_level": rest, "enter": enter, "leave": leave}
    starts, stops = _runs(s > leave, stretch)
    if starts.size == 0:
        return [], levels
    c = np.concatenate([[0], np.cumsum(s > enter)])
    strong = (c[stops] - c[starts]) > 0
    starts, stops = starts[strong], stops[strong]
    if starts.size == 0:
        return [], levels
    # observed still time between runs: frames × their own step, capped at dt (gaps add nothing)
    step = np.minimum(np.append(np.diff(t), dt), dt)
    cs = np.concatenate([[0.0], np.cumsum(step)])
    still = cs[starts[1:]] - cs[stops[:-1]]
    join = still < params.min_rest_s - 1e-9
    join &= stretch[starts[1:]] == stretch[stops[:-1] - 1]
    if positions is not None and params.hold_distance is not None and starts.size > 1:
        rest_frames = np.zeros(n, bool)
        rest_frames[: starts[0]] = True
        rest_frames[stops[-1] :] = True
        if not rest_frames.any():
            rest_frames = ~(s > leave)
        d = rest_pose_distance(positions, rest_frames)
        cd = np.concatenate([[0], np.cumsum(d <= params.hold_distance)])
        near = cd[starts[1:]] - cd[stops[:-1]]  # still frames near the rest pose
        hold = (near * 2 < starts[1:] - stops[:-1]) & (still <= params.max_hold_s + 1e-9)
        join |= hold & (stretch[starts[1:]] == stretch[stops[:-1] - 1])
    first = np.concatenate([[True], ~join])
    last = np.concatenate([~join, [True]])
    out: list[tuple[int, int]] = []
    end_time = t + step
    for a, b in zip(starts[first].tolist(), stops[last].tolist(), strict=True):
        if end_time[b - 1] - t[a] >= params.min_length_s - 1e-9:
            out.append((int(a), int(b)))
    return out, levels
