"""Lifting 2D keypoints with rendered depth images and OpenCV-projected pixels."""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np
import pytest
from normalize_synth import body_motion, camera_from_body, make_seq

from gesturedata.errors import NormalizeError
from gesturedata.normalize import lift_to_3d
from gesturedata.types import CameraInfo, DepthStream, Provenance

W, H = 640, 480
K = np.array([[615.0, 0.0, 322.5], [0.0, 612.0, 241.0], [0.0, 0.0, 1.0]])
D_PLUMB = np.array([-0.12, 0.06, 0.0015, -0.0008, 0.0])


def _camera(d: np.ndarray | None = None, model: str = "plumb_bob") -> CameraInfo:
    return CameraInfo(
        width=W,
        height=H,
        K=K,
        D=np.zeros(5) if d is None else d,
        distortion_model=model,
        frame_id="camera_color_optical_frame",
    )


def _project(p_cam: np.ndarray, d: np.ndarray) -> np.ndarray:
    uv, _ = cv2.projectPoints(p_cam.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, d)
    return uv.reshape((*p_cam.shape[:-1], 2))


def _render(uv: np.ndarray, z_m: np.ndarray, *, wall_m: float = 4.0, half: int = 3) -> np.ndarray:
    """Depth images (T, H, W) in float metres: a wall, a square patch of each point's depth
    (nearer points drawn last), some holes and one outlier pixel per patch."""
    t = uv.shape[0]
    img = np.full((t, H, W), wall_m, dtype=np.float32)
    for f in range(t):
        order = np.argsort(-z_m[f])
        for k in order:
            if not np.isfinite(uv[f, k]).all():
                continue
            u, v = np.rint(uv[f, k]).astype(int)
            img[f, max(v - half, 0) : v + half + 1, max(u - half, 0) : u + half + 1] = z_m[f, k]
            if 0 <= v < H and 0 <= u + 1 < W:
                img[f, v, u + 1] = 0.0  # a hole
            if 0 <= v + 1 < H and 0 <= u < W:
                img[f, v + 1, u] = 9.0  # a flying pixel
    return img


def _scene(n: int = 6, d: np.ndarray = D_PLUMB):
    times = np.arange(n) / 30.0
    body = body_motion(times)[:, :25]  # BODY_25 points are well separated in the image
    cam = camera_from_body(body)
    uv = _project(cam, d)
    return times, cam, uv


def _seq2d(uv: np.ndarray, times: np.ndarray, **kw):
    return make_seq(uv, times, space="pixel", layout="BODY_25", image_size=(W, H), **kw)


def test_lift_recovers_3d_with_distortion_float_depth() -> None:
    times, cam, uv = _scene()
    depth = DepthStream(times, 0, _render(uv, cam[..., 2]), 1.0, "camera_depth_optical_frame")
    out = lift_to_3d(_seq2d(uv, times), depth, _camera(D_PLUMB))
    assert out.space == "metric" and out.frame_id == "camera_color_optical_frame"
    err = np.linalg.norm(out.points - cam, axis=-1)
    assert np.nanmax(err) < 1e-3
    # ignoring the distortion would be visibly wrong (the test can tell)
    naive = lift_to_3d(_seq2d(uv, times), depth, _camera(np.zeros(5)))
    assert np.nanmax(np.linalg.norm(naive.points - cam, axis=-1)) > 5e-3


def test_lift_uint16_millimetres() -> None:
    times, cam, uv = _scene(4, np.zeros(5))
    mm = np.rint(_render(uv, cam[..., 2]) * 1000).astype(np.uint16)
    out = lift_to_3d(_seq2d(uv, times), DepthStream(times, 0, mm, 0.001), _camera())
    err = np.linalg.norm(out.points - cam, axis=-1)
    assert np.nanmax(err) < 1.5e-3  # millimetre quantisation
    assert np.isfinite(err[:, :11]).all()


def test_nearest_depth_frame_in_time_on_the_absolute_clock() -> None:
    times = np.arange(12) / 30.0
    uv = np.tile(np.array([[320.0, 240.0], [100.0, 50.0]]), (12, 1, 1))
    # 15 Hz depth starting 10 ms after the keypoints' clock; frame i is a flat 1 m + i cm
    start_kp = 1_700_000_000_000_000_000
    d_times = np.arange(6) / 15.0
    imgs = (1000 + 10 * np.arange(6, dtype=np.uint16))[:, None, None] * np.ones(
        (1, H, W), np.uint16
    )
    depth = DepthStream(d_times, start_kp + 10_000_000, imgs, 0.001)
    seq = replace(make_seq(uv, times, space="pixel", layout="HAND_21"), start_ns=start_kp)
    out = lift_to_3d(seq, depth, _camera())
    d_abs = d_times + 0.010
    nearest = np.abs(times[:, None] - d_abs[None]).argmin(axis=1)
    np.testing.assert_allclose(out.points[:, 0, 2], 1.0 + 0.01 * nearest, atol=1e-9)
    # a keypoint frame far from every depth frame gets no depth
    late = replace(seq, times=times + 5.0)
    out = lift_to_3d(late, depth, _camera(), max_time_offset_s=0.1)
    assert np.isnan(out.points).all()


def test_lift_missing_depth_and_outside_points_are_nan() -> None:
    times, cam, uv = _scene(2, np.zeros(5))
    img = _render(uv, cam[..., 2])
    u, v = np.rint(uv[0, 4]).astype(int)
    img[0, v - 3 : v + 4, u - 3 : u + 4] = 0.0  # no valid depth at point 4 in frame 0
    uv = uv.copy()
    uv[1, 7] = (W + 50.0, 10.0)  # outside the image
    depth = DepthStream(times, 0, img, 1.0)
    out = lift_to_3d(_seq2d(uv, times), depth, _camera())
    assert np.isnan(out.points[0, 4]).all() and np.isnan(out.points[1, 7]).all()
    assert out.confidence[0, 4] == 0.0
    outside = ~((uv[..., 0] >= -0.5) & (uv[..., 0] < W - 0.5) & (uv[..., 1] < H - 0.5))
    assert outside[:, :19].sum() >= 1  # the demo person's ankles are below the image, too
    assert out.provenance.steps[-1]["no_depth_points"] == 1 + int(outside[:, :19].sum())
    assert np.isfinite(out.points[0, 5]).all()


def test_normalised_image_coordinates_are_scaled() -> None:
    times, cam, uv = _scene(2, np.zeros(5))
    depth = DepthStream(times, 0, _render(uv, cam[..., 2]), 1.0)
    seq = make_seq(uv / np.array([W, H]), times, space="normalized", layout="BODY_25")
    out = lift_to_3d(seq, depth, _camera())
    assert np.nanmax(np.linalg.norm(out.points - cam, axis=-1)) < 1e-3


def test_lift_bad_input() -> None:
    times, cam, uv = _scene(2, np.zeros(5))
    img = _render(uv, cam[..., 2])
    small = DepthStream(times, 0, img[:, ::2, ::2].copy(), 1.0, provenance=Provenance("a.mcap"))
    with pytest.raises(NormalizeError, match=r"320x240.*640x480"):
        lift_to_3d(_seq2d(uv, times), small, _camera())
    depth = DepthStream(times, 0, img, 1.0)
    with pytest.raises(NormalizeError, match="odd"):
        lift_to_3d(_seq2d(uv, times), depth, _camera(), window_px=4)
    with pytest.raises(NormalizeError, match="2D pixel"):
        lift_to_3d(make_seq(cam, times, layout="BODY_25"), depth, _camera())
    with pytest.raises(NormalizeError, match="1280x720"):
        lift_to_3d(replace(_seq2d(uv, times), image_size=(1280, 720)), depth, _camera())
    with pytest.raises(NormalizeError, match="not supported"):
        lift_to_3d(_seq2d(uv, times), depth, _camera(D_PLUMB, model="kannala"))
