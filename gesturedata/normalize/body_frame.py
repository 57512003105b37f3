"""Expressing keypoints in the body frame of the person (docs/normalize.md, `to_body_frame`)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
import numpy.typing as npt

from gesturedata import layouts
from gesturedata.errors import DroppedFramesWarning, GestureDataWarning, NormalizeError
from gesturedata.types import F64, BoolArr, KeypointSequence
from gesturedata.util.threads import map_in_threads, stage_threads

__all__ = ["CONVENTIONS", "Convention", "convention_for", "to_body_frame"]


Convention = Literal["camera_optical", "openpose_pixels", "mediapipe_world"]


@dataclass(frozen=True)
class _Axes:
    """A source frame: its axes expressed in a camera frame with x forward (out of the lens),
    y left, z up (REP-103), and a description."""

    to_rep103: tuple[tuple[float, float, float], ...]
    doc: str


_OPTICAL = ((0.0, 0.0, 1.0), (-1.0, 0.0, 0.0), (0.0, -1.0, 0.0))

CONVENTIONS: dict[str, _Axes] = {
    "camera_optical": _Axes(
        _OPTICAL,
        "camera optical frame (RealSense, ROS *_optical_frame): x right, y down, z forward",
    ),
    "openpose_pixels": _Axes(
        _OPTICAL,
        "OpenPose image axes extended by depth (x right, y down in the image, z into the scene); "
        "lifted points and OpenPose's own 3D output use it",
    ),
    "mediapipe_world": _Axes(
        # MediaPipe world landmarks: x to the image right, y down, z away from the camera
        # (smaller z is closer), origin between the hips: the optical axes, another origin
        _OPTICAL,
        "MediaPipe world landmarks: metres, hip-centred, x image right, y down, z away from camera",
    ),
}
"""Known source conventions. All three are right-handed with y down, so the body frame (built
from the points alone) is the same for each; the convention fixes which way the camera looks, used
to check that the person is upright and facing it (counted as ``facing_away_frames`` and
``upside_down_frames`` in the step, with a warning)."""

_EPS_M = 1e-3  # shorter torso or shoulder line, m: degenerate
_MIN_SIN = 0.1  # sin of the angle between shoulder line and spine below this: collinear


def convention_for(seq: KeypointSequence) -> Convention:
    """The convention a sequence's layout and frame imply (MediaPipe layouts → world)."""
    if seq.layout.startswith("MEDIAPIPE"):
        return "mediapipe_world"
    return "camera_optical"


_THREADED_VALUES = 1 << 20
"""Recordings with more values (frames x points x coordinates) are rotated on two threads."""


def _rotate_into(
    pts: npt.NDArray[np.float32], origin: F64, axes: F64, low: BoolArr | None
) -> npt.NDArray[np.float32]:
    """``axes[t] @ (pts[t, k] - origin[t])`` for all frames and points, in float32; NaN where
    the (T, K) ``low`` is True.

    Computed as ``pts @ axesᵀ − axes @ origin`` (one batched product and a broadcast
    subtraction, no (T, K, 3) temporary for the differences). Long recordings are done in two
    halves of frames on two threads (numpy's products release the GIL; each frame's values are
    the same either way).
    """
    out = np.empty(pts.shape, dtype=np.float32)

    def rows(lo: int, hi: int) -> None:
        a = axes[lo:hi]
        shift = np.einsum("tij,tj->ti", a, origin[lo:hi]).astype(np.float32)
        part = out[lo:hi]
        np.matmul(pts[lo:hi], a.astype(np.float32).transpose(0, 2, 1), out=part)
        for d in range(part.shape[2]):  # one coordinate at a time: long inner loops
            part[:, :, d] -= shift[:, d, None]
        if low is not None:  # masked points: NaN, as if they had been NaN in the input
            part.reshape(-1, part.shape[2])[np.flatnonzero(low[lo:hi])] = np.nan

    t = pts.shape[0]
    threads = stage_threads() if pts.size >= _THREADED_VALUES else 1
    spans = [(0, t // 2), (t // 2, t)] if threads > 1 else [(0, t)]
    map_in_threads(lambda span: rows(*span), spans, threads)
    return out


_TORSO = ("LShoulder", "RShoulder", "LHip", "RHip", "MidHip", "Neck")


def _torso(
    pts: npt.NDArray[np.float32], layout: str, low: BoolArr | None = None
) -> dict[str, F64 | None]:
    """(T, 3) float64 coordinates of the torso points the layout has (None for the others),
    gathered from the (T, K, 3) points in one pass; NaN where ``low`` (T, K) is True."""
    names, idx = [], []
    for name in _TORSO:
        try:
            idx.append(layouts.index(layout, name))
            names.append(name)
        except KeyError:
            continue
    got = np.take(pts, idx, axis=1).astype(np.float64)
    if low is not None:
        got[np.take(low, idx, axis=1)] = np.nan
    out: dict[str, F64 | None] = dict.fromkeys(_TORSO)
    for i, name in enumerate(names):
        out[name] = got[:, i]
    return out


def _mid(a: F64 | None, b: F64 | None) -> F64 | None:
    if a is None or b is None:
        return None
    return 0.5 * (a + b)


def _fallback(first: F64 | None, second: F64) -> F64:
    """Per frame: ``first`` where present, else ``second``."""
    if first is None:
        return second
    return np.where(np.isnan(first.sum(axis=1, keepdims=True)), second, first)


def to_body_frame(
    seq: KeypointSequence, *, convention: Convention | None = None
) -> KeypointSequence:
    """Express metric 3D keypoints in the person's body frame, frame by frame.

    Origin at the neck (the shoulder midpoint when the layout has no neck, as MediaPipe, or the
    neck is missing in a frame); z = unit(Neck − MidHip) (MidHip falls back to the hip midpoint);
    y = unit(LShoulder − RShoulder) made orthogonal to z; x = y × z, forward out of the chest. The
    result is right-handed, X forward, Y the person's left, Z up, metres, ``frame_id="body"``.

    Frames without the torso points, or degenerate ones (torso or shoulder line shorter than
    1 mm, shoulder line within ~6° of the spine) get all points NaN and are counted
    (``missing_torso_frames``, ``degenerate_frames``) with a :class:`DroppedFramesWarning`;
    :func:`~gesturedata.normalize.fill_gaps` then bridges short runs and drops long ones.

    Parameters
    ----------
    seq
        (T, K, 3) metric keypoints in a camera frame of ``convention``.
    convention
        Source convention, a key of :data:`CONVENTIONS`; default from the layout
        (:func:`convention_for`).

    Raises
    ------
    NormalizeError
        Points not metric 3D, the layout lacking shoulders or hips, an unknown convention, or no
        frame at all with a usable torso (the message counts which points were missing).
    """
    return masked_body_frame(seq, None, convention=convention, stacklevel=3)


def masked_body_frame(
    seq: KeypointSequence,
    low: BoolArr | None,
    *,
    convention: Convention | None = None,
    stacklevel: int = 2,
) -> KeypointSequence:
    """:func:`to_body_frame` of ``seq`` with the (T, K) points ``low`` taken as missing (NaN in
    the result), without a masked copy of the input first: the same result as
    :func:`~gesturedata.normalize.mask_low_confidence`, then :func:`to_body_frame` (what
    :func:`~gesturedata.normalize.normalize` does). ``stacklevel`` of the warnings."""
    if seq.frame_id == "body":
        if low is None:
            return seq
        points = seq.points.copy()
        points.reshape(-1, points.shape[2])[np.flatnonzero(low)] = np.nan
        return replace(seq, points=points)
    conv = convention or convention_for(seq)
    if conv not in CONVENTIONS:
        raise NormalizeError(
            f"unknown body-frame convention {conv!r}; known: {', '.join(CONVENTIONS)}",
            field="convention",
            value=conv,
        )
    src = seq.provenance.file or "the keypoint sequence"
    if seq.space != "metric" or seq.points.shape[2] != 3:
        raise NormalizeError(
            f"{src}: the body frame needs metric 3D keypoints, got {seq.space} "
            f"{seq.points.shape[2]}D; lift 2D keypoints with depth and camera info first",
            path=seq.provenance.file or None,
            field="space",
            value=seq.space,
        )
    pts = seq.points  # float32 (T, K, 3); torso vectors below in float64
    torso = _torso(pts, seq.layout, low)
    ls, rs = torso["LShoulder"], torso["RShoulder"]
    hip_mid = _mid(torso["LHip"], torso["RHip"])
    mid_hip = torso["MidHip"]
    hip = mid_hip if hip_mid is None else _fallback(mid_hip, hip_mid)
    if ls is None or rs is None or hip is None:
        raise NormalizeError(
            f"layout {seq.layout} has no shoulders or hips; the body frame needs LShoulder, "
            "RShoulder and MidHip (or LHip and RHip)",
            field="layout",
            value=seq.layout,
        )
    shoulder_mid = 0.5 * (ls + rs)
    neck = torso["Neck"]
    origin = shoulder_mid if neck is None else _fallback(neck, shoulder_mid)
    up = origin - hip
    lateral = ls - rs
    missing = np.isnan(up.sum(axis=1)) | np.isnan(lateral.sum(axis=1))
    up_len = np.linalg.norm(up, axis=1)
    lat_len = np.linalg.norm(lateral, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        z = up / up_len[:, None]
        y0 = lateral - np.einsum("ti,ti->t", lateral, z)[:, None] * z
        y0_len = np.linalg.norm(y0, axis=1)
        y = y0 / y0_len[:, None]
        sin = y0_len / lat_len
    degenerate = ~missing & ((up_len < _EPS_M) | (lat_len < _EPS_M) | ~(sin >= _MIN_SIN))
    bad = missing | degenerate
    n_ok = int((~bad).sum())
    if n_ok == 0:
        raise NormalizeError(
            f"{src}: no frame has a usable torso for the body frame ({int(missing.sum())} of "
            f"{seq.n_frames} frames miss shoulders, neck or hips, {int(degenerate.sum())} are "
            "degenerate); check the topic, the person index and the confidence threshold",
            path=seq.provenance.file or None,
            field="torso",
        )
    x = np.cross(y, z)
    axes = np.stack([x, y, z], axis=1)  # (T, 3 body axes, 3 source coords)
    axes[bad] = np.nan
    body = _rotate_into(pts, origin, axes, low)
    # sanity checks in the camera frame: chest towards the camera, head up
    r = np.asarray(CONVENTIONS[conv].to_rep103)
    x_cam = x[~bad] @ r.T
    z_cam = z[~bad] @ r.T
    facing_away = int((x_cam[:, 0] > 0).sum())
    upside_down = int((z_cam[:, 2] < 0).sum())
    if int(bad.sum()):
        warnings.warn(
            f"{src}: {int(missing.sum())} frames without torso points and "
            f"{int(degenerate.sum())} degenerate frames have no body frame (masked)",
            DroppedFramesWarning,
            stacklevel=stacklevel,
        )
    if facing_away > n_ok // 2:
        warnings.warn(
            f"{src}: in {facing_away} of {n_ok} frames the person's chest points away from the "
            "camera: seen from behind, or a mirrored image with left and right swapped",
            GestureDataWarning,
            stacklevel=stacklevel,
        )
    conf = seq.confidence.copy()
    conf[bad] = 0.0
    return replace(
        seq,
        points=body,
        confidence=conf,
        frame_id="body",
        provenance=seq.provenance.with_step(
            "to_body_frame",
            convention=conv,
            source_frame=seq.frame_id,
            missing_torso_frames=int(missing.sum()),
            degenerate_frames=int(degenerate.sum()),
            facing_away_frames=facing_away,
            upside_down_frames=upside_down,
        ),
    )
