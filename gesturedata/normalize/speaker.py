"""Tracking people across frames and picking the speaker."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from gesturedata import layouts
from gesturedata.errors import NormalizeError
from gesturedata.normalize._tracking import frame_links, merge_tracklets, tracklet_labels
from gesturedata.types import F64, KeypointSequence, PeopleSequence

__all__ = ["pick_speaker", "track_people"]


_TORSO = ("Neck", "LShoulder", "RShoulder", "MidHip", "LHip", "RHip")
_MAX_LOST_S = 1.0  # a track unseen for longer no longer takes detections
_GATE = 1.0  # largest match distance, in units of the median torso size


def _torso_indices(layout: str) -> list[int]:
    pts = layouts.layout_points(layout)
    idx = [i for i, n in enumerate(pts) if n in _TORSO]
    return idx or list(range(len(pts)))


def _torso_size(torso: F64) -> float:
    """Median distance between torso points over all detections (the matching scale)."""
    valid = np.asarray(~np.isnan(torso).any(axis=-1))  # (T, P, M)
    n = valid.sum(axis=2)
    centre = np.where(valid[..., None], torso, 0.0).sum(axis=2) / np.maximum(n, 1)[..., None]
    spread = np.where(valid, np.linalg.norm(np.nan_to_num(torso) - centre[:, :, None], axis=-1), 0)
    per = spread.sum(axis=2) / np.maximum(n, 1)
    good = per[(n >= 2) & (per > 0)]
    return 2.0 * float(np.median(good)) if good.size else 1.0


def track_people(people: PeopleSequence) -> npt.NDArray[np.int32]:
    """Assign each person slot of each frame to a track (an identity over frames).

    Two stages. (1) Consecutive frames are linked by the assignment minimising the mean distance
    between torso points (neck, shoulders, hips), pairs farther apart than the median torso
    size left unlinked — for all frame pairs at once (slot permutations enumerated up to five
    slots; per-frame ``scipy.optimize.linear_sum_assignment`` beyond). Chains of links are
    tracklets. (2) Tracklets broken by missed detections are joined into tracks with the
    Hungarian method on the distance between a tracklet's first torso and each recently ended
    track's last torso predicted at its velocity (a track unseen for over 1 s is not continued).
    Using the whole torso rather than one centroid, and the velocity across gaps, keeps a person
    walking past from taking over a standing speaker where their centroids cross.

    Returns
    -------
    (T, P) int32 track id per slot, -1 for an empty slot.
    """
    ti = _torso_indices(people.layout)
    torso = people.points[:, :, ti, :].astype(np.float64)  # (T, P, M, D)
    present = np.asarray(
        ~np.isnan(people.points).all(axis=(2, 3)) & ~np.isnan(torso).all(axis=(2, 3))
    )
    scale = _torso_size(torso)
    gate = _GATE * scale
    links = frame_links(torso, present, gate)
    labels = tracklet_labels(links, present)
    return merge_tracklets(labels, torso, people.times, gate, _MAX_LOST_S)


def _offcentre(people: PeopleSequence) -> F64:
    """(T, P) off-centre distance of each slot's mean point, 0 at the centre, ~1 at the border."""
    pts = people.points.astype(np.float64)
    valid = np.asarray(~np.isnan(pts).any(axis=-1))
    n = np.maximum(valid.sum(axis=2), 1)[..., None]
    c = np.where(valid[..., None], pts, 0.0).sum(axis=2) / n
    if people.space == "pixel" and people.image_size:
        w = people.image_size[0]
        return np.asarray(np.abs(c[..., 0] - 0.5 * w) / (0.5 * w), dtype=np.float64)
    if people.space == "normalized":
        return np.asarray(np.abs(c[..., 0] - 0.5) / 0.5, dtype=np.float64)
    if people.space == "metric" and c.shape[-1] == 3:
        # camera optical frame: angle off the optical axis, horizontal, over ~45 degrees
        off = np.abs(np.arctan2(c[..., 0], np.abs(c[..., 2]))) / (np.pi / 4)
        return np.asarray(off, dtype=np.float64)
    return np.zeros(c.shape[:2])


def pick_speaker(people: PeopleSequence, *, person: int | None = None) -> KeypointSequence:
    """One person's keypoints from a multi-person sequence.

    People are tracked across frames (:func:`track_people`); the speaker is the track with the
    highest score ``presence − 0.5 · mean off-centre distance``, where presence is the fraction of
    frames it is seen in and the off-centre distance is 0 at the image centre and 1 at its side
    edge (pixels and normalised coordinates; metric camera-frame points use the horizontal
    angle off the optical axis over 45°).

    Parameters
    ----------
    people
        (T, P, K, D) detections.
    person
        Track index to take instead (tracks are numbered in order of first appearance).

    Returns
    -------
    KeypointSequence
        (T, K, D) points, NaN (confidence 0) where the speaker is not seen; ``person`` is the
        track index, None when the sequence has a single slot.

    Raises
    ------
    NormalizeError
        No frames or no detection; ``person`` out of range (the message lists the tracks).
    """
    src = people.provenance.file or "the keypoint stream"
    if people.n_frames == 0 or people.n_slots == 0:
        raise NormalizeError(f"{src} holds no keypoint frames", path=people.provenance.file)
    if people.n_slots == 1:
        if person not in (None, 0):
            raise NormalizeError(
                f"{src} has one person; --person {person} is out of range (use 0)",
                field="person",
                value=person,
            )
        chosen: int | None = None
        pts = people.points[:, 0]
        conf = people.confidence[:, 0]
        n_tracks = 1
        score = {0: float(np.mean(~np.isnan(pts).all(axis=(1, 2))))}
    else:
        ids = track_people(people)
        n_tracks = int(ids.max()) + 1
        if n_tracks == 0:
            raise NormalizeError(f"{src}: no person detected in any frame", path=src)
        off = _offcentre(people)
        counts = np.bincount(ids[ids >= 0], minlength=n_tracks)
        offsum = np.bincount(ids[ids >= 0], weights=off[ids >= 0], minlength=n_tracks)
        presence = counts / people.n_frames
        mean_off = np.divide(offsum, counts, out=np.ones(n_tracks), where=counts > 0)
        scores = presence - 0.5 * np.nan_to_num(mean_off, nan=1.0)
        score = {k: float(s) for k, s in enumerate(scores)}
        if person is None:
            chosen = int(np.argmax(scores))
        elif 0 <= person < n_tracks:
            chosen = int(person)
        else:
            listing = ", ".join(
                f"{k} (seen in {int(counts[k])} frames)" for k in range(min(n_tracks, 20))
            )
            raise NormalizeError(
                f"{src}: person {person} is out of range; {n_tracks} people were tracked: "
                f"{listing}",
                field="person",
                value=person,
            )
        frame, slot = np.nonzero(ids == chosen)
        pts = np.full(people.points.shape[:1] + people.points.shape[2:], np.nan, np.float32)
        conf = np.zeros(people.confidence.shape[:1] + people.confidence.shape[2:], np.float32)
        pts[frame] = people.points[frame, slot]
        conf[frame] = people.confidence[frame, slot]
    return KeypointSequence(
        times=people.times,
        start_ns=people.start_ns,
        points=pts,
        confidence=conf,
        layout=people.layout,
        space=people.space,
        frame_id=people.frame_id,
        person=chosen,
        segments=None,
        provenance=people.provenance.with_step(
            "pick_speaker",
            person=chosen,
            requested=person,
            tracks=n_tracks,
            score=score.get(chosen or 0, float("nan")),
        ),
        image_size=people.image_size,
    )
