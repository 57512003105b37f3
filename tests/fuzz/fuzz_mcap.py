"""Structural mutations of MCAP files: parse a seed into records, edit one field, write it back.

A seed file is parsed into a :class:`Mcap` model (the header, the data section's records and
chunks with their inner records); the summary section (Schema, Channel, Statistics and
ChunkIndex records, summary offsets, the footer) and each chunk's MessageIndex records are
*recomputed* by :func:`write`, so that a mutation changes one thing and the rest of the file stays
consistent (a still-plausible file): a record length, an opcode, a chunk's sizes, compression,
CRC or times, empty or junk records in a chunk, message counts, channel ids, schema and channel
fields, the statistics, the chunk indexes, the footer, the JSON keypoint messages (through
:mod:`fuzz_json`), or the file cut at a record boundary. Record layouts follow the MCAP
specification (https://mcap.dev/spec): opcode u8, length u64, body; strings u32-prefixed.
"""

from __future__ import annotations

import copy
import random
import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import fuzz_json
from fuzz_codecs import compress, decompress
from fuzz_mutate import mutated_copy

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_CHUNK_INDEX, OP_STATISTICS = 0x06, 0x07, 0x08, 0x0B
OP_SUMMARY_OFFSET, OP_DATA_END = 0x0E, 0x0F
_LENGTHS = (0, 1, 8, 2**31, 2**32, 2**63 - 1, 2**64 - 1)
_TIMES = (0, 1, 2**32, 2**63 - 1, 2**63, 2**64 - 1)
_GROW = 4 << 20  # bytes a mutation may add to a file (repeated records), at most


@dataclass
class Record:
    """One record; ``length``: the length field written instead of the body's length."""

    op: int
    body: bytes
    length: int | None = None


@dataclass
class Chunk:
    """A chunk and its inner records; the ``*_field`` values are written instead of the true
    ones when set (``packed``: the compressed bytes written instead of the compressed records)."""

    start: int
    end: int
    compression: str
    records: list[Record]
    usize_field: int | None = None
    csize_field: int | None = None
    crc_field: int | None = None
    compression_field: str | None = None
    packed: bytes | None = None
    tail: bytes = b""  # bytes after the last inner record (junk, a partial record)


@dataclass
class Mcap:
    """A parsed MCAP file. ``overrides`` replace fields of recomputed records:
    ``("stats", name)``, ``("chunk_index", ordinal, name)``, ``("footer", name)``."""

    header: Record
    data: list[Record | Chunk]
    summary: bool = True
    message_indexes: bool = True
    data_end: bool = True
    magic_end: bool = True
    overrides: dict[tuple[object, ...], int] = field(default_factory=dict)
    cut: float | None = None  # keep this fraction of the written file (at a record boundary)


def s(text: str | bytes) -> bytes:
    raw = text.encode() if isinstance(text, str) else text
    return struct.pack("<I", len(raw)) + raw


def rec(r: Record) -> bytes:
    if r.op < 0:  # raw bytes (many empty records at once)
        return r.body
    return struct.pack("<BQ", r.op, len(r.body) if r.length is None else r.length) + r.body


def _records(buf: bytes, pos: int, end: int) -> tuple[list[Record], int]:
    out = []
    while pos + 9 <= end:
        op, n = struct.unpack_from("<BQ", buf, pos)
        if pos + 9 + n > end:
            break
        out.append(Record(op, bytes(buf[pos + 9 : pos + 9 + n])))
        pos += 9 + n
    return out, pos


def parse(buf: bytes) -> Mcap:
    """The model of a well-formed MCAP file (summary and message indexes dropped)."""
    if not buf.startswith(MAGIC):
        raise ValueError("not an MCAP file")
    recs, _ = _records(buf, len(MAGIC), len(buf) - len(MAGIC))
    header = recs[0]
    data: list[Record | Chunk] = []
    for r in recs[1:]:
        if r.op == OP_DATA_END:
            break
        if r.op == OP_CHUNK:
            start, end, usize, _crc = struct.unpack_from("<QQQI", r.body)
            (n,) = struct.unpack_from("<I", r.body, 28)
            name = r.body[32 : 32 + n].decode()
            (clen,) = struct.unpack_from("<Q", r.body, 32 + n)
            packed = r.body[40 + n : 40 + n + clen]
            inner = decompress(name, packed, usize)
            records, _ = _records(inner, 0, len(inner))
            data.append(Chunk(start, end, name, records))
        elif r.op != OP_MESSAGE_INDEX:
            data.append(r)
    return Mcap(header, data)


def message_fields(body: bytes) -> tuple[int, int, int, int, bytes]:
    """channel id, sequence, log time, publish time, data of a Message record body."""
    cid, seq, log, pub = struct.unpack_from("<HIQQ", body)
    return cid, seq, log, pub, body[22:]


def message_body(cid: int, seq: int, log: int, pub: int, data: bytes) -> bytes:
    return struct.pack("<HIQQ", cid, seq, log, pub) + data


def _prefixed(body: bytes, pos: int, k: int) -> tuple[list[bytes], int]:
    """``k`` length-prefixed (u32) byte strings of ``body`` from ``pos``, and where they end."""
    parts = []
    for _ in range(k):
        (n,) = struct.unpack_from("<I", body, pos)
        parts.append(body[pos + 4 : pos + 4 + n])
        pos += 4 + n
    return parts, pos


def schema_fields(body: bytes) -> tuple[int, bytes, bytes, bytes]:
    """id, name, encoding, data of a Schema record body."""
    (sid,) = struct.unpack_from("<H", body)
    (name, enc, data), _ = _prefixed(body, 2, 3)
    return sid, name, enc, data


def channel_fields(body: bytes) -> tuple[int, int, bytes, bytes, bytes]:
    """id, schema id, topic, message encoding, metadata (the map's bytes, length-prefixed)."""
    cid, sid = struct.unpack_from("<HH", body)
    (topic, enc), pos = _prefixed(body, 4, 2)
    return cid, sid, topic, enc, body[pos:]


def channel_body(cid: int, sid: int, topic: bytes, enc: bytes, meta: bytes) -> bytes:
    """A Channel record body of the fields :func:`channel_fields` reads."""
    return struct.pack("<HH", cid, sid) + s(topic) + s(enc) + meta


# -- writing ------------------------------------------------------------------------------------
def write(m: Mcap) -> bytes:
    """The file of ``m``: chunks compressed, message indexes and summary recomputed, then the
    overrides applied and the file cut where ``m.cut`` says."""
    ov = m.overrides
    out = bytearray(MAGIC)
    out += rec(m.header)
    bounds = [len(out)]
    schemas: dict[int, bytes] = {}
    channels: dict[int, bytes] = {}
    counts: dict[int, int] = {}
    times: list[int] = []
    indexes: list[bytes] = []

    def note(r: Record) -> None:
        if r.op == OP_SCHEMA and len(r.body) >= 2:
            schemas.setdefault(struct.unpack_from("<H", r.body)[0], r.body)
        elif r.op == OP_CHANNEL and len(r.body) >= 4:
            channels.setdefault(struct.unpack_from("<H", r.body)[0], r.body)
        elif r.op == OP_MESSAGE and len(r.body) >= 22:
            cid, _, log, _, _ = message_fields(r.body)
            counts[cid] = counts.get(cid, 0) + 1
            times.append(log)

    for ordinal, item in enumerate(m.data):
        if isinstance(item, Record):
            note(item)
            out += rec(item)
            bounds.append(len(out))
            continue
        inner = bytearray()
        per_channel: dict[int, list[tuple[int, int]]] = {}
        for r in item.records:
            note(r)
            if r.op == OP_MESSAGE and len(r.body) >= 22:
                cid, _, log, _, _ = message_fields(r.body)
                per_channel.setdefault(cid, []).append((log, len(inner)))
            inner += rec(r)
        inner += item.tail
        packed = compress(item.compression, bytes(inner)) if item.packed is None else item.packed
        crc = 0 if item.crc_field is None else item.crc_field
        usize = len(inner) if item.usize_field is None else item.usize_field
        csize = len(packed) if item.csize_field is None else item.csize_field
        name = item.compression if item.compression_field is None else item.compression_field
        body = struct.pack("<QQQI", item.start, item.end, usize, crc) + s(name)
        body += struct.pack("<Q", csize) + packed
        chunk_at = len(out)
        out += rec(Record(OP_CHUNK, body))
        chunk_len = len(out) - chunk_at
        bounds.append(len(out))
        offsets = b""
        mi_start = len(out)
        if m.message_indexes:
            for cid, entries in per_channel.items():
                offsets += struct.pack("<HQ", cid, len(out))
                pairs = b"".join(struct.pack("<QQ", t, o) for t, o in entries)
                out += rec(Record(OP_MESSAGE_INDEX, struct.pack("<HI", cid, len(pairs)) + pairs))
                bounds.append(len(out))
        mi_len = len(out) - mi_start

        def ci(name: str, value: int, _o: int = ordinal) -> int:
            return ov.get(("chunk_index", _o, name), value) % 2**64

        idx = struct.pack(
            "<QQQQ",
            ci("start", item.start),
            ci("end", item.end),
            ci("offset", chunk_at),
            ci("length", chunk_len),
        )
        idx += s(offsets) + struct.pack("<Q", ci("mi_length", mi_len)) + s(name)
        idx += struct.pack("<QQ", ci("csize", len(packed)), ci("usize", len(inner)))
        indexes.append(idx)
    if m.data_end:
        out += rec(Record(OP_DATA_END, struct.pack("<I", 0)))
        bounds.append(len(out))
    summary_start = offset_start = 0
    if m.summary:
        summary_start = len(out)
        groups: list[tuple[int, int, int]] = []
        for op, bodies in (
            (OP_SCHEMA, list(schemas.values())),
            (OP_CHANNEL, list(channels.values())),
            (OP_STATISTICS, [_statistics(ov, counts, times, len(schemas), len(channels), m)]),
            (OP_CHUNK_INDEX, indexes),
        ):
            if not bodies:
                continue
            at = len(out)
            for b in bodies:
                out += rec(Record(op, b))
            groups.append((op, at, len(out) - at))
        offset_start = len(out)
        for op, at, n in groups:
            out += rec(Record(OP_SUMMARY_OFFSET, struct.pack("<BQQ", op, at, n)))
        bounds.append(len(out))
    footer = struct.pack(
        "<QQI",
        ov.get(("footer", "summary_start"), summary_start) % 2**64,
        ov.get(("footer", "offset_start"), offset_start) % 2**64,
        ov.get(("footer", "crc"), 0) % 2**32,
    )
    out += rec(Record(OP_FOOTER, footer))
    if m.magic_end:
        out += MAGIC
    bounds.append(len(out))
    if m.cut is not None:
        keep = bounds[min(len(bounds) - 1, int(m.cut * len(bounds)))]
        return bytes(out[: max(len(MAGIC), keep)])
    return bytes(out)


def _statistics(
    ov: dict[tuple[object, ...], int],
    counts: dict[int, int],
    times: list[int],
    n_schemas: int,
    n_channels: int,
    m: Mcap,
) -> bytes:
    def st(name: str, value: int) -> int:
        return ov.get(("stats", name), value)

    n_chunks = sum(isinstance(x, Chunk) for x in m.data)
    body = struct.pack(
        "<QHIIIIQQ",
        st("message_count", sum(counts.values())) % 2**64,
        st("schema_count", n_schemas) % 2**16,
        st("channel_count", n_channels) % 2**32,
        0,
        0,
        st("chunk_count", n_chunks) % 2**32,
        st("start", min(times, default=0)) % 2**64,
        st("end", max(times, default=0)) % 2**64,
    )
    pairs = b"".join(struct.pack("<HQ", c, st(f"count_{c}", n) % 2**64) for c, n in counts.items())
    if ("stats", "extra_channel") in ov:
        pairs += struct.pack("<HQ", 999, ov[("stats", "extra_channel")] % 2**64)
    return body + s(pairs)


# -- mutators -----------------------------------------------------------------------------------
def _all_records(m: Mcap) -> list[Record]:
    out = [m.header]
    for item in m.data:
        out.extend(item.records if isinstance(item, Chunk) else [item])
    return [r for r in out if r.op >= 0]


def _chunks(m: Mcap) -> list[Chunk]:
    return [x for x in m.data if isinstance(x, Chunk)]


def _of(m: Mcap, op: int) -> list[Record]:
    return [r for r in _all_records(m) if r.op == op]


def _pick(found: list[Record], rng: random.Random) -> Record | None:
    """One of ``found`` at random (None, drawing nothing, when there is none)."""
    return rng.choice(found) if found else None


def _messages(m: Mcap) -> list[Record]:
    return [r for r in _of(m, OP_MESSAGE) if len(r.body) >= 22]


def mut_record_length(m: Mcap, rng: random.Random) -> None:
    r = rng.choice(_all_records(m))
    n = len(r.body)
    r.length = rng.choice((n - 1, n + 1, n + 9, 2 * n, n + 2**32, *_LENGTHS)) % 2**64


def mut_opcode(m: Mcap, rng: random.Random) -> None:
    r = rng.choice(_all_records(m)[1:] or [m.header])
    r.op = rng.choice((0x00, 0x10, 0x7F, 0x80, 0xFF, *range(1, 0x10)))


def mut_chunk_sizes(m: Mcap, rng: random.Random) -> None:
    c = rng.choice(_chunks(m) or [None])
    if c is None:
        return
    n = len(b"".join(rec(r) for r in c.records))
    what = rng.choice(("usize", "csize"))
    value = rng.choice((0, n - 1, n + 1, 2 * n, 256 << 20, (256 << 20) + 1, 2**40, *_LENGTHS))
    setattr(c, f"{what}_field", max(0, value) % 2**64)


def mut_chunk_compression(m: Mcap, rng: random.Random) -> None:
    c = rng.choice(_chunks(m) or [None])
    if c is None:
        return
    if rng.random() < 0.5:  # really recompressed with another codec (a valid file)
        c.compression = rng.choice(("", "zstd", "lz4"))
    else:  # the field names another codec than the bytes use
        c.compression_field = rng.choice(("", "zstd", "lz4", "gzip", "ZSTD", "none", "x" * 300))


def mut_chunk_crc(m: Mcap, rng: random.Random) -> None:
    c = rng.choice(_chunks(m) or [None])
    if c is not None:
        c.crc_field = rng.choice((1, 0xFFFFFFFF, 0xDEADBEEF))


def mut_chunk_times(m: Mcap, rng: random.Random) -> None:
    c = rng.choice(_chunks(m) or [None])
    if c is not None:
        if rng.random() < 0.5:
            c.start, c.end = c.end, c.start
        else:
            c.start, c.end = rng.choice(_TIMES), rng.choice(_TIMES)


def mut_chunk_empty_records(m: Mcap, rng: random.Random) -> None:
    """Records of opcode 0 and length 0 (9 zero bytes each), or junk after the last record."""
    c = rng.choice(_chunks(m) or [None])
    if c is None:
        return
    if rng.random() < 0.3:
        c.tail = rng.choice((b"\x00", b"\x05" + b"\xff" * 8, b"\x05\x10", bytes(8)))
        return
    k = rng.choice((1, 100, 1023, 1024, 1025, 5000, 100_000, 1 << 20, (1 << 20) + 1))
    op = rng.choice((0x00, 0x00, 0x10, 0x80))
    at = rng.randrange(len(c.records) + 1)
    c.records.insert(at, Record(-1, struct.pack("<BQ", op, 0) * k))


def mut_chunk_layout(m: Mcap, rng: random.Random) -> None:
    """Chunks split, merged, emptied or unchunked (records moved into the data section)."""
    chunks = _chunks(m)
    how = rng.choice(("split", "merge", "unchunk", "empty", "schema_out"))
    if not chunks:
        return
    if how == "merge":
        allrecs = [r for c in chunks for r in c.records]
        first = m.data.index(chunks[0])
        m.data = [x for x in m.data if not isinstance(x, Chunk)]
        m.data.insert(first, Chunk(chunks[0].start, chunks[-1].end, "zstd", allrecs))
        return
    c = rng.choice(chunks)
    at = m.data.index(c)
    if how == "split" and len(c.records) > 1:
        k = rng.randrange(1, len(c.records))
        m.data[at : at + 1] = [
            Chunk(c.start, c.end, c.compression, c.records[:k]),
            Chunk(c.start, c.end, c.compression, c.records[k:]),
        ]
    elif how == "unchunk":
        m.data[at : at + 1] = list(c.records)
    elif how == "empty":
        c.records = []
    elif how == "schema_out":
        moved = [r for r in c.records if r.op in (OP_SCHEMA, OP_CHANNEL)]
        c.records = [r for r in c.records if r.op not in (OP_SCHEMA, OP_CHANNEL)]
        m.data[at:at] = moved


def mut_message_count(m: Mcap, rng: random.Random) -> None:
    """Messages duplicated (up to thousands), deleted, reordered; or the Statistics wrong."""
    msgs = _messages(m)
    how = rng.choice(("dup", "delete", "reverse", "stats", "stats_channel"))
    if how == "stats" or not msgs:
        total = len(msgs)
        m.overrides[("stats", "message_count")] = rng.choice(
            (0, total - 1, total + 1, 2**32, 2**40, 2**63, 2**64 - 1)
        )
        return
    if how == "stats_channel":
        cid = message_fields(msgs[0].body)[0]
        key = rng.choice((f"count_{cid}", "extra_channel"))
        m.overrides[("stats", key)] = rng.choice((0, 1, 2**40, 2**64 - 1))
        return
    lists: list[list[Any]] = [m.data, *(c.records for c in _chunks(m))]
    for item in lists:
        idx = [i for i, r in enumerate(item) if isinstance(r, Record) and r.op == OP_MESSAGE]
        if not idx:
            continue
        if how == "dup":
            i = rng.choice(idx)
            size = len(item[i].body) + 9
            k = min(rng.choice((1, 10, 100, 1000, 5000)), max(1, _GROW // size))
            item[i:i] = [copy.copy(item[i]) for _ in range(k)]
            return
        if how == "delete":
            for i in sorted(rng.sample(idx, rng.randint(1, len(idx))), reverse=True):
                del item[i]
            return
        vals = [item[i] for i in idx]
        for i, v in zip(idx, reversed(vals), strict=True):
            item[i] = v


def mut_channel_id(m: Mcap, rng: random.Random) -> None:
    """A message on another or an unknown channel; a channel id reused; a schema id unknown."""
    msgs, chans = _messages(m), _of(m, OP_CHANNEL)
    how = rng.choice(("message", "message", "duplicate", "schema"))
    if how == "message" and msgs:
        r = rng.choice(msgs)
        cid, seq, log, pub, data = message_fields(r.body)
        ids = [struct.unpack_from("<H", c.body)[0] for c in chans if len(c.body) >= 2]
        r.body = message_body(rng.choice((0, 999, 65535, *ids)), seq, log, pub, data)
    elif chans:
        c = rng.choice(chans)
        cid, sid, topic, enc, meta = channel_fields(c.body)
        if how == "duplicate" and len(chans) > 1:
            other = rng.choice([x for x in chans if x is not c])
            cid = struct.unpack_from("<H", other.body)[0]
        else:
            sid = rng.choice((0, 7, 65535))
        c.body = channel_body(cid, sid, topic, enc, meta)


def mut_channel_fields(m: Mcap, rng: random.Random) -> None:
    """A channel's encoding or topic changed, or a string length prefix wrong."""
    chans = _of(m, OP_CHANNEL)
    c = _pick(chans, rng)
    if c is None:
        return
    cid, sid, topic, enc, meta = channel_fields(c.body)
    how = rng.choice(("encoding", "topic", "prefix", "metadata"))
    if how == "encoding":
        enc = rng.choice((b"json", b"cdr", b"ros1", b"protobuf", b"", b"JSON"))
    elif how == "topic":
        others = [channel_fields(x.body)[2] for x in chans if x is not c]
        topic = rng.choice((b"", b"/", b"\xff\xfe", b"/a" * 5000, *others))
    elif how == "metadata":
        meta = rng.choice((struct.pack("<I", 2**31), struct.pack("<I", 3) + b"abc", b""))
    if how == "prefix":
        bad = rng.choice((0, len(topic) + 1, 2**31, 2**32 - 1))
        c.body = struct.pack("<HHI", cid, sid, bad) + topic + s(enc) + meta
    else:
        c.body = channel_body(cid, sid, topic, enc, meta)


def mut_schema_fields(m: Mcap, rng: random.Random) -> None:
    """A schema's name, encoding or definition changed (cut short, emptied, garbage)."""
    r = _pick(_of(m, OP_SCHEMA), rng)
    if r is None:
        return
    sid, name, enc, data = schema_fields(r.body)
    how = rng.choice(("name", "encoding", "data", "data", "id"))
    if how == "name":
        name = rng.choice(
            (b"", b"gesturedata/Keypoints", b"openpose_ros_msgs/msg/OpenPoseHumanList", b"x/y")
        )
    elif how == "encoding":
        enc = rng.choice((b"", b"ros2msg", b"jsonschema", b"ros2idl", b"protobuf"))
    elif how == "id":
        sid = rng.choice((0, 2, 65535))
    else:
        lines = data.split(b"\n")
        pick = rng.choice(("cut", "drop_line", "dup_line", "garbage", "type"))
        if pick == "cut":
            data = data[: rng.randrange(len(data) + 1)]
        elif pick == "drop_line" and lines:
            del lines[rng.randrange(len(lines))]
            data = b"\n".join(lines)
        elif pick == "dup_line" and lines:
            i = rng.randrange(len(lines))
            lines.insert(i, lines[i])
            data = b"\n".join(lines)
        elif pick == "type":
            data = data.replace(b"float32", rng.choice((b"float128", b"Foo", b"float32[]")), 1)
        else:
            data = rng.choice((b"{", b"\x00" * 64, b"=" * 80 + b"\nMSG: \n", b"[]"))
    r.body = struct.pack("<H", sid) + s(name) + s(enc) + s(data)


def mut_message_time(m: Mcap, rng: random.Random) -> None:
    msgs = _messages(m)
    if msgs:
        r = rng.choice(msgs)
        cid, seq, _log, pub, data = message_fields(r.body)
        t = rng.choice(_TIMES)
        r.body = message_body(cid, seq, t, t if rng.random() < 0.5 else pub, data)


def mut_message_data(m: Mcap, rng: random.Random) -> None:
    """A message's payload cut, emptied, doubled, or (JSON channels) changed in shape."""
    msgs = _messages(m)
    if not msgs:
        return
    json_ids = {
        channel_fields(c.body)[0]
        for c in _of(m, OP_CHANNEL)
        if len(c.body) >= 4 and b"json" in c.body
    }
    r = rng.choice(msgs)
    cid, seq, log, pub, data = message_fields(r.body)
    if cid in json_ids and rng.random() < 0.8:
        data = fuzz_json.mutate_keypoints(data, rng)
    else:
        how = rng.choice(("cut", "empty", "double", "zero"))
        data = (
            data[: rng.randrange(len(data) + 1)]
            if how == "cut"
            else b""
            if how == "empty"
            else data + data
            if how == "double"
            else bytes(len(data))
        )
    r.body = message_body(cid, seq, log, pub, data)


def mut_summary(m: Mcap, rng: random.Random) -> None:
    """No summary, no message indexes, a chunk index or the footer pointing elsewhere."""
    how = rng.choice(("none", "no_mi", "chunk_index", "chunk_index", "footer", "ends"))
    if how == "none":
        m.summary = False
    elif how == "no_mi":
        m.message_indexes = False
    elif how == "chunk_index" and _chunks(m):
        k = rng.randrange(len(_chunks(m)))
        name = rng.choice(("offset", "length", "mi_length", "csize", "usize", "start", "end"))
        m.overrides[("chunk_index", k, name)] = rng.choice((0, 1, 8, 4096, 2**31, *_LENGTHS))
    elif how == "footer":
        name = rng.choice(("summary_start", "offset_start", "crc"))
        m.overrides[("footer", name)] = rng.choice((1, 8, 100, 2**32, 2**63, 2**64 - 1))
    else:
        if rng.random() < 0.5:
            m.data_end = False
        else:
            m.magic_end = False


def mut_cut(m: Mcap, rng: random.Random) -> None:
    """The file cut at a record boundary (a recording that stopped)."""
    m.cut = rng.random()


MUTATORS: dict[str, Callable[[Mcap, random.Random], None]] = {
    "record_length": mut_record_length,
    "opcode": mut_opcode,
    "chunk_sizes": mut_chunk_sizes,
    "chunk_compression": mut_chunk_compression,
    "chunk_crc": mut_chunk_crc,
    "chunk_times": mut_chunk_times,
    "chunk_empty_records": mut_chunk_empty_records,
    "chunk_layout": mut_chunk_layout,
    "message_count": mut_message_count,
    "channel_id": mut_channel_id,
    "channel_fields": mut_channel_fields,
    "schema_fields": mut_schema_fields,
    "message_time": mut_message_time,
    "message_data": mut_message_data,
    "summary": mut_summary,
    "cut": mut_cut,
}
"""Name -> mutator; each edits a copy of the model in place."""

_WEIGHTS = {"message_data": 4, "chunk_sizes": 2, "record_length": 2, "message_count": 2}


def mutate(model: Mcap, rng: random.Random) -> tuple[bytes, list[str]]:
    """One to three mutators applied to a copy of ``model``; the file and the mutators' names."""
    m, picked = mutated_copy(model, MUTATORS, _WEIGHTS, rng)
    return write(m), picked
