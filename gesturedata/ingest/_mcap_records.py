"""MCAP records straight from the bytes: chunk decompression under an output limit, and the
schema / channel / message records of a chunk or of the data section.

Decompression is bounded by ``min(the chunk's stated size, MAX_CHUNK_BYTES) + 1`` bytes of
*output*, whatever the compressed frame's own header claims, so a decompression bomb stops after
at most that many bytes.
"""

from __future__ import annotations

import contextlib
import struct
import zlib
from collections.abc import Iterator
from typing import Any, Protocol

from gesturedata._reader_limits import MAX_CHUNK_BYTES

__all__ = [
    "COMPRESSIONS",
    "DamageError",
    "Definitions",
    "decompress_chunk",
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


class DamageError(Exception):
    """Internal: the bytes at ``offset`` are not a valid record (caught and translated by the
    reader into an :class:`~gesturedata.errors.IngestError`)."""

    def __init__(self, offset: int, what: str) -> None:
        super().__init__(what)
        self.offset = offset
        self.what = what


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


def records(
    buf: Any, ids: set[int] | None, base: int, defs: Definitions | None = None
) -> Iterator[tuple[int, int, bytes]]:
    """(channel id, log time ns, payload) of the message records in ``buf``; schemas and
    channels found on the way are registered in ``defs`` when given. ``ids`` None = every
    channel, an empty set = none (a definitions-only scan)."""
    pos, size = 0, len(buf)
    unpack_u64, unpack_u16 = _U64.unpack_from, _U16.unpack_from
    while pos < size:
        if pos + 9 > size:
            raise DamageError(base + pos, "a record header is cut short")
        op = buf[pos]
        end = pos + 9 + unpack_u64(buf, pos + 1)[0]
        if end > size:
            raise DamageError(base + pos, f"a record (opcode 0x{op:02x}) runs past its chunk")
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
        As :func:`records`: a record header cut short, a record past the end of ``buf``, a
        message record shorter than its fixed fields (offsets relative to ``base``).
    """
    times: list[int] = []
    datas: list[bytes] = []
    add_time, add_data = times.append, datas.append
    unpack_u64, unpack_u16 = _U64.unpack_from, _U16.unpack_from
    pos, size = 0, len(buf)
    while pos < size:
        if pos + 9 > size:
            raise DamageError(base + pos, "a record header is cut short")
        end = pos + 9 + unpack_u64(buf, pos + 1)[0]
        if end > size:
            raise DamageError(base + pos, f"a record (opcode 0x{buf[pos]:02x}) runs past its chunk")
        if buf[pos] == OP_MESSAGE:
            if end < pos + 31:
                raise DamageError(base + pos, "message record too short")
            if unpack_u16(buf, pos + 9)[0] in ids:
                add_time(unpack_u64(buf, pos + 15)[0])
                add_data(buf[pos + 31 : end])
        pos = end
    return times, datas
