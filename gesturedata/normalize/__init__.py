"""Normalise: raw keypoints → one speaker's clean, metric 3D keypoints in the body frame.

Each step is a pure function from a sequence to a new sequence that records its parameters (and
what it counted) with :meth:`~gesturedata.types.Provenance.with_step`. :func:`normalize` chains
them in this order:

1. :func:`pick_speaker` — track people over frames, keep the speaker (``person`` overrides);
2. :func:`mask_low_confidence` — points below a confidence threshold become missing;
3. :func:`lift_to_3d` — 2D pixels + aligned depth + intrinsics → metres (camera optical frame),
   then :func:`despike_depth` — depths that jump off the body for a frame or two (the wall
   behind a wrist, the side of the head behind an ear) moved back to the local median along
   their rays; both skipped for 3D input;
4. :func:`to_body_frame` — origin neck, X forward, Y the person's left, Z up (docs/normalize.md);
5. :func:`fill_gaps` — interpolate gaps up to ``max_gap_s``; longer gaps of the arms or torso
   split the recording into segments;
6. :func:`lowpass` — zero-phase Butterworth at the native rate (also the anti-alias filter);
7. :func:`resample` — a uniform grid at ``rate_hz`` per segment, from the real timestamps.

Filtering the body-frame points rather than the camera-frame ones removes trembling of the
limbs relative to the torso, which is what the joint angles see. The parameters of the steps are
one :class:`NormalizeParams` (:mod:`.normalize_params`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gesturedata.errors import NormalizeError
from gesturedata.normalize.body_frame import (
    CONVENTIONS,
    Convention,
    convention_for,
    masked_body_frame,
    to_body_frame,
)
from gesturedata.normalize.clean import CORE_POINTS, fill_gaps, low_confidence, mask_low_confidence
from gesturedata.normalize.despike import despike_depth
from gesturedata.normalize.filtering import (
    DEFAULT_CUTOFF_HZ,
    default_cutoff_hz,
    lowpass,
    resample,
)
from gesturedata.normalize.lift import lift_to_3d, pixels_to_rays
from gesturedata.normalize.normalize_params import DEFAULT_CONFIDENCE, NormalizeParams
from gesturedata.normalize.speaker import pick_speaker, track_people
from gesturedata.types import DEFAULT_RATE_HZ, KeypointSequence, Recording

__all__ = [
    "CONVENTIONS",
    "CORE_POINTS",
    "DEFAULT_CONFIDENCE",
    "DEFAULT_CUTOFF_HZ",
    "Convention",
    "NormalizeParams",
    "convention_for",
    "default_cutoff_hz",
    "despike_depth",
    "fill_gaps",
    "lift_to_3d",
    "lowpass",
    "mask_low_confidence",
    "normalize",
    "pick_speaker",
    "pixels_to_rays",
    "resample",
    "to_body_frame",
    "track_people",
]


def normalize(
    rec: Recording,
    params: NormalizeParams | None = None,
    *,
    rate_hz: float = DEFAULT_RATE_HZ,
) -> KeypointSequence:
    """Clean one recording's keypoints into the speaker's body-frame motion.

    Parameters
    ----------
    rec
        What :func:`gesturedata.ingest.read` returned; needs ``people``, and for 2D keypoints
        also ``depth`` and ``camera_info``.
    params
        Speaker choice, confidence threshold, longest gap filled (s), low-pass cutoff (Hz),
        depth window (pixels), source convention, core points and whether to go to the body
        frame (:class:`NormalizeParams`; default its defaults).
    rate_hz
        Output frame rate, Hz.

    Returns
    -------
    KeypointSequence
        (T', K, 3) float32 metres in the body frame (``frame_id="body"``), uniform at ``rate_hz``
        within each segment, ``segments`` set; provenance lists every step with its parameters.

    Raises
    ------
    NormalizeError
        No keypoints; 2D keypoints without depth or camera info; and the steps' own errors.
    """
    p = params if params is not None else NormalizeParams()
    person, confidence_threshold, max_gap_s = p.person, p.confidence_threshold, p.max_gap_s
    cutoff_hz, window_px, convention, core = p.cutoff_hz, p.window_px, p.convention, p.core
    body_frame = p.body_frame
    src = rec.path
    if rec.people is None:
        raise NormalizeError(
            f"{src} holds no keypoints to normalise (format {rec.format}); pass --topic with a "
            "keypoint topic",
            path=src,
            field="keypoints",
        )
    seq = pick_speaker(rec.people, person=person)
    if body_frame and seq.points.shape[2] == 3 and seq.space == "metric":
        # masking and the body frame in one pass over the points (the same result)
        low, provenance = low_confidence(seq, confidence_threshold)
        seq = masked_body_frame(replace(seq, provenance=provenance), low, convention=convention)
        return _clean(seq, max_gap_s, core, cutoff_hz, rate_hz)
    seq = mask_low_confidence(seq, confidence_threshold)
    if seq.points.shape[2] == 2:
        if rec.depth is None or rec.camera_info is None:
            lacking = " and ".join(
                n
                for n, v in (("depth images", rec.depth), ("camera info", rec.camera_info))
                if v is None
            )
            raise NormalizeError(
                f"{src} has 2D keypoints ({seq.space}) but no {lacking}, so they cannot be lifted "
                "to 3D; record (or pass with --topic) an aligned depth topic and a camera-info "
                "topic, or use 3D keypoints (e.g. OpenPose pose_keypoints_3d, MediaPipe world "
                "landmarks)",
                path=src,
                field="depth/camera_info",
            )
        seq = despike_depth(lift_to_3d(seq, rec.depth, rec.camera_info, window_px=window_px))
    elif seq.space != "metric":
        raise NormalizeError(
            f"{src} has 3D keypoints in {seq.space} space; the body frame needs metres",
            path=src,
            field="space",
            value=seq.space,
        )
    if body_frame:
        seq = to_body_frame(seq, convention=convention)
    return _clean(seq, max_gap_s, core, cutoff_hz, rate_hz)


def _clean(
    seq: KeypointSequence,
    max_gap_s: float,
    core: tuple[str, ...] | None,
    cutoff_hz: float | None,
    rate_hz: float,
) -> KeypointSequence:
    """The steps after the body frame: fill gaps, low-pass, resample."""
    seq = fill_gaps(seq, max_gap_s, core=core)
    if cutoff_hz is None:
        cutoff_hz = default_cutoff_hz(rate_hz)
        seg = seq.segment_ids()
        same = np.diff(seg) == 0
        if same.any():
            fs_in = float(1.0 / np.median(np.diff(seq.times)[same]))
            cutoff_hz = min(cutoff_hz, 0.4 * fs_in)
    seq = lowpass(seq, cutoff_hz)
    return resample(seq, rate_hz)
