"""Recording → trajectory: normalise + retarget end to end, joint-state recordings, bad input."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from normalize.normalize_synth import body_motion, camera_from_body, make_people

from gesturedata import layouts
from gesturedata.errors import GestureDataError, NormalizeError
from gesturedata.pipeline import PipelineResult, recording_to_trajectory
from gesturedata.robots import get_robot
from gesturedata.types import (
    CameraInfo,
    DepthStream,
    JointTrajectory,
    Provenance,
    Recording,
)

FS = 30.0
W, H = 640, 480
K = np.array([[600.0, 0.0, 320.0], [0.0, 600.0, 240.0], [0.0, 0.0, 1.0]])


def _metric_recording(seconds: float = 6.0) -> tuple[Recording, np.ndarray]:
    t = np.arange(int(seconds * FS)) / FS
    cam = camera_from_body(body_motion(t))
    cam[90:105, layouts.index("BODY_25+HANDS", "RWrist")] = np.nan  # 0.5 s: splits
    cam[40:42, layouts.index("BODY_25+HANDS", "LElbow")] = np.nan  # short: filled
    people = make_people(cam[:, None], t, space="metric", image_size=None)
    return Recording(path="synthetic.mcap", format="mcap", people=people), t


def test_metric_keypoints_to_pepper_trajectory() -> None:
    rec, _ = _metric_recording()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = recording_to_trajectory(rec, robot="pepper", rate_hz=15.0)
    assert isinstance(res, PipelineResult)
    traj = res.trajectory
    robot = get_robot("pepper")
    assert traj.joints == robot.unit_joints and traj.robot == "pepper"
    assert np.isfinite(traj.q).all()
    lo, hi, vmax = robot.limits(traj.joints)
    assert (traj.q >= lo - 1e-9).all() and (traj.q <= hi + 1e-9).all()
    for s in np.unique(traj.segment_ids()):
        m = traj.segment_ids() == s
        np.testing.assert_allclose(np.diff(traj.times[m]), 1 / 15.0, atol=1e-9)
        if m.sum() > 1:
            v = np.abs(np.diff(traj.q[m], axis=0)) * 15.0
            assert (v <= vmax * (1 + 1e-6)).all()
    assert res.keypoints is not None and res.keypoints.frame_id == "body"
    assert res.raw is rec.people and res.recording is rec
    s = res.summary
    assert s["frames"] == traj.n_frames and s["segments"] == 2
    assert s["rate_hz"] == pytest.approx(15.0)
    assert s["dropped_frames"] == 15 and s["counts"]["dropped_frames"] == 15
    assert s["counts"]["filled_points"] >= 2
    assert set(s["clipped_frames"]) == set(traj.joints)
    assert s["source"]["format"] == "mcap"
    names = [st["step"] for st in s["steps"]]
    for step in ("pick_speaker", "mask_low_confidence", "to_body_frame", "fill_gaps", "lowpass"):
        assert step in names
    assert names.index("lowpass") < names.index("resample") < names.index("retarget")


def test_retargeted_elbow_follows_the_speaker() -> None:
    # the forearm swing of the synthetic speaker shows up in ElbowRoll at its 1 Hz frequency
    rec, _ = _metric_recording(8.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = recording_to_trajectory(rec)
    seg0 = res.trajectory.segment_ids() == 1
    er = res.trajectory.column("LElbowRoll")[seg0]
    f = np.fft.rfftfreq(er.size, 1 / 15.0)
    spec = np.abs(np.fft.rfft(er - er.mean()))
    assert abs(f[np.argmax(spec)] - 1.0) < 0.15
    assert np.ptp(er) > 0.3


def test_two_dimensional_keypoints_with_depth(tmp_path: Path) -> None:
    t = np.arange(45) / FS
    cam = camera_from_body(body_motion(t * 0.1))[:, :25]  # slow motion
    uvw = cam @ K.T
    uv = uvw[..., :2] / uvw[..., 2:3]
    depth = np.zeros((t.size, H, W), np.uint16)
    for f in range(t.size):  # a patch of each point's depth, nearer drawn last
        for k in np.argsort(-cam[f, :, 2]):
            if np.isfinite(uv[f, k]).all():
                u, v = np.rint(uv[f, k]).astype(int)
                depth[f, max(v - 3, 0) : v + 4, max(u - 3, 0) : u + 4] = round(cam[f, k, 2] * 1e3)
    people = make_people(uv[:, None], t, space="pixel")
    people = type(people)(**{**people.__dict__, "layout": "BODY_25"})
    info = CameraInfo(W, H, K, np.zeros(5), "plumb_bob", "camera_color_optical_frame")
    rec = Recording(
        "synthetic.bag",
        "ros1bag",
        people=people,
        depth=DepthStream(t, 0, depth, 0.001),
        camera_info=info,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = recording_to_trajectory(rec, robot="nao")
    assert res.trajectory.robot == "nao" and np.isfinite(res.trajectory.q).all()
    assert res.keypoints is not None
    assert any(s["step"] == "lift_to_3d" for s in res.keypoints.provenance.steps)
    # without depth: the clear error
    bare = Recording("synthetic.bag", "ros1bag", people=people)
    with pytest.raises(NormalizeError, match=r"camera-info topic.*3D keypoints"):
        recording_to_trajectory(bare)
    with pytest.raises(NormalizeError, match=r"no depth images$|no depth images and camera"):
        recording_to_trajectory(bare)


def test_joint_state_recording_is_resampled() -> None:
    t = np.cumsum(np.full(200, 0.01))  # 100 Hz /joint_states
    joints = ("HeadYaw", "HeadPitch", "HipRoll")
    q = np.stack([np.sin(t), 0.1 * t, np.zeros_like(t)], 1)
    traj = JointTrajectory(t, q, joints, "pepper", provenance=Provenance("robot.mcap", "ab12"))
    rec = Recording("robot.mcap", "mcap", joints=traj)
    res = recording_to_trajectory(rec, rate_hz=15.0)
    assert res.keypoints is None and res.raw is None
    assert res.trajectory.joints == joints
    np.testing.assert_allclose(np.diff(res.trajectory.times), 1 / 15.0, atol=1e-9)
    np.testing.assert_allclose(res.trajectory.q[:, 0], np.sin(res.trajectory.times), atol=1e-3)
    assert res.summary["source"]["sha256"] == "ab12" and res.summary["frames"] == 30


def test_recording_without_keypoints_or_joints() -> None:
    with pytest.raises(GestureDataError, match="neither keypoints nor joint states"):
        recording_to_trajectory(Recording("empty.mcap", "mcap"))


# --- real files and the demo recordings ---------------------------------------------------------


def _within_limits(traj: JointTrajectory) -> None:
    robot = get_robot(traj.robot)
    lo, hi, vmax = robot.limits(traj.joints)
    assert np.isfinite(traj.q).all()
    assert (traj.q >= lo - 1e-9).all() and (traj.q <= hi + 1e-9).all()
    seg = traj.segment_ids()
    same = np.diff(seg) == 0
    v = np.abs(np.diff(traj.q, axis=0))[same] / np.diff(traj.times)[same][:, None]
    assert (v <= vmax * (1 + 1e-6)).all()


def test_real_mediapipe_world_files_retarget_within_limits(shared_data: Path) -> None:
    files = sorted((shared_data / "keypoints/mediapipe_flesh").glob("*_body_world.csv"))
    assert len(files) == 7
    for path in files:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = recording_to_trajectory(path, robot="pepper")
        assert res.keypoints is not None and res.keypoints.frame_id == "body"
        assert res.keypoints.provenance.steps[2]["convention"] == "mediapipe_world"
        # 232 frames at 59 fps are ~3.9 s: about 59 frames at 15 Hz, one segment
        assert res.summary["frames"] >= 50 and res.summary["segments"] == 1
        assert len(res.summary["source"]["sha256"]) == 64
        _within_limits(res.trajectory)


def test_real_openpose_2d_sample_says_what_is_missing(shared_data: Path, capsys) -> None:
    from gesturedata.cli import main

    sample = shared_data / "keypoints/openpose_json"
    with pytest.raises(NormalizeError, match=r"2D keypoints.*no depth images and camera info"):
        recording_to_trajectory(sample, fps=30.0)
    with pytest.raises(SystemExit) as exc:
        main(["retarget", str(sample), "--fps", "30", "-o", "/nonexistent/x.parquet"])
    assert exc.value.code == 1
    err = capsys.readouterr().err
    assert "error:" in err and "camera-info topic" in err and "3D keypoints" in err
    assert "Traceback" not in err


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_demo_mcap_through_the_cli(demo_recordings: Path, tmp_path: Path, capsys) -> None:
    import json

    from gesturedata.cli import main
    from gesturedata.dataset.trajectory_io import read_trajectory

    out = tmp_path / "x.parquet"
    capsys.readouterr()
    main(["retarget", str(demo_recordings / "speaker_a.mcap"), "-o", str(out), "--json"])
    doc = json.loads(capsys.readouterr().out)  # one JSON document, nothing else on stdout
    traj = read_trajectory(out)
    assert traj.n_frames == doc["frames"] > 1500  # two minutes at 15 Hz, minus long gaps
    assert doc["rate_hz"] == pytest.approx(15.0) and doc["robot"] == "pepper"
    assert doc["segments"] >= 2  # the demo has missed detections longer than 0.2 s
    assert doc["dropped_frames"] > 0 and doc["counts"]["masked_points"] > 0
    assert set(doc["clipped_frames"]) == set(traj.joints) and len(traj.joints) == 14
    assert len(doc["source"]["sha256"]) == 64
    _within_limits(traj)


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_demo_passerby_does_not_take_over(demo_recordings: Path) -> None:
    import json

    from gesturedata.ingest import read
    from gesturedata.normalize import pick_speaker

    manifest = json.loads((demo_recordings / "demo_manifest.json").read_text())
    windows = manifest["files"]["speaker_a.mcap"]["faults"]["passerby_s"]
    rec = read(demo_recordings / "speaker_a.mcap")
    assert rec.people is not None and rec.people.n_slots >= 2 and rec.camera_info is not None
    seq = pick_speaker(rec.people)
    neck = seq.points[:, layouts.index(seq.layout, "Neck")]
    ok = np.isfinite(neck).all(axis=1)
    centre = np.median(neck[ok], axis=0)
    for lo, hi in windows:
        m = ok & (seq.times >= lo) & (seq.times < hi)
        assert m.sum() > 0.5 * FS * (hi - lo)  # the speaker is still followed there
        # the picked person's neck stays where the speaker stands (pixels)
        assert np.abs(neck[m] - centre).max() < 0.15 * rec.camera_info.width


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_demo_joint_states_and_bag_through_the_cli(
    demo_recordings: Path, tmp_path: Path, capsys
) -> None:
    import json

    from gesturedata.cli import main
    from gesturedata.dataset.trajectory_io import read_trajectory

    out = tmp_path / "robot.parquet"
    capsys.readouterr()
    main(["retarget", str(demo_recordings / "robot_joint_states.mcap"), "-o", str(out), "--json"])
    doc = json.loads(capsys.readouterr().out)
    traj = read_trajectory(out)
    assert doc["person"] is None and doc["dropped_frames"] == 0
    np.testing.assert_allclose(np.diff(traj.times), 1 / 15.0, atol=1e-6)
    # a person index that does not exist in the ROS 1 bag: exit 1 with the tracks listed
    with pytest.raises(SystemExit) as exc:
        bag = str(demo_recordings / "speaker_b.bag")
        main(["retarget", bag, "-o", str(tmp_path / "b.parquet"), "--person", "7"])
    assert exc.value.code == 1
    err = capsys.readouterr().err
    assert "person 7 is out of range" in err and "seen in" in err


def test_partial_joint_state_messages_are_filled_not_passed_on_as_nan() -> None:
    import numpy as np

    from gesturedata.errors import DroppedFramesWarning
    from gesturedata.pipeline import recording_to_trajectory
    from gesturedata.types import JointTrajectory, Provenance, Recording

    t = np.arange(0.0, 2.0, 0.02)
    q = np.stack([np.sin(t), np.cos(t), np.full_like(t, np.nan)], axis=1)
    q[10:15, 0] = np.nan  # messages that named only the second joint
    joints = JointTrajectory(t, q, ("HeadYaw", "HeadPitch", "LHand"), "pepper",
                             provenance=Provenance(file="robot.mcap"))  # fmt: skip
    rec = Recording("robot.mcap", "mcap", joints=joints)
    with pytest.warns(DroppedFramesWarning, match=r"5 value\(s\) unset.*LHand"):
        res = recording_to_trajectory(rec, rate_hz=10.0)
    assert res.trajectory.joints == ("HeadYaw", "HeadPitch")
    assert np.isfinite(res.trajectory.q).all()
    assert np.allclose(res.trajectory.column("HeadYaw"), np.sin(res.trajectory.times), atol=2e-3)
