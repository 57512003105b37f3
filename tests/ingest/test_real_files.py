"""Real public files from ../shared/data: bags without keypoints, OpenPose JSON, MediaPipe CSV."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import SHARED_DATA

from gesturedata.errors import IngestError
from gesturedata.ingest import inspect, read, read_mediapipe

ROOT = SHARED_DATA
_MCAPS = sorted((ROOT / "bags" / "ros2_mcap").rglob("*.mcap")) if ROOT.exists() else []
_BAGS = sorted((ROOT / "bags" / "ros1").glob("*.bag")) if ROOT.exists() else []
_FOLDERS = (
    sorted(p.parent for p in (ROOT / "bags" / "ros2_mcap").rglob("metadata.yaml"))
    if ROOT.exists()
    else []
)


def test_the_real_file_lists_are_complete(shared_data: Path) -> None:
    assert len(_MCAPS) == 17
    assert len(_BAGS) == 2


@pytest.mark.parametrize("path", _MCAPS + _BAGS + _FOLDERS, ids=lambda p: p.name)
def test_real_bag_inspects_and_holds_no_keypoints(shared_data: Path, path: Path) -> None:
    res = inspect(path)
    assert res.format in ("mcap", "ros1bag", "rosbag2")
    assert res.topics, "every real bag has at least one topic"
    assert all(t.role is None for t in res.topics)
    assert res.keypoint_topics() == []
    doc = res.to_dict()
    assert set(doc) >= {"path", "format", "duration_s", "start_time_ns", "start_time", "topics"}
    with pytest.raises(IngestError, match="no keypoint stream") as err:
        read(path)
    assert str(path) in str(err.value)
    assert res.topics[0].name in str(err.value)


def test_split_bag_counts_every_file(shared_data: Path) -> None:
    folder = ROOT / "bags/ros2_mcap/rosbag2_py/test/resources/mcap/wbag"
    whole = {t.name: t.count for t in inspect(folder).topics}
    parts: dict[str, int] = {}
    for f in sorted(folder.glob("*.mcap")):
        for t in inspect(f).topics:
            parts[t.name] = parts.get(t.name, 0) + t.count
    assert whole == parts
    # metadata.yaml of wbag: message_count: 6074 over the five files
    assert sum(whole.values()) == 6074


def test_ros1_bag_with_custom_type_from_embedded_definition(shared_data: Path) -> None:
    res = inspect(ROOT / "bags/ros1/array_test.bag")
    (topic,) = res.topics
    assert (topic.name, topic.type, topic.count) == ("/array_test", "basic_msgs/msg/Arrays", 20)
    assert math.isclose(topic.rate_hz, 1.0, rel_tol=1e-6)


def test_openpose_json_sample(shared_data: Path) -> None:
    folder = ROOT / "keypoints/openpose_json"
    rec = read(folder, fps=30.0)
    seq = rec.people
    assert seq is not None and rec.format == "openpose_json"
    assert seq.points.shape == (9, 1, 25 + 2 * 21, 2)
    assert seq.layout == "BODY_25+HANDS" and seq.space == "pixel"
    np.testing.assert_allclose(seq.times, np.arange(9) / 30.0)
    assert seq.provenance.time_source == "file"
    # first file: nose at (627.385, 245.392) conf 0.816087; point 8 (MidHip) is 0,0,0 -> missing
    np.testing.assert_allclose(seq.points[0, 0, 0], [627.385, 245.392], rtol=1e-6)
    assert math.isclose(float(seq.confidence[0, 0, 0]), 0.816087, rel_tol=1e-6)
    assert np.isnan(seq.points[0, 0, 8]).all() and seq.confidence[0, 0, 8] == 0


def test_openpose_json_needs_fps(shared_data: Path) -> None:
    with pytest.raises(IngestError, match="fps"):
        read(ROOT / "keypoints/openpose_json")


_TRIALS = sorted((ROOT / "keypoints/mediapipe_flesh").glob("*_body.csv")) if ROOT.exists() else []
# frame steps read from the files' time columns: 16.949 ms (59 Hz) for trials 20-22 and
# 16.667 ms (60 Hz) for trials 23-26
_RATE = {"20": 59.0, "21": 59.0, "22": 59.0, "23": 60.0, "24": 60.0, "25": 60.0, "26": 60.0}


@pytest.mark.parametrize("body", _TRIALS, ids=lambda p: p.name.split("_p0_")[1][:12])
def test_mediapipe_trial(shared_data: Path, body: Path) -> None:
    n_rows = len(body.read_text().splitlines()) - 1
    trial = body.name.split("_trial_")[1][:2]
    for given in (body, body.with_name(body.name.replace("_body.csv", "_hands_world.csv"))):
        with pytest.warns(UserWarning, match="not metres"):
            rec = read(given)
        seq = rec.people
        assert seq is not None
        assert seq.n_frames == n_rows
        assert seq.layout == "MEDIAPIPE_33+HANDS" and seq.points.shape == (n_rows, 1, 75, 3)
        assert seq.space == "metric" and seq.frame_id == "mediapipe_world"
        rate = (seq.n_frames - 1) / seq.times[-1]
        assert abs(rate - _RATE[trial]) <= 0.5
        assert rate == pytest.approx(59.0, abs=0.5) or trial >= "23"
    img = read_mediapipe(body, world=False).people
    assert img is not None and img.space == "normalized" and img.points.shape[-1] == 2
    hands = img.confidence[:, 0, 33:]
    assert (hands > 0).any(), "hands are read in image coordinates"


def test_mediapipe_prefix_and_single_hand_rows(shared_data: Path) -> None:
    body = next(p for p in _TRIALS if "trial_24" in p.name)
    prefix = Path(str(body)[: -len("_body.csv")])
    seq = read_mediapipe(prefix, world=False).people
    assert seq is not None
    # row 102 (0-based 101) of the hands file holds one hand only, nearest the RIGHT wrist
    i = 101
    left, right = seq.confidence[i, 0, 33:54], seq.confidence[i, 0, 54:]
    assert (left == 0).all() and (right > 0).all()
    wrist = seq.points[i, 0, 54]
    assert np.linalg.norm(wrist - seq.points[i, 0, 16]) < np.linalg.norm(
        wrist - seq.points[i, 0, 15]
    )
