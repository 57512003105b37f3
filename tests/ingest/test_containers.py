"""Recordings written with the real writers (and once by hand) read back exactly."""

from __future__ import annotations

import struct
import warnings
from pathlib import Path

import numpy as np
import pytest
from ingest_builders import (
    OP,
    make_people,
    msgdef,
    openpose_msgs,
    raw_mcap,
    serialize,
    to_layout,
    write_mcap,
)

from gesturedata.errors import DroppedFramesWarning, IngestError
from gesturedata.ingest import KEYPOINTS_SCHEMA, inspect, keypoints_json, read
from gesturedata.ingest._fastdecode import decode_openpose, decode_skeleton2d
from gesturedata.ingest._generic import openpose_from_msg, skeleton_from_msg
from gesturedata.ingest.msgdefs import SKELETON_2D, typestore


def _expected(stored: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    v = to_layout(stored)
    missing = ((v[..., 0] == 0) & (v[..., 1] == 0) & (v[..., 2] == 0)) | np.isnan(v[..., 0])
    pts = v[..., :2].astype(np.float32)
    pts[missing] = np.nan
    conf = np.where(missing, 0, v[..., 2]).astype(np.float32)
    return pts, conf


@pytest.mark.parametrize(
    ("kind", "kw"),
    [
        ("mcap", {"compression": "zstd"}),
        ("mcap", {"compression": "lz4"}),
        ("mcap", {"compression": "", "chunk_size": 20_000}),
        ("bag1", {}),
        ("bag2_sqlite3", {}),
        ("bag2_mcap", {}),
    ],
)
def test_openpose_round_trip(openpose_recording, kind: str, kw: dict) -> None:
    path, stored, stamps = openpose_recording(kind, **kw)
    rec = read(path)
    seq = rec.people
    assert seq is not None
    pts, conf = _expected(stored)
    np.testing.assert_array_equal(seq.points, pts)
    np.testing.assert_array_equal(seq.confidence, conf)
    assert seq.start_ns == stamps[0]
    assert seq.provenance.time_source == "header"
    assert seq.provenance.topic == "/openpose/humans" and len(seq.provenance.sha256) == 64
    np.testing.assert_array_equal(
        np.round(seq.times * 1e9).astype(np.int64), np.array(stamps) - stamps[0]
    )
    assert (seq.layout, seq.space, seq.n_slots) == ("BODY_25+HANDS", "pixel", 3)
    res = inspect(path)
    assert res.keypoint_topics() == ["/openpose/humans"]
    assert res.topics[0].rate_hz == pytest.approx(30.0, rel=1e-6)


def test_mcap_ros2_writer_and_decoder_agree(tmp_path: Path) -> None:
    from mcap_ros2.decoder import DecoderFactory
    from mcap_ros2.writer import Writer

    stored = make_people(12, [2, 1, 0])
    stamps = [10**18 + i * 50_000_000 for i in range(12)]
    msgs = openpose_msgs(stored, stamps)
    path = tmp_path / "ros2writer.mcap"
    with path.open("wb") as fh:
        w = Writer(fh)
        schema = w.register_msgdef(OP, msgdef(OP))
        for m, t in zip(msgs, stamps, strict=True):
            w.write_message("/op", schema, m, log_time=t)
        w.finish()
    seq = read(path).people
    assert seq is not None
    pts, _ = _expected(stored)
    np.testing.assert_array_equal(seq.points, pts)
    # mcap_ros2's per-message decoder gives the same values as the batch decoder, bit for bit
    datas = serialize(msgs, OP)
    decode = DecoderFactory().decoder_for("cdr", schema)
    generic = np.full((12, 2, 67, 3), np.nan)
    for i, d in enumerate(datas):
        v, _ = openpose_from_msg(decode(d))
        generic[i, : v.shape[0]] = v
    fast, _, people = decode_openpose(datas, "cdr", None)
    np.testing.assert_array_equal(fast, generic)
    np.testing.assert_array_equal(people, [2, 1, 0] * 4)


@pytest.mark.parametrize("ros", [1, 2])
def test_fast_decoder_equals_generic(ros: int) -> None:
    stored = make_people(30, [0, 1, 4, 2], seed=3)
    stamps = [1_600_000_000_000_000_000 + 7 * i for i in range(30)]
    msgs = openpose_msgs(stored, stamps, ros, frame_ids=["", "a", "ab", "abc", "camera_frame"])
    datas = serialize(msgs, OP, ros)
    enc = "ros1" if ros == 1 else "cdr"
    store = typestore(ros)
    deser = store.deserialize_ros1 if ros == 1 else store.deserialize_cdr
    fast, fast_stamps, _ = decode_openpose(datas, enc, None)
    generic = np.full_like(fast, np.nan)
    for i, d in enumerate(datas):
        v, stamp = openpose_from_msg(deser(d, OP))
        generic[i, : v.shape[0]] = v
        assert stamp == fast_stamps[i]
    np.testing.assert_array_equal(fast, generic)  # float64, NaN slots equal
    np.testing.assert_array_equal(fast, to_layout(stored))
    # a message that does not fit the layout goes through the generic decoder, same result
    mixed, _, _ = decode_openpose(
        [*datas, datas[2] + b"\0\0\0\0"], enc, lambda d: deser(d[:-4], OP)
    )
    np.testing.assert_array_equal(mixed[:-1], fast)
    np.testing.assert_array_equal(mixed[-1], fast[2])


def _skeletons(n: int, ros: int, seed: int, fid: str = "cam") -> tuple[list[object], np.ndarray]:
    store = typestore(ros)
    T = store.types
    rng = np.random.default_rng(seed)
    vals = rng.uniform(0, 1, (n, 18, 3)).astype(np.float32)
    msgs = []
    for i in range(n):
        kw = {"stamp": T["builtin_interfaces/msg/Time"](sec=100 + i, nanosec=seed), "frame_id": fid}
        if ros == 1:
            kw["seq"] = i
        pts = [
            T["hri_msgs/msg/NormalizedPointOfInterest2D"](x=float(a), y=float(b), c=float(c))
            for a, b, c in vals[i]
        ]
        msgs.append(T[SKELETON_2D](header=T["std_msgs/msg/Header"](**kw), skeleton=pts))
    return msgs, vals


@pytest.mark.parametrize("ros", [1, 2])
def test_skeleton2d_fast_equals_generic(ros: int) -> None:
    msgs, vals = _skeletons(9, ros, 1, fid="x")
    datas = serialize(msgs, SKELETON_2D, ros)
    store = typestore(ros)
    deser = store.deserialize_ros1 if ros == 1 else store.deserialize_cdr
    fast, stamps, _ = decode_skeleton2d(datas, "ros1" if ros == 1 else "cdr", None)
    generic = np.stack([skeleton_from_msg(deser(d, SKELETON_2D))[0] for d in datas])
    np.testing.assert_array_equal(fast, generic)
    np.testing.assert_array_equal(fast[:, 0], vals.astype(np.float64))
    assert stamps[3] == 103 * 10**9 + 1


def test_skeleton2d_topics_become_person_slots(tmp_path: Path) -> None:
    a, va = _skeletons(5, 2, 0)
    b, vb = _skeletons(5, 2, 0)  # same stamps: one frame per stamp, two people
    topics = {
        "/humans/bodies/abc/skeleton2d": (
            SKELETON_2D,
            serialize(a, SKELETON_2D),
            list(range(1, 6)),
        ),
        "/humans/bodies/xyz/skeleton2d": (
            SKELETON_2D,
            serialize(b, SKELETON_2D),
            list(range(1, 6)),
        ),
    }
    seq = read(write_mcap(tmp_path / "hri.mcap", topics)).people
    assert seq is not None
    assert (seq.layout, seq.space, seq.points.shape) == ("COCO_18", "normalized", (5, 2, 18, 2))
    np.testing.assert_array_equal(seq.points[:, 0], va[..., :2])
    np.testing.assert_array_equal(seq.points[:, 1], vb[..., :2])


def test_handwritten_mcap_bytes(tmp_path: Path) -> None:
    stored = make_people(6, [1])
    stamps = [2 * 10**18 + i * 10**8 for i in range(6)]
    datas = serialize(openpose_msgs(stored, stamps), OP)
    path = tmp_path / "hand.mcap"
    path.write_bytes(raw_mcap("/kp", OP, "cdr", "ros2msg", datas, stamps))
    seq = read(path).people
    assert seq is not None
    np.testing.assert_array_equal(seq.points, _expected(stored)[0])
    assert inspect(path).topics[0].count == 6


def test_json_keypoint_channel(tmp_path: Path) -> None:
    from mcap.writer import CompressionType, Writer

    from gesturedata.ingest import KEYPOINTS_JSONSCHEMA

    rng = np.random.default_rng(5)
    pts = rng.normal(size=(8, 1, 67, 3))
    pts[2, 0, 4] = np.nan  # written as null -> missing
    conf = rng.uniform(0.1, 1, (8, 1, 67))
    path = tmp_path / "json.mcap"
    with path.open("wb") as fh:
        w = Writer(fh, compression=CompressionType.LZ4)
        w.start()
        import json

        sid = w.register_schema(
            KEYPOINTS_SCHEMA, "jsonschema", json.dumps(KEYPOINTS_JSONSCHEMA).encode()
        )
        cid = w.register_channel("/gesturedata/keypoints", "json", sid)
        for i in range(8):
            data = keypoints_json(
                pts[i],
                conf[i],
                stamp_ns=10**18 + i * 10**9 // 30,
                layout="BODY_25+HANDS",
                space="metric",
                frame_id="camera_optical",
            )
            w.add_message(cid, log_time=i + 1, data=data, publish_time=i + 1)
        w.finish()
    seq = read(path).people
    assert seq is not None
    assert (seq.space, seq.frame_id, seq.points.shape) == (
        "metric",
        "camera_optical",
        (8, 1, 67, 3),
    )
    want = pts.astype(np.float32)
    assert np.isnan(seq.points[2, 0, 4]).all() and seq.confidence[2, 0, 4] == 0
    want[2, 0, 4] = np.nan
    np.testing.assert_array_equal(seq.points, want)


def _joint_state_bytes(names: list[str], q: np.ndarray, stamps: list[int]) -> list[bytes]:
    store = typestore(2)
    T = store.types
    out = []
    for row, s in zip(q, stamps, strict=True):
        sec, ns = divmod(s, 10**9)
        h = T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=sec, nanosec=ns), frame_id=""
        )
        msg = T["sensor_msgs/msg/JointState"](
            header=h, name=names, position=row, velocity=np.zeros(0), effort=np.zeros(0)
        )
        out.append(bytes(store.serialize_cdr(msg, "sensor_msgs/msg/JointState")))
    return out


def test_joint_states_only_round_trip_bit_for_bit(tmp_path: Path) -> None:
    names = ["HeadYaw", "HeadPitch", "LShoulderPitch", "HipPitch", "KneePitch", "LHand"]
    rng = np.random.default_rng(2)
    q = rng.normal(size=(50, len(names)))  # arbitrary float64 bit patterns
    stamps = [10**18 + i * 20_000_000 for i in range(50)]
    topics = {
        "/joint_states": (
            "sensor_msgs/msg/JointState",
            _joint_state_bytes(names, q, stamps),
            stamps,
        )
    }
    rec = read(write_mcap(tmp_path / "robot.mcap", topics))
    assert rec.people is None and rec.joints is not None
    assert rec.joints.robot == "pepper" and rec.joints.joints == tuple(names)
    assert rec.joints.q.tobytes() == q.tobytes()
    assert rec.joints.rate_hz() == pytest.approx(50.0)


def test_depth_and_camera_info(tmp_path: Path) -> None:
    import cv2

    store = typestore(2)
    T = store.types
    rng = np.random.default_rng(4)
    depth_mm = rng.integers(0, 5000, (3, 6, 8), dtype=np.uint16)
    depth_m = rng.uniform(0.3, 4.0, (3, 6, 8)).astype(np.float32)
    stamps = [10**18 + i * 10**8 for i in range(3)]

    def hdr(s: int) -> object:
        return T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=s // 10**9, nanosec=s % 10**9),
            frame_id="depth_optical",
        )

    def images(depth: np.ndarray, encoding: str) -> list[object]:
        """One raw 6 x 8 ``Image`` per frame of ``depth``, row step 8 x its item size."""
        return [
            T["sensor_msgs/msg/Image"](
                header=hdr(s),
                height=6,
                width=8,
                encoding=encoding,
                is_bigendian=0,
                step=8 * d.itemsize,
                data=d.view(np.uint8).ravel(),
            )
            for d, s in zip(depth, stamps, strict=True)
        ]

    raw16 = images(depth_mm, "16UC1")
    raw32 = images(depth_m, "32FC1")
    comp = []
    for d, s in zip(depth_mm, stamps, strict=True):
        ok, png = cv2.imencode(".png", d)
        assert ok
        payload = struct.pack("<iff", 0, 0.0, 0.0) + png.tobytes()
        comp.append(
            T["sensor_msgs/msg/CompressedImage"](
                header=hdr(s),
                format="16UC1; compressedDepth png",
                data=np.frombuffer(payload, np.uint8),
            )
        )
    k = np.array([600.0, 0, 4.0, 0, 601.5, 3.0, 0, 0, 1]) + rng.normal(scale=1e-9, size=9)
    dist = rng.normal(size=5)
    info = T["sensor_msgs/msg/CameraInfo"](
        header=hdr(stamps[0]),
        height=6,
        width=8,
        distortion_model="plumb_bob",
        d=dist,
        k=k,
        r=np.eye(3).ravel(),
        p=np.zeros(12),
        binning_x=0,
        binning_y=0,
        roi=T["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        ),
    )
    kp = serialize(openpose_msgs(make_people(3, [1]), stamps), OP)
    for name, msgs, want, scale in (
        ("raw16", raw16, depth_mm, 0.001),
        ("raw32", raw32, depth_m, 1.0),
        ("comp", comp, depth_mm, 0.001),
    ):
        typ = "sensor_msgs/msg/CompressedImage" if name == "comp" else "sensor_msgs/msg/Image"
        topics = {
            "/camera/depth/image": (
                typ,
                [bytes(store.serialize_cdr(m, typ)) for m in msgs],
                stamps,
            ),
            "/camera/depth/camera_info": (
                "sensor_msgs/msg/CameraInfo",
                [bytes(store.serialize_cdr(info, "sensor_msgs/msg/CameraInfo"))],
                stamps[:1],
            ),
            "/op": (OP, kp, stamps),
        }
        rec = read(write_mcap(tmp_path / f"{name}.mcap", topics))
        assert rec.depth is not None and rec.camera_info is not None
        np.testing.assert_array_equal(rec.depth.images, want)
        assert rec.depth.scale_m == scale and rec.depth.frame_id == "depth_optical"
        assert rec.camera_info.K.tobytes() == k.reshape(3, 3).tobytes()
        assert rec.camera_info.D.tobytes() == dist.tobytes()
        assert (rec.camera_info.width, rec.camera_info.height) == (8, 6)
        roles = {t.name: t.role for t in inspect(tmp_path / f"{name}.mcap").topics}
        assert roles == {
            "/camera/depth/image": "depth",
            "/camera/depth/camera_info": "camera_info",
            "/op": "keypoints",
        }


def test_out_of_order_and_duplicate_stamps(tmp_path: Path) -> None:
    stored = make_people(6, [1])
    stamps = [10**18 + i * 10**8 for i in (0, 2, 1, 3, 3, 4)]
    datas = serialize(openpose_msgs(stored, stamps), OP)
    path = write_mcap(tmp_path / "ooo.mcap", {"/op": (OP, datas, list(range(1, 7)))})
    with pytest.warns(
        DroppedFramesWarning, match="1 message.* out of time order.*1 with a repeated"
    ):
        rec = read(path)
    seq = rec.people
    assert seq is not None and seq.n_frames == 5
    assert rec.counts["duplicate_stamps"] == 1 and rec.counts["out_of_order_stamps"] == 1
    np.testing.assert_allclose(seq.times, [0, 0.1, 0.2, 0.3, 0.4])
    pts, _ = _expected(stored)
    np.testing.assert_array_equal(seq.points, pts[[0, 2, 1, 3, 5]])


def test_zero_stamps_fall_back_to_log_time(tmp_path: Path) -> None:
    stored = make_people(4, [1])
    datas = serialize(openpose_msgs(stored, [0, 0, 0, 0]), OP)
    logs = [5 * 10**17 + i * 10**7 for i in range(4)]
    seq = read(write_mcap(tmp_path / "log.mcap", {"/op": (OP, datas, logs)})).people
    assert seq is not None and seq.provenance.time_source == "log" and seq.start_ns == logs[0]


def test_nonfinite_points_are_missing_and_counted(tmp_path: Path) -> None:
    stored = make_people(4, [1])
    stored[1, 0, 3, 0] = np.nan
    stored[2, 0, 120, 1] = np.inf  # a left-hand point
    datas = serialize(openpose_msgs(stored, [10**18 + i for i in range(4)]), OP)
    with pytest.warns(DroppedFramesWarning, match="2 point"):
        rec = read(write_mcap(tmp_path / "nan.mcap", {"/op": (OP, datas, [1, 2, 3, 4])}))
    seq = rec.people
    assert seq is not None and rec.counts["nonfinite_points"] == 2
    assert np.isnan(seq.points[1, 0, 3]).all() and seq.confidence[1, 0, 3] == 0
    assert np.isnan(seq.points[2, 0, 25 + 4]).all()
    assert np.isfinite(seq.points[np.isfinite(seq.points)]).all()


def test_several_keypoint_topics_need_a_choice(tmp_path: Path) -> None:
    stored = make_people(3, [1])
    datas = serialize(openpose_msgs(stored, [10**18, 10**18 + 1, 10**18 + 2]), OP)
    path = write_mcap(
        tmp_path / "two.mcap", {"/a": (OP, datas, [1, 2, 3]), "/b": (OP, datas, [1, 2, 3])}
    )
    with pytest.raises(IngestError, match=r"several keypoint streams: /a .*, /b"):
        read(path)
    assert read(path, topic="/b").people is not None
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read(path, topic="/a")
