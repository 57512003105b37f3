"""MediaPipe image landmarks lifted to metric 3-D keypoints (monocular: no depth camera).

MediaPipe's image landmarks hold ``x`` and ``y`` normalised by the image width and height and a
relative depth ``z`` (hip midpoint = 0 for the body, the wrist for a hand, "roughly the scale of
x"). Three numbers are needed to turn them into a 3-D body:

aspect ``a`` = image width / height
    Given (``image_size``) or estimated from the recording: the ``a`` (and depth scale) under
    which the body's constant-length segments (upper arms, forearms, shoulder and hip width,
    torso sides) vary least over time, i.e. the least summed variance of their log lengths over
    the frames where both arms are visible (a grid search). Too few such frames: an error asking
    for ``--image-size``.
depth scale ``k``
    ``z`` in units of ``a * k`` image heights; estimated with the aspect (with it where the
    aspect is given), or :data:`DEPTH_SCALE_PRIOR` where too few frames show both arms.
metric scale
    Metres per image height, from a body prior: the median shoulder width (landmarks 11-12) is
    :data:`SHOULDER_WIDTH_M`.

The lifted points are ``s * ((x - 0.5) * a, y - 0.5, z * a * k)``: metres, camera-centred,
x to the image right, y down, z away from the camera (MediaPipe's world axes, so the body frame
is found the same way as for world landmarks); a hand's depth is placed at the body wrist's.
Measured against the world landmarks of the shared FLESH trials (docs/ingest.md): arm joint
angles after retargeting 3.9 deg apart at the median.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from gesturedata.errors import IngestError
from gesturedata.types import F64

__all__ = [
    "CONFIDENT_RANGE",
    "DEPTH_SCALE_PRIOR",
    "MIN_FRAMES",
    "SHOULDER_WIDTH_M",
    "Lift",
    "estimate_lift",
    "lift_landmarks",
]


SHOULDER_WIDTH_M = 0.36
"""Body prior of the metric scale: distance of MediaPipe's shoulder landmarks, metres (adult
biacromial breadth is 0.36-0.40 m; the landmarks sit a little inside the acromion)."""

DEPTH_SCALE_PRIOR = 0.28
"""Depth scale ``k`` used where the recording cannot tell (MediaPipe's world z is 0.28 x its
image z in image-width units on the shared FLESH trials, fitted over all their frames)."""

MIN_FRAMES = 30
"""Frames with both arms visible needed to estimate the aspect and depth scale."""

ESTIMATE_FRAMES = 1000
"""At most this many of those frames (evenly spaced) enter the estimate: its cost stays that of
a minute of video however long the recording."""

VISIBLE = 0.8
"""Landmark visibility from which a segment's length is used."""

_BONES = ((11, 13), (12, 14), (13, 15), (14, 16), (11, 12), (23, 24), (11, 23), (12, 24))
"""Constant-length segments: upper arms, forearms, shoulder width, hip width, torso sides."""
_ARMS = (11, 12, 13, 14, 15, 16)
_ASPECTS = np.exp(np.linspace(np.log(0.25), np.log(4.0), 41))
_DEPTHS = np.exp(np.linspace(np.log(0.03), np.log(2.0), 36))
"""The coarse grid (log steps of 7 % and 12.8 %); the best cell is refined on a 21 x 21 grid
spanning its neighbours (steps of 0.7 % and 1.3 %)."""
_FINE = 21
_NEAR = 1.10
"""The aspect's range: where the least cost is within 10 % of the best."""

CONFIDENT_RANGE = 1.5
"""An estimated aspect is of high confidence when its range spans at most this ratio."""


@dataclass(frozen=True)
class Lift:
    """How image landmarks were lifted (recorded as the ``monocular_lift`` provenance step).

    Attributes
    ----------
    aspect
        Image width / height used.
    aspect_source
        ``"image_size"`` (given) or ``"estimated"`` (from the recording).
    aspect_range
        (low, high): aspects whose cost is within 10 % of the best (the given aspect twice).
    depth_scale
        ``k``: z in units of ``aspect * k`` image heights.
    depth_source
        ``"estimated"`` or ``"prior"``.
    metres_per_height
        Metres per image height (from :data:`SHOULDER_WIDTH_M`).
    frames_used
        Frames with both arms visible the estimate used.
    confidence
        ``"high"`` (the aspect given, or its range's high end at most
        :data:`CONFIDENT_RANGE` x the low end) or ``"low"``.
    """

    aspect: float
    aspect_source: str
    aspect_range: tuple[float, float]
    depth_scale: float
    depth_source: str
    metres_per_height: float
    frames_used: int
    confidence: str

    def step(self) -> dict[str, Any]:
        """The provenance step's parameters."""
        return {
            "depth": "monocular",
            "aspect": round(self.aspect, 4),
            "aspect_source": self.aspect_source,
            "aspect_range": [round(self.aspect_range[0], 4), round(self.aspect_range[1], 4)],
            "depth_scale": round(self.depth_scale, 4),
            "depth_source": self.depth_source,
            "metres_per_height": round(self.metres_per_height, 5),
            "scale_prior": f"shoulder width {SHOULDER_WIDTH_M} m",
            "frames_used": self.frames_used,
            "confidence": self.confidence,
        }


def _segments(lm: F64) -> tuple[F64, npt.NDArray[np.bool_], int]:
    """Squared components (B, N, 3) of the segments over the frames with both arms visible,
    which of them are visible (B, N), and N."""
    vis = np.nan_to_num(lm[..., 3], nan=0.0)
    arms = (vis[:, list(_ARMS)] > VISIBLE).all(axis=1) & np.isfinite(lm[:, _ARMS, :3]).all(
        axis=(1, 2)
    )
    sel = lm[arms]
    if sel.shape[0] > ESTIMATE_FRAMES:
        sel = sel[np.linspace(0, sel.shape[0] - 1, ESTIMATE_FRAMES).astype(np.intp)]
    s = np.array([b[0] for b in _BONES])
    e = np.array([b[1] for b in _BONES])
    d = sel[:, e, :3] - sel[:, s, :3]  # (N, B, 3)
    ok = (sel[:, s, 3] > VISIBLE) & (sel[:, e, 3] > VISIBLE) & np.isfinite(d).all(axis=-1)
    d2 = np.where(ok[..., None], d, 0.0) ** 2
    return np.moveaxis(d2, 1, 0), ok.T, int(arms.sum())


def _around(grid: F64, best: int) -> F64:
    """A fine grid spanning the neighbours of coarse cell ``best`` of ``grid``."""
    lo = np.log(grid[max(best - 1, 0)])
    hi = np.log(grid[min(best + 1, grid.size - 1)])
    return np.exp(np.linspace(lo, hi, _FINE))


def _costs(d2: F64, ok: npt.NDArray[np.bool_], aspects: F64, depths: F64) -> F64:
    """(A, K) summed variance over frames of each segment's log length."""
    out = np.zeros((aspects.size, depths.size))
    for b in range(d2.shape[0]):
        m = ok[b]
        if m.sum() < 2:
            continue
        x2, y2, z2 = (d2[b, m, i] for i in range(3))
        for i, a in enumerate(aspects):
            sq = a * a * x2[None] + y2[None] + (a * a * depths * depths)[:, None] * z2[None]
            out[i] += (0.5 * np.log(np.maximum(sq, 1e-12))).var(axis=1)
    return out


def estimate_lift(
    lm: F64, *, image_size: tuple[int, int] | None = None, path: Path | None = None
) -> Lift:
    """The aspect, depth scale and metric scale of a trial's body landmarks.

    Parameters
    ----------
    lm
        (T, 33, 4) image landmarks: x, y (normalised to the image), z (relative depth),
        visibility; NaN where missing.
    image_size
        (width, height) in pixels, when known.
    path
        The trial, named in errors.

    Returns
    -------
    Lift

    Raises
    ------
    IngestError
        Fewer than :data:`MIN_FRAMES` frames with both arms visible and no ``image_size``.
    """
    d2, ok, n = _segments(lm)
    where = path.name if path is not None else "the trial"
    if image_size is not None:
        w, h = image_size
        if w <= 0 or h <= 0:
            raise IngestError(f"image size {w}x{h} must be positive (WIDTHxHEIGHT in pixels)")
        aspect = w / h
        if n >= MIN_FRAMES:
            coarse = _costs(d2, ok, np.array([aspect]), _DEPTHS)[0]
            fine = _around(_DEPTHS, int(np.argmin(coarse)))
            costs = _costs(d2, ok, np.array([aspect]), fine)[0]
            depth, depth_source = float(fine[int(np.argmin(costs))]), "estimated"
        else:
            depth, depth_source = DEPTH_SCALE_PRIOR, "prior"
        lift = Lift(aspect, "image_size", (aspect, aspect), depth, depth_source, 1.0, n, "high")
    else:
        if n < MIN_FRAMES:
            raise IngestError(
                f"{where}: image landmarks, and only {n} frames show both arms (at least "
                f"{MIN_FRAMES} are needed to estimate the image's aspect ratio); pass "
                "--image-size WIDTHxHEIGHT (Python: image_size=(w, h)) with the video's size",
                path=path,
                field="image_size",
            )
        coarse = _costs(d2, ok, _ASPECTS, _DEPTHS)
        i, k = np.unravel_index(int(np.argmin(coarse)), coarse.shape)
        fine_a, fine_k = _around(_ASPECTS, int(i)), _around(_DEPTHS, int(k))
        costs = _costs(d2, ok, fine_a, fine_k)
        fi, fk = np.unravel_index(int(np.argmin(costs)), costs.shape)
        least = float(costs[fi, fk])
        # the range: the aspects (coarse and fine) within 10 % of the least cost
        near = np.concatenate([
            _ASPECTS[coarse.min(axis=1) <= _NEAR * least],
            fine_a[costs.min(axis=1) <= _NEAR * least],
        ])  # fmt: skip
        lo, hi = float(near.min()), float(near.max())
        aspect = float(fine_a[fi])
        confidence = "high" if hi <= CONFIDENT_RANGE * lo else "low"
        lift = Lift(aspect, "estimated", (lo, hi), float(fine_k[fk]), "estimated", 1.0, n,
                    confidence)  # fmt: skip
    width = np.hypot(
        (lm[:, 11, 0] - lm[:, 12, 0]) * lift.aspect,
        np.hypot(lm[:, 11, 1] - lm[:, 12, 1], (lm[:, 11, 2] - lm[:, 12, 2]) * lift.aspect
                 * lift.depth_scale),
    )  # fmt: skip
    seen = (np.nan_to_num(lm[:, [11, 12], 3]) > VISIBLE).all(axis=1) & np.isfinite(width)
    if not seen.any():
        raise IngestError(
            f"{where}: no frame shows both shoulders, so the metric scale (shoulder width "
            f"{SHOULDER_WIDTH_M} m) cannot be set",
            path=path,
        )
    scale = SHOULDER_WIDTH_M / float(np.median(width[seen]))
    return Lift(
        lift.aspect, lift.aspect_source, lift.aspect_range, lift.depth_scale, lift.depth_source,
        scale, lift.frames_used, lift.confidence,
    )  # fmt: skip


def lift_landmarks(body: F64, hands: F64, lift: Lift) -> tuple[F64, F64]:
    """Body and hand image landmarks as metric 3-D points.

    Parameters
    ----------
    body
        (T, 33, 3+) image landmarks (x, y, z[, visibility]).
    hands
        (T, 42, 3) hand image landmarks (left 21, right 21; z relative to each hand's wrist);
        NaN where missing.
    lift
        From :func:`estimate_lift`.

    Returns
    -------
    body_m, hands_m
        (T, 33, 3) and (T, 42, 3) metres, camera-centred, x right, y down, z away; a hand's
        wrist at the depth of the body's wrist of its side (landmarks 15 left, 16 right).
    """
    a, k, s = lift.aspect, lift.depth_scale, lift.metres_per_height
    scale = np.array([a * s, s, a * k * s])
    centre = np.array([0.5, 0.5, 0.0])
    body_m = (body[..., :3] - centre) * scale
    hands_m = (hands[..., :3] - centre) * scale
    for lo, wrist in ((0, 15), (21, 16)):
        hands_m[:, lo : lo + 21, 2] += body_m[:, wrist, 2][:, None]
    return body_m, hands_m
