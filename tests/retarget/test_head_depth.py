"""The depth-camera head: angles from the face points' lateral and vertical offsets, checked on
heads built from known angles (exact rotations), with the depth errors of a depth camera's ears."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gesturedata.retarget.head import head_angles_3d
from gesturedata.retarget.head_depth import NOSE_DEPTH_RATIO, head_angles_lateral

SPAN_M = 0.15  # ear to ear
DROP_M = 0.03  # the nose sits below the ears' line


def _head(yaw: np.ndarray, pitch: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nose and ears (T, 3) in the body frame (x forward, y left, z up) of a head turned by
    ``yaw`` (left +) and ``pitch`` (down +), rad."""
    rot = Rotation.from_euler("ZY", np.stack([yaw, pitch], 1))
    centre = np.array([0.0, 0.0, 0.25])
    nose = centre + rot.apply([NOSE_DEPTH_RATIO * SPAN_M, 0.0, -DROP_M])
    lear = centre + rot.apply([0.0, SPAN_M / 2, 0.0])
    rear = centre + rot.apply([0.0, -SPAN_M / 2, 0.0])
    return nose, lear, rear


def _angles(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) / 15.0
    yaw = np.deg2rad(25.0) * np.sin(2 * np.pi * 0.2 * t) + np.deg2rad(rng.normal(0, 3, n))
    pitch = np.deg2rad(10.0) * np.sin(2 * np.pi * 0.33 * t + 1.0)
    return yaw, pitch


def _err_deg(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.rad2deg(np.sqrt(np.mean((a - b) ** 2))))


def test_exact_points_give_the_true_angles() -> None:
    yaw, pitch = _angles(900, np.random.default_rng(0))
    nose, lear, rear = _head(yaw, pitch)
    y3, _, v3 = head_angles_3d(nose, lear, rear)
    yl, pl, vl = head_angles_lateral(nose, lear, rear)
    assert v3.all() and vl.all()
    # the 3-D head is exact; the lateral one within the ear span read off the most frontal
    # frames (cos of a few degrees)
    assert _err_deg(y3, yaw) < 1e-6
    assert _err_deg(yl, yaw) < 1.0
    # pitch about the speaker's median (the neutral): compare deviations from the median
    want = pitch - np.median(pitch)
    assert _err_deg(pl - np.median(pl), want) < 1.0


def test_ear_depth_errors_of_a_depth_camera() -> None:
    rng = np.random.default_rng(1)
    yaw, pitch = _angles(900, rng)
    nose, lear, rear = _head(yaw, pitch)
    # the person faces the camera: depth is the body's x. Ears read 6-10 cm too near with a
    # 2 cm spread (the side of the head), the nose within 2 mm; image positions within 1 mm
    for pts, bias, sd in ((lear, 0.09, 0.02), (rear, 0.07, 0.02), (nose, 0.0, 0.002)):
        pts[:, 0] += bias + rng.normal(0, sd, len(pts))
        pts[:, 1:] += rng.normal(0, 0.001, (len(pts), 2))
    y3, _, _ = head_angles_3d(nose, lear, rear)
    yl, pl, _ = head_angles_lateral(nose, lear, rear)
    assert _err_deg(yl, yaw) < 2.0
    assert _err_deg(y3, yaw) > 10.0  # why the depth-camera head exists
    assert _err_deg(pl - np.median(pl), pitch - np.median(pitch)) < 2.0


def test_missing_ears_and_no_frames() -> None:
    yaw, pitch = _angles(30, np.random.default_rng(2))
    nose, lear, rear = _head(yaw, pitch)
    lear[5:9] = np.nan
    yl, _, valid = head_angles_lateral(nose, lear, rear)
    assert not valid[5:9].any() and valid[:5].all() and np.isnan(yl[5:9]).all()
    nan = np.full_like(nose, np.nan)
    yl, pl, valid = head_angles_lateral(nose, nan, rear)
    assert not valid.any() and np.isnan(yl).all() and np.isnan(pl).all()


@pytest.mark.parametrize("head", ["3d", "seed"])
def test_retarget_uses_it_for_depth_lifted_points_only(head: str) -> None:
    from dataclasses import replace

    from gesturedata.layouts import layout_points
    from gesturedata.retarget import retarget
    from gesturedata.types import KeypointSequence, Provenance

    names = layout_points("BODY_25")
    yaw, pitch = _angles(60, np.random.default_rng(3))
    nose, lear, rear = _head(yaw, pitch)
    pts = np.full((60, len(names), 3), np.nan)
    fixed = {
        "Neck": (0, 0, 0), "LShoulder": (0, 0.18, 0), "RShoulder": (0, -0.18, 0),
        "LElbow": (0, 0.2, -0.28), "RElbow": (0, -0.2, -0.28), "LWrist": (0.2, 0.2, -0.3),
        "RWrist": (0.2, -0.2, -0.3), "MidHip": (0, 0, -0.5), "LHip": (0, 0.1, -0.5),
        "RHip": (0, -0.1, -0.5),
    }  # fmt: skip
    for k, v in fixed.items():
        pts[:, names.index(k)] = v
    for k, v in (("Nose", nose), ("LEar", lear), ("REar", rear)):
        pts[:, names.index(k)] = v
    seq = KeypointSequence(
        points=pts.astype(np.float32),
        confidence=np.ones(pts.shape[:2], dtype=np.float32),
        layout="BODY_25",
        space="metric",
        times=np.arange(60) / 15.0,
        frame_id="body",
        provenance=Provenance("synthetic.mcap"),
        start_ns=0,
    )
    plain = retarget(seq, head=head)
    lifted = retarget(
        replace(seq, provenance=seq.provenance.with_step("lift_to_3d", window_px=5)), head=head
    )
    step = lifted.provenance.steps[-1]
    if head == "3d":
        assert step["head_points"].startswith("lateral")
        assert plain.provenance.steps[-1]["head_points"] == "3-D"
        # exact points: both read the true yaw, the lateral one within 2° at 25° of turn
        np.testing.assert_allclose(lifted.column("HeadYaw"), plain.column("HeadYaw"), atol=0.035)
    else:
        assert step["head_points"] == "3-D"
        np.testing.assert_array_equal(lifted.column("HeadYaw"), plain.column("HeadYaw"))
