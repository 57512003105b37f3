"""Segment a keypoint recording by hand speed: what ``gesturedata recognize segment`` runs.

Segmentation needs only the hands, so the recording is normalised with only the points the stage
uses as required (:func:`gesturedata.normalize.normalize` with ``core``): the wrists (``LWrist``,
``RWrist``), or, when the body has none, the hand models' wrists (``LHand.Wrist``,
``RHand.Wrist``); a side that is never tracked is left out. The body frame is used when the
skeleton has shoulders and hips (it removes the person's own walking and turning); without them
the source's metric frame is kept — speeds do not depend on the frame's orientation.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gesturedata import layouts
from gesturedata.errors import NormalizeError, RecognitionError
from gesturedata.recognition.motion import SegmentParams
from gesturedata.recognition.segment import DEFAULT_KEYPOINT_PARAMS, Segment
from gesturedata.types import KeypointSequence, PeopleSequence, Recording

__all__ = ["HAND_POINTS", "SegmentationResult", "hand_points", "segment_recording"]

HAND_POINTS: tuple[tuple[str, ...], ...] = (
    ("LWrist", "RWrist"),
    ("LHand.Wrist", "RHand.Wrist"),
)
"""Points tried in order: the body's wrists, then the hand models' wrists."""

DEFAULT_RATE_HZ = 30.0
"""Rate the keypoints are resampled to before segmentation, Hz."""


@dataclass(frozen=True)
class SegmentationResult:
    """Detected gestures of one recording, with what was used to find them.

    Attributes
    ----------
    recording
        Path (or ``provenance.file``) of the recording.
    segments
        Gestures in time order (peak speed in m/s).
    points
        The points whose speed was used.
    frame
        ``"body"`` or the source frame id (when the skeleton has no torso for the body frame).
    levels
        ``rest_level``, ``enter``, ``leave`` (m/s) used.
    params
        The segmentation parameters.
    duration_s
        Time spanned by the normalised keypoints, s.
    """

    recording: str
    segments: list[Segment]
    points: tuple[str, ...]
    frame: str
    levels: dict[str, float]
    params: SegmentParams
    duration_s: float
    rate_hz: float = DEFAULT_RATE_HZ
    extra: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready document (``gesturedata recognize segment --json``): per segment also
        ``above_rest`` (peak speed / rest level) and ``confidence`` (``1 − enter / peak``: 0 at
        the level that starts a gesture, 0.5 at twice it, 0.9 at ten times); ``phases`` (runs of
        :data:`~gesturedata.recognition.phases.PHASES`) when they were asked for."""
        rest = self.levels.get("rest_level", 0.0)
        enter = self.levels.get("enter", 0.0)
        segs = []
        for s in self.segments:
            d: dict[str, Any] = dict(s.as_dict())
            d["above_rest"] = s.peak_speed / rest if rest > 0 else None
            d["confidence"] = max(0.0, 1.0 - enter / s.peak_speed) if s.peak_speed > 0 else 0.0
            segs.append(d)
        out = {
            "recording": self.recording,
            "points": list(self.points),
            "frame": self.frame,
            "rate_hz": self.rate_hz,
            "duration_s": self.duration_s,
            "levels_m_s": self.levels,
            "params": self.params.as_dict(),
            "segments": segs,
        }
        if "phases" in self.extra:
            out["phases"] = self.extra["phases"]
        return out


def _tracked(people: PeopleSequence, name: str) -> bool:
    """Whether the point is in the layout and has any finite, confident sample."""
    try:
        i = layouts.index(people.layout, name)
    except KeyError:
        return False
    pts = people.points[..., i, :]
    ok = np.isfinite(pts).all(axis=-1) & (people.confidence[..., i] > 0)
    return bool(ok.any())


def hand_points(people: PeopleSequence, where: str) -> tuple[str, ...]:
    """The hand points segmentation uses for these detections (see :data:`HAND_POINTS`).

    Raises
    ------
    RecognitionError
        When neither the wrists nor the hand models' wrists are ever tracked; the message names
        the points looked for and the layout's points.
    """
    for group in HAND_POINTS:
        have = tuple(n for n in group if _tracked(people, n))
        if have:
            return have
    wanted = ", ".join(n for g in HAND_POINTS for n in g)
    raise RecognitionError(
        f"{where}: segmentation by hand speed needs a tracked wrist ({wanted}); layout "
        f"{people.layout} has {', '.join(layouts.layout_points(people.layout))}, and none of the "
        "wrists has a valid sample — record the hands, or segment a joint trajectory instead",
        path=where,
        field="points",
        value=wanted,
    )


def _normalise(rec: Recording, core: tuple[str, ...], rate_hz: float) -> KeypointSequence:
    from gesturedata.normalize import NormalizeParams, normalize

    try:
        return normalize(rec, NormalizeParams(core=core), rate_hz=rate_hz)
    except NormalizeError as err:
        if err.field not in ("layout", "torso"):
            raise
    # no torso for the body frame: the source frame's metric points carry the same speeds
    return normalize(rec, NormalizeParams(core=core, body_frame=False), rate_hz=rate_hz)


def segment_recording(
    source: str | Path | Recording,
    params: SegmentParams | None = None,
    *,
    rate_hz: float = DEFAULT_RATE_HZ,
    phases: bool = False,
) -> SegmentationResult:
    """Gesture intervals of a keypoint recording by wrist speed.

    Parameters
    ----------
    source
        A recording path (read with :func:`gesturedata.ingest.read`) or what it returned.
    params
        Default :data:`~gesturedata.recognition.segment.DEFAULT_KEYPOINT_PARAMS`.
    rate_hz
        Resampling rate before segmentation, Hz.
    phases
        Also label the five gesture phases inside the units
        (:func:`~gesturedata.recognition.phases.label_phases`): ``extra["phases"]`` (runs),
        ``extra["phase_times"]`` and ``extra["phase_labels"]`` (per frame).

    Returns
    -------
    SegmentationResult
        Segments in seconds from the recording start, peak speeds in m/s.

    Raises
    ------
    RecognitionError
        A recording without keypoints, or without any tracked wrist.
    """
    if isinstance(source, Recording):
        rec = source
    else:
        from gesturedata.ingest import read

        rec = read(source)
    where = rec.path or "the recording"
    if rec.people is None:
        raise RecognitionError(
            f"{where} holds no keypoints (format {rec.format}); segmentation by hand speed needs "
            "a keypoint recording (joint-state recordings: gesturedata convert --moving-only)",
            path=rec.path or None,
            field="keypoints",
        )
    pts = hand_points(rec.people, where)
    seq = _normalise(rec, pts, rate_hz)
    p = params or DEFAULT_KEYPOINT_PARAMS
    from gesturedata.recognition.motion import bridge_gaps
    from gesturedata.recognition.segment import joint_speeds, segment_motion

    idx = [layouts.index(seq.layout, n) for n in pts]
    xyz = seq.points[:, idx, :].astype(np.float64)
    ids = bridge_gaps(seq.times, seq.segments, p.max_gap_s)
    speeds = joint_speeds(seq.times, xyz, ids)
    segs, levels = segment_motion(
        seq.times,
        speeds,
        p,
        channels=pts,
        segments=ids,
        positions=xyz,
    )
    extra: dict[str, Any] = {}
    if phases:
        extra = _phases(seq.times, speeds, xyz, ids, segs, p, levels)
    return SegmentationResult(
        recording=str(rec.path),
        segments=segs,
        points=pts,
        frame=seq.frame_id or "source",
        levels=levels,
        params=p,
        duration_s=float(seq.times[-1] - seq.times[0]) if seq.n_frames else 0.0,
        rate_hz=rate_hz,
        extra=extra,
    )


def _phases(
    times: np.ndarray,
    speeds: np.ndarray,
    xyz: np.ndarray,
    ids: np.ndarray,
    segs: list[Segment],
    p: SegmentParams,
    levels: dict[str, float],
) -> dict[str, Any]:
    """Per-frame phases and their runs (see :mod:`gesturedata.recognition.phases`)."""
    from gesturedata.recognition.motion import rest_pose_distance, smooth
    from gesturedata.recognition.phases import label_phases, phase_runs

    fastest = np.nan_to_num(speeds).max(axis=1) if speeds.shape[1] else np.zeros(times.size)
    same = np.diff(ids) == 0
    dt = float(np.median(np.diff(times)[same])) if same.any() else 1.0
    s = smooth(fastest, ids, round(p.smooth_s / dt) if p.smooth_s > 0 else 1)
    units = [(g.start_index, g.stop_index) for g in segs]
    outside = np.ones(times.size, bool)
    for a, b in units:
        outside[a:b] = False
    dist = rest_pose_distance(xyz, outside)
    labels = label_phases(times, s, dist, units, levels["leave"])
    return {
        "phases": phase_runs(times, labels),
        "phase_times": times,
        "phase_labels": labels,
    }
