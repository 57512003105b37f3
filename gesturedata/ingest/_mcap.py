"""MCAP container reader: the summary through the ``mcap`` library, message records by offset.

The summary (schemas, channels, statistics, chunk indexes) is read with :mod:`mcap`; message
records are then taken straight out of each chunk (one ``struct.unpack_from`` per record instead
of one Python object per record), which keeps a full read within a small factor of a bare scan.
Files without a summary, and damaged files read with ``salvage=True``, are scanned record by
record from the start until the damage. A JSON message longer than
:data:`~gesturedata.ingest._reader_limits.MAX_JSON_MESSAGE_BYTES` is refused inside its chunk,
before it is copied out or parsed.
"""

from __future__ import annotations

import contextlib
import io
import mmap
import struct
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
from gesturedata.ingest._mcap_batches import ahead, fill
from gesturedata.ingest._mcap_records import (
    OP_CHANNEL,
    OP_CHUNK,
    OP_DATA_END,
    OP_FOOTER,
    OP_MESSAGE,
    OP_SCHEMA,
    DamageError,
    decompress_chunk,
    largest_payload,
    message_lists,
    records,
)
from gesturedata.ingest._reader_limits import MAX_JSON_MESSAGE_BYTES, os_error_text

__all__ = ["MAGIC", "McapSource"]

MAGIC = b"\x89MCAP0\r\n"

_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")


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
    stated
        Message counts per topic that a rosbag2 ``metadata.yaml`` states: a topic whose count
        differs is warned about with both numbers.
    """

    format = "mcap"

    def __init__(
        self,
        paths: list[Path],
        shown: Path,
        *,
        salvage: bool = False,
        stated: dict[str, int] | None = None,
    ) -> None:
        self.path = shown
        self.salvage = salvage
        self._stated = stated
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
        out = sorted(merged.values(), key=lambda t: t.name)
        if self._stated is not None:
            from gesturedata.ingest._rosbag2 import cross_check

            cross_check(self.path, out, self._stated)
        return out

    def batches(self, topic: str, part: tuple[int, int] | None = None) -> Iterator[RawBatch]:
        """Raw messages of ``topic`` in batches of about :data:`BATCH_BYTES`, file order.
        ``part=(i, n)``: only the ``i``-th of ``n`` runs of consecutive indexed chunks (one file
        with a summary only, see :meth:`indexed_chunks`)."""
        if part is not None:
            yield from self._files[0].batches(topic, part)
            return
        for f in self._files:
            yield from f.batches(topic)

    def indexed_chunks(self, topic: str) -> int:
        """Indexed chunks that may hold ``topic`` when this is one file with a summary (which
        ``batches(topic, part)`` splits), else 0."""
        if len(self._files) != 1 or self._files[0]._summary is None:
            return 0
        return len(self._files[0].wanted_chunks(self._files[0]._channel_ids(topic)))

    def decoder(self, topic: str) -> GenericDecoder:
        """Generic decoder for ``topic``: mcap_ros2 from the embedded schema, or JSON."""
        for f in self._files:
            dec = f.decoder(topic)
            if dec is not None:
                return dec
        raise IngestError(f"{self.path}: no channel named {topic!r}", path=self.path, field=topic)

    @property
    def counts_from(self) -> str:
        """Where the message counts come from: ``message_index``, ``statistics`` or ``scan``
        (several, comma-separated, when the files of a split bag differ)."""
        seen = dict.fromkeys(f.counts_from for f in self._files)
        return ",".join(seen)


class _McapFile:
    def __init__(self, path: Path, *, salvage: bool) -> None:
        self.path = path
        self.salvage = salvage
        self._lost_msgs: dict[int, int] = {}  # damaged chunk offset -> messages lost there
        try:
            with path.open("rb") as fh:
                self._buf: Any = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        except OSError as err:
            raise IngestError(os_error_text(path, err), path=path) from err
        except ValueError as err:  # mmap of an empty file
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
        self._damage: DamageError | None = None
        self._scanned: dict[int, list[int]] | None = None  # cid -> [count, first, last]
        self.counts_from = "scan"
        self._load_summary()

    # -- summary ------------------------------------------------------------------------------
    def close(self) -> None:
        """Release the file's memory map (left to the garbage collector while a view of it is
        still alive)."""
        with contextlib.suppress(BufferError):
            self._buf.close()

    def _load_summary(self) -> None:
        from mcap.reader import SeekingReader

        try:
            with self.path.open("rb") as fh:
                summary = SeekingReader(fh, record_size_limit=self.size).get_summary()
        except Exception as err:  # the library's errors (any kind) on a damaged summary
            self._damage = DamageError(self.size, f"no valid footer or summary at the end ({err})")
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
                    DamageError(c.chunk_start_offset, "a chunk index points past EOF")
                )
        self._summary = summary
        indexed = all(ci.message_index_offsets for ci in summary.chunk_indexes)
        stats = summary.statistics
        if indexed:
            self.counts_from = "message_index"
        elif stats is not None and stats.channel_message_counts and self._stats_plausible():
            self.counts_from = "statistics"
        if self._definitions_missing() or self.counts_from == "scan":
            # definitions only inside the chunks (no repeated channels / schemas in the summary)
            # or nothing to count with: one pass over every chunk, which also counts exactly
            self._scan_chunks()
            self.counts_from = "scan"

    def _stats_plausible(self) -> bool:
        """The Statistics counts fit in the chunks (a message record is at least 31 bytes);
        a record claiming more is not trusted (the chunks are scanned instead)."""
        room = sum(int(ci.uncompressed_size) for ci in self._summary.chunk_indexes) // 31
        claimed = sum(int(n) for n in self._summary.statistics.channel_message_counts.values())
        return claimed <= room

    def _definitions_missing(self) -> bool:
        """True when the summary lacks a channel or schema that the file uses."""
        s = self._summary
        used: set[int] = set()
        for ci in s.chunk_indexes:
            used.update(ci.message_index_offsets)
        if s.statistics is not None:
            used.update(s.statistics.channel_message_counts)
            if s.statistics.channel_count > len(self.channels):
                return True
            if s.statistics.schema_count > len(self.schemas):
                return True
        if not self.channels or not used.issubset(self.channels):
            return True
        return any(sid != 0 and sid not in self.schemas for _, sid, _ in self.channels.values())

    def _scan_chunks(self) -> None:
        """Register the schemas and channels of every chunk and count its messages."""
        counts: dict[int, list[int]] = {}
        for ci in self._summary.chunk_indexes:
            try:
                data, base = self._chunk_records(ci.chunk_start_offset)
                for cid, log_ns, _ in records(data, None, base, self):
                    have = counts.get(cid)
                    if have is None:
                        counts[cid] = [1, log_ns, log_ns]
                    else:
                        have[0] += 1
                        have[1] = log_ns if log_ns < have[1] else have[1]
                        have[2] = log_ns if log_ns > have[2] else have[2]
            except DamageError as dmg:
                if not self.salvage:
                    raise self._error(dmg) from None
                self._lost_msgs.setdefault(ci.chunk_start_offset, 0)
        self._scanned = counts

    def lost(self) -> dict[str, int]:
        """Salvage counts of this file (empty when nothing was skipped)."""
        out: dict[str, int] = {}
        if self._lost_msgs:
            out["salvaged_lost"] = sum(self._lost_msgs.values())
            out["salvaged_damaged_chunks"] = len(self._lost_msgs)
        if self._damage is not None and self._summary is None:
            out["salvaged_bytes_lost"] = self.size - self._damage.offset
        return out

    def _error(self, dmg: DamageError) -> IngestError:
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
        if self._summary is None:
            for cid, log_ns, _ in self._linear(None):
                _count(stats, cid, log_ns)
        elif self._scanned is not None:
            for cid, (n, lo, hi) in self._scanned.items():
                if cid in stats:
                    stats[cid].count, stats[cid].first_ns, stats[cid].last_ns = n, lo, hi
        elif self.counts_from == "statistics":
            st = self._summary.statistics
            for cid, n in st.channel_message_counts.items():
                if cid in stats and n:
                    # the Statistics record has only the file's time range, not per channel
                    s = stats[cid]
                    s.count, s.first_ns, s.last_ns = n, st.message_start_time, st.message_end_time
        else:
            self._index_stats(stats)
        return list(stats.values())

    def _index_stats(self, stats: dict[int, TopicStats]) -> None:
        for ci in self._summary.chunk_indexes:
            for cid, off in ci.message_index_offsets.items():
                if cid not in stats:
                    continue
                times = self._message_index_times(off, ci)
                if times.size == 0:
                    continue
                st = stats[cid]
                lo, hi = int(times.min()), int(times.max())
                st.first_ns = lo if st.count == 0 else min(st.first_ns, lo)
                st.last_ns = max(st.last_ns, hi)
                st.count += int(times.size)

    def _message_index_times(self, off: int, ci: Any) -> npt.NDArray[np.uint64]:
        """Log times (ns) listed in the MessageIndex record at ``off``."""
        buf = self._buf
        if off + 15 > self.size or buf[off] != 0x07:
            raise self._error(DamageError(off, "a chunk index points to no message index"))
        n = _U32.unpack_from(buf, off + 11)[0] // 16
        if off + 15 + 16 * n > self.size:
            raise self._error(DamageError(off, "a message index runs past the end of the file"))
        return np.frombuffer(buf, "<u8", count=2 * n, offset=off + 15)[0::2].copy()

    # -- messages -----------------------------------------------------------------------------
    def _channel_ids(self, topic: str) -> set[int]:
        return {cid for cid, (t, _, _) in self.channels.items() if t == topic}

    def batches(self, topic: str, part: tuple[int, int] | None = None) -> Iterator[RawBatch]:
        ids = self._channel_ids(topic)
        if not ids:
            return
        batch = RawBatch()
        if self._summary is None:
            if part is not None:
                raise ValueError("only an indexed MCAP file is read in parts")
            for _, log_ns, data in self._linear(ids):
                batch.log_ns.append(log_ns)
                batch.data.append(data)
                batch.nbytes += len(data)
                if batch.nbytes >= BATCH_BYTES:
                    yield batch
                    batch = RawBatch()
        else:
            for times, datas in self._chunk_messages(ids, part):
                full, batch = fill(batch, times, datas, BATCH_BYTES)
                yield from full
        if batch.data:
            yield batch

    def wanted_chunks(self, ids: set[int]) -> list[Any]:
        """The chunk indexes (summary order) of chunks that may hold ``ids``."""
        return [
            ci
            for ci in self._summary.chunk_indexes
            if not ci.message_index_offsets or ids.intersection(ci.message_index_offsets)
        ]

    def _chunk_messages(
        self, ids: set[int], part: tuple[int, int] | None = None
    ) -> Iterator[tuple[list[int], list[bytes]]]:
        """Per indexed chunk (summary order) that may hold ``ids``: its messages of ``ids``
        (``part=(i, n)``: of the ``i``-th of ``n`` runs of those chunks only). The next chunk is
        read and decompressed in a thread meanwhile (see
        :func:`~gesturedata.ingest._mcap_batches.ahead`)."""
        wanted = self.wanted_chunks(ids)
        if part is not None:
            i, n = part
            wanted = wanted[i * len(wanted) // n : (i + 1) * len(wanted) // n]
        for ci, chunk in ahead(wanted, lambda ci: self._chunk_records(ci.chunk_start_offset)):
            try:
                data, base = chunk()
                self._check_json_sizes(data, ids, base)
                found = message_lists(data, ids, base)
            except DamageError as dmg:
                if not self.salvage:
                    raise self._error(dmg) from None
                lost = 0
                for cid in ids.intersection(ci.message_index_offsets):
                    with contextlib.suppress(IngestError):
                        lost += self._message_index_times(ci.message_index_offsets[cid], ci).size
                key = ci.chunk_start_offset
                self._lost_msgs[key] = self._lost_msgs.get(key, 0) + lost
                continue
            yield found

    def _chunk_records(self, start: int) -> tuple[Any, int]:
        buf = self._buf
        if start + 9 > self.size or buf[start] != OP_CHUNK:
            raise DamageError(start, "expected a chunk record")
        (length,) = _U64.unpack_from(buf, start + 1)
        end = start + 9 + length
        if end > self.size:
            raise DamageError(start, "the chunk runs past the end of the file")
        return decompress_chunk(buf, start + 9, end)

    def _linear(self, ids: set[int] | None) -> Iterator[tuple[int, int, bytes]]:
        """Every message record from the start up to the DataEnd or Footer record; stops at
        damage (salvage) or raises."""
        buf, pos = self._buf, 8
        try:
            while pos < self.size:
                if pos + 9 > self.size:
                    raise DamageError(pos, "a record header is cut short")
                op = buf[pos]
                (length,) = _U64.unpack_from(buf, pos + 1)
                end = pos + 9 + length
                if end > self.size:
                    raise DamageError(pos, f"a record (opcode 0x{op:02x}) runs past the end")
                if op in (OP_DATA_END, OP_FOOTER):
                    return
                if op == OP_CHUNK:
                    data, base = decompress_chunk(buf, pos + 9, end)
                    if ids:
                        self._check_json_sizes(data, ids, base)
                    yield from records(data, ids, base, self)
                elif op in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE):
                    yield from records(buf[pos:end], ids, pos, self)
                pos = end
        except DamageError as dmg:
            if not self.salvage:
                raise self._error(dmg) from None
            self._damage = dmg

    def _check_json_sizes(self, data: Any, ids: set[int], base: int) -> None:
        """Refuse a message of a JSON channel of ``ids`` in the decompressed chunk ``data`` that
        is longer than :data:`~gesturedata.ingest._reader_limits.MAX_JSON_MESSAGE_BYTES`, in place
        (its copy and its parse would cost several times its size)."""
        if len(data) <= MAX_JSON_MESSAGE_BYTES:
            return
        json_ids = {c for c in ids if self.channels.get(c, ("", 0, ""))[2] == "json"}
        if not json_ids:
            return
        start, stop = largest_payload(data, json_ids)
        if stop - start <= MAX_JSON_MESSAGE_BYTES:
            return
        from gesturedata.ingest._jsonkp import refusal

        topic = self.channels[next(iter(json_ids))][0]
        raise IngestError(
            f"{self.path}: a JSON message on {topic} in the chunk at byte {base} "
            f"{refusal(data, start, stop)}; no real recording comes near this: the file is "
            "damaged or hostile (nothing of it was parsed)",
            path=self.path,
            field=topic,
            value=stop - start,
        )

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
            said = io.StringIO()  # the vendored rosidl parser prints to stderr before it raises
            try:
                with contextlib.redirect_stderr(said), contextlib.redirect_stdout(said):
                    fn = DecoderFactory().decoder_for("cdr", rec)
            except (McapError, InvalidSpecification, ValueError, KeyError) as err:
                printed = " ".join(said.getvalue().split())
                raise IngestError(
                    f"{path}: the embedded definition of {schema[0]} on {topic} does not parse "
                    f"({err}{'; the parser says: ' + printed[:300] if printed else ''}); the "
                    "recording's schema is damaged",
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
    import orjson

    return orjson.loads(data)
