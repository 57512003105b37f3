"""ROS 1 ``.bag`` files and rosbag2 folders through rosbags' ``AnyReader``.

Message definitions embedded in the file are used when present; a bag without them (rosbag2
sqlite3 files written before ROS 2 Iron) falls back to :func:`gesturedata.ingest.msgdefs.typestore`.

A ROS 1 bag that rosbags cannot read (cut short, so without its index, or with a damaged chunk) is
scanned from the start by :mod:`gesturedata.ingest._ros1_salvage`: with ``salvage=True`` the
messages before the damage are served from that scan, otherwise the scan only says where the bag
breaks in the error. A bag whose header declares more connections than
:data:`~gesturedata.ingest._reader_limits.MAX_BAG_CONNECTIONS` is refused before rosbags reads them
(with ``salvage=True`` it is scanned, up to the limit).
"""

from __future__ import annotations

import contextlib
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from gesturedata.errors import IngestError
from gesturedata.ingest._common import (
    BATCH_BYTES,
    GenericDecoder,
    RawBatch,
    TopicStats,
    normalize_type,
)
from gesturedata.ingest._reader_limits import MAX_BAG_CONNECTIONS, check_regular
from gesturedata.ingest._ros1_salvage import (
    SalvagedBag,
    SalvagedConnection,
    bag_header,
    scan_bag,
)
from gesturedata.ingest._rosbag2 import (
    Sqlite3Storage,
    cross_check,
    metadata,
    storage_files,
    yaml_counts,
)
from gesturedata.ingest.msgdefs import store_for

__all__ = ["BagSource"]


def _reader_errors() -> tuple[type[BaseException], ...]:
    from rosbags.highlevel import AnyReaderError
    from rosbags.rosbag1 import ReaderError as Reader1Error
    from rosbags.rosbag2 import ReaderError as Reader2Error
    from rosbags.serde import SerdeError
    from rosbags.typesys.base import TypesysError

    return (
        AnyReaderError,
        Reader1Error,
        Reader2Error,
        SerdeError,
        TypesysError,
        struct.error,
        ValueError,
        KeyError,
        IndexError,
        EOFError,
        OSError,
        UnicodeDecodeError,
        RuntimeError,  # lz4.frame's error for a corrupt frame in a chunk
    )


def _says(err: BaseException) -> str:
    """An error's message without a trailing full stop (its class name when it has none)."""
    return str(err).rstrip(".") or type(err).__name__


class BagSource:
    """Topics and raw messages of a ROS 1 bag or a rosbag2 folder.

    Parameters
    ----------
    path
        A ``.bag`` file or a rosbag2 folder (with ``metadata.yaml``).
    ros
        1 for a ROS 1 bag, 2 for rosbag2.
    salvage
        ROS 1 only: when rosbags cannot read the bag, serve the messages that a linear scan
        recovers before the damage; :attr:`lost` then says what was lost
        (``salvaged_lost`` messages when the bag's index says how many it held,
        ``salvaged_damaged_chunks``, ``salvaged_bytes_lost`` after the first broken record).
    """

    def __init__(self, path: Path, ros: int, *, salvage: bool = False) -> None:
        from rosbags.highlevel import AnyReader

        from gesturedata.ingest.msgdefs import typestore

        self.path = path
        self.format = "ros1bag" if ros == 1 else "rosbag2"
        self.counts_from = "scan"
        self.lost: dict[str, int] = {}
        self._sqlite: Sqlite3Storage | None = None
        self._stated: dict[str, int] | None = None
        if ros == 2:
            info = metadata(path)
            self._stated = yaml_counts(info)
            compressed = str(info.get("compression_mode") or "").lower() not in ("", "none")
            if info.get("storage_identifier") == "sqlite3" and not compressed:
                self._sqlite = Sqlite3Storage(path, storage_files(path, info, ".db3"))
        else:
            check_regular(path, "ROS 1 bag")
        self._errors = _reader_errors()
        self._salvage = salvage and ros == 1
        self._salvaged: SalvagedBag | None = None
        self._stats: list[TopicStats] | None = None
        self._reader: Any = None
        self._raw_stores: dict[str, Any] | None = None  # msgtype -> typestore (raw ROS 1 path)
        if ros == 1:
            over = _connections_over_limit(path)
            if over is not None:
                if not self._salvage:
                    raise over
                self._use_scan(over)  # the scan stops at the limit, keeping what precedes
                return
        open_errors: tuple[type[BaseException], ...] = (*self._errors, AssertionError)
        try:
            try:
                self._reader = AnyReader([path], default_typestore=typestore(ros))
                self._reader.open()
            except open_errors as err:
                if self._sqlite is not None:
                    # rosbags cannot open this sqlite3 bag (a version's assertion on the
                    # definitions, an unknown serialization format): the storage is read here
                    # and definitions come from its message_definitions table
                    self._close_reader()
                elif ros == 1 and _definition_error(err):
                    # a definition embedded in the bag does not parse (rosbags' own test bags
                    # carry a fake one): read the raw messages, decode with a per-type store
                    self._open_raw_ros1()
                else:
                    raise
            self._conns = [] if self._reader is None else list(self._reader.connections)
            if self._salvage:
                self._stats = self._scan_stats()  # reads every chunk: damage shows up here
        except self._errors as err:
            if not self._salvage:
                raise self._error(err) from err
            self._use_scan(err)

    def _close_reader(self) -> None:
        if self._reader is not None and getattr(self._reader, "isopen", False):
            with contextlib.suppress(Exception):
                self._reader.close()
        self._reader = None

    def _open_raw_ros1(self) -> None:
        from rosbags.rosbag1 import Reader

        self._close_reader()
        self._reader = Reader(self.path)
        self._reader.open()
        self._raw_stores = {}
        for c in self._reader.connections:
            text = getattr(c.msgdef, "data", c.msgdef)
            if c.msgtype not in self._raw_stores:
                self._raw_stores[c.msgtype] = store_for(str(text or ""), c.msgtype, 1)

    def _error(self, err: BaseException) -> IngestError:
        if self.format == "ros1bag":
            where = ""
            try:
                scanned = scan_bag(self.path, keep=False)
            except OSError:
                scanned = None
            if scanned is not None and scanned.damaged:
                where = f" It breaks {scanned.where()}."
            return IngestError(
                f"{self.path} is not a readable bag file: {_says(err)}.{where} "
                "It may be truncated or corrupt (a bag cut short loses its index at the end); "
                "re-copy it, or pass salvage=True (--salvage) to read the messages before the "
                "damage",
                path=self.path,
            )
        return IngestError(
            f"{self.path} is not a readable rosbag2 folder: {_says(err)}. It may "
            "be truncated or corrupt; re-copy it, or for MCAP storage pass salvage=True "
            "(--salvage) to read what precedes the damage",
            path=self.path,
        )

    def _use_scan(self, err: BaseException) -> None:
        """Switch to the linear scan of :func:`scan_bag` after rosbags failed with ``err``."""
        if self._reader is not None and getattr(self._reader, "isopen", False):
            self._reader.close()
        self._reader = None
        try:
            scanned = scan_bag(self.path)
        except OSError as os_err:
            raise self._error(os_err) from os_err
        if not scanned.connections:
            raise IngestError(
                f"{self.path}: nothing is readable before the damage; the bag breaks "
                f"{scanned.where()} (rosbags: {_says(err)}). Re-copy the file",
                path=self.path,
            ) from err
        self._salvaged = scanned
        self.lost = scanned.lost()
        self._stats = _salvaged_stats(scanned)

    def topics(self) -> list[TopicStats]:
        """Every topic with type, message count and log-time range (scans the timestamps)."""
        if self._stats is None:
            try:
                self._stats = self._scan_stats()
            except self._errors as err:
                raise self._error(err) from err
        return self._stats

    def _scan_stats(self) -> list[TopicStats]:
        if self._sqlite is not None:
            found = self._sqlite.stats()
            for st in found.values():
                st.msgtype = normalize_type(st.msgtype)
            out = sorted(found.values(), key=lambda s: s.name)
            cross_check(self.path, out, self._stated or {})
            return out
        stats: dict[str, TopicStats] = {}
        for c in self._conns:
            enc = (
                "ros1"
                if self.format == "ros1bag"
                else getattr(c.ext, "serialization_format", "cdr")
            )
            stats.setdefault(c.topic, TopicStats(c.topic, normalize_type(c.msgtype), enc))
        for c, t, _ in self._reader.messages():
            st = stats[c.topic]
            if st.count == 0:
                st.first_ns = st.last_ns = t
            st.first_ns, st.last_ns = min(st.first_ns, t), max(st.last_ns, t)
            st.count += 1
        out = sorted(stats.values(), key=lambda s: s.name)
        if self._stated is not None:
            cross_check(self.path, out, self._stated)
        return out

    def batches(self, topic: str) -> Iterator[RawBatch]:
        """Raw messages of ``topic`` in batches of about :data:`BATCH_BYTES`, log-time order."""
        if self._salvaged is not None:
            yield from _salvaged_batches(self._salvaged, topic)
            return
        conns = [c for c in self._conns if c.topic == topic]
        if not conns and self._sqlite is None:
            return
        batch = RawBatch()
        try:
            found: Iterator[tuple[Any, int, bytes]] = (
                self._reader.messages(connections=conns)
                if self._sqlite is None
                else ((None, t, d) for t, d in self._sqlite.messages(topic))
            )
            for _, t, data in found:
                batch.log_ns.append(t)
                batch.data.append(bytes(data))
                batch.nbytes += len(data)
                if batch.nbytes >= BATCH_BYTES:
                    yield batch
                    batch = RawBatch()
        except self._errors as err:
            raise self._error(err) from err
        if batch.data:
            yield batch

    def decoder(self, topic: str) -> GenericDecoder:
        """rosbags' deserialiser for ``topic``'s type, with the bag's own definitions."""
        if self._salvaged is not None:
            found = [c for c in self._salvaged.connections.values() if c.topic == topic]
            if not found:
                raise IngestError(
                    f"{self.path}: no topic named {topic!r}", path=self.path, field=topic
                )
            msgtype = normalize_type(found[0].msgtype)
            deserialize = _embedded_store(found[0], msgtype).deserialize_ros1
        elif self._reader is None and self._sqlite is not None:
            msgtype, deserialize = self._sqlite.deserializer(topic)
        else:
            conns = [c for c in self._conns if c.topic == topic]
            if not conns:
                raise IngestError(
                    f"{self.path}: no topic named {topic!r}", path=self.path, field=topic
                )
            msgtype = conns[0].msgtype
            if self._raw_stores is not None:
                deserialize = self._raw_stores[msgtype].deserialize_ros1
            else:
                deserialize = self._reader.deserialize
        errors = self._errors

        def decode(data: bytes) -> object:
            try:
                return deserialize(data, msgtype)
            except errors as err:
                raise IngestError(
                    f"{self.path}: a {msgtype} message on {topic} does not deserialise ({err}); "
                    "the bag is damaged or its definition does not match",
                    path=self.path,
                    field=topic,
                ) from err

        return decode

    def close(self) -> None:
        """Close the underlying reader (nothing to close after a salvage scan)."""
        if self._reader is not None:
            self._reader.close()


def _connections_over_limit(path: Path) -> IngestError | None:
    """The error for a ROS 1 bag whose header declares more connections than
    :data:`~gesturedata.ingest._reader_limits.MAX_BAG_CONNECTIONS` (rosbags would read and parse
    each one's definition, ~0.1-0.3 ms apiece), else None."""
    header = bag_header(path)
    n = 0 if header is None else header["conn_count"]
    if n <= MAX_BAG_CONNECTIONS:
        return None
    return IngestError(
        f"{path}: the bag header declares {n} connections, over gesturedata's limit "
        f"MAX_BAG_CONNECTIONS = {MAX_BAG_CONNECTIONS} (a recording of a large robot has a few "
        "thousand): the bag is damaged or hostile. Re-copy it, or pass salvage=True "
        f"(--salvage) to read the messages of its first {MAX_BAG_CONNECTIONS} connections",
        path=path,
        value=n,
    )


def _salvaged_stats(bag: SalvagedBag) -> list[TopicStats]:
    stats: dict[str, TopicStats] = {}
    for c in bag.connections.values():
        st = stats.setdefault(c.topic, TopicStats(c.topic, normalize_type(c.msgtype), "ros1"))
        if not c.log_ns:
            continue
        lo, hi = min(c.log_ns), max(c.log_ns)
        st.first_ns = lo if st.count == 0 else min(st.first_ns, lo)
        st.last_ns = hi if st.count == 0 else max(st.last_ns, hi)
        st.count += len(c.log_ns)
    return sorted(stats.values(), key=lambda s: s.name)


def _salvaged_batches(bag: SalvagedBag, topic: str) -> Iterator[RawBatch]:
    """The recovered messages of ``topic`` (all its connections), stably sorted by log time."""
    conns = [c for c in bag.connections.values() if c.topic == topic]
    times = np.concatenate([np.asarray(c.log_ns, np.int64) for c in conns])
    datas = [d for c in conns for d in c.data]
    batch = RawBatch()
    for k in np.argsort(times, kind="stable").tolist():
        data = datas[k]
        batch.log_ns.append(int(times[k]))
        batch.data.append(data)
        batch.nbytes += len(data)
        if batch.nbytes >= BATCH_BYTES:
            yield batch
            batch = RawBatch()
    if batch.data:
        yield batch


def _definition_error(err: BaseException) -> bool:
    """True when rosbags refused a bag because an embedded message definition does not parse."""
    from rosbags.typesys.base import TypesysError

    seen: BaseException | None = err
    while seen is not None:
        if isinstance(seen, TypesysError) or "Could not parse" in str(seen):
            return True
        seen = seen.__cause__ or seen.__context__
    return False


def _embedded_store(conn: SalvagedConnection, msgtype: str) -> Any:
    """A typestore with ``conn``'s embedded definition, or the project's own when it has none
    (or it does not parse)."""
    return store_for(conn.msgdef, msgtype, 1)
