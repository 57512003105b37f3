"""Body frame of known poses, invariance to the camera pose, degenerate and missing torsos."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest
from normalize_synth import LAYOUT, R_CAM_FROM_BODY, body_motion, camera_from_body, make_seq
from scipy.spatial.transform import Rotation

from gesturedata import layouts
from gesturedata.errors import DroppedFramesWarning, GestureDataWarning, NormalizeError
from gesturedata.normalize import to_body_frame

T = np.arange(60) / 30.0


def _idx(name: str, layout: str = LAYOUT) -> int:
    return layouts.index(layout, name)


def test_known_pose_facing_the_camera() -> None:
    body = body_motion(T)
    out = to_body_frame(make_seq(camera_from_body(body), T))
    assert out.frame_id == "body" and out.space == "metric"
    np.testing.assert_allclose(out.points, body, atol=1e-5)
    # body-frame conventions (docs/normalize.md): the left shoulder on +Y, the nose in front (+X),
    # head up
    assert out.points[0, _idx("LShoulder"), 1] > 0.1
    assert out.points[0, _idx("Nose"), 0] > 0.05
    assert out.points[0, _idx("Nose"), 2] > 0.1
    np.testing.assert_allclose(out.points[:, _idx("Neck")], 0.0, atol=1e-6)
    step = out.provenance.steps[-1]
    assert step["convention"] == "camera_optical" and step["facing_away_frames"] == 0


def test_invariant_to_random_rigid_camera_transform() -> None:
    rng = np.random.default_rng(7)
    body = body_motion(T)
    for _ in range(5):
        rot = Rotation.random(random_state=rng).as_matrix()
        shift = rng.uniform(-3, 3, 3)
        with warnings.catch_warnings():
            # a random rotation may show the person from behind: that warning is expected
            warnings.simplefilter("ignore", GestureDataWarning)
            out = to_body_frame(make_seq(camera_from_body(body, rot, shift), T))
        np.testing.assert_allclose(out.points, body, atol=1e-5)


def test_per_frame_rotation_follows_the_torso() -> None:
    # the person turns 90 degrees on the spot: body coordinates do not change
    body = body_motion(T)
    yaw = np.linspace(0.0, np.pi / 2, T.size)
    rots = Rotation.from_euler("y", yaw[:, None]).as_matrix() @ R_CAM_FROM_BODY
    cam = np.einsum("tij,tkj->tki", rots, body) + np.array([0.0, -0.2, 2.5])
    out = to_body_frame(make_seq(cam, T))
    np.testing.assert_allclose(out.points, body, atol=1e-5)


def test_degenerate_and_missing_torso_frames_are_masked_and_counted() -> None:
    body = body_motion(T)
    cam = camera_from_body(body)
    cam[5, _idx("LShoulder")] = cam[5, _idx("Neck")] + 0.3 * (
        cam[5, _idx("Neck")] - cam[5, _idx("MidHip")]
    )  # shoulders collinear with the spine
    cam[5, _idx("RShoulder")] = cam[5, _idx("MidHip")]
    cam[9, _idx("MidHip")] = cam[9, _idx("Neck")]  # zero-length torso (hips also)
    cam[9, _idx("LHip")] = cam[9, _idx("Neck")]
    cam[9, _idx("RHip")] = cam[9, _idx("Neck")]
    cam[12, _idx("RShoulder")] = np.nan  # missing
    with pytest.warns(DroppedFramesWarning, match="1 frames without torso points and 2 degen"):
        out = to_body_frame(make_seq(cam, T))
    for f in (5, 9, 12):
        assert np.isnan(out.points[f]).all() and (out.confidence[f] == 0).all()
    assert np.isfinite(out.points[[0, 6, 11, 13], :19]).all()  # BODY_25 without feet
    step = out.provenance.steps[-1]
    assert step["degenerate_frames"] == 2 and step["missing_torso_frames"] == 1


def test_fallbacks_neck_and_midhip() -> None:
    body = body_motion(T)
    cam = camera_from_body(body)
    cam[:, _idx("MidHip")] = np.nan  # hip midpoint from LHip, RHip
    cam[3, _idx("Neck")] = np.nan  # origin at the shoulder midpoint in that frame
    out = to_body_frame(make_seq(cam, T))
    keep = [i for i in range(19) if i != _idx("MidHip")]
    np.testing.assert_allclose(out.points[:3, keep], body[:3, keep], atol=1e-5)
    assert np.isnan(out.points[:, _idx("MidHip")]).all()
    np.testing.assert_allclose(
        out.points[3, _idx("LShoulder")], body[3, _idx("LShoulder")] - [0, 0, -0.02], atol=1e-5
    )


def test_mediapipe_world_origin_is_shoulder_midpoint() -> None:
    mp = "MEDIAPIPE_33"
    body = body_motion(T)
    pts = np.full((T.size, 33, 3), np.nan)
    for name in ("LShoulder", "RShoulder", "LElbow", "RElbow", "LWrist", "RWrist", "LHip", "RHip"):
        pts[:, layouts.index(mp, name)] = body[:, _idx(name)]
    pts[:, layouts.index(mp, "Nose")] = body[:, _idx("Nose")]
    # MediaPipe world: hip-centred, x image right, y down, z away from the camera
    hip = 0.5 * (pts[:, layouts.index(mp, "LHip")] + pts[:, layouts.index(mp, "RHip")])
    world = camera_from_body(pts - hip[:, None], translation=(0.0, 0.0, 0.0))
    out = to_body_frame(make_seq(world, T, layout=mp, frame_id="mediapipe_world"))
    assert out.provenance.steps[-1]["convention"] == "mediapipe_world"
    mid = 0.5 * (body[:, _idx("LShoulder")] + body[:, _idx("RShoulder")])
    want = pts - mid[:, None]
    np.testing.assert_allclose(out.points, want, atol=1e-5, equal_nan=True)


def test_body_frame_bad_input() -> None:
    body = body_motion(T)
    cam = camera_from_body(body)
    cam[:, _idx("LShoulder")] = np.nan
    with pytest.raises(NormalizeError, match="no frame has a usable torso"):
        to_body_frame(make_seq(cam, T))
    seq2d = make_seq(cam[..., :2], T, space="pixel")
    with pytest.raises(NormalizeError, match="lift 2D keypoints"):
        to_body_frame(seq2d)
    with pytest.raises(NormalizeError, match="unknown body-frame convention"):
        to_body_frame(make_seq(camera_from_body(body), T), convention="kinect")  # type: ignore[arg-type]
    hands = make_seq(np.zeros((T.size, 21, 3)), T, layout="HAND_21")
    with pytest.raises(NormalizeError, match="no shoulders or hips"):
        to_body_frame(hands)


def test_mirrored_image_warns() -> None:
    body = body_motion(T)
    mirrored = camera_from_body(body) * np.array([-1.0, 1.0, 1.0])  # left-right flipped image
    with pytest.warns(GestureDataWarning, match="points away from the camera"):
        to_body_frame(make_seq(mirrored, T))


def test_normalize_masks_inside_the_body_frame_step_with_the_same_result() -> None:
    """normalize() masks low-confidence points while expressing them in the body frame (one pass);
    the result, provenance and warnings are those of the steps run one after the other."""
    from dataclasses import replace

    from normalize_synth import make_people

    from gesturedata.normalize import (
        fill_gaps,
        lowpass,
        mask_low_confidence,
        normalize,
        pick_speaker,
        resample,
    )
    from gesturedata.types import Recording

    rng = np.random.default_rng(8)
    t = np.arange(600) / 30.0
    cam = camera_from_body(body_motion(t))
    people = make_people(cam[:, None], t, space="metric")
    conf = people.confidence.copy()
    conf[rng.random(conf.shape) < 0.05] = 0.1  # masked points, torso ones included
    conf[100:110, 0, layouts.index(LAYOUT, "Neck")] = np.nan
    people = replace(people, confidence=conf)
    rec = Recording(path="synthetic", format="synthetic", people=people)
    with warnings.catch_warnings(record=True) as got:
        warnings.simplefilter("always")
        out = normalize(rec)
    with warnings.catch_warnings(record=True) as want:
        warnings.simplefilter("always")
        seq = to_body_frame(mask_low_confidence(pick_speaker(people), 0.3))
        ref = resample(lowpass(fill_gaps(seq, 0.2), 4.0), 15.0)
    assert out.points.tobytes() == ref.points.tobytes()
    assert out.confidence.tobytes() == ref.confidence.tobytes()
    assert np.array_equal(out.times, ref.times) and np.array_equal(out.segments, ref.segments)
    assert out.provenance == ref.provenance
    assert [str(w.message) for w in got] == [str(w.message) for w in want]


def test_two_threads_give_the_one_thread_result_bit_for_bit(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Long recordings are rotated in two halves on two threads: the same bits, masked points and
    torso-less frames included, as one thread."""
    from gesturedata.normalize import body_frame

    t = np.arange(901) / 30.0  # odd: the halves differ in length
    rng = np.random.default_rng(3)
    cam = camera_from_body(body_motion(t)) + rng.normal(0, 0.003, (t.size, 67, 3))
    seq = make_seq(cam, t)
    cam32 = seq.points.copy()
    cam32[100:110, _idx("LHip")] = np.nan  # frames without a hip midpoint fall back to MidHip
    cam32[200:205, _idx("MidHip")] = np.nan
    cam32[200:205, _idx("LHip")] = np.nan  # no hip at all: frames without a body frame
    seq = dataclasses.replace(seq, points=cam32)
    low = rng.random((t.size, 67)) < 0.05
    monkeypatch.setattr(body_frame, "_THREADED_VALUES", 0)
    results = []
    for threads in (1, 2):
        monkeypatch.setattr(body_frame, "stage_threads", lambda threads=threads: threads)
        with warnings.catch_warnings(record=True) as record:
            warnings.simplefilter("always")
            out = body_frame.masked_body_frame(seq, low)
        results.append((out, [str(w.message) for w in record]))
    (one, w1), (two, w2) = results
    assert w1 == w2 and any("frames without torso points" in m for m in w1)
    assert one.provenance == two.provenance
    np.testing.assert_array_equal(one.points.view(np.uint32), two.points.view(np.uint32))
    assert one.provenance.steps[-1]["missing_torso_frames"] >= 5
    assert np.isnan(one.points[low]).all() and np.isnan(one.points[200:205]).all()
