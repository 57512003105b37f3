"""Lifting 2D image keypoints to 3D with an aligned depth image and pinhole intrinsics."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from gesturedata.errors import NormalizeError
from gesturedata.types import F64, CameraInfo, DepthStream, KeypointSequence

__all__ = ["lift_to_3d", "pixels_to_rays"]


_CHUNK_FRAMES = 1024  # keypoint frames gathered at once (bounds the window buffer's memory)
_UNDISTORT_ITERATIONS = (50, 1e-12)
"""cv2.undistortPoints stops after this many iterations or below this change (both criteria).
OpenCV is imported only where distortion is undone (its import costs ~0.1 s per process)."""


def _check(seq: KeypointSequence, depth: DepthStream, camera: CameraInfo, window_px: int) -> None:
    src = seq.provenance.file or "the keypoint sequence"
    if seq.points.shape[2] != 2 or seq.space not in ("pixel", "normalized"):
        raise NormalizeError(
            f"{src}: lifting needs 2D pixel or normalised image keypoints, got {seq.space} "
            f"{seq.points.shape[2]}D",
            field="space",
            value=seq.space,
        )
    if not (isinstance(window_px, int | np.integer) and window_px >= 1 and window_px % 2 == 1):
        raise NormalizeError(
            f"depth window must be an odd number of pixels >= 1, got {window_px!r}",
            field="window_px",
            value=window_px,
        )
    if depth.images.ndim != 3 or depth.images.shape[0] == 0:
        raise NormalizeError(
            f"{depth.provenance.file or 'depth stream'}: no depth images to lift with "
            f"(shape {depth.images.shape})",
            field="depth",
        )
    h, w = depth.images.shape[1:]
    if (w, h) != (camera.width, camera.height):
        raise NormalizeError(
            f"depth images are {w}x{h} pixels but the camera info is {camera.width}x"
            f"{camera.height}; pass the aligned depth topic (aligned_depth_to_color) that matches "
            "the colour camera the keypoints come from",
            path=depth.provenance.file or None,
            field="depth resolution",
            value=(w, h),
        )
    if seq.image_size is not None and tuple(seq.image_size) != (camera.width, camera.height):
        raise NormalizeError(
            f"{src}: keypoints come from {seq.image_size[0]}x{seq.image_size[1]} images but the "
            f"camera info is {camera.width}x{camera.height}; pass the camera-info topic of the "
            "camera the keypoints were detected in",
            field="image size",
            value=seq.image_size,
        )
    k = np.asarray(camera.K, dtype=np.float64)
    if k.shape != (3, 3) or not (k[0, 0] > 0 and k[1, 1] > 0):
        raise NormalizeError(
            f"camera matrix K must be 3x3 with positive focal lengths, got {k.tolist()}",
            field="K",
            value=k.tolist(),
        )


def pixels_to_rays(uv: F64, camera: CameraInfo) -> F64:
    """Normalised, undistorted image coordinates of pixel positions.

    Parameters
    ----------
    uv
        (N, 2) pixel coordinates (column x, row y; pixel centres at integers), finite.
    camera
        Intrinsics; with nonzero distortion the points are undistorted by OpenCV
        (``cv2.undistortPoints`` iterated to convergence, or ``cv2.fisheye.undistortPoints`` for
        the ``equidistant`` model).

    Returns
    -------
    (N, 2) ``(x/z, y/z)`` in the camera optical frame (x right, y down, z forward).
    """
    k = np.asarray(camera.K, dtype=np.float64)
    d = np.asarray(camera.D, dtype=np.float64).ravel()
    if uv.shape[0] == 0:
        return np.zeros((0, 2))
    if d.size == 0 or not np.any(d):
        yn = (uv[:, 1] - k[1, 2]) / k[1, 1]
        xn = (uv[:, 0] - k[0, 2] - k[0, 1] * yn) / k[0, 0]
        return np.stack([xn, yn], axis=1)
    import cv2

    criteria = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, *_UNDISTORT_ITERATIONS)
    src = np.ascontiguousarray(uv.reshape(-1, 1, 2))
    model = camera.distortion_model
    try:
        if model == "equidistant":
            if d.size < 4:
                raise NormalizeError(
                    f"equidistant distortion needs 4 coefficients, got {d.size}",
                    field="D",
                    value=d.tolist(),
                )
            out = cv2.fisheye.undistortPoints(src, k, d[:4], criteria=criteria)
        elif model in ("plumb_bob", "rational_polynomial", ""):
            out = cv2.undistortPoints(src, k, d, criteria=criteria)
        else:
            raise NormalizeError(
                f"distortion model {model!r} is not supported; use plumb_bob, "
                "rational_polynomial or equidistant (or rectified images with D = 0)",
                field="distortion_model",
                value=model,
            )
    except cv2.error as err:
        raise NormalizeError(
            f"OpenCV could not undistort with model {model!r} and D={d.tolist()}: {err}",
            field="D",
            value=d.tolist(),
        ) from err
    return np.asarray(out, dtype=np.float64).reshape(-1, 2)


def _window_median(values: F64) -> F64:
    """Median of the finite entries along the last axis, NaN where none (no warnings)."""
    s = np.sort(np.where(np.isfinite(values), values, np.inf), axis=-1)
    n = np.isfinite(s).sum(axis=-1)
    lo = np.clip((n - 1) // 2, 0, None)
    hi = np.clip(n // 2, 0, None)
    a = np.take_along_axis(s, lo[..., None], axis=-1)[..., 0]
    b = np.take_along_axis(s, hi[..., None], axis=-1)[..., 0]
    with np.errstate(invalid="ignore"):
        med = 0.5 * (a + b)
    return np.where(n > 0, med, np.nan)


def lift_to_3d(
    seq: KeypointSequence,
    depth: DepthStream,
    camera: CameraInfo,
    *,
    window_px: int = 5,
    max_time_offset_s: float = 0.1,
) -> KeypointSequence:
    """Lift 2D keypoints to metric 3D points in the camera optical frame.

    For each point: the nearest-in-time depth frame; the median of the valid depths (nonzero,
    finite) in a ``window_px`` × ``window_px`` window around the rounded pixel, NaN when none is
    valid, the point lies outside the image, or the nearest depth frame is more than
    ``max_time_offset_s`` away; the pixel undistorted to a ray (OpenCV, when ``D`` is nonzero);
    ``P = depth · (x_n, y_n, 1)`` (depth is the z distance, as aligned RealSense depth is).
    All points of a block of frames are gathered at once (no loop over frames).

    Parameters
    ----------
    seq
        (T, K, 2) keypoints in pixels, or normalised image coordinates in [0, 1] (ROS4HRI
        ``Skeleton2D``), which are multiplied by the camera's width and height first.
    depth
        Depth images (Td, H, W) aligned to the colour camera; H, W must match ``camera``.
    camera
        Colour camera intrinsics (K, D, distortion model).
    window_px
        Side of the square depth window, odd, pixels.
    max_time_offset_s
        Largest time between a keypoint frame and the depth frame used, s.

    Returns
    -------
    KeypointSequence
        (T, K, 3) float32 metres, ``space="metric"``, ``frame_id`` the camera's optical frame;
        the step records ``no_depth_points``.

    References
    ----------
    Zabala et al. (2022), sec. 3.1: OpenPose 2D keypoints combined with RealSense D435 depth
    into a 3D skeleton.
    """
    _check(seq, depth, camera, window_px)
    t, kp, _ = seq.points.shape
    uv = seq.points.astype(np.float64)
    if seq.space == "normalized":
        uv = uv * np.array([camera.width, camera.height], dtype=np.float64)
    # nearest depth frame, both clocks on the keypoints' time base
    offset_s = 0.0
    if seq.start_ns and depth.start_ns:
        offset_s = (depth.start_ns - seq.start_ns) * 1e-9
    dtimes = depth.times + offset_s
    j = np.clip(np.searchsorted(dtimes, seq.times), 1, max(len(dtimes) - 1, 1))
    if len(dtimes) == 1:
        nearest = np.zeros(t, dtype=np.intp)
    else:
        left_closer = np.abs(seq.times - dtimes[j - 1]) <= np.abs(dtimes[j] - seq.times)
        nearest = np.where(left_closer, j - 1, j)
    time_ok = np.abs(dtimes[nearest] - seq.times) <= max_time_offset_s
    h, w = depth.images.shape[1:]
    r = window_px // 2
    off = np.arange(-r, r + 1)
    dy_grid, dx_grid = np.meshgrid(off, off, indexing="ij")
    dy, dx = dy_grid.ravel(), dx_grid.ravel()
    z = np.full((t, kp), np.nan)
    for lo in range(0, t, _CHUNK_FRAMES):
        hi = min(lo + _CHUNK_FRAMES, t)
        c = uv[lo:hi]
        finite = np.isfinite(c).all(axis=2)
        ui = np.rint(np.where(finite, c[..., 0], -1.0)).astype(np.int64)
        vi = np.rint(np.where(finite, c[..., 1], -1.0)).astype(np.int64)
        inside = finite & (ui >= 0) & (ui < w) & (vi >= 0) & (vi < h) & time_ok[lo:hi, None]
        uu = np.clip(ui[..., None] + dx, 0, w - 1)
        vv = np.clip(vi[..., None] + dy, 0, h - 1)
        in_win = (
            (ui[..., None] + dx >= 0)
            & (ui[..., None] + dx < w)
            & (vi[..., None] + dy >= 0)
            & (vi[..., None] + dy < h)
        )
        fidx = nearest[lo:hi, None, None]
        raw = depth.images[fidx, vv, uu].astype(np.float64)
        valid = in_win & np.isfinite(raw) & (raw > 0)
        med = _window_median(np.where(valid, raw, np.nan)) * depth.scale_m
        z[lo:hi] = np.where(inside, med, np.nan)
    ok = np.isfinite(z)
    rays = pixels_to_rays(uv[ok], camera)
    out = np.full((t, kp, 3), np.nan)
    zs = z[ok]
    out[ok] = np.column_stack([rays[:, 0] * zs, rays[:, 1] * zs, zs])
    had_point = np.isfinite(uv).all(axis=2)
    frame_id = camera.frame_id or depth.frame_id or seq.frame_id
    conf = np.where(ok, seq.confidence, 0.0).astype(np.float32)
    return replace(
        seq,
        points=out.astype(np.float32),
        confidence=conf,
        space="metric",
        frame_id=frame_id,
        provenance=seq.provenance.with_step(
            "lift_to_3d",
            window_px=int(window_px),
            max_time_offset_s=float(max_time_offset_s),
            depth_topic=depth.provenance.topic,
            distortion_model=camera.distortion_model,
            undistorted=bool(np.any(np.asarray(camera.D))),
            no_depth_points=int((had_point & ~ok).sum()),
        ),
    )
