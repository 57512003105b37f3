"""Damaged and wrong input: always an IngestError naming the file, never a hang or a crash."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from conftest import SHARED_DATA
from ingest_builders import OP, make_people, openpose_msgs, read_damaged, serialize, write_mcap

from gesturedata.errors import DroppedFramesWarning, IngestError
from gesturedata.ingest import SUPPORTED_FORMATS, inspect, read

TALKER = SHARED_DATA / "bags/ros2_mcap/rosbag2_py/test/resources/mcap/talker/talker.mcap"


def _offsets(size: int, n: int = 40) -> list[int]:
    return sorted({*range(0, 40), *np.linspace(40, size - 1, n).astype(int).tolist()})


@pytest.mark.timeout(60)
def test_written_mcap_cut_at_many_offsets(tmp_path: Path, openpose_recording) -> None:
    path, _, _ = openpose_recording("mcap", n=60, chunk_size=30_000)
    blob = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    full = read(path).people
    assert full is not None
    for off in _offsets(len(blob)):
        cut.write_bytes(blob[:off])
        with pytest.raises(IngestError) as err:
            read(cut)
        assert str(cut) in str(err.value)
        with pytest.raises(IngestError):
            inspect(cut)
        # salvage gives the messages before the damage (a prefix), or a clear error
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                rec = read(cut, salvage=True)
        except IngestError:
            continue
        got = rec.people
        assert got is not None and got.n_frames <= full.n_frames
        np.testing.assert_array_equal(got.points, full.points[: got.n_frames, : got.n_slots])
        lost_bytes = rec.counts.get("salvaged_bytes_lost", 0)
        assert 0 <= lost_bytes <= off
        if got.n_frames < full.n_frames:  # the cut reached the messages: said so, with a count
            assert lost_bytes > 0
            assert any(issubclass(w.category, DroppedFramesWarning) for w in caught)


@pytest.mark.timeout(60)
def test_real_mcap_cut_at_many_offsets(shared_data: Path, tmp_path: Path) -> None:
    blob = TALKER.read_bytes()
    cut = tmp_path / "talker_cut.mcap"
    for off in _offsets(len(blob)):
        cut.write_bytes(blob[:off])
        with pytest.raises(IngestError):
            inspect(cut)
        with pytest.raises(IngestError):
            read(cut)


@pytest.mark.timeout(60)
def test_bags_cut_at_many_offsets(tmp_path: Path, openpose_recording) -> None:
    path, _, _ = openpose_recording("bag1", n=20)
    blob = path.read_bytes()
    cut = tmp_path / "cut.bag"
    for off in _offsets(len(blob), 30):
        cut.write_bytes(blob[:off])
        with pytest.raises(IngestError):
            read(cut)


def test_corrupt_chunk_salvaged_around(tmp_path: Path, openpose_recording) -> None:
    path, _, _ = openpose_recording("mcap", n=60, chunk_size=30_000, compression="zstd")
    full = read(path).people
    blob = bytearray(path.read_bytes())
    mid = len(blob) // 3
    blob[mid : mid + 64] = bytes(64)  # zero a stretch inside a chunk; the summary survives
    rec = read_damaged(tmp_path / "bad.mcap", bytes(blob), r"corrupt.*at byte \d+.*salvage")
    assert full is not None and rec.people is not None
    lost = rec.counts["salvaged_lost"]
    assert lost > 0 and rec.people.n_frames == full.n_frames - lost
    assert rec.counts["salvaged_damaged_chunks"] >= 1


def test_not_a_recording(tmp_path: Path) -> None:
    txt = tmp_path / "notes.txt"
    txt.write_text("hello")
    with pytest.raises(IngestError) as err:
        read(txt)
    msg = str(err.value)
    assert str(txt) in msg and all(name in msg for name in SUPPORTED_FORMATS)
    with pytest.raises(IngestError, match="does not exist"):
        read(tmp_path / "missing.mcap")
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(IngestError, match="without a recording"):
        inspect(empty)


def test_unknown_topic_lists_topics(openpose_recording) -> None:
    path, _, _ = openpose_recording("mcap", n=5)
    with pytest.raises(
        IngestError, match=r"no topic '/nope'.*/openpose/humans \(openpose_ros_msgs"
    ):
        read(path, topic="/nope")


def test_topic_of_another_type(tmp_path: Path) -> None:
    from gesturedata.ingest.msgdefs import typestore

    store = typestore(2)
    s = store.types["std_msgs/msg/String"](data="hi")
    data = bytes(store.serialize_cdr(s, "std_msgs/msg/String"))
    path = write_mcap(tmp_path / "chat.mcap", {"/chatter": ("std_msgs/msg/String", [data], [1])})
    with pytest.raises(
        IngestError, match=r"no keypoint stream; it has /chatter \(std_msgs/msg/String\)"
    ):
        read(path)
    with pytest.raises(IngestError, match="cannot read as keypoints"):
        read(path, topic="/chatter")


def test_nobody_detected(tmp_path: Path) -> None:
    stored = make_people(5, [0])
    datas = serialize(openpose_msgs(stored, [10**18 + i for i in range(5)]), OP)
    path = write_mcap(tmp_path / "nobody.mcap", {"/op": (OP, datas, [1, 2, 3, 4, 5])})
    with pytest.raises(IngestError, match="nobody was detected in any of the 5 frames"):
        read(path)


def test_empty_messages(tmp_path: Path) -> None:
    stored = make_people(4, [1])
    datas = serialize(openpose_msgs(stored, [10**18 + i for i in range(4)]), OP)
    datas[2] = b""
    path = write_mcap(tmp_path / "empty_msg.mcap", {"/op": (OP, datas, [1, 2, 3, 4])})
    with pytest.raises(IngestError, match="message 2 on /op is empty"):
        read(path)
    rec = read(path, salvage=True)
    assert rec.counts["empty_messages"] == 1 and rec.people is not None and rec.people.n_frames == 3
    none = write_mcap(tmp_path / "no_msgs.mcap", {"/op": (OP, [], [])})
    with pytest.raises(IngestError, match="has no messages"):
        read(none)


def test_wrong_point_count(tmp_path: Path) -> None:
    from mcap.writer import Writer

    from gesturedata.ingest import KEYPOINTS_SCHEMA

    path = tmp_path / "wrong.mcap"
    with path.open("wb") as fh:
        w = Writer(fh)
        w.start()
        cid = w.register_channel(
            "/kp", "json", w.register_schema(KEYPOINTS_SCHEMA, "jsonschema", b"{}")
        )
        doc = {
            "stamp_ns": 1,
            "layout": "COCO_18",
            "space": "pixel",
            "people": [{"points": [[1, 2]] * 17}],
        }
        w.add_message(cid, log_time=1, data=json.dumps(doc).encode(), publish_time=1)
        w.finish()
    with pytest.raises(IngestError, match="17 points, layout COCO_18 needs 18"):
        read(path)


def test_openpose_json_wrong_point_count(tmp_path: Path) -> None:
    folder = tmp_path / "op"
    folder.mkdir()
    person = {
        "pose_keypoints_2d": [1.0] * 54,
        "hand_left_keypoints_2d": [],
        "hand_right_keypoints_2d": [],
    }
    (folder / "v_000000000000_keypoints.json").write_text(json.dumps({"people": [person]}))
    with pytest.raises(IngestError, match=r"pose_keypoints_2d has 54 values.*COCO"):
        read(folder, fps=25)


def test_openpose_json_3d_is_metric(tmp_path: Path) -> None:
    folder = tmp_path / "op3d"
    folder.mkdir()
    rng = np.random.default_rng(0)
    pose = np.concatenate(
        [rng.normal(size=(25, 2)), rng.uniform(1, 3, (25, 1)), np.ones((25, 1))], axis=1
    )
    for i in (0, 1, 3):  # frame 2 missing: its time is simply absent
        person = {
            "pose_keypoints_2d": [0.0] * 75,
            "pose_keypoints_3d": pose.ravel().tolist(),
            "hand_left_keypoints_3d": [0.0] * 84,
            "hand_right_keypoints_3d": [0.0] * 84,
        }
        (folder / f"cam_{i:012d}_keypoints.json").write_text(json.dumps({"people": [person]}))
    seq = read(folder, fps=10).people
    assert seq is not None
    assert (seq.space, seq.frame_id, seq.points.shape) == (
        "metric",
        "camera_optical",
        (3, 1, 67, 3),
    )
    np.testing.assert_allclose(seq.times, [0.0, 0.1, 0.3])
    np.testing.assert_array_equal(seq.points[0, 0, :25], pose[:, :3].astype(np.float32))
    assert np.isnan(seq.points[:, 0, 25:]).all()


def test_cli_inspect_json_and_error(openpose_recording, tmp_path: Path) -> None:
    path, _, _ = openpose_recording("mcap", n=10)
    exe = [sys.executable, "-m", "gesturedata.cli", "inspect"]
    out = subprocess.run([*exe, str(path), "--json"], capture_output=True, text=True, check=False)
    if out.returncode != 0 and "No module named gesturedata.cli.__main__" in out.stderr:
        exe = [str(Path(sys.executable).parent / "gesturedata"), "inspect"]
        out = subprocess.run(
            [*exe, str(path), "--json"], capture_output=True, text=True, check=False
        )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc["format"] == "mcap" and doc["topics"][0]["role"] == "keypoints"
    assert doc["topics"][0]["count"] == 10 and doc["start_time"].startswith("2023-11-14")
    table = subprocess.run([*exe, str(path)], capture_output=True, text=True, check=False)
    assert "/openpose/humans" in table.stdout and "keypoints" in table.stdout
    bad = tmp_path / "x.txt"
    bad.write_text("no")
    err = subprocess.run([*exe, str(bad)], capture_output=True, text=True, check=False)
    assert (
        err.returncode == 1 and err.stderr.startswith("error: ") and "Traceback" not in err.stderr
    )
