"""MCAP container reader: the summary through the ``mcap`` library, message records by offset.

The summary (schemas, channels, statistics, chunk indexes) is read with :mod:`mcap`; message
records are then taken straight out of each chunk (one ``struct.unpack_from`` per record instead
of one Python object per record), which keeps a full read within a small factor of a bare scan.
Files without a summary, and damaged files read with ``salvage=True``, are scanned record by
record from the start until the damage.
"""

from __future__ import annotations

import contextlib
import json
import mmap
import struct
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any, cast

import numpy as np
import numpy.typing as npt

from gesturedata.errors import IngestError
from gesturedata.ingest._common import (
    BATCH_BYTES,
    GenericDecoder,
    RawBatch,
    TopicStats,
    normalize_type,
)

__all__ = ["MAGIC", "McapSource"]

MAGIC = b"\x89MCAP0\r\n"
_U16 = struct.Struct("<H")
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")
_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK, _OP_DATA_END = 0x03, 0x04, 0x05, 0x06, 0x0F


class _DamageError(Exception):
    """Internal: the bytes at ``offset`` are not a valid record (caught and translated here)."""

    def __init__(self, offset: int, what: str) -> None:
        super().__init__(what)
        self.offset = offset
        self.what = what


def _str(buf: Any, pos: int, end: int) -> tuple[str, int]:
    if pos + 4 > end:
        raise _DamageError(pos, "string length runs past the record")
    (n,) = _U32.unpack_from(buf, pos)
    if pos + 4 + n > end:
        raise _DamageError(pos, "string runs past the record")
    try:
        return bytes(buf[pos + 4 : pos + 4 + n]).decode(), pos + 4 + n
    except UnicodeDecodeError as err:
        raise _DamageError(pos, f"string is not UTF-8 ({err.reason})") from err


class McapSource:
    """Read topics and raw messages of one or more MCAP files (a split bag: several).

    Parameters
    ----------
    paths
        The MCAP files, in order.
    shown
        The path the user gave (file or rosbag2 folder), used in messages.
    salvage
        Read what can be read before (or around) damage instead of raising.
    """

    format = "mcap"

    def __init__(self, paths: list[Path], shown: Path, *, salvage: bool = False) -> None:
        self.path = shown
        self.salvage = salvage
        self._files = [_McapFile(p, salvage=salvage) for p in paths]

    def close(self) -> None:
        """Release every file's memory map (the reader calls this when it is done)."""
        for f in self._files:
            f.close()

    @property
    def lost(self) -> dict[str, int]:
        """What salvage skipped: ``salvaged_lost`` messages in damaged chunks,
        ``salvaged_damaged_chunks``, ``salvaged_bytes_lost`` after the first damage of a file."""
        out: dict[str, int] = {}
        for f in self._files:
            for k, v in f.lost().items():
                out[k] = out.get(k, 0) + v
        return out

    def topics(self) -> list[TopicStats]:
        """Every channel (merged by topic across files) with type, count and log-time range."""
        merged: dict[str, TopicStats] = {}
        for f in self._files:
            for t in f.topic_stats():
                have = merged.get(t.name)
                if have is None:
                    merged[t.name] = t
                    continue
                if have.count == 0 or (t.count and t.first_ns < have.first_ns):
                    have.first_ns = t.first_ns
                have.last_ns = max(have.last_ns, t.last_ns)
                have.count += t.count
        return sorted(merged.values(), key=lambda t: t.name)

    def batches(self, topic: str) -> Iterator[RawBatch]:
        """Raw messages of ``topic`` in batches of about :data:`BATCH_BYTES`, file order."""
        for f in self._files:
            yield from f.batches(topic)

    def decoder(self, topic: str) -> GenericDecoder:
        """Generic decoder for ``topic``: mcap_ros2 from the embedded schema, or JSON."""
        for f in self._files:
            dec = f.decoder(topic)
            if dec is not None:
                return dec
        raise IngestError(f"{self.path}: no channel named {topic!r}", path=self.path, field=topic)


class _McapFile:
    def __init__(self, path: Path, *, salvage: bool) -> None:
        self.path = path
        self.salvage = salvage
        self._lost_msgs: dict[int, int] = {}  # damaged chunk offset -> messages lost there
        try:
            with path.open("rb") as fh:
                self._buf: Any = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        except (OSError, ValueError) as err:
            raise IngestError(f"cannot read {path}: {err}", path=path) from err
        self.size = len(self._buf)
        if self._buf[:8] != MAGIC:
            raise IngestError(
                f"{path} does not start with the MCAP magic bytes: it is cut short or not an MCAP "
                "file; check that the copy is complete",
                path=path,
            )
        self.schemas: dict[int, tuple[str, str, bytes]] = {}  # id -> (name, encoding, data)
        self.channels: dict[int, tuple[str, int, str]] = {}  # id -> (topic, schema_id, encoding)
        self._summary: Any = None
        self._damage: _DamageError | None = None
        self._load_summary()

    # -- summary ------------------------------------------------------------------------------
    def close(self) -> None:
        """Release the file's memory map (left to the garbage collector while a view of it is
        still alive)."""
        with contextlib.suppress(BufferError):
            self._buf.close()

    def _load_summary(self) -> None:
        from mcap.exceptions import McapError
        from mcap.reader import SeekingReader

        try:
            with self.path.open("rb") as fh:
                summary = SeekingReader(fh, record_size_limit=self.size).get_summary()
        except (McapError, ValueError, KeyError, struct.error, EOFError, OSError) as err:
            self._damage = _DamageError(self.size, f"no valid footer or summary at the end ({err})")
            if not self.salvage:
                raise self._error(self._damage) from err
            self._scan_definitions()
            return
        if summary is not None:
            for sid, sch in summary.schemas.items():
                self.schemas[sid] = (sch.name, sch.encoding, bytes(sch.data))
            for cid, ch in summary.channels.items():
                self.channels[cid] = (ch.topic, ch.schema_id, ch.message_encoding)
        if summary is None or not summary.chunk_indexes:
            self._scan_definitions()
            return
        for c in summary.chunk_indexes:
            if c.chunk_start_offset + c.chunk_length > self.size:
                raise self._error(
                    _DamageError(c.chunk_start_offset, "a chunk index points past EOF")
                )
        self._summary = summary

    def lost(self) -> dict[str, int]:
        """Salvage counts of this file (empty when nothing was skipped)."""
        out: dict[str, int] = {}
        if self._lost_msgs:
            out["salvaged_lost"] = sum(self._lost_msgs.values())
            out["salvaged_damaged_chunks"] = len(self._lost_msgs)
        if self._damage is not None and self._summary is None:
            out["salvaged_bytes_lost"] = self.size - self._damage.offset
        return out

    def _error(self, dmg: _DamageError) -> IngestError:
        return IngestError(
            f"{self.path} is truncated or corrupt: {dmg.what}, at byte {dmg.offset} of "
            f"{self.size}; pass salvage=True (--salvage) to read the messages before the damage",
            path=self.path,
            value=dmg.offset,
        )

    def _msgtype(self, schema_id: int, encoding: str) -> str:
        if schema_id in self.schemas:
            return normalize_type(self.schemas[schema_id][0])
        return f"({encoding} without schema)"

    def topic_stats(self) -> list[TopicStats]:
        stats: dict[int, TopicStats] = {}
        for cid, (topic, sid, enc) in self.channels.items():
            stats[cid] = TopicStats(topic, self._msgtype(sid, enc), _encoding(enc))
        if self._summary is not None:
            self._index_stats(stats)
        else:
            for cid, log_ns, _ in self._linear(None):
                _count(stats, cid, log_ns)
        return list(stats.values())

    def _index_stats(self, stats: dict[int, TopicStats]) -> None:
        counts = (
            {}
            if self._summary.statistics is None
            else dict(self._summary.statistics.channel_message_counts)
        )
        for ci in self._summary.chunk_indexes:
            for cid, off in ci.message_index_offsets.items():
                if cid not in stats:
                    continue
                times = self._message_index_times(off)
                if times is None:  # no readable message index: chunk-level times
                    st = stats[cid]
                    st.first_ns = ci.message_start_time if st.count == 0 else st.first_ns
                    st.last_ns = max(st.last_ns, ci.message_end_time)
                    st.count = counts.get(cid, st.count)
                    continue
                if times.size == 0:
                    continue
                st = stats[cid]
                lo, hi = int(times.min()), int(times.max())
                st.first_ns = lo if st.count == 0 else min(st.first_ns, lo)
                st.last_ns = max(st.last_ns, hi)
                st.count += int(times.size)

    def _message_index_times(self, off: int) -> npt.NDArray[np.uint64] | None:
        """Log times (ns) listed in the MessageIndex record at ``off``; None if unreadable."""
        buf = self._buf
        if off + 15 > self.size or buf[off] != 0x07:
            return None
        n = _U32.unpack_from(buf, off + 11)[0] // 16
        if off + 15 + 16 * n > self.size:
            return None
        return np.frombuffer(buf, "<u8", count=2 * n, offset=off + 15)[0::2].copy()

    # -- messages -----------------------------------------------------------------------------
    def _channel_ids(self, topic: str) -> set[int]:
        return {cid for cid, (t, _, _) in self.channels.items() if t == topic}

    def batches(self, topic: str) -> Iterator[RawBatch]:
        ids = self._channel_ids(topic)
        if not ids:
            return
        batch = RawBatch()
        for _, log_ns, data in self._messages(ids):
            batch.log_ns.append(log_ns)
            batch.data.append(data)
            batch.nbytes += len(data)
            if batch.nbytes >= BATCH_BYTES:
                yield batch
                batch = RawBatch()
        if batch.data:
            yield batch

    def _messages(self, ids: set[int]) -> Iterator[tuple[int, int, bytes]]:
        if self._summary is None:
            yield from self._linear(ids)
            return
        for ci in self._summary.chunk_indexes:
            if ci.message_index_offsets and not ids.intersection(ci.message_index_offsets):
                continue
            try:
                records, base = self._chunk_records(ci.chunk_start_offset)
                found = list(_records(records, ids, base))
            except _DamageError as dmg:
                if not self.salvage:
                    raise self._error(dmg) from None
                lost = 0
                for cid in ids.intersection(ci.message_index_offsets):
                    times = self._message_index_times(ci.message_index_offsets[cid])
                    lost += 0 if times is None else int(times.size)
                key = ci.chunk_start_offset
                self._lost_msgs[key] = self._lost_msgs.get(key, 0) + lost
                continue
            for cid, log_ns, data in found:
                if cid in ids:
                    yield cid, log_ns, data

    def _chunk_records(self, start: int) -> tuple[Any, int]:
        buf = self._buf
        if start + 9 > self.size or buf[start] != _OP_CHUNK:
            raise _DamageError(start, "expected a chunk record")
        (length,) = _U64.unpack_from(buf, start + 1)
        end = start + 9 + length
        if end > self.size:
            raise _DamageError(start, "the chunk runs past the end of the file")
        return _decompress_chunk(buf, start + 9, end)

    def _linear(self, ids: set[int] | None) -> Iterator[tuple[int, int, bytes]]:
        """Every message record from the start; stops at damage (salvage) or raises."""
        buf, pos = self._buf, 8
        try:
            while pos < self.size:
                if pos + 9 > self.size:
                    raise _DamageError(pos, "a record header is cut short")
                op = buf[pos]
                (length,) = _U64.unpack_from(buf, pos + 1)
                end = pos + 9 + length
                if end > self.size:
                    raise _DamageError(pos, f"a record (opcode 0x{op:02x}) runs past the end")
                if op == _OP_DATA_END:
                    return
                if op == _OP_CHUNK:
                    records, base = _decompress_chunk(buf, pos + 9, end)
                    yield from _records(records, ids, base, self)
                elif op in (_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE):
                    yield from _records(buf[pos:end], ids, pos, self)
                pos = end
        except _DamageError as dmg:
            if not self.salvage:
                raise self._error(dmg) from None
            self._damage = dmg

    def _scan_definitions(self) -> None:
        for _ in self._linear(set()):
            pass

    def decoder(self, topic: str) -> GenericDecoder | None:
        for cid in self._channel_ids(topic):
            _, sid, enc = self.channels[cid]
            schema = self.schemas.get(sid)
            return _decoder_for(self.path, topic, enc, schema)
        return None


def _encoding(enc: str) -> str:
    return {"cdr": "cdr", "ros1": "ros1", "json": "json"}.get(enc, enc)


def _count(stats: dict[int, TopicStats], cid: int, log_ns: int) -> None:
    st = stats.get(cid)
    if st is None:
        return
    if st.count == 0:
        st.first_ns = st.last_ns = log_ns
    else:
        st.first_ns = min(st.first_ns, log_ns)
        st.last_ns = max(st.last_ns, log_ns)
    st.count += 1


def _zstd_error() -> type[Exception]:
    import zstandard

    err: type[Exception] = zstandard.ZstdError
    return err


def _decompress_chunk(buf: Any, pos: int, end: int) -> tuple[Any, int]:
    """Records of a chunk body ``buf[pos:end]``; returns (bytes, offset base for messages)."""
    if pos + 28 > end:
        raise _DamageError(pos, "chunk header cut short")
    usize, crc = _U64.unpack_from(buf, pos + 16)[0], _U32.unpack_from(buf, pos + 24)[0]
    compression, p = _str(buf, pos + 28, end)
    if p + 8 > end:
        raise _DamageError(p, "chunk records length cut short")
    (n,) = _U64.unpack_from(buf, p)
    if p + 8 + n > end:
        raise _DamageError(p, "chunk records run past the chunk")
    raw = buf[p + 8 : p + 8 + n]
    try:
        if compression == "":
            records = raw
        elif compression == "zstd":
            import zstandard

            records = zstandard.ZstdDecompressor().decompress(raw, max_output_size=usize)
        elif compression == "lz4":
            import lz4.frame

            records = lz4.frame.decompress(raw)
        else:
            raise _DamageError(
                pos, f"unsupported chunk compression {compression!r} (zstd, lz4, none)"
            )
    except _DamageError:
        raise
    except (_zstd_error(), RuntimeError, ValueError) as err:  # lz4.frame raises RuntimeError
        raise _DamageError(pos, f"the {compression} chunk does not decompress ({err})") from err
    if len(records) != usize:
        raise _DamageError(pos, f"chunk holds {len(records)} bytes, its header says {usize}")
    if crc and zlib.crc32(records) != crc:
        raise _DamageError(pos, "chunk CRC mismatch")
    return records, pos


def _records(
    buf: Any, ids: set[int] | None, base: int, defs: _McapFile | None = None
) -> Iterator[tuple[int, int, bytes]]:
    """(channel id, log time ns, payload) of the message records in ``buf``; schemas and
    channels found on the way are registered in ``defs`` (linear scans)."""
    pos, size = 0, len(buf)
    unpack_u64, unpack_u16 = _U64.unpack_from, _U16.unpack_from
    while pos < size:
        if pos + 9 > size:
            raise _DamageError(base + pos, "a record header is cut short")
        op = buf[pos]
        end = pos + 9 + unpack_u64(buf, pos + 1)[0]
        if end > size:
            raise _DamageError(base + pos, f"a record (opcode 0x{op:02x}) runs past its chunk")
        if op == _OP_MESSAGE:
            if end < pos + 31:
                raise _DamageError(base + pos, "message record too short")
            cid = unpack_u16(buf, pos + 9)[0]
            if ids is None or cid in ids:
                yield cid, unpack_u64(buf, pos + 15)[0], bytes(buf[pos + 31 : end])
        elif defs is not None and op == _OP_SCHEMA:
            sid = unpack_u16(buf, pos + 9)[0]
            name, p = _str(buf, pos + 11, end)
            enc, p = _str(buf, p, end)
            (n,) = _U32.unpack_from(buf, p) if p + 4 <= end else (end,)
            if p + 4 + n > end:
                raise _DamageError(base + pos, "schema data runs past the record")
            defs.schemas[sid] = (name, enc, bytes(buf[p + 4 : p + 4 + n]))
        elif defs is not None and op == _OP_CHANNEL:
            cid = unpack_u16(buf, pos + 9)[0]
            sid = unpack_u16(buf, pos + 11)[0]
            topic, p = _str(buf, pos + 13, end)
            enc, p = _str(buf, p, end)
            defs.channels[cid] = (topic, sid, enc)
        pos = end


def _decoder_for(
    path: Path, topic: str, encoding: str, schema: tuple[str, str, bytes] | None
) -> GenericDecoder:
    """The per-message decoder of a channel; a message that does not decode is an IngestError."""
    decode = _raw_decoder_for(path, topic, encoding, schema)

    def checked(data: bytes) -> object:
        try:
            return decode(data)
        except (ValueError, IndexError, KeyError, TypeError, UnicodeDecodeError) as err:
            raise IngestError(
                f"{path}: a message on {topic} does not decode ({type(err).__name__}: {err}); "
                "the recording is damaged",
                path=path,
                field=topic,
            ) from err
        except struct.error as err:
            raise IngestError(
                f"{path}: a message on {topic} is shorter than its type ({err}); the recording "
                "is damaged",
                path=path,
                field=topic,
            ) from err

    return checked


def _raw_decoder_for(
    path: Path, topic: str, encoding: str, schema: tuple[str, str, bytes] | None
) -> GenericDecoder:
    if encoding == "json":
        return _json_decode
    if encoding == "cdr":
        if schema is not None and schema[1] == "ros2msg" and schema[2]:
            from mcap.exceptions import McapError
            from mcap.records import Schema
            from mcap_ros2._vendor.rosidl_adapter.parser import InvalidSpecification
            from mcap_ros2.decoder import DecoderFactory

            rec = Schema(id=1, name=schema[0], encoding=schema[1], data=schema[2])
            try:
                fn = DecoderFactory().decoder_for("cdr", rec)
            except (McapError, InvalidSpecification, ValueError, KeyError) as err:
                raise IngestError(
                    f"{path}: the embedded definition of {schema[0]} on {topic} does not parse "
                    f"({err}); the recording's schema is damaged",
                    path=path,
                    field=topic,
                ) from err
            if fn is not None:
                return cast(GenericDecoder, fn)
        from gesturedata.ingest.msgdefs import typestore

        store, typ = typestore(2), normalize_type(schema[0]) if schema else ""
        if typ not in store.fielddefs:
            raise IngestError(
                f"{path}: {topic} carries {typ or 'an unnamed type'} without an embedded "
                "definition, and gesturedata has no copy of it; re-record with schemas",
                path=path,
                field=topic,
            )
        return lambda data: store.deserialize_cdr(data, typ)
    raise IngestError(
        f"{path}: {topic} uses message encoding {encoding!r}; gesturedata reads cdr and json",
        path=path,
        field=topic,
    )


def _json_decode(data: bytes) -> object:
    return json.loads(data)
