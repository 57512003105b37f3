"""What a 2-D keypoint detector reports, faults included, for each frame of a demo recording.

From the true 3-D motion this builds the per-frame detections that the writers serialise: pixels
(pinhole projection plus jitter), probabilities, and the faults real captures have:

- runs of missed detections (the speaker absent for 0.1-0.5 s; one run longer than 0.3 s);
- jitter (Gaussian pixel noise, larger on the hands);
- low-confidence hands (runs where one hand's probabilities fall below 0.2);
- a second person crossing the background for a few seconds, listed before the speaker in some
  messages;
- a few dropped frames (no message at all);
- for the file that carries them, duplicate and out-of-order header stamps.

Points outside the image, or not detected, are reported as OpenPose does: x = y = prob = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gesturedata.demo.camera import HEIGHT, WIDTH, project
from gesturedata.demo.speaker import Passerby, SpeakerMotion
from gesturedata.layouts import BODY_25

F64 = npt.NDArray[np.float64]
Bool = npt.NDArray[np.bool_]

__all__ = ["FaultPlan", "Observations", "observe", "plan_faults"]

_N_BODY = len(BODY_25)
JITTER_BODY_PX = 1.2
"""Standard deviation of the pixel jitter on body points."""
JITTER_HAND_PX = 1.6
"""Standard deviation of the pixel jitter on hand points."""
LOW_CONF_MAX = 0.18
"""Highest probability of a hand point in a low-confidence run."""


@dataclass(frozen=True)
class FaultPlan:
    """Where the faults fall, in seconds from the start (windows half-open ``[start, stop)``).

    Attributes
    ----------
    missed
        Windows in which the speaker is not detected.
    low_conf
        ``(start, stop, hand)`` windows in which hand ``"left"``/``"right"`` has low confidence.
    passerby
        The second person's crossing.
    n_dropped
        Number of frames whose message is missing altogether.
    n_duplicates, n_swaps
        Messages written twice with the same stamp, and neighbouring pairs written in the wrong
        order (only in files that ask for stamp faults).
    """

    missed: tuple[tuple[float, float], ...]
    low_conf: tuple[tuple[float, float, str], ...]
    passerby: Passerby
    n_dropped: int = 5
    n_duplicates: int = 3
    n_swaps: int = 3


def plan_faults(rng: np.random.Generator, duration_s: float) -> FaultPlan:
    """Draw where the faults fall in a recording of ``duration_s`` seconds (at least ~20 s)."""
    # missed-detection runs: one of 0.4-0.5 s (a real gap), three of 0.1-0.3 s, well apart
    # the recording is cut into slots and each fault takes a different slot, so none overlap
    lengths = [float(rng.uniform(0.4, 0.5)), *rng.uniform(0.1, 0.3, size=3)]
    slot = duration_s / 24.0
    slots = np.sort(rng.choice(np.arange(1, 23), size=4, replace=False))
    missed = tuple(
        (s := float(slot * k + rng.uniform(0.0, 0.3 * slot)), s + length)
        for k, length in zip(slots, rng.permutation(lengths), strict=True)
    )
    low = []
    slot = duration_s / 30.0
    for k in np.sort(rng.choice(np.arange(1, 29), size=6, replace=False)):
        start = float(slot * k + rng.uniform(0.0, 0.5 * slot))
        low.append((start, start + float(rng.uniform(0.3, 1.2)), ("left", "right")[k % 2]))
    cross = float(rng.uniform(3.5, 5.0))
    start = float(rng.uniform(0.25, 0.7) * (duration_s - cross))
    rtl = rng.uniform() < 0.5
    passerby = Passerby(start, cross, y_from_m=1.7 if rtl else -1.7, y_to_m=-1.7 if rtl else 1.7)
    return FaultPlan(missed, tuple(low), passerby)


@dataclass(frozen=True, eq=False)
class Observations:
    """Detections of one recording, frame by frame (N frames at a fixed rate).

    Point arrays are in ``BODY_25+HANDS`` order (body, left hand, right hand); pixels are (u, v)
    with 0, 0 and probability 0 where a point is not reported.

    Attributes
    ----------
    times_s
        (N,) frame times, seconds from the start.
    truth_m
        (N, 67, 3) the speaker's true points, optical frame, metres.
    pixels, prob
        (N, 67, 2) reported pixels and (N, 67) probabilities of the speaker.
    detected
        (N,) whether the speaker is reported in the frame.
    passerby_present
        (N,) whether the second person is reported.
    passerby_truth_m, passerby_pixels, passerby_prob
        The second person's true points, reported pixels and probabilities (zeros where absent).
    passerby_first
        (N,) whether the second person comes before the speaker in the frame's list.
    dropped
        (N,) frames with no message at all.
    duplicated, swapped
        (N,) frames written twice; frames written after the next frame (stamp faults).
    """

    times_s: F64
    truth_m: F64
    pixels: F64
    prob: F64
    detected: Bool
    passerby_present: Bool
    passerby_truth_m: F64
    passerby_pixels: F64
    passerby_prob: F64
    passerby_first: Bool
    dropped: Bool
    duplicated: Bool
    swapped: Bool


def _in_windows(t: F64, windows: tuple[tuple[float, float], ...]) -> Bool:
    out = np.zeros(t.shape, dtype=bool)
    for a, b in windows:
        out |= (t >= a) & (t < b)
    return out


def _report(rng: np.random.Generator, truth_m: F64, base_prob: F64) -> tuple[F64, F64]:
    """Project, jitter, and zero what falls outside the image or behind the camera."""
    n, k, _ = truth_m.shape
    px = project(truth_m)
    sigma = np.where(np.arange(k) < _N_BODY, JITTER_BODY_PX, JITTER_HAND_PX)
    px = px + rng.normal(size=(n, k, 2)) * sigma[None, :, None]
    prob = np.clip(base_prob + rng.normal(0.0, 0.04, size=(n, k)), 0.05, 0.99)
    inside = (
        (truth_m[..., 2] > 0.1)
        & (px[..., 0] >= 0)
        & (px[..., 0] <= WIDTH - 1)
        & (px[..., 1] >= 0)
        & (px[..., 1] <= HEIGHT - 1)
    )
    # about 1% of single points are missed by the detector
    inside &= rng.uniform(size=(n, k)) > 0.01
    prob = np.where(inside, prob, 0.0)
    px = np.where(inside[..., None], px, 0.0)
    return px, prob


def _flags(rng: np.random.Generator, n: int, count: int, exclude: Bool, offset: int) -> Bool:
    """``count`` frames out of every 10th (from ``offset``) frame not in ``exclude`` nor before one
    (so flagged frames never touch each other or an excluded frame)."""
    out = np.zeros(n, dtype=bool)
    grid = np.arange(offset, n - 1, 10)
    candidates = grid[~exclude[grid] & ~exclude[grid + 1]]
    if count and len(candidates):
        out[rng.choice(candidates, size=min(count, len(candidates)), replace=False)] = True
    return out


def observe(
    motion: SpeakerMotion,
    plan: FaultPlan,
    times_s: F64,
    rng: np.random.Generator,
    *,
    stamp_faults: bool = False,
) -> Observations:
    """Detections of ``motion`` at ``times_s`` with the faults of ``plan``.

    Parameters
    ----------
    motion
        The speaker.
    plan
        Where the faults fall.
    times_s
        (N,) frame times, seconds from the start (a fixed rate).
    rng
        Random generator for jitter, probabilities and the choice of faulty frames.
    stamp_faults
        Also mark duplicate and out-of-order frames.
    """
    t = np.asarray(times_s, dtype=np.float64)
    n = t.shape[0]
    k = motion.keypoints(t[:1]).shape[1]
    truth = motion.keypoints(t)
    # per-point base confidence: body steadier than hands, face points are not reported
    base = np.concatenate([rng.uniform(0.6, 0.95, _N_BODY), rng.uniform(0.45, 0.85, k - _N_BODY)])
    base = np.broadcast_to(base, (n, k)).copy()
    for a, b, hand in plan.low_conf:
        rows = (t >= a) & (t < b)
        lo = _N_BODY if hand == "left" else _N_BODY + 21
        base[rows, lo : lo + 21] = rng.uniform(0.03, LOW_CONF_MAX - 0.06, (int(rows.sum()), 21))
    pixels, prob = _report(rng, truth, base)
    low_rows = np.zeros((n, k), dtype=bool)
    for a, b, hand in plan.low_conf:
        lo = _N_BODY if hand == "left" else _N_BODY + 21
        low_rows[(t >= a) & (t < b), lo : lo + 21] = True
    prob = np.where(low_rows & (prob > 0), np.minimum(prob, LOW_CONF_MAX), prob)
    detected = ~_in_windows(t, plan.missed)
    pb = plan.passerby
    present = pb.visible(t)
    pb_truth = np.zeros_like(truth)
    pb_px = np.zeros_like(pixels)
    pb_prob = np.zeros_like(prob)
    if present.any():
        pb_truth[present] = pb.keypoints(t[present])
        pb_base = np.concatenate([rng.uniform(0.3, 0.7, _N_BODY), np.full(k - _N_BODY, 0.12)])
        pb_px[present], pb_prob[present] = _report(
            rng, pb_truth[present], np.broadcast_to(pb_base, (int(present.sum()), k))
        )
        # a walker at the image border is not reported until enough of them is visible
        present &= (pb_prob[:, :_N_BODY] > 0).sum(axis=1) >= 8
        pb_px[~present] = 0.0
        pb_prob[~present] = 0.0
    first = present & (rng.uniform(size=n) < 0.5)
    dropped = _flags(rng, n, plan.n_dropped, ~detected, 3)
    dup = _flags(rng, n, plan.n_duplicates if stamp_faults else 0, dropped, 6)
    swapped = _flags(rng, n, plan.n_swaps if stamp_faults else 0, dropped | dup, 8)
    return Observations(
        times_s=t,
        truth_m=truth,
        pixels=pixels,
        prob=prob,
        detected=detected,
        passerby_present=present,
        passerby_truth_m=pb_truth,
        passerby_pixels=pb_px,
        passerby_prob=pb_prob,
        passerby_first=first,
        dropped=dropped,
        duplicated=dup,
        swapped=swapped,
    )
