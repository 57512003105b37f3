"""ROS exports read back by third-party readers (mcap-ros2-support, rosbags) and by the
project's own reader, with the expected values computed here by hand."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
from _data import JOINTS
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.rosbag1 import Reader as Bag1Reader
from rosbags.typesys import Stores, get_typestore

from gesturedata import ingest
from gesturedata.dataset.folder import read_dataset
from gesturedata.robot_export import export_ros1, export_ros2

RATE = 15.0
START_NS = 1_700_000_000_000_000_000  # the fixture's start time


def _folder_sha256(root: Path) -> str:
    """Digest of a folder written out here: ``relative-path NUL hex-digest LF`` per file."""
    h = hashlib.sha256()
    for f in sorted(p for p in root.rglob("*") if p.is_file()):
        digest = hashlib.sha256(f.read_bytes()).hexdigest()
        h.update(f"{f.relative_to(root).as_posix()}\0{digest}\n".encode())
    return h.hexdigest()


def _expected(dataset: Path) -> list[tuple[str, int, np.ndarray, np.ndarray]]:
    """(recording, segment, times from the recording start, values) per unit sequence."""
    ds = read_dataset(dataset)
    out = []
    for name in ds.recording_names():
        t = ds.trajectory(name)
        for seg in np.unique(t.segments):
            rows = t.segments == seg
            out.append((name, int(seg), t.times[rows], t.q[rows]))
    return out


def _hand_velocity(times: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Central differences inside, one-sided at the ends, written out on a uniform grid."""
    dt = times[1] - times[0]
    v = np.empty_like(q)
    v[1:-1] = (q[2:] - q[:-2]) / (2 * dt)
    v[0] = (q[1] - q[0]) / dt
    v[-1] = (q[-1] - q[-2]) / dt
    return v


def test_ros2_mcap_decoded_by_mcap_ros2_support(dataset, tmp_path):
    out = export_ros2(dataset, tmp_path / "motion.mcap")
    seqs = _expected(dataset)
    trajs, states, infos = [], [], []
    with out.path.open("rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            assert channel.message_encoding == "cdr" and schema.encoding == "ros2msg"
            {"/joint_trajectory": trajs, "/joint_states": states, "/gesturedata/export": infos}[
                channel.topic
            ].append((schema, message, decoded))
    assert len(trajs) == len(seqs) == 3  # r0 has two segments, r1 one
    assert len(states) == sum(len(s[2]) for s in seqs) == 48
    assert trajs[0][0].name == "trajectory_msgs/msg/JointTrajectory"
    assert states[0][0].name == "sensor_msgs/msg/JointState"
    for (_, _, msg), (_, _, times, q) in zip(trajs, seqs, strict=True):
        assert list(msg.joint_names) == list(JOINTS)
        assert len(msg.points) == len(times)
        pos = np.array([p.positions for p in msg.points])
        vel = np.array([p.velocities for p in msg.points])
        tfs = np.array(
            [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
        )
        np.testing.assert_array_equal(pos, q)
        np.testing.assert_allclose(vel, _hand_velocity(times, q), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(tfs, np.arange(len(times)) / RATE, atol=1e-9)
        assert [len(p.accelerations) for p in msg.points] == [0] * len(times)
    # JointState at the data's rate inside a sequence; the messages' stamps are their log times
    stamps = np.array([m.log_time for _, m, _ in states])
    hdr = np.array([d.header.stamp.sec * 10**9 + d.header.stamp.nanosec for _, _, d in states])
    np.testing.assert_array_equal(stamps, hdr)
    steps = np.diff(stamps[:21]) * 1e-9
    np.testing.assert_allclose(steps, 1 / RATE, atol=1e-9)
    assert stamps[0] == START_NS
    np.testing.assert_array_equal(
        np.array([d.position for _, _, d in states]), np.concatenate([s[3] for s in seqs])
    )
    meta = json.loads(infos[0][2].data)
    assert meta["robot"] == "pepper" and meta["rate_hz"] == RATE
    assert meta["source"] == {
        "path": str(dataset),
        "kind": "dataset",
        "sha256": _folder_sha256(dataset),
    }


def test_ros2_mcap_read_by_rosbags_and_metadata_record(dataset, tmp_path):
    out = export_ros2(dataset, tmp_path / "motion.mcap")
    seqs = _expected(dataset)
    with AnyReader([out.path]) as reader:
        by_topic: dict[str, list[object]] = {}
        for conn, _, raw in reader.messages():
            by_topic.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
    trajs = by_topic["/joint_trajectory"]
    assert [len(t.points) for t in trajs] == [len(s[2]) for s in seqs]  # type: ignore[attr-defined]
    np.testing.assert_array_equal(trajs[1].points[4].positions, seqs[1][3][4])  # type: ignore[attr-defined]
    assert len(by_topic["/joint_states"]) == 48
    with out.path.open("rb") as fh:
        records = list(make_reader(fh).iter_metadata())
    assert [r.name for r in records] == ["gesturedata.export"]
    meta = json.loads(records[0].metadata["json"])
    assert meta["robot"] == "pepper" and meta["rate_hz"] == RATE
    assert meta["source"]["sha256"] == _folder_sha256(dataset)
    assert meta["limits"]["total"] == 0


def test_ros2_round_trip_through_the_project_reader(dataset, tmp_path):
    out = export_ros2(dataset, tmp_path / "motion.mcap")
    rec = ingest.read(out.path)
    assert rec.joints is not None and rec.people is None
    seqs = _expected(dataset)
    assert rec.joints.joints == JOINTS
    np.testing.assert_array_equal(rec.joints.q, np.concatenate([s[3] for s in seqs]))


def test_ros1_bag_read_by_rosbags_and_the_project_reader(dataset, tmp_path):
    out = export_ros1(dataset, tmp_path / "motion.bag")
    seqs = _expected(dataset)
    store = get_typestore(Stores.ROS1_NOETIC)
    with Bag1Reader(out.path) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert conns["/joint_trajectory"].msgtype == "trajectory_msgs/msg/JointTrajectory"
        assert conns["/joint_states"].msgtype == "sensor_msgs/msg/JointState"
        # the connection records carry ROS 1's md5sums of the standard definitions
        assert conns["/joint_trajectory"].digest == "65b4f94a94d1ed67169da35a02f33d3f"
        assert conns["/joint_states"].digest == "3066dcd76a6cfaef579bd0f34173e9fd"
        msgs: dict[str, list[object]] = {}
        for conn, _, raw in reader.messages():
            msgs.setdefault(conn.topic, []).append(store.deserialize_ros1(raw, conn.msgtype))
    trajs = msgs["/joint_trajectory"]
    assert len(trajs) == 3 and len(msgs["/joint_states"]) == 48
    for t, (_, _, times, q) in zip(trajs, seqs, strict=True):
        pos = np.array([p.positions for p in t.points])  # type: ignore[attr-defined]
        vel = np.array([p.velocities for p in t.points])  # type: ignore[attr-defined]
        np.testing.assert_array_equal(pos, q)
        np.testing.assert_allclose(vel, _hand_velocity(times, q), rtol=1e-9, atol=1e-12)
    meta = json.loads(msgs["/gesturedata/export"][0].data)  # type: ignore[attr-defined]
    assert meta["export"] == "ros1" and meta["robot"] == "pepper" and meta["rate_hz"] == RATE
    rec = ingest.read(out.path)
    assert rec.joints is not None
    np.testing.assert_array_equal(rec.joints.q, np.concatenate([s[3] for s in seqs]))
