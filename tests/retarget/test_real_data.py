"""Real recordings of ../shared/data: MediaPipe world landmarks → normalise → retarget."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from gesturedata.errors import GestureDataError, GestureDataWarning, RetargetError
from gesturedata.ingest import read
from gesturedata.normalize import normalize
from gesturedata.retarget import retarget
from gesturedata.robots import get_robot
from gesturedata.types import KeypointSequence


@pytest.mark.parametrize("robot", ["pepper", "nao"])
def test_mediapipe_world_files_within_limits(shared_data: Path, robot: str) -> None:
    files = sorted((shared_data / "keypoints" / "mediapipe_flesh").glob("*_body_world.csv"))
    assert files, "no MediaPipe world files in ../shared/data/keypoints/mediapipe_flesh"
    model = get_robot(robot)
    lo, hi, vmax = model.limits()
    for path in files:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", GestureDataWarning)  # counted fallbacks, checked below
            seq = normalize(read(path))
            traj = retarget(seq, robot=robot)
        assert traj.n_frames == seq.n_frames > 10, path.name
        assert np.isfinite(traj.q).all(), path.name
        assert np.all(traj.q >= lo - 1e-12) and np.all(traj.q <= hi + 1e-12), path.name
        same = np.diff(traj.segment_ids()) == 0
        speed = np.abs(np.diff(traj.q, axis=0))[same] / np.diff(traj.times)[same, None]
        assert np.all(speed <= vmax * (1 + 1e-9)), path.name
        for c in model.coupled:
            blo, bhi = model.coupled_bounds(c.joint, traj.column(c.depends_on))
            col = traj.column(c.joint)
            assert np.all((col >= blo - 1e-9) & (col <= bhi + 1e-9)), (path.name, c.joint)
        # the arms move: the person gestures in every trial
        arm = [traj.joints.index(j) for j in ("LShoulderPitch", "RShoulderPitch")]
        assert np.ptp(traj.q[:, arm], axis=0).max() > np.radians(2.0), path.name


def test_openpose_2d_without_depth_is_a_clear_error(shared_data: Path) -> None:
    rec = read(shared_data / "keypoints" / "openpose_json", fps=30.0)
    assert rec.people is not None
    with pytest.raises(GestureDataError, match="camera info"):
        normalize(rec)
    people = rec.people
    seq = KeypointSequence(
        times=people.times,
        start_ns=people.start_ns,
        points=people.points[:, 0],
        confidence=people.confidence[:, 0],
        layout=people.layout,
        space=people.space,
        frame_id=people.frame_id,
        provenance=people.provenance,
    )
    with pytest.raises(RetargetError, match=r"metric 3-D keypoints.*lift 2-D keypoints"):
        retarget(seq)
