"""A linear scanner of ROS 1 bags (format 2.0) that keeps what precedes the damage.

rosbags' reader starts from the index at the end of a bag, so a bag cut short (or with a damaged
index) cannot be opened at all. This scanner reads from the start instead: the ``#ROSBAG V2.0``
line, then records of ``<u32 header length><header><u32 data length><data>``, the header being
fields of ``<u32 field length>name=value``. Op codes (field ``op``):

- ``0x03`` bag header (``index_pos``: byte offset of the connection and chunk-info records),
- ``0x05`` chunk (``compression`` ``none`` / ``bz2`` / ``lz4``, ``size`` uncompressed), whose data
  holds ``0x07`` connection and ``0x02`` message-data records,
- ``0x04`` index data after each chunk (``conn``, ``count``), ``0x06`` chunk info (``count`` and
  per-connection counts), ``0x07`` connection (``conn``, ``topic``; the data holds ``type``,
  ``md5sum``, ``message_definition``), ``0x02`` message data (``conn``, ``time`` = u32 sec, u32
  nsec).

The scan stops at the first record whose framing is incomplete or corrupt. A chunk whose framing
is intact but whose content is damaged (a bad compressed stream, a broken inner record) keeps its
complete messages before the damage and the scan goes on with the next record. It is used only
for ``salvage=True`` after rosbags fails, and to say where a bag breaks when it is not. More
than :data:`~gesturedata.ingest._reader_limits.MAX_BAG_CONNECTIONS` connections are damage: the scan
stops at the first connection past the limit.
"""

from __future__ import annotations

import bz2
import mmap
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gesturedata.ingest._reader_limits import MAX_BAG_CONNECTIONS, MAX_CHUNK_BYTES

__all__ = ["MAGIC", "SalvagedBag", "SalvagedConnection", "bag_header", "scan_bag"]

MAGIC = b"#ROSBAG V2.0\n"
_OP_MSG, _OP_HEADER, _OP_INDEX, _OP_CHUNK, _OP_CHUNK_INFO, _OP_CONN = 2, 3, 4, 5, 6, 7
_TOP_OPS = {_OP_MSG, _OP_HEADER, _OP_INDEX, _OP_CHUNK, _OP_CHUNK_INFO, _OP_CONN}
_CHUNK_OPS = {_OP_MSG, _OP_CONN}
_MAX_HEADER = 1 << 24
"""Longest record header accepted (bytes); real headers are tens of bytes, connections < 1 KiB."""
_FEED = 1 << 16
"""Compressed bytes fed at a time when a damaged chunk is decompressed piece by piece."""


@dataclass
class SalvagedConnection:
    """One connection of a scanned bag and its recovered messages (file order).

    ``log_ns``: receive times in ns since the Unix epoch; ``data``: ROS 1 serialised payloads.
    """

    conn: int
    topic: str
    msgtype: str
    md5sum: str
    msgdef: str
    log_ns: list[int] = field(default_factory=list)
    data: list[bytes] = field(default_factory=list)


@dataclass
class SalvagedBag:
    """What :func:`scan_bag` recovered and what it lost.

    ``damage_offset``: byte where the record framing first broke (None when the scan reached the
    end of the file); ``damaged_chunks``: chunks with intact framing whose content was damaged;
    ``indexed``: messages the bag's own index lists (chunk infos, else the index-data records of
    the damaged chunks; None when neither is readable); ``recovered``: messages kept;
    ``missing_bytes``: for a file cut at a record boundary, how far short of its index it ends.
    """

    path: Path
    size: int
    connections: dict[int, SalvagedConnection] = field(default_factory=dict)
    damage_offset: int | None = None
    damage_reason: str = ""
    damaged_chunks: list[tuple[int, str]] = field(default_factory=list)
    indexed: int | None = None
    recovered: int = 0
    missing_bytes: int = 0

    @property
    def damaged(self) -> bool:
        """Whether anything was damaged."""
        return self.damage_offset is not None or bool(self.damaged_chunks)

    def where(self) -> str:
        """Where the bag first breaks, in words (byte offsets into the file)."""
        if self.damage_offset is not None and (
            not self.damaged_chunks or self.damage_offset < self.damaged_chunks[0][0]
        ):
            return f"at byte {self.damage_offset} of {self.size} ({self.damage_reason})"
        if self.damaged_chunks:
            off, why = self.damaged_chunks[0]
            return f"in the chunk at byte {off} of {self.size} ({why})"
        return "nowhere the record structure shows"

    def lost(self) -> dict[str, int]:
        """``salvaged_lost`` (messages, when an index says how many there were),
        ``salvaged_damaged_chunks`` and ``salvaged_bytes_lost`` (bytes from the first broken
        record to the end of the file, plus those missing before the index of a file cut at a
        record boundary), each only when non-zero."""
        out: dict[str, int] = {}
        if self.indexed is not None and self.indexed > self.recovered:
            out["salvaged_lost"] = self.indexed - self.recovered
        if self.damaged_chunks:
            out["salvaged_damaged_chunks"] = len(self.damaged_chunks)
        if self.damage_offset is not None:
            gone = self.size - self.damage_offset + self.missing_bytes
            if gone > 0:
                out["salvaged_bytes_lost"] = gone
        return out


class _BrokenRecordError(Exception):
    """A record that is incomplete or corrupt, at ``offset`` of the buffer being parsed."""

    def __init__(self, offset: int, reason: str) -> None:
        super().__init__(reason)
        self.offset, self.reason = offset, reason


class _LimitError(_BrokenRecordError):
    """A record past one of the readers' limits: the scan stops there, also inside a chunk."""


@dataclass
class _Record:
    start: int
    op: int
    fields: dict[str, bytes]
    data: slice
    end: int
    complete: bool = True


def _u32(buf: bytes | mmap.mmap, at: int) -> int:
    value: int = struct.unpack_from("<I", buf, at)[0]
    return value


def _fields(buf: bytes | mmap.mmap, start: int, end: int) -> dict[str, bytes]:
    out: dict[str, bytes] = {}
    at = start
    while at < end:
        if at + 4 > end:
            raise _BrokenRecordError(at, "a header field length runs past the header")
        n = _u32(buf, at)
        if n > end - at - 4:
            raise _BrokenRecordError(at, f"a header field of {n} bytes runs past the header")
        raw = bytes(buf[at + 4 : at + 4 + n])
        name, eq, value = raw.partition(b"=")
        if not eq or not name:
            raise _BrokenRecordError(at, "a header field without name=value")
        out[name.decode("ascii", "replace")] = value
        at += 4 + n
    return out


def _records(
    buf: bytes | mmap.mmap, start: int, end: int, ops: set[int], partial_last: bool = False
) -> Iterator[_Record]:
    """Records of ``buf[start:end]``; raises :class:`_BrokenRecordError` at the first bad one.

    With ``partial_last`` a record whose header is whole but whose data runs past ``end`` is
    yielded once with ``complete=False`` (its data cut at ``end``) before the error.
    """
    at = start
    while at < end:
        if at + 4 > end:
            raise _BrokenRecordError(at, "a record header length is cut off")
        hlen = _u32(buf, at)
        if hlen < 5 or hlen > _MAX_HEADER or hlen > end - at - 4:
            raise _BrokenRecordError(at, f"a record header of {hlen} bytes does not fit")
        fields = _fields(buf, at + 4, at + 4 + hlen)
        op_raw = fields.get("op", b"")
        if len(op_raw) != 1 or op_raw[0] not in ops:
            raise _BrokenRecordError(at, f"unexpected record op {op_raw!r}")
        d0 = at + 4 + hlen + 4
        if d0 > end:
            raise _BrokenRecordError(at, "a record data length is cut off")
        dlen = _u32(buf, d0 - 4)
        if op_raw[0] == _OP_HEADER and buf[d0 - 4 : d0] == b"    ":
            # the bag header padded with spaces up to 4096 bytes and no data length (as
            # rosbags' own tests write it): the first record follows the padding
            pad = at + 4096
            if pad > end or bytes(buf[d0 - 4 : pad].rstrip(b" ")):
                raise _BrokenRecordError(at, "the bag header's space padding is not 4096 bytes")
            yield _Record(at, op_raw[0], fields, slice(pad, pad), pad)
            at = pad
            continue
        if dlen > end - d0:
            if partial_last:
                yield _Record(at, op_raw[0], fields, slice(d0, end), end, complete=False)
            raise _BrokenRecordError(
                at, f"record data of {dlen} bytes runs past the end ({end - d0} left)"
            )
        yield _Record(at, op_raw[0], fields, slice(d0, d0 + dlen), d0 + dlen)
        at = d0 + dlen


def _int(fields: dict[str, bytes], name: str, size: int, at: int) -> int:
    raw = fields.get(name, b"")
    if len(raw) != size:
        raise _BrokenRecordError(at, f"field {name!r} is not {size} bytes")
    value: int = int.from_bytes(raw, "little")
    return value


def _decompress(kind: str, data: bytes, size: int) -> tuple[bytes, str]:
    """Decompressed chunk data and '' or, for damaged data, what decompresses and why not all."""
    if kind == "none":
        return data, "" if len(data) == size else f"{len(data)} of {size} chunk bytes"
    if kind == "bz2":
        dec: Any = bz2.BZ2Decompressor()
        errors: tuple[type[BaseException], ...] = (OSError, ValueError, EOFError)
    elif kind == "lz4":
        import lz4.frame

        dec = lz4.frame.LZ4FrameDecompressor()
        errors = (RuntimeError, ValueError, EOFError)
    else:
        return b"", f"unknown chunk compression {kind!r}"
    out: list[bytes] = []
    why = ""
    if size > MAX_CHUNK_BYTES:
        return b"", f"the chunk claims {size} bytes, over the limit of {MAX_CHUNK_BYTES}"
    room = size + 1  # output limit: a bomb stops here, whatever its own header claims
    for i in range(0, max(len(data), 1), _FEED):
        try:
            part = dec.decompress(data[i : i + _FEED], max_length=room)
        except errors as err:
            why = f"{kind} data breaks: {err}"
            break
        out.append(part)
        room -= len(part)
        if room <= 0:
            why = f"{kind} data decompresses to more than the chunk's {size} bytes"
            break
    got = b"".join(out)
    if not why and len(got) != size:
        why = f"{kind} data gives {len(got)} of {size} bytes"
    return got, why


def _connection(rec: _Record, buf: bytes | mmap.mmap) -> SalvagedConnection:
    conn = _int(rec.fields, "conn", 4, rec.start)
    topic = rec.fields.get("topic", b"").decode("utf-8", "replace")
    inner = _fields(buf, rec.data.start, rec.data.stop)
    text = {k: v.decode("utf-8", "replace") for k, v in inner.items()}
    if "type" not in text:
        raise _BrokenRecordError(rec.start, "a connection record without a type")
    return SalvagedConnection(
        conn, topic, text["type"], text.get("md5sum", ""), text.get("message_definition", "")
    )


class _Scan:
    def __init__(self, bag: SalvagedBag, keep: bool) -> None:
        self.bag, self.keep = bag, keep

    def chunk_content(self, buf: bytes) -> tuple[dict[int, int], str, int]:
        """Keep the chunk's complete records: per-connection message counts, '' or why it
        stopped early, and the (uncompressed) chunk byte where it stopped."""
        got: dict[int, int] = {}
        try:
            for rec in _records(buf, 0, len(buf), _CHUNK_OPS):
                self.take(rec, buf, got)
        except _LimitError:
            raise
        except _BrokenRecordError as err:
            return got, f"inner record at chunk byte {err.offset}: {err.reason}", err.offset
        return got, "", len(buf)

    def take(self, rec: _Record, buf: bytes | mmap.mmap, got: dict[int, int]) -> None:
        bag = self.bag
        if rec.op == _OP_CONN:
            c = _connection(rec, buf)
            if c.conn not in bag.connections and len(bag.connections) >= MAX_BAG_CONNECTIONS:
                raise _LimitError(rec.start, _too_many_connections(len(bag.connections) + 1))
            bag.connections.setdefault(c.conn, c)
            return
        conn = _int(rec.fields, "conn", 4, rec.start)
        time = _int(rec.fields, "time", 8, rec.start)
        if conn not in bag.connections:
            raise _BrokenRecordError(rec.start, f"a message on connection {conn}, never declared")
        sec, nsec = time & 0xFFFFFFFF, time >> 32
        c = bag.connections[conn]
        c.log_ns.append(sec * 1_000_000_000 + nsec)
        if self.keep:
            c.data.append(bytes(buf[rec.data]))
        got[conn] = got.get(conn, 0) + 1
        bag.recovered += 1


def _too_many_connections(n: int) -> str:
    return (
        f"{n} connections or more, over gesturedata's limit MAX_BAG_CONNECTIONS = "
        f"{MAX_BAG_CONNECTIONS} (a recording of a large robot has a few thousand)"
    )


def bag_header(path: Path) -> dict[str, int] | None:
    """``conn_count``, ``chunk_count`` and ``index_pos`` of a ROS 1 bag's header record (the
    first record, within its first 4 KiB), or None when they are not readable there (the reader
    then says what is wrong)."""
    try:
        with path.open("rb") as fh:
            head = fh.read(len(MAGIC) + 4096 + 8)
    except OSError:
        return None
    if not head.startswith(MAGIC):
        return None
    try:
        rec = next(_records(head, len(MAGIC), len(head), {_OP_HEADER}, partial_last=True))
        return {
            name: _int(rec.fields, name, size, rec.start)
            for name, size in (("conn_count", 4), ("chunk_count", 4), ("index_pos", 8))
        }
    except (_BrokenRecordError, StopIteration):
        return None


def scan_bag(path: Path, *, keep: bool = True) -> SalvagedBag:
    """Scan a ROS 1 bag from the start and recover every message before the damage.

    Parameters
    ----------
    path
        A ``.bag`` file (format 2.0).
    keep
        Keep the payloads (False: only count them and their times, to say where a bag breaks).

    Returns
    -------
    SalvagedBag
        Connections with their messages (bytes and log times in ns) in file order, and what was
        lost. A file that does not start with ``#ROSBAG V2.0`` yields no connections and damage
        at byte 0.
    """
    size = path.stat().st_size
    bag = SalvagedBag(path, size)
    with path.open("rb") as fh:
        if size < len(MAGIC) or fh.read(len(MAGIC)) != MAGIC:
            bag.damage_offset, bag.damage_reason = 0, "no '#ROSBAG V2.0' line"
            return bag
        with mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            _scan(buf, bag, keep)
    return bag


def _scan(buf: mmap.mmap, bag: SalvagedBag, keep: bool) -> None:
    scan = _Scan(bag, keep)
    index_pos = 0
    chunk_index: dict[int, int] | None = None  # index-data counts of the last damaged chunk
    damaged_listed = 0
    got: dict[int, int] = {}
    cut_at: int | None = None  # where a cut-off uncompressed chunk stops being readable
    first = True
    try:
        for rec in _records(buf, len(MAGIC), bag.size, _TOP_OPS, partial_last=True):
            if first != (rec.op == _OP_HEADER):
                raise _BrokenRecordError(rec.start, "the bag header is missing or repeated")
            if rec.op == _OP_HEADER:
                first = False
                index_pos = _int(rec.fields, "index_pos", 8, rec.start)
            elif rec.op == _OP_CHUNK:
                chunk_index = None
                kind = rec.fields.get("compression", b"").decode("ascii", "replace")
                usize = _int(rec.fields, "size", 4, rec.start)
                raw, why = _decompress(kind, bytes(buf[rec.data]), usize)
                try:
                    got, why_inner, stop = scan.chunk_content(raw)
                except _LimitError as err:  # its offset is the chunk's: say where in the file
                    raise _LimitError(rec.start, f"in the chunk: {err.reason}") from None
                why = why_inner or why
                if why and rec.complete:
                    bag.damaged_chunks.append((rec.start, why))
                    chunk_index = {}
                elif not rec.complete and kind == "none":
                    cut_at = rec.data.start + stop  # uncompressed: the exact byte in the file
            elif rec.op == _OP_INDEX:
                if chunk_index is not None:  # index data of a damaged chunk: what it held
                    conn = _int(rec.fields, "conn", 4, rec.start)
                    count = _int(rec.fields, "count", 4, rec.start)
                    if conn not in chunk_index:
                        chunk_index[conn] = count
                        damaged_listed += max(count - got.get(conn, 0), 0)
            elif rec.op in (_OP_CONN, _OP_MSG):
                scan.take(rec, buf, got)
    except _BrokenRecordError as err:
        bag.damage_offset, bag.damage_reason = err.offset, err.reason
        if cut_at is not None:
            bag.damage_offset = cut_at
            bag.damage_reason = f"the chunk at byte {err.offset} is cut off: {err.reason}"
    indexed = _indexed(buf, index_pos, bag.size)
    if bag.damage_offset is None and indexed is None:  # a cut at a record boundary
        bag.damage_offset = bag.size
        if first:
            bag.damage_reason = "the file ends before the bag header"
        else:
            bag.damage_reason = f"the file ends before the index that starts at byte {index_pos}"
            bag.missing_bytes = max(index_pos - bag.size, 0)
    if indexed is not None:
        bag.indexed = indexed
    elif bag.damaged_chunks and damaged_listed:
        bag.indexed = bag.recovered + damaged_listed


def _indexed(buf: mmap.mmap, index_pos: int, size: int) -> int | None:
    """Messages the chunk-info records at ``index_pos`` list (None when they are unreadable)."""
    if index_pos < len(MAGIC) or index_pos >= size:
        return None
    total, infos, conns = 0, 0, 0
    try:
        for rec in _records(buf, index_pos, size, {_OP_CONN, _OP_CHUNK_INFO}):
            if rec.op != _OP_CHUNK_INFO:
                conns += 1
                if conns > MAX_BAG_CONNECTIONS:
                    return None
                continue
            n = _int(rec.fields, "count", 4, rec.start)
            width = rec.data.stop - rec.data.start
            if width != 8 * n:
                raise _BrokenRecordError(rec.start, "chunk info data does not match its count")
            counts = struct.unpack_from(f"<{2 * n}I", buf, rec.data.start)
            total += sum(counts[1::2])
            infos += 1
    except _BrokenRecordError:
        return None
    return total if infos else None
