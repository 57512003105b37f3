"""Yan et al. (2012) pan-tilt inverse: exact angles, bounded rates at the singularity, the arm
contract."""

from __future__ import annotations

import numpy as np
import pytest

from gesturedata.errors import RetargetError
from gesturedata.retarget import arms, pantilt
from gesturedata.robots import get_robot


def test_pan_and_tilt_recover_known_angles() -> None:
    rng = np.random.default_rng(0)
    pan = rng.uniform(-np.pi + 0.01, np.pi - 0.01, 500)
    tilt = rng.uniform(-1.5, 1.5, 500)
    r = rng.uniform(0.1, 2.0, 500)
    # the module's forward kinematics: x_r = r cos(tilt), z = -r sin(tilt)
    pts = np.stack(
        [r * np.cos(tilt) * np.cos(pan), r * np.cos(tilt) * np.sin(pan), -r * np.sin(tilt)], axis=1
    )
    p, t = pantilt.pan_tilt(pts)
    np.testing.assert_allclose(p, pan, atol=1e-12)
    np.testing.assert_allclose(t, tilt, atol=1e-12)
    # and integrating the rates along a smooth path stays on the exact angles
    s = np.linspace(0, 1, 300)
    path_pan, path_tilt = 0.3 + 1.2 * s, -0.4 + 0.8 * s**2
    path = np.stack(
        [
            np.cos(path_tilt) * np.cos(path_pan),
            np.cos(path_tilt) * np.sin(path_pan),
            -np.sin(path_tilt),
        ],
        axis=1,
    )
    a, b = pantilt.track(path)
    np.testing.assert_allclose(a, path_pan, atol=2e-4)
    np.testing.assert_allclose(b, path_tilt, atol=2e-4)


def test_epsilon_blend_is_c1_between_b1_and_b2() -> None:
    eps0, b1, b2 = 0.01, 0.01, 0.04
    r2 = np.array([0.0, b1, b2, 0.5])
    np.testing.assert_allclose(pantilt.epsilon(r2, eps0=eps0, b1=b1, b2=b2), [eps0, eps0, 0, 0])
    h = 1e-7
    for x in (b1, b2):  # zero slope at both ends (eq. 12's boundary conditions)
        lo = pantilt.epsilon(x - h, eps0=eps0, b1=b1, b2=b2)
        hi = pantilt.epsilon(x + h, eps0=eps0, b1=b1, b2=b2)
        assert abs(float(hi - lo)) / (2 * h) < 1e-3
    mid = pantilt.epsilon((b1 + b2) / 2, eps0=eps0, b1=b1, b2=b2)
    np.testing.assert_allclose(mid, eps0 / 2)


def test_rates_stay_bounded_through_the_singularity_while_the_plain_inverse_blows_up() -> None:
    # a point sweeping past the pan axis (x = y = 0) at a miss distance of 1e-4
    fps = 100.0
    t = np.arange(-1.0, 1.0, 1 / fps)
    pts = np.stack([0.4 * t, np.full_like(t, 1e-4), np.ones_like(t)], axis=1)
    pts /= np.linalg.norm(pts, axis=1, keepdims=True)
    vel = np.gradient(pts, t, axis=0)
    plain, _ = pantilt.pan_tilt_rates(pts, vel, eps=0.0)
    reg, _ = pantilt.pan_tilt_rates(
        pts, vel, eps=pantilt.epsilon((pts[:, :2] ** 2).sum(1), eps0=0.01, b1=0.01, b2=0.04)
    )
    speed = np.linalg.norm(vel[:, :2], axis=1).max()
    assert np.abs(plain).max() > 1000.0  # rad/s: |v| / miss distance
    assert np.abs(reg).max() <= speed / (2 * np.sqrt(0.01)) + 1e-9  # the bound |v| / (2 √ε0)
    # integrated: exact pan (atan2) jumps by ~π in one frame, the tracked pan does not
    pan_exact, _ = pantilt.pan_tilt(pts)
    pan_tracked, _ = pantilt.track(pts)
    exact_rate = np.abs(np.diff(np.unwrap(pan_exact))) * fps
    tracked_rate = np.abs(np.diff(pan_tracked)) * fps
    assert exact_rate.max() > 100.0  # a jump of about pi/2 within one frame
    assert tracked_rate.max() < 10.0
    # the module still reaches the desired point: holding pan through the axis and tilting over
    # the top (pan + π, π − tilt) is the other solution for the same point
    _, tilt_tracked = pantilt.track(pts)
    reached = np.stack(
        [
            np.cos(tilt_tracked) * np.cos(pan_tracked),
            np.cos(tilt_tracked) * np.sin(pan_tracked),
            -np.sin(tilt_tracked),
        ],
        axis=1,
    )
    np.testing.assert_allclose(reached, pts, atol=0.02)


@pytest.mark.parametrize("side", ["L", "R"])
def test_arm_angles_match_the_closed_form_on_smooth_motion(side: str) -> None:
    robot = get_robot("pepper")
    t = np.arange(0, 6, 1 / 30)
    s = 1.0 if side == "L" else -1.0
    sp = 0.6 + 0.7 * np.sin(0.9 * t)
    sr = s * (0.35 + 0.25 * np.sin(0.6 * t))
    u = np.stack([np.cos(sr) * np.cos(sp), np.sin(sr), -np.cos(sr) * np.sin(sp)], axis=1)
    bend = 0.9 + 0.4 * np.sin(1.3 * t)
    f = np.stack([np.cos(sp + bend), s * 0.25 * np.ones_like(t), -np.sin(sp + bend)], axis=1)
    shoulder = np.zeros_like(u)
    elbow = 0.18 * u
    wrist = elbow + 0.15 * f / np.linalg.norm(f, axis=1, keepdims=True)
    ref = arms.arm_angles(shoulder, elbow, wrist, side=side, robot=robot)  # type: ignore[arg-type]
    got = pantilt.arm_angles(shoulder, elbow, wrist, side=side, robot=robot, times=t)  # type: ignore[arg-type]
    assert got.shape == (t.size, 4)
    np.testing.assert_allclose(got, ref, atol=np.radians(0.5))


def test_bad_input_is_a_retarget_error() -> None:
    robot = get_robot("pepper")
    z = np.zeros((3, 3))
    with pytest.raises(RetargetError, match="zero-length"):
        pantilt.arm_angles(z, z, z, side="L", robot=robot, times=np.arange(3.0))
    p = np.ones((3, 3))
    with pytest.raises(RetargetError, match="unknown pan-tilt"):
        pantilt.arm_angles(z, p, 2 * p, side="L", robot=robot, times=np.arange(3.0), gain=1.0)
    with pytest.raises(RetargetError, match="b1 < b2"):
        pantilt.arm_angles(z, p, 2 * p, side="L", robot=robot, times=np.arange(3.0), b1=0.5)
