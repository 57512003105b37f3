"""Builders of small recordings for the ingest tests, written with the real writers.

``openpose_msgs`` makes rosbags message objects; ``write_*`` put them into MCAP (mcap's Writer
and mcap_ros2's Writer), ROS 1 bags and rosbag2 folders (rosbags' writers). ``raw_mcap`` builds an
MCAP file byte by byte (our own minimal record writer) so the reader is not only tested against
the library that it shares code with.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gesturedata.errors import DroppedFramesWarning, IngestError
from gesturedata.ingest import KEYPOINTS_JSONSCHEMA, KEYPOINTS_SCHEMA, read
from gesturedata.ingest.msgdefs import OPENPOSE_HUMAN_LIST, typestore
from gesturedata.types import Recording

OP = OPENPOSE_HUMAN_LIST


def make_people(n: int, people: list[int], seed: int = 0) -> np.ndarray:
    """(n, P, 67+70, 3) float64: body, face, right, left blocks as stored in the message."""
    rng = np.random.default_rng(seed)
    p = max(people)
    vals = np.full((n, p, 137, 3), np.nan)
    for i in range(n):
        k = people[i % len(people)]
        v = rng.uniform(1.0, 640.0, (k, 137, 3))
        v[..., 2] = rng.uniform(0.05, 1.0, (k, 137))
        miss = rng.random((k, 137)) < 0.1
        v[miss] = 0.0
        vals[i, :k] = v
    return vals


def to_layout(stored: np.ndarray) -> np.ndarray:
    """Stored order (body, face, right, left) -> BODY_25+HANDS (body, left, right), no face."""
    return np.concatenate(
        [stored[..., :25, :], stored[..., 116:137, :], stored[..., 95:116, :]], axis=-2
    )


def openpose_msgs(
    stored: np.ndarray, stamps_ns: list[int], ros: int = 2, frame_ids: list[str] | None = None
) -> list[Any]:
    store = typestore(ros)
    T = store.types
    hdr = T["std_msgs/msg/Header"]
    tm = T["builtin_interfaces/msg/Time"]
    human_t = T["openpose_ros_msgs/msg/OpenPoseHuman"]
    pt = T["openpose_ros_msgs/msg/PointWithProb"]
    bb = T["openpose_ros_msgs/msg/BoundingBox"]
    out = []
    for i, stamp in enumerate(stamps_ns):
        fid = frame_ids[i % len(frame_ids)] if frame_ids else "camera_color_optical_frame"
        humans = []
        for j in range(stored.shape[1]):
            v = stored[i, j]
            if np.isnan(v).all():
                continue
            pts = [pt(x=float(a), y=float(b), prob=float(c)) for a, b, c in v]
            humans.append(
                human_t(
                    num_body_key_points_with_non_zero_prob=25,
                    num_face_key_points_with_non_zero_prob=70,
                    num_right_hand_key_points_with_non_zero_prob=21,
                    num_left_hand_key_points_with_non_zero_prob=21,
                    body_bounding_box=bb(x=1.0, y=2.0, width=3.0, height=4.0),
                    face_bounding_box=bb(x=5.0, y=6.0, width=7.0, height=8.0),
                    body_key_points_with_prob=pts[:25],
                    face_key_points_with_prob=pts[25:95],
                    right_hand_key_points_with_prob=pts[95:116],
                    left_hand_key_points_with_prob=pts[116:137],
                )
            )
        sec, nsec = divmod(stamp, 1_000_000_000)
        kw: dict[str, Any] = {"stamp": tm(sec=sec, nanosec=nsec), "frame_id": fid}
        if ros == 1:
            kw["seq"] = i
        h = hdr(**kw)
        out.append(T[OP](header=h, image_header=h, num_humans=len(humans), human_list=humans))
    return out


def serialize(msgs: list[Any], typename: str, ros: int = 2) -> list[bytes]:
    store = typestore(ros)
    if ros == 1:
        return [bytes(store.serialize_ros1(m, typename)) for m in msgs]
    return [bytes(store.serialize_cdr(m, typename)) for m in msgs]


def msgdef(typename: str) -> str:
    return typestore(2).generate_msgdef(typename, ros_version=2)[0]


def keypoint_channels(writer: Any, json_topic: str, cdr_topic: str) -> tuple[int, int]:
    """Register on a started mcap ``writer`` a channel of gesturedata keypoints JSON on
    ``json_topic`` and one of CDR OpenPose messages on ``cdr_topic``; their channel ids."""
    js = writer.register_schema(
        KEYPOINTS_SCHEMA, "jsonschema", json.dumps(KEYPOINTS_JSONSCHEMA).encode()
    )
    jc = writer.register_channel(json_topic, "json", js)
    cs = writer.register_schema(OP, "ros2msg", msgdef(OP).encode())
    return jc, writer.register_channel(cdr_topic, "cdr", cs)


def write_mcap(
    path: Path,
    topics: dict[str, tuple[str, list[bytes], list[int]]],
    compression: str = "zstd",
    chunk_size: int = 1 << 20,
) -> Path:
    """mcap Writer: {topic: (type, cdr payloads, log times)}."""
    from mcap.writer import CompressionType, Writer

    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "": CompressionType.NONE}
    with path.open("wb") as fh:
        w = Writer(fh, compression=comp[compression], chunk_size=chunk_size)
        w.start(profile="ros2", library="gesturedata-tests")
        for topic, (typ, datas, logs) in topics.items():
            sid = w.register_schema(typ, "ros2msg", msgdef(typ).encode())
            cid = w.register_channel(topic, "cdr", sid)
            for d, t in zip(datas, logs, strict=True):
                w.add_message(cid, log_time=t, data=d, publish_time=t)
        w.finish()
    return path


def write_bag1(path: Path, topics: dict[str, tuple[str, list[bytes], list[int]]]) -> Path:
    from rosbags.rosbag1 import Writer

    with Writer(path) as w:
        for topic, (typ, datas, logs) in topics.items():
            conn = w.add_connection(topic, typ, typestore=typestore(1))
            for d, t in zip(datas, logs, strict=True):
                w.write(conn, t, d)
    return path


def write_bag2(
    path: Path, topics: dict[str, tuple[str, list[bytes], list[int]]], storage: str
) -> Path:
    from rosbags.rosbag2 import StoragePlugin, Writer

    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as w:
        for topic, (typ, datas, logs) in topics.items():
            conn = w.add_connection(topic, typ, typestore=typestore(2))
            for d, t in zip(datas, logs, strict=True):
                w.write(conn, t, d)
    return path


# --- hand-written MCAP bytes (MCAP spec: magic, records = opcode u8 + length u64 + body) -------
def _rec(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


def _s(text: str) -> bytes:
    b = text.encode()
    return struct.pack("<I", len(b)) + b


def raw_mcap(
    topic: str, typ: str, encoding: str, schema_enc: str, datas: list[bytes], logs: list[int]
) -> bytes:
    """A minimal unchunked MCAP: Header, Schema, Channel, Messages, DataEnd, Footer (no summary)."""
    magic = b"\x89MCAP0\r\n"
    out = [magic, _rec(0x01, _s("ros2") + _s("handwritten"))]
    schema = msgdef(typ).encode() if schema_enc == "ros2msg" else b"{}"
    out.append(
        _rec(
            0x03,
            struct.pack("<H", 1)
            + _s(typ)
            + _s(schema_enc)
            + struct.pack("<I", len(schema))
            + schema,
        )
    )
    out.append(
        _rec(0x04, struct.pack("<HH", 1, 1) + _s(topic) + _s(encoding) + struct.pack("<I", 0))
    )
    for i, (d, t) in enumerate(zip(datas, logs, strict=True)):
        out.append(_rec(0x05, struct.pack("<HIQQ", 1, i, t, t) + d))
    out.append(_rec(0x0F, struct.pack("<I", 0)))
    out.append(_rec(0x02, struct.pack("<QQI", 0, 0, 0)))
    out.append(magic)
    return b"".join(out)


def read_damaged(bad: Path, blob: bytes, refusal: str) -> Recording:
    """Write ``blob`` to ``bad``; check that a plain read refuses it (an ``IngestError`` matching
    ``refusal``) and that ``salvage=True`` reads it with a ``DroppedFramesWarning`` of frames
    lost; the salvaged recording."""
    bad.write_bytes(blob)
    with pytest.raises(IngestError, match=refusal):
        read(bad)
    with pytest.warns(DroppedFramesWarning, match="lost"):
        return read(bad, salvage=True)
