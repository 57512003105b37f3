"""Demo recordings and real MediaPipe trials through `convert`, read back and exported."""

from __future__ import annotations

import json

import numpy as np
import polars as pl
import pytest

from gesturedata.dataset import ConvertOptions, convert, read_dataset
from gesturedata.dataset.lerobot import export_lerobot
from gesturedata.dataset.units import cut_units
from gesturedata.pipeline import recording_to_trajectory
from gesturedata.util.files import sha256_path

DEMO = ("speaker_a.mcap", "speaker_b.bag", "speaker_c_openpose", "robot_joint_states.mcap")


@pytest.fixture(scope="module")
def demo_dataset(demo_recordings, tmp_path_factory):
    out = tmp_path_factory.mktemp("e2e") / "demo"
    # a dataset of people and the recorded robot, asked for: robot recordings are left out of a
    # human dataset unless include_robot (tests/dataset/test_robot_recordings.py)
    opts = ConvertOptions(fps=30.0, include_robot=True)
    summary = convert([demo_recordings / n for n in DEMO], out, opts)
    return out, summary


def test_demo_speakers_become_one_dataset(demo_dataset, demo_recordings):
    out, summary = demo_dataset
    assert summary.files == 4 and not summary.failures and summary.jobs == 2
    ds = read_dataset(out)
    assert ds.recording_names() == [
        "speaker_a",
        "speaker_b",
        "speaker_c_openpose",
        "robot_joint_states",
    ]
    kinds = {r["name"]: r["kind"] for r in summary.recordings}
    assert kinds["robot_joint_states"] == "joint_states" and kinds["speaker_a"] == "keypoints"
    assert ds.keypoints("robot_joint_states") is None
    kp = ds.keypoints("speaker_b")
    assert kp is not None and kp.layout == "BODY_25+HANDS" and kp.points.shape[2] == 3
    man = ds.manifest
    assert man["counts"]["units"] == ds.units.n_units == summary.units > 0
    for src in man["sources"]:
        assert src["sha256"] == sha256_path(src["path"])
        assert src["frames"] > 0 and src["format"]
    assert {s["format"] for s in man["sources"]} >= {"mcap", "ros1bag", "openpose_json"}
    assert man["params"]["fps"] == 30.0
    # no unit spans a gap: each unit's 4 frames are one segment of its recording
    for name in ds.recording_names():
        traj = ds.trajectory(name)
        units = ds.units.units[(ds.units.index["recording"] == name).to_numpy()]
        np.testing.assert_array_equal(units, cut_units(traj)[0].units)
    assert summary.segments == sum(
        len(np.unique(t.segment_ids())) for t in ds.trajectories().values()
    )


def test_read_back_equals_the_pipeline(demo_dataset, demo_recordings):
    out, _ = demo_dataset
    ds = read_dataset(out)
    res = recording_to_trajectory(demo_recordings / "speaker_b.bag")
    got = ds.trajectory("speaker_b")
    np.testing.assert_array_equal(got.q, res.trajectory.q)
    np.testing.assert_array_equal(got.times, res.trajectory.times)
    np.testing.assert_array_equal(got.clipped, res.trajectory.clipped)
    kp = ds.keypoints("speaker_b")
    np.testing.assert_array_equal(kp.points, res.keypoints.points)


def test_lerobot_export_of_the_demo(demo_dataset, tmp_path):
    out, _ = demo_dataset
    ds = read_dataset(out)
    lr = export_lerobot(out, tmp_path / "lerobot")
    info = json.loads((lr / "meta" / "info.json").read_text())
    assert info["fps"] == 15 and info["total_episodes"] == 4
    data = pl.read_parquet(lr / "data" / "chunk-000" / "file-000.parquet")
    assert data.height == ds.frames.height == info["total_frames"]
    q = data.filter(pl.col("episode_index") == 1)["observation.state"].to_numpy()
    np.testing.assert_array_equal(q, ds.trajectory("speaker_b").q.astype(np.float32))


def test_real_mediapipe_trials(shared_data, tmp_path):
    trials = sorted((shared_data / "keypoints" / "mediapipe_flesh").glob("*_body.csv"))[:3]
    summary = convert(trials, tmp_path / "mp", jobs=1)
    assert summary.files == 3, summary.failures
    ds = read_dataset(tmp_path / "mp")
    assert all(not n.endswith("_body") for n in ds.recording_names())
    assert ds.keypoints(ds.recording_names()[0]).layout == "MEDIAPIPE_33+HANDS"
    assert ds.units.n_units == summary.units > 0
