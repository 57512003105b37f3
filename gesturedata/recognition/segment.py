"""Velocity-threshold gesture segmentation (Yan et al., section III.E).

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
Yan et al. (2012), section III.E: "the gesture motion is considered to start if any joint
velocity exceeds a certain threshold, and is considered to end if it goes below the threshold for
a duration of time".
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from gesturedata.errors import RecognitionError
from gesturedata.recognition._threshold import (
    DEFAULT_MIN_LENGTH_S,
    DEFAULT_MIN_REST_S,
    DEFAULT_THRESHOLD_M_S,
    DEFAULT_THRESHOLD_RAD_S,
    Segment,
    joint_speeds,
    segment_speeds,
)
from gesturedata.recognition.motion import (
    DEFAULT_PARAMS,
    SegmentParams,
    bridge_gaps,
    motion_intervals,
)
from gesturedata.types import F64, I32, JointTrajectory, KeypointSequence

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


ARM_JOINTS: tuple[str, ...] = tuple(
    f"{s}{j}" for s in "LR" for j in ("ShoulderPitch", "ShoulderRoll", "ElbowYaw", "ElbowRoll")
)
"""The 4-DOF arm joints of Yan et al. (2012) (Fig. 7), in Pepper/NAO naming: the default for
speeds."""

DEFAULT_JOINT_PARAMS = DEFAULT_PARAMS.with_(
    hold_distance=0.3, max_rest_level=0.13, min_rest_level=0.01
)
"""Default for joint trajectories: relative thresholds with the rest level capped at 0.13 rad/s
(robot animations never rest) and floored at 0.01 rad/s; a still stretch with some arm joint
more than 0.3 rad (17°) from its rest angle is a hold (see docs/recognition.md)."""
DEFAULT_KEYPOINT_PARAMS = DEFAULT_PARAMS.with_(
    enter=10.0,
    leave=4.0,
    min_rest_s=0.3,
    hold_distance=0.2,
    max_rest_level=0.1,
    min_rest_level=0.005,
)
"""Default for metric keypoints: a gesture starts above 10× and lasts while above 4× the rest
level (in [0.005, 0.1] m/s); 0.3 s of stillness near the rest pose ends it, while a still stretch
with a wrist more than 0.2 m from its rest position is a hold inside it. Chosen on the first 60 %
(in time) of the expert-labelled UCI recording a1 and checked on its last 40 % and on the FLESH
and CMU labels (docs/recognition.md)."""

_ARM_POINTS = tuple(f"{s}{p}" for s in "LR" for p in ("Elbow", "Wrist"))
_WRISTS = ("LWrist", "RWrist")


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
    q = traj.q[:, cols].astype(np.float64)
    p = params or DEFAULT_JOINT_PARAMS
    limits = (threshold_rad_s, min_rest_s, min_length_s)
    return _segment_channels(traj.times, q, q[:, :, None], traj.segments, names, p, limits)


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
    p = params or DEFAULT_KEYPOINT_PARAMS
    limits = (threshold_m_s, min_rest_s, min_length_s)
    return _segment_channels(seq.times, pts, pts, seq.segments, names, p, limits)


def _segment_channels(
    times: F64,
    values: F64,
    positions: F64,
    segments: I32 | None,
    names: list[str],
    params: SegmentParams,
    limits: tuple[float | None, float | None, float | None],
) -> list[Segment]:
    """Gestures by the speed of ``values`` (T, C) or (T, C, D) (channels ``names``; ``positions``
    (T, C, D) for holds): with an absolute threshold (``limits``: threshold, min rest, min
    length) :func:`segment_speeds` over the input segments, else :func:`segment_motion` with
    ``params`` (min rest and length overridden) over the segments with short gaps bridged."""
    threshold, min_rest_s, min_length_s = limits
    if threshold is not None:
        return segment_speeds(
            times,
            joint_speeds(times, values, segments),
            threshold=threshold,
            min_rest_s=DEFAULT_MIN_REST_S if min_rest_s is None else min_rest_s,
            min_length_s=DEFAULT_MIN_LENGTH_S if min_length_s is None else min_length_s,
            channels=names,
            segments=segments,
        )
    p = params.with_(min_rest_s=min_rest_s, min_length_s=min_length_s)
    ids = bridge_gaps(times, segments, p.max_gap_s)
    speeds = joint_speeds(times, values, ids)
    return segment_motion(times, speeds, p, channels=names, segments=ids, positions=positions)[0]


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
        {
            "threshold_rad_s": threshold_rad_s,
            "min_rest_s": DEFAULT_MIN_REST_S if min_rest_s is None else min_rest_s,
            "min_length_s": DEFAULT_MIN_LENGTH_S if min_length_s is None else min_length_s,
        }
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
