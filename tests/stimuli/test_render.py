"""Clips read back with OpenCV: frame count, size and rate; the robot's pixels follow its joints."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from stimuli_helpers import write_system_dataset, write_system_trajectory

from gesturedata.dataset.trajectory_io import write_trajectory
from gesturedata.errors import DatasetError
from gesturedata.robots import UNIT_JOINTS, get_robot
from gesturedata.stimuli import RenderOptions, read_system, render_clip
from gesturedata.types import JointTrajectory

SMALL = RenderOptions(width_px=160, height_px=120, fps=15.0, web=False)


def _frames(path: Path) -> tuple[list[np.ndarray], float]:
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened(), path
    fps = cap.get(cv2.CAP_PROP_FPS)
    out = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        out.append(frame.astype(np.int16))
    cap.release()
    return out, fps


def _arm_raise(path: Path, robot: str = "pepper") -> Path:
    """The left arm rising from hanging (ShoulderPitch 1.5 rad) to above the shoulder (-0.8)."""
    model = get_robot(robot)
    t = np.arange(0, 2.0, 1 / 25)
    q = np.tile([model.neutral[j] for j in UNIT_JOINTS], (len(t), 1))
    q[:, UNIT_JOINTS.index("LShoulderPitch")] = np.linspace(1.5, -0.8, len(t))
    return write_trajectory(JointTrajectory(times=t, q=q, joints=UNIT_JOINTS, robot=robot), path)


def test_clip_size_rate_and_frame_count(tmp_path: Path) -> None:
    motion = read_system("s", write_system_trajectory(tmp_path / "s.parquet", 3.0))
    files = render_clip([motion], 0.5, 2.5, tmp_path / "clip", SMALL)
    assert files == [tmp_path / "clip.mp4"]
    cap = cv2.VideoCapture(str(files[0]))
    assert int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)) == 160
    assert int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)) == 120
    cap.release()
    frames, fps = _frames(files[0])
    assert fps == pytest.approx(15.0)
    assert len(frames) == 30  # [0.5, 2.5) s at 15 fps
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no partial files


def test_the_robot_moves_where_its_joints_move(tmp_path: Path) -> None:
    moving = read_system("up", _arm_raise(tmp_path / "up.parquet"))
    still = read_system(
        "still", write_system_trajectory(tmp_path / "still.parquet", 2.0, amplitude=0.0)
    )
    opts = RenderOptions(width_px=320, height_px=240, fps=10.0, web=False)
    f_move, _ = _frames(render_clip([moving], 0.0, 2.0, tmp_path / "up", opts)[0])
    f_still, _ = _frames(render_clip([still], 0.0, 2.0, tmp_path / "still", opts)[0])
    # the robot is drawn: many pixels differ from the plain background of the corners
    bg = f_still[0][0, 0]
    assert (np.abs(f_still[0] - bg).sum(axis=2) > 40).mean() > 0.05
    # a robot that stands still gives (up to the codec) the same frame throughout
    assert np.abs(f_still[-1] - f_still[0]).max(axis=2).mean() < 1.0
    changed = np.abs(f_move[-1] - f_move[0]).sum(axis=2) > 60
    assert changed.sum() > 300
    ys, xs = np.nonzero(changed)
    # camera in front of the robot: its left arm is on the image's right half, and the raised
    # arm reaches above the shoulders (the top part of the frame)
    assert xs.mean() > 160
    assert ys.min() < 240 * 0.3


def test_pair_clip_and_webm(tmp_path: Path) -> None:
    a = read_system("a", write_system_dataset(tmp_path / "a", 2.0, amplitude=0.6))
    b = read_system("b", write_system_trajectory(tmp_path / "b.parquet", 2.0, amplitude=0.1))
    opts = RenderOptions(width_px=160, height_px=120, fps=10.0, caption="test", web=True)
    files = render_clip([a, b], 0.0, 1.0, tmp_path / "pair", opts)
    assert [f.suffix for f in files] == [".mp4", ".webm"]
    for f in files:
        cap = cv2.VideoCapture(str(f))
        assert int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)) == 2 * 160 + 8
        cap.release()
        frames, fps = _frames(f)
        assert len(frames) == 10 and fps == pytest.approx(10.0)


def test_nao_renders(tmp_path: Path) -> None:
    motion = read_system("nao", _arm_raise(tmp_path / "nao.parquet", robot="nao"))
    assert motion.robot == "nao"
    frames, _ = _frames(render_clip([motion], 0.0, 2.0, tmp_path / "nao", SMALL)[0])
    assert len(frames) == 30
    assert np.abs(frames[-1] - frames[0]).sum(axis=2).max() > 60


def test_dataset_of_a_robot_without_a_model(tmp_path: Path) -> None:
    ds = write_system_dataset(tmp_path / "romeo", 2.0)
    manifest = json.loads((ds / "manifest.json").read_text())
    manifest["robot"] = "romeo"
    (ds / "manifest.json").write_text(json.dumps(manifest))
    with pytest.raises(DatasetError) as err:
        read_system("r", ds)
    msg = str(err.value)
    assert "romeo" in msg and "manifest.json" in msg and "pepper, nao" in msg


def test_not_a_source(tmp_path: Path) -> None:
    (tmp_path / "x.csv").write_text("a,b\n")
    with pytest.raises(DatasetError, match="neither a dataset folder nor a trajectory"):
        read_system("x", tmp_path / "x.csv")


def test_dataset_recordings_are_laid_end_to_end(tmp_path: Path) -> None:
    motion = read_system("d", write_system_dataset(tmp_path / "d", 4.0))
    assert motion.duration_s == pytest.approx(4.0)
    assert np.all(np.diff(motion.times_s) > 0)
    assert motion.q.shape == (100, 14)


def test_non_finite_joint_values_are_refused(tmp_path: Path) -> None:
    from stimuli_helpers import beat_trajectory

    traj = beat_trajectory(2.0)
    q = traj.q.copy()
    q[7, 3] = np.nan
    path = write_trajectory(
        JointTrajectory(times=traj.times, q=q, joints=traj.joints, robot="pepper"),
        tmp_path / "nan.parquet",
    )
    with pytest.raises(DatasetError, match=r"not finite .*frame 7, joint LShoulderRoll"):
        read_system("nan", path)


def test_a_window_without_a_frame_is_refused(tmp_path: Path) -> None:
    from gesturedata.errors import ConfigError

    motion = read_system("s", write_system_trajectory(tmp_path / "s.parquet", 2.0))
    with pytest.raises(ConfigError, match="holds no frame at 15 fps"):
        render_clip([motion], 0.0, 0.02, tmp_path / "c", SMALL)
    assert list(tmp_path.iterdir()) == [tmp_path / "s.parquet"]
