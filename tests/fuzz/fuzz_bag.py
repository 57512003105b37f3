"""Structural mutations of ROS 1 bags (format 2.0): parse a seed, edit one thing, write it back.

A seed bag is parsed into a :class:`Bag` (its chunks with their connection and message records,
and the connection records after them); :func:`write` recomputes what depends on the layout
(the bag header's ``index_pos``, ``conn_count`` and ``chunk_count``, the index data after each
chunk, the chunk info records, chunk sizes), so a mutation changes one thing and the bag stays
plausible: connection counts (thousands of connections), header fields (dropped, repeated, of
the wrong width, without ``=``, an unknown op), connection fields (type, md5sum, message
definition), chunk info and index data fields, chunk sizes and compression, message times,
connection ids and payloads, record lengths, or the bag cut at a record boundary. Record
layout: ``<u32 header length><header><u32 data length><data>``, a header being fields of
``<u32 length>name=value`` (http://wiki.ros.org/Bags/Format/2.0).
"""

from __future__ import annotations

import copy
import random
import struct
from collections.abc import Callable
from dataclasses import dataclass, field

from fuzz_codecs import compress, decompress
from fuzz_mutate import mutated_copy

MAGIC = b"#ROSBAG V2.0\n"
OP_MSG, OP_HEADER, OP_INDEX, OP_CHUNK, OP_CHUNK_INFO, OP_CONN = 2, 3, 4, 5, 6, 7
_U32 = (0, 1, 2, 0x7FFFFFFF, 0xFFFFFFFF, 10_000, 10_001)

Fields = list[tuple[bytes, bytes]]


@dataclass
class BagRecord:
    """A record; ``head_len`` / ``data_len``: the length fields written instead of the true."""

    fields: Fields
    data: bytes
    head_len: int | None = None
    data_len: int | None = None

    def get(self, name: bytes) -> bytes | None:
        return next((v for k, v in self.fields if k == name), None)

    def put(self, name: bytes, value: bytes) -> None:
        self.fields = [(k, value if k == name else v) for k, v in self.fields]

    @property
    def op(self) -> int:
        v = self.get(b"op")
        return v[0] if v else -1


@dataclass
class BagChunk:
    """A chunk: its inner records, the codec, and fields written instead of the true ones."""

    records: list[BagRecord]
    compression: str = "none"
    compression_field: bytes | None = None
    size_field: int | None = None
    extra_fields: Fields = field(default_factory=list)


@dataclass
class Bag:
    """A parsed bag. ``overrides``: ``("header", name)`` -> bytes, ``("index", chunk, conn,
    name)`` -> int, ``("info", chunk, name)`` -> bytes or int."""

    chunks: list[BagChunk]
    connections: list[BagRecord]
    overrides: dict[tuple[object, ...], int | bytes] = field(default_factory=dict)
    index_data: bool = True
    chunk_infos: bool = True
    cut: float | None = None


def fields_bytes(items: Fields) -> bytes:
    return b"".join(struct.pack("<I", len(k) + 1 + len(v)) + k + b"=" + v for k, v in items)


def parse_fields(head: bytes) -> Fields:
    out, pos = [], 0
    while pos + 4 <= len(head):
        (n,) = struct.unpack_from("<I", head, pos)
        k, _, v = head[pos + 4 : pos + 4 + n].partition(b"=")
        out.append((k, v))
        pos += 4 + n
    return out


def record_bytes(r: BagRecord) -> bytes:
    head = fields_bytes(r.fields)
    hl = len(head) if r.head_len is None else r.head_len
    dl = len(r.data) if r.data_len is None else r.data_len
    return struct.pack("<I", hl) + head + struct.pack("<I", dl) + r.data


def _records(buf: bytes, pos: int) -> list[BagRecord]:
    out = []
    while pos + 4 <= len(buf):
        (hl,) = struct.unpack_from("<I", buf, pos)
        head = buf[pos + 4 : pos + 4 + hl]
        (dl,) = struct.unpack_from("<I", buf, pos + 4 + hl)
        out.append(BagRecord(parse_fields(head), bytes(buf[pos + 8 + hl : pos + 8 + hl + dl])))
        pos += 8 + hl + dl
    return out


def parse(buf: bytes) -> Bag:
    """The model of a well-formed bag (index data and chunk info dropped: recomputed)."""
    if not buf.startswith(MAGIC):
        raise ValueError("not a ROS 1 bag")
    chunks, conns = [], []
    for r in _records(buf, len(MAGIC)):
        if r.op == OP_CHUNK:
            name = r.get(b"compression") or b"none"
            inner = _records(decompress(name.decode(), r.data), 0)
            chunks.append(BagChunk(inner, name.decode()))
        elif r.op == OP_CONN:
            conns.append(r)
    return Bag(chunks, conns)


def _u32(v: int) -> bytes:
    return struct.pack("<I", v % 2**32)


def _time(r: BagRecord) -> tuple[int, int]:
    t = r.get(b"time") or bytes(8)
    return struct.unpack("<II", t[:8]) if len(t) >= 8 else (0, 0)


def write(b: Bag) -> bytes:
    """The bag file of ``b``, with its index recomputed and the overrides applied."""
    ov = b.overrides

    def num(key: tuple[object, ...], value: int) -> int:
        got = ov.get(key, value)
        return got if isinstance(got, int) else value

    def raw(key: tuple[object, ...], value: bytes) -> bytes:
        got = ov.get(key, value)
        return got if isinstance(got, bytes) else struct.pack("<Q", int(got) % 2**64)

    body = bytearray()
    infos: list[BagRecord] = []
    bounds: list[int] = []
    start = len(MAGIC) + 4096
    for k, c in enumerate(b.chunks):
        inner = bytearray()
        per_conn: dict[int, list[tuple[tuple[int, int], int]]] = {}
        for r in c.records:
            if r.op == OP_MSG:
                per_conn.setdefault(conn_id(r), []).append((_time(r), len(inner)))
            inner += record_bytes(r)
        data = compress(c.compression, bytes(inner))
        size = len(inner) if c.size_field is None else c.size_field
        name = c.compression.encode() if c.compression_field is None else c.compression_field
        fields: Fields = [(b"op", bytes([OP_CHUNK])), (b"compression", name)]
        fields += [(b"size", _u32(size)), *c.extra_fields]
        pos = start + len(body)
        body += record_bytes(BagRecord(fields, data))
        bounds.append(len(body))
        if b.index_data:
            for conn, entries in per_conn.items():
                pairs = b"".join(
                    struct.pack("<II", *t) + _u32(num(("index", k, conn, "offset"), o))
                    for t, o in entries
                )
                ifields: Fields = [
                    (b"op", bytes([OP_INDEX])),
                    (b"ver", _u32(num(("index", k, conn, "ver"), 1))),
                    (b"conn", _u32(num(("index", k, conn, "conn"), conn))),
                    (b"count", _u32(num(("index", k, conn, "count"), len(entries)))),
                ]
                body += record_bytes(BagRecord(ifields, pairs))
                bounds.append(len(body))
        times = [t for e in per_conn.values() for t, _ in e] or [(0, 0)]
        counts = b"".join(
            _u32(conn) + _u32(num(("info", k, "conn_count", conn), len(e)))
            for conn, e in per_conn.items()
        )
        infos.append(
            BagRecord(
                [
                    (b"op", bytes([OP_CHUNK_INFO])),
                    (b"ver", raw(("info", k, "ver"), _u32(1))),
                    (b"chunk_pos", raw(("info", k, "chunk_pos"), struct.pack("<Q", pos))),
                    (
                        b"start_time",
                        raw(("info", k, "start_time"), struct.pack("<II", *min(times))),
                    ),
                    (b"end_time", raw(("info", k, "end_time"), struct.pack("<II", *max(times)))),
                    (b"count", raw(("info", k, "count"), _u32(len(per_conn)))),
                ],
                counts,
            )
        )
    index_pos = start + len(body)
    for r in b.connections:
        body += record_bytes(r)
        bounds.append(len(body))
    if b.chunk_infos:
        for r in infos:
            body += record_bytes(r)
            bounds.append(len(body))
    hfields: Fields = [
        (b"op", raw(("header", "op"), bytes([OP_HEADER]))),
        (b"index_pos", raw(("header", "index_pos"), struct.pack("<Q", index_pos))),
        (b"conn_count", raw(("header", "conn_count"), _u32(len(b.connections)))),
        (b"chunk_count", raw(("header", "chunk_count"), _u32(len(b.chunks)))),
    ]
    dropped = ov.get(("header", "drop"))
    hfields = [f for f in hfields if f[0] != dropped]
    head = fields_bytes(hfields)
    pad = max(0, 4096 - 8 - len(head))
    out = MAGIC + struct.pack("<I", len(head)) + head + struct.pack("<I", pad) + b" " * pad
    out += bytes(body)
    if b.cut is not None:
        keep = ([0, *bounds])[min(len(bounds), int(b.cut * (len(bounds) + 1)))]
        return out[: len(MAGIC) + 4096 + keep]
    return out


def conn_id(r: BagRecord) -> int:
    """The ``conn`` field of a record (0 when missing or short)."""
    v = (r.get(b"conn") or b"")[:4].ljust(4, b"\0")
    return int(struct.unpack("<I", v)[0])


# -- mutators -----------------------------------------------------------------------------------
def _all(b: Bag) -> list[BagRecord]:
    return [r for c in b.chunks for r in c.records] + list(b.connections)


def _msgs(b: Bag) -> list[BagRecord]:
    return [r for c in b.chunks for r in c.records if r.op == OP_MSG]


def _conns(b: Bag) -> list[BagRecord]:
    return [r for r in _all(b) if r.op == OP_CONN]


_STRING = [
    (b"topic", b"/t"),
    (b"type", b"std_msgs/String"),
    (b"md5sum", b"992ce8a1687cec8c8bd883ec73ca41d1"),
    (b"message_definition", b"string data\n"),
]


def mut_connection_count(b: Bag, rng: random.Random) -> None:
    """Connections added by the thousand (std_msgs/String, one message each or none), or the
    header's ``conn_count`` wrong."""
    if rng.random() < 0.4:
        b.overrides[("header", "conn_count")] = _u32(rng.choice((*_U32, len(b.connections) + 1)))
        return
    n = rng.choice((1, 10, 100, 2000, 10_000, 10_001))
    base = 1000
    chunk = b.chunks[-1] if b.chunks else None
    for i in range(n):
        topic = b"/t%d" % i
        head = [(b"op", bytes([OP_CONN])), (b"conn", _u32(base + i)), (b"topic", topic)]
        data = fields_bytes([(k, topic if k == b"topic" else v) for k, v in _STRING])
        b.connections.append(BagRecord(head, data))
        if chunk is not None and rng.random() < 0.5:
            chunk.records.append(BagRecord(head, data))
            mf = [(b"op", bytes([OP_MSG])), (b"conn", _u32(base + i)), (b"time", bytes(8))]
            chunk.records.append(BagRecord(mf, b"\x02\x00\x00\x00hi"))


def mut_header_fields(b: Bag, rng: random.Random) -> None:
    """A record's header field dropped, repeated, emptied, widened, without ``=``, or its op
    unknown; or a bag header field wrong."""
    if rng.random() < 0.3:
        name = rng.choice(("op", "index_pos", "chunk_count", "drop"))
        if name == "drop":
            b.overrides[("header", "drop")] = rng.choice((b"index_pos", b"conn_count", b"op"))
        else:
            b.overrides[("header", name)] = rng.choice(
                (b"", b"\x00", b"\x03\x00", bytes(8), b"\xff" * 8, struct.pack("<Q", 13))
            )
        return
    r = rng.choice(_all(b))
    if not r.fields:
        return
    i = rng.randrange(len(r.fields))
    k, v = r.fields[i]
    how = rng.choice(("drop", "dup", "empty", "wide", "noeq", "op", "unknown", "value"))
    if how == "drop":
        del r.fields[i]
    elif how == "dup":
        r.fields.insert(i, (k, v))
    elif how == "empty":
        r.fields[i] = (k, b"")
    elif how == "wide":
        r.fields[i] = (k, v + b"\x00" * rng.choice((1, 4)))
    elif how == "noeq":
        r.fields[i] = (k + v, b"")  # written as "kv=": the name swallows the value
    elif how == "op":
        r.put(b"op", bytes([rng.choice((0, 1, 8, 0x7F, 0xFF, OP_HEADER, OP_CHUNK, OP_INDEX))]))
    elif how == "unknown":
        r.fields.insert(i, (rng.choice((b"", b"x" * 300, b"\xff")), b"1"))
    else:
        r.fields[i] = (k, rng.choice((b"\xff" * len(v), bytes(len(v)), b"/" * 5000)))


def mut_connection_fields(b: Bag, rng: random.Random) -> None:
    """A connection's type, md5sum or message definition changed (cut, emptied, a wrong type,
    a line dropped), a field missing, or its topic repeated with another type."""
    conns = _conns(b)
    if not conns:
        return
    r = rng.choice(conns)
    items = parse_fields(r.data)
    if not items:
        return
    i = rng.randrange(len(items))
    k, v = items[i]
    how = rng.choice(("drop", "value", "definition", "definition", "latching"))
    if how == "drop":
        del items[i]
    elif how == "latching":
        items.append((b"latching", rng.choice((b"1", b"x", b""))))
    elif how == "definition" or k == b"message_definition":
        j = next((n for n, (kk, _) in enumerate(items) if kk == b"message_definition"), None)
        if j is not None:
            d = items[j][1]
            lines = d.split(b"\n")
            pick = rng.choice(("cut", "drop_line", "type", "garbage", "msg_sep"))
            if pick == "cut":
                d = d[: rng.randrange(len(d) + 1)]
            elif pick == "drop_line" and lines:
                del lines[rng.randrange(len(lines))]
                d = b"\n".join(lines)
            elif pick == "type":
                d = d.replace(b"float32", rng.choice((b"float128", b"Foo", b"float32[-1]")), 1)
            elif pick == "msg_sep":
                d = d + b"\n" + b"=" * 80 + b"\nMSG: nope/Nope\nint32 x\n"
            else:
                d = rng.choice((b"", b"\x00" * 40, b"int32 x\nint32 x\n", b"string[999999999] s"))
            items[j] = (b"message_definition", d)
    else:
        items[i] = (
            k,
            rng.choice(
                (b"", b"std_msgs/String", b"nope/Nope", b"0" * 32, b"x" * 31, b"a/b/c", v * 2)
            ),
        )
    r.data = fields_bytes(items)


def mut_index(b: Bag, rng: random.Random) -> None:
    """Index data or chunk info wrong: version, counts, offsets, chunk position, times, conn."""
    if not b.chunks:
        return
    k = rng.randrange(len(b.chunks))
    conns = [conn_id(r) for r in b.chunks[k].records if r.op == OP_MSG]
    what = rng.choice(("index", "index", "info", "info", "none"))
    if what == "none":
        if rng.random() < 0.5:
            b.index_data = False
        else:
            b.chunk_infos = False
    elif what == "index" and conns:
        name = rng.choice(("ver", "count", "offset", "conn"))
        b.overrides[("index", k, rng.choice(conns), name)] = rng.choice((*_U32, 999, 4096))
    else:
        name = rng.choice(("ver", "chunk_pos", "start_time", "end_time", "count", "conn_count"))
        if name == "conn_count" and conns:
            b.overrides[("info", k, "conn_count", conns[0])] = rng.choice(_U32)
        elif name in ("ver", "count"):
            b.overrides[("info", k, name)] = _u32(rng.choice(_U32))
        else:
            b.overrides[("info", k, name)] = rng.choice(
                (0, 13, 4109, 2**32, 2**63, 2**64 - 1, 0xFFFFFFFF00000000)
            )


def mut_chunk(b: Bag, rng: random.Random) -> None:
    """A chunk's size field wrong, its compression field another codec than its bytes, its
    bytes really compressed with bz2 or lz4, its records split or emptied."""
    if not b.chunks:
        return
    c = rng.choice(b.chunks)
    how = rng.choice(("size", "size", "field", "codec", "split", "empty", "extra"))
    n = sum(len(record_bytes(r)) for r in c.records)
    if how == "size":
        c.size_field = rng.choice((0, n - 1, n + 1, 2 * n, 256 << 20, (256 << 20) + 1, *_U32))
    elif how == "field":
        c.compression_field = rng.choice((b"", b"bz2", b"lz4", b"gzip", b"NONE", b"x" * 300))
    elif how == "codec":
        c.compression = rng.choice(("bz2", "lz4", "none"))
    elif how == "split" and len(c.records) > 1:
        i = b.chunks.index(c)
        k = rng.randrange(1, len(c.records))
        b.chunks[i : i + 1] = [
            BagChunk(c.records[:k], c.compression),
            BagChunk(c.records[k:], c.compression),
        ]
    elif how == "empty":
        c.records = []
    else:
        c.extra_fields.append((b"size", _u32(rng.choice(_U32))))


def mut_messages(b: Bag, rng: random.Random) -> None:
    """A message on an unknown connection, at an extreme time, cut short, emptied, doubled;
    messages duplicated by the thousand or deleted."""
    msgs = _msgs(b)
    if not msgs:
        return
    r = rng.choice(msgs)
    how = rng.choice(("conn", "time", "cut", "empty", "double", "dup", "delete"))
    if how == "conn":
        r.put(b"conn", _u32(rng.choice((1, 999, 0xFFFFFFFF))))
    elif how == "time":
        r.put(b"time", struct.pack("<II", rng.choice(_U32), rng.choice((0, 999_999_999, 2**31))))
    elif how == "cut":
        r.data = r.data[: rng.randrange(len(r.data) + 1)]
    elif how == "empty":
        r.data = b""
    elif how == "double":
        r.data = r.data * 2
    else:
        c = next(c for c in b.chunks if r in c.records)
        i = c.records.index(r)
        if how == "dup":
            k = min(rng.choice((1, 10, 1000, 5000)), max(1, (4 << 20) // len(record_bytes(r))))
            c.records[i:i] = [copy.deepcopy(r) for _ in range(k)]
        else:
            del c.records[i]


def mut_record_length(b: Bag, rng: random.Random) -> None:
    recs = _all(b)
    if recs:
        r = rng.choice(recs)
        what = rng.choice(("head_len", "data_len"))
        n = len(fields_bytes(r.fields)) if what == "head_len" else len(r.data)
        setattr(r, what, rng.choice((0, n - 1, n + 1, n + 4, 2 * n, *_U32)) % 2**32)


def mut_layout(b: Bag, rng: random.Random) -> None:
    """Connection records only inside the chunks or only after them, reordered."""
    how = rng.choice(("no_tail", "no_inner", "reverse", "messages_first"))
    if how == "no_tail":
        b.connections = []
    elif how == "no_inner":
        for c in b.chunks:
            c.records = [r for r in c.records if r.op != OP_CONN]
    elif how == "reverse":
        b.connections.reverse()
    else:
        for c in b.chunks:
            c.records.sort(key=lambda r: r.op != OP_MSG)


def mut_cut(b: Bag, rng: random.Random) -> None:
    b.cut = rng.random()


MUTATORS: dict[str, Callable[[Bag, random.Random], None]] = {
    "connection_count": mut_connection_count,
    "header_fields": mut_header_fields,
    "connection_fields": mut_connection_fields,
    "index": mut_index,
    "chunk": mut_chunk,
    "messages": mut_messages,
    "record_length": mut_record_length,
    "layout": mut_layout,
    "cut": mut_cut,
}
"""Name -> mutator; each edits a copy of the model in place."""

_WEIGHTS = {
    "header_fields": 2,
    "connection_fields": 2,
    "index": 2,
    "messages": 2,
    "connection_count": 0.5,
}


def mutate(model: Bag, rng: random.Random) -> tuple[bytes, list[str]]:
    """One to three mutators applied to a copy of ``model``; the bag and the mutators' names."""
    b, picked = mutated_copy(model, MUTATORS, _WEIGHTS, rng)
    return write(b), picked
