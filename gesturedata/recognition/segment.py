"""Velocity-threshold gesture segmentation (seed 003, section III.E).

A gesture starts when any joint's speed exceeds a threshold and ends when every joint stays below
it for at least ``min_rest_s``. By default the thresholds are relative to the recording's own rest
level, with hysteresis, gap bridging and hold detection (:mod:`~gesturedata.recognition.motion`,
:func:`segment_motion`); an absolute threshold (``threshold_rad_s`` / ``threshold_m_s``, or
:func:`segment_speeds`) gives the single-threshold segmenter, whose speeds are central
differences within each gap-free stretch and whose gestures never span a gap.

Segments are half-open ``[start, stop)``: in frames, ``start_index`` is the first moving frame and
``stop_index`` one past the last; in seconds, ``start_s = times[start_index]`` and ``stop_s`` the
time of frame ``stop_index`` (one median frame interval after the last frame at the very end).

Defaults (:data:`DEFAULT_JOINT_PARAMS`, :data:`DEFAULT_KEYPOINT_PARAMS`; for the absolute
segmenter ``DEFAULT_THRESHOLD_RAD_S``, ``DEFAULT_MIN_REST_S``, ``DEFAULT_THRESHOLD_M_S``) were
chosen on data; ``docs/recognition.md`` gives the measurements behind them.

References
----------
Seed 003 (Yan et al. 2012), section III.E: "the gesture motion is considered to start if any joint
velocity exceeds a certain threshold, and is considered to end if it goes below the threshold for
a duration of time".
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from gesturedata.errors import RecognitionError
from gesturedata.recognition.motion import (
    DEFAULT_PARAMS,
    SegmentParams,
    bridge_gaps,
    motion_intervals,
)
from gesturedata.types import JointTrajectory, KeypointSequence

__all__ = [
    "ARM_JOINTS",
    "DEFAULT_JOINT_PARAMS",
    "DEFAULT_KEYPOINT_PARAMS",
    "DEFAULT_MIN_LENGTH_S",
    "DEFAULT_MIN_REST_S",
    "DEFAULT_THRESHOLD_M_S",
    "DEFAULT_THRESHOLD_RAD_S",
    "Segment",
    "joint_speeds",
    "moving_segments",
    "segment_keypoints",
    "segment_motion",
    "segment_speeds",
    "segment_trajectory",
]

F64 = npt.NDArray[np.float64]
I32 = npt.NDArray[np.int32]

ARM_JOINTS: tuple[str, ...] = tuple(
    f"{s}{j}" for s in "LR" for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")
)
"""The 4-DOF arm joints of seed 003 (Fig. 7), in Pepper/NAO naming: the default for speeds."""

DEFAULT_JOINT_PARAMS = DEFAULT_PARAMS.with_(hold_distance=0.3)
"""Default for joint trajectories: relative thresholds; a still stretch with some arm joint more
than 0.3 rad (17°) from its rest angle is a hold (see docs/recognition.md)."""
DEFAULT_KEYPOINT_PARAMS = DEFAULT_PARAMS.with_(hold_distance=0.2)
"""Default for metric keypoints: relative thresholds; a still stretch with a wrist more than
0.2 m from its rest position is a hold (see docs/recognition.md)."""

DEFAULT_THRESHOLD_RAD_S = 0.8
"""Absolute segmenter: joint speed above which a gesture is moving, rad/s (docs/recognition.md)."""
DEFAULT_THRESHOLD_M_S = 0.15
"""Absolute segmenter: keypoint speed above which a gesture is moving, m/s."""
DEFAULT_MIN_REST_S = 1.5
"""Absolute segmenter: time every speed must stay below the threshold to end a gesture, s."""
DEFAULT_MIN_LENGTH_S = 0.2
"""Absolute segmenter: moving stretches shorter than this are noise, not gestures, s."""

_ARM_POINTS = tuple(f"{s}{p}" for s in "LR" for p in ("Elbow", "Wrist"))
_WRISTS = ("LWrist", "RWrist")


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


def segment_motion(
    times: F64,
    speeds: F64,
    params: SegmentParams = DEFAULT_PARAMS,
    *,
    channels: Sequence[str] | None = None,
    segments: I32 | None = None,
    positions: F64 | None = None,
) -> tuple[list[Segment], dict[str, float]]:
    """Gestures from per-frame channel speeds with rest-relative hysteresis thresholds.

    Parameters
    ----------
    times
        (T,) seconds, strictly increasing.
    speeds
        (T, C) speeds (units/s); NaN counts as still.
    params
        See :class:`~gesturedata.recognition.motion.SegmentParams`.
    channels
        C channel names (for ``peak_channel``).
    segments
        (T,) input segment ids; gaps up to ``params.max_gap_s`` are bridged.
    positions
        (T, C, D) positions for hold detection, or None.

    Returns
    -------
    segments, levels
        Gestures in time order, and the rest level and thresholds used (units/s).
    """
    t = np.asarray(times, dtype=np.float64)
    s = np.nan_to_num(np.asarray(speeds, dtype=np.float64), nan=0.0)
    names = list(channels) if channels is not None else [str(i) for i in range(s.shape[1])]
    fastest = s.max(axis=1) if s.shape[1] else np.zeros(t.size)
    found, levels = motion_intervals(t, fastest, params, segments=segments, positions=positions)
    if not found:
        return [], levels
    step = np.diff(t)
    dt = float(np.median(step)) if step.size else 0.0
    end_time = t + np.minimum(np.append(step, dt), dt)
    out = []
    for i0, i1 in found:
        block = s[i0:i1]
        k = int(np.argmax(block.max(axis=0)))
        out.append(
            Segment(
                float(t[i0]), float(end_time[i1 - 1]), i0, i1, float(block[:, k].max()), names[k]
            )
        )
    return out, levels


def segment_trajectory(
    traj: JointTrajectory,
    params: SegmentParams | None = None,
    *,
    threshold_rad_s: float | None = None,
    min_rest_s: float | None = None,
    min_length_s: float | None = None,
    joints: Sequence[str] | None = None,
) -> list[Segment]:
    """Gestures of a robot (or human joint-space) trajectory by joint speed.

    Parameters
    ----------
    traj
        Joint trajectory (rad); its ``segments`` are gaps (bridged up to ``params.max_gap_s``).
    params
        Default :data:`DEFAULT_JOINT_PARAMS` (relative thresholds, holds farther than
        0.3 rad from the rest pose); ``min_rest_s`` / ``min_length_s`` override it.
    threshold_rad_s
        An absolute threshold (rad/s): the single-threshold segmenter of
        :func:`segment_speeds` (gestures never span a gap), ``min_rest_s`` default 1.5 s.
    joints
        Joints whose speeds count; default the arm joints :data:`ARM_JOINTS` that ``traj`` has,
        else every joint.

    Returns
    -------
    list of Segment
        Empty when nothing moves.
    """
    names = _pick_channels(traj.joints, joints, ARM_JOINTS, traj.provenance.file)
    cols = [traj.joints.index(j) for j in names]
    if threshold_rad_s is not None:
        speeds = joint_speeds(traj.times, traj.q[:, cols], traj.segments)
        return segment_speeds(
            traj.times,
            speeds,
            threshold=threshold_rad_s,
            min_rest_s=DEFAULT_MIN_REST_S if min_rest_s is None else min_rest_s,
            min_length_s=DEFAULT_MIN_LENGTH_S if min_length_s is None else min_length_s,
            channels=names,
            segments=traj.segments,
        )
    p = (params or DEFAULT_JOINT_PARAMS).with_(min_rest_s=min_rest_s, min_length_s=min_length_s)
    q = traj.q[:, cols].astype(np.float64)
    ids = bridge_gaps(traj.times, traj.segments, p.max_gap_s)
    speeds = joint_speeds(traj.times, q, ids)
    return segment_motion(
        traj.times, speeds, p, channels=names, segments=ids, positions=q[:, :, None]
    )[0]


def segment_keypoints(
    seq: KeypointSequence,
    params: SegmentParams | None = None,
    *,
    threshold_m_s: float | None = None,
    min_rest_s: float | None = None,
    min_length_s: float | None = None,
    points: Sequence[str] | None = None,
) -> list[Segment]:
    """Gestures of metric keypoints by point speed (e.g. normalised, body-frame keypoints).

    Parameters
    ----------
    seq
        Keypoints with ``space == "metric"`` (m); NaN points count as still.
    params
        Default :data:`DEFAULT_KEYPOINT_PARAMS` (relative thresholds, holds farther than 0.2 m
        from the rest pose); ``min_rest_s`` / ``min_length_s`` override it.
    threshold_m_s
        An absolute threshold (m/s): the single-threshold segmenter of :func:`segment_speeds`.
    points
        Points whose speeds count; default the wrists (else the elbows and wrists, else all).
    """
    from gesturedata import layouts

    where = seq.provenance.file or "the keypoint sequence"
    if seq.space != "metric":
        raise RecognitionError(
            f"{where}: keypoint segmentation needs metric points (m/s threshold), got "
            f"{seq.space!r} points; normalise to 3-D first or segment the joint trajectory",
            path=seq.provenance.file or None,
            field="space",
            value=seq.space,
        )
    names_all = layouts.layout_points(seq.layout)
    default = _WRISTS if threshold_m_s is None else _ARM_POINTS
    names = _pick_channels(tuple(names_all), points, default, seq.provenance.file)
    idx = [layouts.index(seq.layout, n) for n in names]
    pts = seq.points[:, idx, :].astype(np.float64)
    if threshold_m_s is not None:
        return segment_speeds(
            seq.times,
            joint_speeds(seq.times, pts, seq.segments),
            threshold=threshold_m_s,
            min_rest_s=DEFAULT_MIN_REST_S if min_rest_s is None else min_rest_s,
            min_length_s=DEFAULT_MIN_LENGTH_S if min_length_s is None else min_length_s,
            channels=names,
            segments=seq.segments,
        )
    p = (params or DEFAULT_KEYPOINT_PARAMS).with_(min_rest_s=min_rest_s, min_length_s=min_length_s)
    ids = bridge_gaps(seq.times, seq.segments, p.max_gap_s)
    speeds = joint_speeds(seq.times, pts, ids)
    return segment_motion(seq.times, speeds, p, channels=names, segments=ids, positions=pts)[0]


def _pick_channels(
    have: tuple[str, ...], asked: Sequence[str] | None, default: tuple[str, ...], where: str
) -> list[str]:
    if asked is None:
        names = [c for c in default if c in have]
        return names or list(have)
    missing = [c for c in asked if c not in have]
    if missing:
        raise RecognitionError(
            f"{where or 'the input'} has no channels {missing}; it has {', '.join(have)}",
            field="joints",
            value=missing,
        )
    return list(asked)


def moving_segments(
    traj: JointTrajectory,
    params: SegmentParams | None = None,
    *,
    threshold_rad_s: float | None = None,
    min_rest_s: float | None = None,
    min_length_s: float | None = None,
    joints: Sequence[str] | None = None,
) -> JointTrajectory:
    """Keep only the moving stretches of a trajectory (``gesturedata convert --moving-only``).

    Parameters
    ----------
    traj
        Joint trajectory (rad).
    params, threshold_rad_s, min_rest_s, min_length_s, joints
        As :func:`segment_trajectory` (default :data:`DEFAULT_JOINT_PARAMS`, the same defaults
        as ``gesturedata recognize segment``).

    Returns
    -------
    JointTrajectory
        The frames inside detected gestures, each gesture its own segment id (0, 1, ...), so no
        unit of movement spans the still time removed between them; a ``"moving_segments"``
        provenance step records the parameters and the kept intervals.

    Raises
    ------
    RecognitionError
        When nothing moves (there would be no frames left).
    """
    found = segment_trajectory(
        traj,
        params,
        threshold_rad_s=threshold_rad_s,
        min_rest_s=min_rest_s,
        min_length_s=min_length_s,
        joints=joints,
    )
    if not found:
        where = traj.provenance.file or "the trajectory"
        peak = joint_speeds(traj.times, traj.q, traj.segments).max(initial=0.0)
        what = (
            f"above {threshold_rad_s:g} rad/s"
            if threshold_rad_s is not None
            else "above the recording's rest level"
        )
        raise RecognitionError(
            f"{where}: no movement {what} (fastest joint speed {peak:.3g} rad/s), so "
            "--moving-only would keep nothing; convert without --moving-only",
            path=traj.provenance.file or None,
            field="threshold_rad_s",
            value=threshold_rad_s,
        )
    keep = np.concatenate([np.arange(g.start_index, g.stop_index) for g in found])
    seg = np.concatenate(
        [np.full(g.stop_index - g.start_index, k, np.int32) for k, g in enumerate(found)]
    )
    used = (
        {"threshold_rad_s": threshold_rad_s, "min_rest_s": min_rest_s, "min_length_s": min_length_s}
        if threshold_rad_s is not None
        else (params or DEFAULT_JOINT_PARAMS)
        .with_(min_rest_s=min_rest_s, min_length_s=min_length_s)
        .as_dict()
    )
    prov = traj.provenance.with_step(
        "moving_segments",
        **used,
        joints=list(joints) if joints is not None else None,
        kept=[[g.start_s, g.stop_s] for g in found],
        kept_frames=int(keep.size),
        dropped_frames=int(traj.n_frames - keep.size),
    )
    return replace(
        traj,
        times=traj.times[keep].copy(),
        q=traj.q[keep].copy(),
        segments=seg,
        clipped=None if traj.clipped is None else traj.clipped[keep].copy(),
        provenance=prov,
    )
