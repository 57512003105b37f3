"""The demo recordings (written by gesturedata.demo with the real writers) read as documented."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gesturedata.errors import DroppedFramesWarning
from gesturedata.ingest import inspect, read


def test_speaker_mcap_with_depth_and_camera_info(demo_recordings: Path) -> None:
    path = demo_recordings / "speaker_a.mcap"
    with pytest.warns(DroppedFramesWarning, match="out of time order"):
        rec = read(path)
    seq = rec.people
    assert seq is not None and rec.depth is not None and rec.camera_info is not None
    assert (seq.layout, seq.space, seq.provenance.time_source) == (
        "BODY_25+HANDS",
        "pixel",
        "header",
    )
    assert np.all(np.diff(seq.times) > 0)
    assert rec.counts["duplicate_stamps"] > 0
    assert seq.n_slots >= 2, "a second person crosses the frame"
    assert rec.depth.images.dtype == np.uint16 and rec.depth.scale_m == 0.001
    assert rec.camera_info.K[2, 2] == 1.0
    roles = {t.role for t in inspect(path).topics}
    assert roles == {"keypoints", "depth", "camera_info"}


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_speaker_bag_and_openpose_folder(demo_recordings: Path) -> None:
    bag = read(demo_recordings / "speaker_b.bag")
    assert bag.format == "ros1bag" and bag.people is not None and bag.depth is not None
    op = read(demo_recordings / "speaker_c_openpose", fps=30)
    assert op.people is not None
    assert (op.people.space, op.people.points.shape[-1]) == ("metric", 3)
    assert op.people.frame_id == "camera_optical"
    z = op.people.points[..., 2]
    assert 0.3 < np.nanmedian(z) < 6.0, "3-D points in metres in front of the camera"


def test_robot_joint_states(demo_recordings: Path) -> None:
    rec = read(demo_recordings / "robot_joint_states.mcap")
    assert rec.people is None and rec.joints is not None
    assert rec.joints.robot == "pepper" and rec.joints.q.shape[1] == 17
    assert rec.joints.rate_hz() == pytest.approx(50.0, rel=1e-3)
