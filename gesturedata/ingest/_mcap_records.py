"""MCAP records straight from the bytes: chunk decompression under an output limit, and the
schema / channel / message records of a chunk or of the data section.

Decompression is bounded by ``min(the chunk's stated size, MAX_CHUNK_BYTES) + 1`` bytes of
*output*, whatever the compressed frame's own header claims, so a decompression bomb stops after
at most that many bytes.

The walk over a chunk's records is bounded too: at most
:data:`~gesturedata.ingest._reader_limits.MAX_CHUNK_RECORDS` records, and at most
:data:`~gesturedata.ingest._reader_limits.MAX_CHUNK_OTHER_RECORDS` of kinds a chunk does not hold. A
chunk of zero bytes (30 million empty 9-byte records at the decompression limit) is damage found
in microseconds, not a minute of Python loop; a compressed chunk of more than
:data:`PROBE_FROM_BYTES` has its first :data:`PROBE_BYTES` walked before the whole of it is
decompressed.
"""

from __future__ import annotations

import contextlib
import struct
import zlib
from collections.abc import Iterator
from typing import Any, Protocol

from gesturedata.ingest._reader_limits import (
    MAX_CHUNK_BYTES,
    MAX_CHUNK_OTHER_RECORDS,
    MAX_CHUNK_RECORDS,
)

__all__ = [
    "COMPRESSIONS",
    "PROBE_BYTES",
    "PROBE_FROM_BYTES",
    "DamageError",
    "Definitions",
    "check_head",
    "decompress_chunk",
    "largest_payload",
    "message_lists",
    "records",
]

COMPRESSIONS = ("", "zstd", "lz4")
"""Chunk compressions the ``mcap`` library supports (and so does this reader)."""

_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_DATA_END = 0x03, 0x04, 0x05, 0x06, 0x0F
OP_FOOTER = 0x02
_MIN_DEFINITION = 23
"""Bytes of the shortest Schema record (opcode, length, id, two empty strings, empty data); a
Channel record is at least 25, a Message record 31. A shorter record, or one of another kind,
counts against :data:`~gesturedata.ingest._reader_limits.MAX_CHUNK_OTHER_RECORDS`."""

PROBE_FROM_BYTES = 8 << 20
"""Compressed chunks larger than this (decompressed, bytes) are probed before decompression."""
PROBE_BYTES = 1 << 16
"""Decompressed bytes of a probed chunk whose records are walked first (64 KiB: more than
:data:`~gesturedata.ingest._reader_limits.MAX_CHUNK_OTHER_RECORDS` empty records fit in it)."""


class DamageError(Exception):
    """Internal: the bytes at ``offset`` are not a valid record (caught and translated by the
    reader into an :class:`~gesturedata.errors.IngestError`)."""

    def __init__(self, offset: int, what: str) -> None:
        super().__init__(what)
        self.offset = offset
        self.what = what


def _too_many(base: int, what: str, limit: int, name: str) -> DamageError:
    return DamageError(
        base,
        f"the chunk holds more than {limit} {what}, over gesturedata's limit {name} = {limit} "
        "(no MCAP writer makes such a chunk: it is damaged or hostile)",
    )


def _other_records(base: int) -> DamageError:
    return _too_many(
        base,
        "records that are no schema, channel or message (or too short to be one)",
        MAX_CHUNK_OTHER_RECORDS,
        "MAX_CHUNK_OTHER_RECORDS",
    )


def _all_records(base: int) -> DamageError:
    return _too_many(base, "records", MAX_CHUNK_RECORDS, "MAX_CHUNK_RECORDS")


class Definitions(Protocol):
    """Where schemas and channels found by a scan are registered."""

    schemas: dict[int, tuple[str, str, bytes]]
    channels: dict[int, tuple[str, int, str]]


def _str(buf: Any, pos: int, end: int) -> tuple[str, int]:
    if pos + 4 > end:
        raise DamageError(pos, "string length runs past the record")
    (n,) = _U32.unpack_from(buf, pos)
    if pos + 4 + n > end:
        raise DamageError(pos, "string runs past the record")
    try:
        return bytes(buf[pos + 4 : pos + 4 + n]).decode(), pos + 4 + n
    except UnicodeDecodeError as err:
        raise DamageError(pos, f"string is not UTF-8 ({err.reason})") from err


def _zstd(raw: Any, limit: int) -> bytes:
    """Decompress a zstd chunk body to at most ``limit`` bytes.

    A single frame whose header states exactly the chunk's size (``limit - 1``, what every MCAP
    writer makes) is decompressed in one call into a buffer of that size (twice as fast as the
    stream); anything else (several frames, no or another stated size, a frame that does not
    decompress as its header says) is read by :func:`_zstd_stream`, whose errors and limits are
    the reader's reference behaviour.
    """
    import zstandard

    with contextlib.suppress(zstandard.ZstdError):
        # one-shot decompression allocates what the header states: only trusted once checked
        if zstandard.frame_content_size(raw) == limit - 1:
            out: bytes = zstandard.ZstdDecompressor().decompress(raw, allow_extra_data=False)
            if len(out) == limit - 1:
                return out
    return _zstd_stream(raw, limit)


def _zstd_stream(raw: Any, limit: int) -> bytes:
    """Decompress zstd frames through a stream, stopping after ``limit`` bytes of output."""
    import zstandard

    parts: list[bytes] = []
    got = 0
    with zstandard.ZstdDecompressor().stream_reader(bytes(raw), read_across_frames=True) as rd:
        while got < limit:
            part = rd.read(limit - got)
            if not part:
                break
            parts.append(part)
            got += len(part)
    return parts[0] if len(parts) == 1 else b"".join(parts)


def _lz4(raw: Any, limit: int) -> bytes:
    import lz4.frame

    out: bytes = lz4.frame.LZ4FrameDecompressor().decompress(bytes(raw), max_length=limit)
    return out


def decompress_chunk(buf: Any, pos: int, end: int) -> tuple[Any, int]:
    """Records of a chunk body ``buf[pos:end]``; returns (bytes, offset base for messages).

    Raises
    ------
    DamageError
        Framing, size limit, decompression or CRC failure (with the chunk's offset).
    """
    if pos + 28 > end:
        raise DamageError(pos, "chunk header cut short")
    usize, crc = _U64.unpack_from(buf, pos + 16)[0], _U32.unpack_from(buf, pos + 24)[0]
    compression, p = _str(buf, pos + 28, end)
    if p + 8 > end:
        raise DamageError(p, "chunk records length cut short")
    (n,) = _U64.unpack_from(buf, p)
    if p + 8 + n > end:
        raise DamageError(p, "chunk records run past the chunk")
    if usize > MAX_CHUNK_BYTES:
        raise DamageError(
            pos,
            f"a chunk claims {usize} bytes decompressed, over gesturedata's limit of "
            f"{MAX_CHUNK_BYTES} bytes per chunk (re-record with a smaller chunk size)",
        )
    raw = buf[p + 8 : p + 8 + n]
    try:
        if compression in ("zstd", "lz4") and usize > PROBE_FROM_BYTES:
            head = (_zstd_stream if compression == "zstd" else _lz4)(raw, PROBE_BYTES)
            check_head(head, pos)
        if compression == "":
            records = raw
        elif compression == "zstd":
            records = _zstd(raw, usize + 1)
        elif compression == "lz4":
            records = _lz4(raw, usize + 1)
        else:
            raise DamageError(
                pos, f"unsupported chunk compression {compression!r} (zstd, lz4, none)"
            )
    except DamageError:
        raise
    except Exception as err:  # zstandard.ZstdError, lz4's RuntimeError, ... on corrupt frames
        raise DamageError(pos, f"the {compression} chunk does not decompress ({err})") from err
    if len(records) != usize:
        what = "more than" if len(records) > usize else f"{len(records)} bytes,"
        raise DamageError(pos, f"chunk decompresses to {what} its header's {usize} bytes")
    if crc and zlib.crc32(records) != crc:
        raise DamageError(pos, "chunk CRC mismatch")
    return records, pos


def check_head(head: bytes, base: int) -> None:
    """Walk the complete records at the start of a chunk (``head``: its first decompressed
    bytes) as :func:`message_lists` would, up to the first one that runs past ``head``.

    Raises
    ------
    DamageError
        More records of other kinds than schemas, channels and messages than
        :data:`~gesturedata.ingest._reader_limits.MAX_CHUNK_OTHER_RECORDS` (at ``base``, the chunk).
    """
    pos, size, other = 0, len(head), 0
    unpack_u64 = _U64.unpack_from
    while pos + 9 <= size:
        op = head[pos]
        end = pos + 9 + unpack_u64(head, pos + 1)[0]
        if end > size:
            return
        if op != OP_MESSAGE and (end - pos < _MIN_DEFINITION or op not in (OP_SCHEMA, OP_CHANNEL)):
            other += 1
            if other > MAX_CHUNK_OTHER_RECORDS:
                raise _other_records(base)
        pos = end


def records(
    buf: Any, ids: set[int] | None, base: int, defs: Definitions | None = None
) -> Iterator[tuple[int, int, bytes]]:
    """(channel id, log time ns, payload) of the message records in ``buf``; schemas and
    channels found on the way are registered in ``defs`` when given. ``ids`` None = every
    channel, an empty set = none (a definitions-only scan).

    Raises
    ------
    DamageError
        As :func:`message_lists`, and for a schema or channel record cut short.
    """
    pos, size, n, other = 0, len(buf), 0, 0
    unpack_u64, unpack_u16 = _U64.unpack_from, _U16.unpack_from
    while pos < size:
        if pos + 9 > size:
            raise DamageError(base + pos, "a record header is cut short")
        n += 1
        if n > MAX_CHUNK_RECORDS:
            raise _all_records(base)
        op = buf[pos]
        end = pos + 9 + unpack_u64(buf, pos + 1)[0]
        if end > size:
            raise DamageError(base + pos, f"a record (opcode 0x{op:02x}) runs past its chunk")
        if op != OP_MESSAGE and (end - pos < _MIN_DEFINITION or op not in (OP_SCHEMA, OP_CHANNEL)):
            other += 1
            if other > MAX_CHUNK_OTHER_RECORDS:
                raise _other_records(base)
        if op == OP_MESSAGE:
            if end < pos + 31:
                raise DamageError(base + pos, "message record too short")
            cid = unpack_u16(buf, pos + 9)[0]
            if ids is None or cid in ids:
                yield cid, unpack_u64(buf, pos + 15)[0], bytes(buf[pos + 31 : end])
        elif defs is not None and op == OP_SCHEMA:
            if end < pos + 11:
                raise DamageError(base + pos, "schema record too short")
            sid = unpack_u16(buf, pos + 9)[0]
            name, p = _str(buf, pos + 11, end)
            enc, p = _str(buf, p, end)
            if p + 4 > end:
                raise DamageError(base + pos, "schema data length runs past the record")
            (n,) = _U32.unpack_from(buf, p)
            if p + 4 + n > end:
                raise DamageError(base + pos, "schema data runs past the record")
            defs.schemas[sid] = (name, enc, bytes(buf[p + 4 : p + 4 + n]))
        elif defs is not None and op == OP_CHANNEL:
            if end < pos + 13:
                raise DamageError(base + pos, "channel record too short")
            cid = unpack_u16(buf, pos + 9)[0]
            sid = unpack_u16(buf, pos + 11)[0]
            topic, p = _str(buf, pos + 13, end)
            enc, p = _str(buf, p, end)
            defs.channels[cid] = (topic, sid, enc)
        pos = end


def message_lists(buf: Any, ids: set[int], base: int) -> tuple[list[int], list[bytes]]:
    """Log times (ns) and payloads of the message records of channels ``ids`` in ``buf``, in
    record order: what :func:`records` yields for them, as two lists (one tight loop, no
    generator or tuple per record; the read's hot path).

    Raises
    ------
    DamageError
        A record header cut short, a record past the end of ``buf``, a message record shorter
        than its fixed fields (offsets relative to ``base``); more records than
        :data:`~gesturedata.ingest._reader_limits.MAX_CHUNK_RECORDS`, or more of other kinds than
        :data:`~gesturedata.ingest._reader_limits.MAX_CHUNK_OTHER_RECORDS` (at ``base``).
    """
    times: list[int] = []
    datas: list[bytes] = []
    add_time, add_data = times.append, datas.append
    unpack_u64, unpack_u16 = _U64.unpack_from, _U16.unpack_from
    pos, size, n, other = 0, len(buf), 0, 0
    while pos < size:
        if pos + 9 > size:
            raise DamageError(base + pos, "a record header is cut short")
        n += 1
        if n > MAX_CHUNK_RECORDS:
            raise _all_records(base)
        end = pos + 9 + unpack_u64(buf, pos + 1)[0]
        if end > size:
            raise DamageError(base + pos, f"a record (opcode 0x{buf[pos]:02x}) runs past its chunk")
        if buf[pos] == OP_MESSAGE:
            if end < pos + 31:
                raise DamageError(base + pos, "message record too short")
            if unpack_u16(buf, pos + 9)[0] in ids:
                add_time(unpack_u64(buf, pos + 15)[0])
                add_data(buf[pos + 31 : end])
        elif end - pos < _MIN_DEFINITION or buf[pos] not in (OP_SCHEMA, OP_CHANNEL):
            other += 1
            if other > MAX_CHUNK_OTHER_RECORDS:
                raise _other_records(base)
        pos = end
    return times, datas


def largest_payload(buf: Any, ids: set[int]) -> tuple[int, int]:
    """(start, stop) in ``buf`` of the longest message payload of channels ``ids`` (0, 0 when
    none), without copying any; a damaged record ends the walk (:func:`message_lists` reports
    it)."""
    best = (0, 0)
    unpack_u64, unpack_u16 = _U64.unpack_from, _U16.unpack_from
    pos, size, n, other = 0, len(buf), 0, 0
    while pos + 9 <= size and n < MAX_CHUNK_RECORDS and other <= MAX_CHUNK_OTHER_RECORDS:
        n += 1
        end = pos + 9 + unpack_u64(buf, pos + 1)[0]
        if end > size:
            break
        if buf[pos] != OP_MESSAGE or end < pos + 31:
            other += 1
        elif unpack_u16(buf, pos + 9)[0] in ids and end - pos - 31 > best[1] - best[0]:
            best = (pos + 31, end)
        pos = end
    return best
