"""The demo files are valid recordings of their formats and say what the truth says.

Read back with the real libraries (mcap's reader and mcap_ros2's decoder, rosbags' AnyReader, the
json module, OpenCV), never with gesturedata's own readers, so the files are checked independently.
"""

from __future__ import annotations

import json
import re
import struct
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from gesturedata.demo import (
    DEMO_FILES,
    MANIFEST_NAME,
    QUESTIONNAIRE_NAME,
    demo_observations,
    true_keypoints,
)
from gesturedata.demo._writer import SPEECH_FILES, speech_name
from gesturedata.demo.camera import HEIGHT, WIDTH, project
from gesturedata.demo.faults import JITTER_BODY_PX, LOW_CONF_MAX
from gesturedata.demo.robot import PEPPER_JOINTS, PEPPER_LIMITS
from gesturedata.ingest.msgdefs import typestore
from gesturedata.layouts import index

START_NS = 1_710_410_400_000_000_000
KP_TOPIC = "/openpose/human_list"
CDEPTH_TOPIC = "/camera/aligned_depth_to_color/image_raw/compressedDepth"
DEPTH_TOPIC = "/camera/aligned_depth_to_color/image_raw"
INFO_TOPIC = "/camera/color/camera_info"
LAYOUT = "BODY_25+HANDS"


@pytest.fixture(scope="module")
def manifest(demo_recordings: Path) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads((demo_recordings / MANIFEST_NAME).read_text())
    return doc


def _human_arrays(human: Any) -> tuple[np.ndarray, np.ndarray]:
    """(67, 2) pixels and (67,) prob in BODY_25+HANDS order from a decoded OpenPoseHuman."""
    pts = (
        list(human.body_key_points_with_prob)
        + list(human.left_hand_key_points_with_prob)
        + list(human.right_hand_key_points_with_prob)
    )
    arr = np.array([[p.x, p.y, p.prob] for p in pts])
    return arr[:, :2], arr[:, 2]


def _offset_px(px: np.ndarray, prob: np.ndarray, truth_px: np.ndarray) -> float:
    """Median distance of a person's reported body points from the speaker's true projection."""
    seen = prob[:25] > 0
    return (
        float(np.median(np.hypot(*(px[:25][seen] - truth_px[:25][seen]).T))) if seen.any() else 1e9
    )


def _mcap_messages(path: Path, topic: str) -> list[tuple[int, bytes]]:
    with path.open("rb") as fh:
        reader = make_reader(fh)
        return [(m.log_time, m.data) for _, _, m in reader.iter_messages(topics=[topic])]


def test_every_file_written_and_nothing_partial_left(demo_recordings: Path) -> None:
    names = sorted(p.name for p in demo_recordings.iterdir())
    want = [*DEMO_FILES, *SPEECH_FILES, QUESTIONNAIRE_NAME, "commands", MANIFEST_NAME]
    assert names == sorted(want)
    # the speech sidecars are named so that convert finds them beside their recordings
    from gesturedata.ingest import find_speech

    for rec in DEMO_FILES[:4]:
        assert find_speech(demo_recordings / rec) == demo_recordings / speech_name(rec)


def test_mcap_topics_types_and_counts(demo_recordings: Path, manifest: dict[str, Any]) -> None:
    path = demo_recordings / "speaker_a.mcap"
    with path.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        assert reader.get_header().profile == "ros2"
        types = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        counts = {
            summary.channels[cid].topic: n
            for cid, n in summary.statistics.channel_message_counts.items()
        }
    assert types == {
        KP_TOPIC: "openpose_ros_msgs/msg/OpenPoseHumanList",
        CDEPTH_TOPIC: "sensor_msgs/msg/CompressedImage",
        INFO_TOPIC: "sensor_msgs/msg/CameraInfo",
    }
    faults = manifest["files"]["speaker_a.mcap"]["faults"]
    assert len(faults["dropped_frames"]) == 5 and len(faults["duplicated_frames"]) == 3
    assert counts[KP_TOPIC] == 120 * 30 - 5 + 3
    assert counts[CDEPTH_TOPIC] == 120 * 15 - 2
    assert counts[INFO_TOPIC] == 120
    assert counts == manifest["files"]["speaker_a.mcap"]["topics"]


def test_mcap_decodes_with_mcap_ros2(demo_recordings: Path) -> None:
    with (demo_recordings / "speaker_a.mcap").open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        seen: dict[str, Any] = {}
        for _, channel, _, msg in reader.iter_decoded_messages():
            seen.setdefault(channel.topic, msg)
            if len(seen) == 3:
                break
    hl = seen[KP_TOPIC]
    assert hl.num_humans == len(hl.human_list) >= 1
    human = hl.human_list[0]
    assert len(human.body_key_points_with_prob) == 25
    assert len(human.face_key_points_with_prob) == 70
    assert len(human.right_hand_key_points_with_prob) == 21
    assert len(human.left_hand_key_points_with_prob) == 21
    assert hl.header.frame_id == "camera_color_optical_frame"
    info = seen[INFO_TOPIC]
    assert (info.width, info.height, info.distortion_model) == (WIDTH, HEIGHT, "plumb_bob")
    assert list(info.k) == [300.0, 0.0, 159.5, 0.0, 300.0, 119.5, 0.0, 0.0, 1.0]
    assert seen[CDEPTH_TOPIC].format == "16UC1; compressedDepth png"


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_mcap_keypoints_are_the_projected_truth(demo_recordings: Path) -> None:
    store = typestore(2)
    obs = demo_observations("speaker_a")
    msgs = [
        store.deserialize_cdr(d, "openpose_ros_msgs/msg/OpenPoseHumanList")
        for _, d in _mcap_messages(demo_recordings / "speaker_a.mcap", KP_TOPIC)
    ]
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in msgs])
    frames = np.round((stamps - START_NS) / 1e9 * 30).astype(int)
    truth_px = project(obs.truth_m)
    residuals = []
    n_speaker = n_passerby_first = 0
    for f, m in zip(frames, msgs, strict=True):
        people = [_human_arrays(h) for h in m.human_list]
        # the speaker is the person whose points lie where the truth projects
        dists = [_offset_px(px, prob, truth_px[f]) for px, prob in people]
        assert obs.detected[f] == (len(dists) > 0 and min(dists) < 10.0)
        if not obs.detected[f]:
            continue
        j = int(np.argmin(dists))
        n_speaker += 1
        n_passerby_first += int(j == 1)
        px, prob = people[j]
        # bit-exact float64 round trip of what was meant to be written
        np.testing.assert_array_equal(px, obs.pixels[f])
        np.testing.assert_array_equal(prob, obs.prob[f])
        seen = prob > 0
        residuals.append((px - truth_px[f])[seen])
    res = np.concatenate(residuals)
    assert n_speaker == int((obs.detected & ~obs.dropped).sum()) + 3  # 3 duplicated frames
    assert n_passerby_first > 0  # the second person is sometimes listed first
    assert np.abs(res.mean(axis=0)).max() < 0.1
    assert JITTER_BODY_PX * 0.9 < res.std() < 2.0 and np.abs(res).max() < 12.0


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_mcap_stamp_faults_and_speaker_sides(demo_recordings: Path) -> None:
    store = typestore(2)
    msgs = _mcap_messages(demo_recordings / "speaker_a.mcap", KP_TOPIC)
    logs = np.array([t for t, _ in msgs])
    decoded = [store.deserialize_cdr(d, "openpose_ros_msgs/msg/OpenPoseHumanList") for _, d in msgs]
    stamps = np.array([m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in decoded])
    assert np.all(np.diff(logs) >= 0)  # log times in order, as a recorder writes them
    steps = np.diff(stamps)
    assert int((steps == 0).sum()) == 3  # duplicates
    assert int((steps < 0).sum()) == 3  # out of order
    assert np.all(logs > stamps)  # logged after capture (detector latency)
    # facing the camera, the person's left side is on the image's right
    lw, rw = index(LAYOUT, "LShoulder"), index(LAYOUT, "RShoulder")
    sides = [_human_arrays(m.human_list[0])[0][[lw, rw], 0] for m in decoded if m.num_humans == 1]
    assert np.mean([left > right for left, right in sides]) > 0.99


def _check_depth(images: dict[int, np.ndarray], name: str) -> None:
    """Depth at visible keypoints' pixels is their true depth less the limb's half-thickness."""
    _, truth = true_keypoints(name, rate_hz=15.0)
    errors = []
    for k in ("Nose", "LWrist", "RWrist", "LElbow", "RElbow", "LHand.Middle1"):
        i = index(LAYOUT, k)
        for f, img in images.items():
            u, v = np.round(project(truth[f, i])).astype(int)
            if 0 <= u < WIDTH and 0 <= v < HEIGHT and img[v, u] > 0:
                errors.append(img[v, u] / 1000.0 - truth[f, i, 2])
    err = np.array(errors)
    assert len(err) > 0.8 * 6 * len(images)
    assert np.quantile(err, 0.95) < 0.01  # never behind the point
    assert np.median(err) > -0.08 and np.quantile(err, 0.05) > -0.15
    wall = np.concatenate([img[:20].ravel() for img in images.values()])
    assert np.median(wall) == 3500  # the background wall at 3.5 m
    zero = np.mean([np.mean(img == 0) for img in images.values()])
    assert 0.0005 < zero < 0.05  # a few holes, not many


def test_compressed_depth_decodes_to_the_scene(demo_recordings: Path) -> None:
    store = typestore(2)
    images: dict[int, np.ndarray] = {}
    for _, data in _mcap_messages(demo_recordings / "speaker_a.mcap", CDEPTH_TOPIC)[::15]:
        msg: Any = store.deserialize_cdr(data, "sensor_msgs/msg/CompressedImage")
        raw = bytes(msg.data)
        assert struct.unpack("<iff", raw[:12]) == (0, 0.0, 0.0)
        img = cv2.imdecode(np.frombuffer(raw[12:], np.uint8), cv2.IMREAD_UNCHANGED)
        assert img is not None and img.dtype == np.uint16 and img.shape == (HEIGHT, WIDTH)
        stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        images[round((stamp - START_NS) / 1e9 * 15)] = img
    _check_depth(images, "speaker_a")


def test_bag_topics_counts_and_depth(demo_recordings: Path, manifest: dict[str, Any]) -> None:
    path = demo_recordings / "speaker_b.bag"
    store = typestore(1)
    images: dict[int, np.ndarray] = {}
    first_humans: Any = None
    with AnyReader([path], default_typestore=store) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert types == {
            KP_TOPIC: "openpose_ros_msgs/msg/OpenPoseHumanList",
            DEPTH_TOPIC: "sensor_msgs/msg/Image",
            INFO_TOPIC: "sensor_msgs/msg/CameraInfo",
        }
        for conn, _, raw in reader.messages():
            if conn.topic == DEPTH_TOPIC and len(images) < 120:
                msg: Any = reader.deserialize(raw, conn.msgtype)
                assert (msg.encoding, msg.height, msg.width, msg.step) == ("16UC1", 240, 320, 640)
                stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                frame = round((stamp - START_NS) / 1e9 * 15)
                if frame % 15 == 0:
                    images[frame] = np.frombuffer(bytes(msg.data), "<u2").reshape(240, 320)
            elif conn.topic == KP_TOPIC and first_humans is None:
                first_humans = reader.deserialize(raw, conn.msgtype)
    assert counts[KP_TOPIC] == 120 * 30 - 5
    assert counts[DEPTH_TOPIC] == 120 * 15 - 2
    assert counts[INFO_TOPIC] == 120
    assert counts == manifest["files"]["speaker_b.bag"]["topics"]
    assert first_humans is not None and first_humans.header.seq == 0
    _check_depth(images, "speaker_b")


def test_openpose_json_folder(demo_recordings: Path, manifest: dict[str, Any]) -> None:
    folder = demo_recordings / "speaker_c_openpose"
    files = sorted(folder.iterdir())
    pattern = re.compile(r"speaker_c_(\d{12})_keypoints\.json")
    frames = [int(m.group(1)) for f in files if (m := pattern.fullmatch(f.name))]
    assert len(frames) == len(files) == 120 * 30 - 5
    faults = manifest["files"]["speaker_c_openpose"]["faults"]
    assert sorted(set(range(3600)) - set(frames)) == faults["dropped_frames"]
    obs = demo_observations("speaker_c")
    truth_px = project(obs.truth_m)
    counts = {0: 0, 1: 0, 2: 0}
    residuals, low_hand = [], 0
    for f, path in zip(frames[::3], files[::3], strict=True):
        doc = json.loads(path.read_text())
        assert doc["version"] == 1.3
        counts[len(doc["people"])] += 1
        for person in doc["people"]:
            lengths = {
                k: len(v) for k, v in person.items() if k.endswith("_2d") or k.endswith("_3d")
            }
            assert lengths == {
                "pose_keypoints_2d": 75, "face_keypoints_2d": 210, "hand_left_keypoints_2d": 63,
                "hand_right_keypoints_2d": 63, "pose_keypoints_3d": 100, "face_keypoints_3d": 280,
                "hand_left_keypoints_3d": 84, "hand_right_keypoints_3d": 84,
            }  # fmt: skip
            p2 = np.array(
                person["pose_keypoints_2d"]
                + person["hand_left_keypoints_2d"]
                + person["hand_right_keypoints_2d"]
            ).reshape(67, 3)
            p3 = np.array(
                person["pose_keypoints_3d"]
                + person["hand_left_keypoints_3d"]
                + person["hand_right_keypoints_3d"]
            ).reshape(67, 4)
            seen = p2[:, 2] > 0
            np.testing.assert_array_equal(seen, p3[:, 3] > 0)
            # the 3-D points project onto the 2-D points (3-D noise 4 mm, pixel jitter ~1.5 px)
            res = project(p3[seen, :3]) - p2[seen, :2]
            assert np.abs(res).max() < 12.0
            if _offset_px(p2[:, :2], p2[:, 2], truth_px[f]) < 10:
                np.testing.assert_allclose(p2[:, :2], obs.pixels[f], atol=5e-4)
                residuals.append((p2[seen, :2] - truth_px[f][seen]).ravel())
                low_hand += int(np.all(p2[25:46, 2][p2[25:46, 2] > 0] <= LOW_CONF_MAX))
    assert (
        counts[2] > 0 and counts[0] > 0
    )  # a second person passes; the speaker is sometimes missed
    assert low_hand > 0
    res_all = np.concatenate(residuals)
    assert abs(res_all.mean()) < 0.1 and 0.9 < res_all.std() < 2.0


def test_robot_joint_states(demo_recordings: Path) -> None:
    store = typestore(2)
    msgs = _mcap_messages(demo_recordings / "robot_joint_states.mcap", "/joint_states")
    assert len(msgs) == 120 * 50
    decoded = [store.deserialize_cdr(d, "sensor_msgs/msg/JointState") for _, d in msgs]
    assert all(tuple(m.name) == PEPPER_JOINTS for m in decoded[::100])
    q = np.array([m.position for m in decoded])
    t = np.array([m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in decoded])
    np.testing.assert_allclose(np.diff(t), 0.02, atol=1e-6)
    lo = np.array([PEPPER_LIMITS[j][0] for j in PEPPER_JOINTS])
    hi = np.array([PEPPER_LIMITS[j][1] for j in PEPPER_JOINTS])
    assert np.all((q >= lo) & (q <= hi))
    legs = [PEPPER_JOINTS.index(j) for j in ("HipRoll", "HipPitch", "KneePitch")]
    assert np.abs(q[:, legs]).max() < 0.06
    speed = np.abs(np.diff(q, axis=0)) / 0.02
    assert speed.max() < 4.0  # rad/s, well under Pepper's 7.3-17 rad/s
    # the arms move: beat strokes make the elbows swing by tenths of a radian
    elbow = q[:, PEPPER_JOINTS.index("RElbowRoll")]
    assert np.ptp(elbow) > 0.4
