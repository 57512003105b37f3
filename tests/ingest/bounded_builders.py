"""Writers of the hostile inputs of issue 33 whose cost was not bounded by their size.

Each is small on disk and written at test time (no large file in the repository):

- :func:`write_json_crowd`: an MCAP with one JSON keypoint message of ``people`` people (200,000
  make a 7.5 KB file of 113 MB of JSON), through the ``mcap`` library's Writer;
- :func:`write_zero_chunks`: an MCAP whose zstd chunks decompress to ``usize`` zero bytes
  (about 30 million empty records at the 256 MiB decompression limit) after one good chunk of
  keypoints, with a summary of chunk indexes, in hand-built MCAP records;
- :func:`write_many_connections`: a ROS 1 bag of ``n`` connections with one message each, in
  hand-built bag records (rosbags' Writer takes minutes for 200,000 connections).
"""

from __future__ import annotations

import json
import struct
import zlib
from pathlib import Path

from gesturedata.ingest import KEYPOINTS_JSONSCHEMA

T0 = 1_700_000_000_000_000_000
TOPIC = "/kp"


def json_person(k: int = 67, point: bytes = b"[1.5,2.5]", conf: bytes = b"0.5") -> bytes:
    """One person of ``k`` 2D points and confidences, as the JSON channel writes it."""
    pts = b",".join([point] * k)
    confs = b",".join([conf] * k)
    return b'{"points":[' + pts + b'],"confidence":[' + confs + b"]}"


def crowd_payload(
    people: int, k: int = 67, person: bytes | None = None, stamp_ns: int = T0
) -> bytes:
    """A ``gesturedata/Keypoints`` message (BODY_25+HANDS) of ``people`` identical people of
    ``k`` points (``person``: the JSON of one, default :func:`json_person`)."""
    head = json.dumps({"stamp_ns": stamp_ns, "layout": "BODY_25+HANDS", "space": "pixel"})
    one = json_person(k) if person is None else person
    return head[:-1].encode() + b', "people": [' + b",".join([one] * people) + b"]}"


def write_json_mcap(path: Path, payloads: list[bytes]) -> Path:
    """An MCAP (zstd chunks, summary) of JSON keypoint messages on :data:`TOPIC`."""
    from mcap.writer import CompressionType, Writer

    with path.open("wb") as fh:
        w = Writer(fh, compression=CompressionType.ZSTD, chunk_size=1 << 20)
        w.start(profile="", library="gesturedata-tests")
        sid = w.register_schema(
            "gesturedata/Keypoints", "jsonschema", json.dumps(KEYPOINTS_JSONSCHEMA).encode()
        )
        cid = w.register_channel(TOPIC, "json", sid)
        for i, data in enumerate(payloads):
            t = T0 + i * 33_333_333
            w.add_message(cid, log_time=t, data=data, publish_time=t)
        w.finish()
    return path


def write_json_crowd(path: Path, people: int) -> Path:
    """The segfault reproducer: a frame of one person, then one of ``people`` people (566 bytes
    each, points (0, 0) with confidence 0), then one of one person again."""
    crowd = crowd_payload(people, person=json_person(67, b"[0,0]", b"0"), stamp_ns=T0 + 1)
    return write_json_mcap(path, [crowd_payload(1), crowd, crowd_payload(1, stamp_ns=T0 + 2)])


# --- hand-built MCAP records (MCAP spec: opcode u8, length u64, body) ---------------------------
def _rec(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


def _s(text: str) -> bytes:
    raw = text.encode()
    return struct.pack("<I", len(raw)) + raw


def _schema() -> bytes:
    data = json.dumps(KEYPOINTS_JSONSCHEMA).encode()
    body = struct.pack("<H", 1) + _s("gesturedata/Keypoints") + _s("jsonschema")
    return _rec(0x03, body + struct.pack("<I", len(data)) + data)


def _channel() -> bytes:
    return _rec(0x04, struct.pack("<HH", 1, 1) + _s(TOPIC) + _s("json") + struct.pack("<I", 0))


def _zstd_zeros(usize: int) -> bytes:
    """zstd frame of ``usize`` zero bytes, compressed piece by piece (little memory)."""
    import zstandard

    comp = zstandard.ZstdCompressor(level=3).compressobj(size=usize)
    piece = bytes(1 << 20)
    out = []
    left = usize
    while left:
        n = min(left, len(piece))
        out.append(comp.compress(piece[:n]))
        left -= n
    out.append(comp.flush())
    return b"".join(out)


def _chunk(compressed: bytes, usize: int, crc: int) -> bytes:
    body = struct.pack("<QQQI", T0, T0 + 10**9, usize, crc) + _s("zstd")
    return _rec(0x06, body + struct.pack("<Q", len(compressed)) + compressed)


def write_zero_chunks(path: Path, chunks: int, usize: int, *, good: int = 3) -> Path:
    """An MCAP of one zstd chunk of ``good`` JSON keypoint messages, then ``chunks`` zstd
    chunks of ``usize`` zero bytes each (records of opcode 0 and length 0), then a summary of
    Schema, Channel and ChunkIndex records (no message indexes, no statistics)."""
    import zstandard

    msgs = b"".join(
        _rec(0x05, struct.pack("<HIQQ", 1, i, T0 + i, T0 + i) + crowd_payload(1, stamp_ns=T0 + i))
        for i in range(good)
    )
    inner = _schema() + _channel() + msgs
    good_packed = zstandard.ZstdCompressor().compress(inner)
    good_chunk = _chunk(good_packed, len(inner), zlib.crc32(inner))
    zeros = _zstd_zeros(usize)
    zero = _chunk(zeros, usize, 0)
    out = [b"\x89MCAP0\r\n", _rec(0x01, _s("") + _s("gesturedata-tests"))]
    pos = len(out[0]) + len(out[1])
    starts: list[tuple[int, int, int, int]] = []  # offset, length, sizes (records, compressed)
    for blob, size, packed in [(good_chunk, len(inner), good_packed)] + [
        (zero, usize, zeros)
    ] * chunks:
        starts.append((pos, len(blob), size, len(packed)))
        out.append(blob)
        pos += len(blob)
    out.append(_rec(0x0F, struct.pack("<I", 0)))
    pos += 9 + 4
    summary_start = pos
    summary = [_schema(), _channel()]
    for off, length, size, packed_size in starts:
        body = struct.pack("<QQQQ", T0, T0 + 10**9, off, length)
        body += struct.pack("<I", 0)  # no message index offsets
        body += struct.pack("<Q", 0) + _s("zstd") + struct.pack("<QQ", packed_size, size)
        summary.append(_rec(0x08, body))
    blob = b"".join(summary)
    out.append(blob)
    out.append(_rec(0x02, struct.pack("<QQI", summary_start, 0, 0)))
    out.append(b"\x89MCAP0\r\n")
    path.write_bytes(b"".join(out))
    return path


# --- hand-built ROS 1 bag records (header fields name=value, then data) --------------------------
def _bag_rec(fields: dict[str, bytes], data: bytes | None) -> bytes:
    head = _fields(fields)
    out = struct.pack("<I", len(head)) + head
    return out if data is None else out + struct.pack("<I", len(data)) + data


def _fields(items: dict[str, bytes]) -> bytes:
    return b"".join(
        struct.pack("<I", len(k) + 1 + len(v)) + k.encode() + b"=" + v for k, v in items.items()
    )


_STRING_DEF = _fields(
    {
        "type": b"std_msgs/String",
        "md5sum": b"992ce8a1687cec8c8bd883ec73ca41d1",
        "message_definition": b"string data\n",
    }
)


def _conn(cid: int, topic: str) -> bytes:
    """A connection record of a std_msgs/String topic (the topic repeated in its data)."""
    name = topic.encode()
    data = struct.pack("<I", 6 + len(name)) + b"topic=" + name + _STRING_DEF
    head = (
        b"\x04\x00\x00\x00op=\x07\x09\x00\x00\x00conn="
        + struct.pack("<I", cid)
        + struct.pack("<I", 6 + len(name))
        + b"topic="
        + name
    )
    return struct.pack("<I", len(head)) + head + struct.pack("<I", len(data)) + data


def write_many_connections(path: Path, n: int, *, messages: bool = True) -> Path:
    """A ROS 1 bag (format 2.0, one uncompressed chunk) of ``n`` std_msgs/String connections
    ``/t<i>``, indexed as rosbag writes it. ``messages``: one message on each (in the chunk);
    else one on ``/t0`` only and the others declared in the index alone (200,000 take 19 MB)."""
    conns = [_conn(i, f"/t{i}") for i in range(n)]
    body = bytearray()
    index = []
    msg = struct.pack("<I", 2) + b"hi"
    for i in range(n if messages else 1):
        body += conns[i]
        index.append((i, len(body)))
        fields = {"op": b"\x02", "conn": struct.pack("<I", i), "time": struct.pack("<II", 1, 0)}
        body += _bag_rec(fields, msg)
    start = 13 + 4096
    chunk = _bag_rec(
        {"op": b"\x05", "compression": b"none", "size": struct.pack("<I", len(body))}, bytes(body)
    )
    index_data = []
    for i, off in index:
        fields = {
            "op": b"\x04",
            "ver": struct.pack("<I", 1),
            "conn": struct.pack("<I", i),
            "count": struct.pack("<I", 1),
        }
        index_data.append(_bag_rec(fields, struct.pack("<III", 1, 0, off)))
    chunk += b"".join(index_data)
    info = _bag_rec(
        {
            "op": b"\x06",
            "ver": struct.pack("<I", 1),
            "chunk_pos": struct.pack("<Q", start),
            "start_time": struct.pack("<II", 1, 0),
            "end_time": struct.pack("<II", 1, 0),
            "count": struct.pack("<I", len(index)),
        },
        b"".join(struct.pack("<II", i, 1) for i, _ in index),
    )
    fields = {
        "op": b"\x03",
        "conn_count": struct.pack("<I", n),
        "chunk_count": struct.pack("<I", 1),
        "index_pos": struct.pack("<Q", start + len(chunk)),
    }
    head = _bag_rec(fields, None)
    header = _bag_rec(fields, b" " * (4096 - len(head) - 4))  # padded to 4096 bytes
    path.write_bytes(b"#ROSBAG V2.0\n" + header + chunk + b"".join(conns) + info)
    return path


__all__ = [
    "crowd_payload",
    "json_person",
    "write_json_crowd",
    "write_json_mcap",
    "write_many_connections",
    "write_zero_chunks",
]
