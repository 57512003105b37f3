"""ROS 1 ``.bag`` files and rosbag2 folders through rosbags' ``AnyReader``.

Message definitions embedded in the file are used when present; a bag without them (rosbag2
sqlite3 files written before ROS 2 Iron) falls back to :func:`gesturedata.ingest.msgdefs.typestore`.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from gesturedata.errors import IngestError
from gesturedata.ingest._common import (
    BATCH_BYTES,
    GenericDecoder,
    RawBatch,
    TopicStats,
    normalize_type,
)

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
    )


class BagSource:
    """Topics and raw messages of a ROS 1 bag or a rosbag2 folder.

    Parameters
    ----------
    path
        A ``.bag`` file or a rosbag2 folder (with ``metadata.yaml``).
    ros
        1 for a ROS 1 bag, 2 for rosbag2.
    """

    def __init__(self, path: Path, ros: int) -> None:
        from rosbags.highlevel import AnyReader

        from gesturedata.ingest.msgdefs import typestore

        self.path = path
        self.format = "ros1bag" if ros == 1 else "rosbag2"
        self.lost: dict[str, int] = {}
        self._errors = _reader_errors()
        try:
            self._reader: Any = AnyReader([path], default_typestore=typestore(ros))
            self._reader.open()
        except self._errors as err:
            raise self._error(err) from err
        self._conns = list(self._reader.connections)
        self._stats: list[TopicStats] | None = None

    def _error(self, err: BaseException) -> IngestError:
        what = "bag file" if self.format == "ros1bag" else "rosbag2 folder"
        return IngestError(
            f"{self.path} is not a readable {what}: {err or type(err).__name__}. It may be "
            "truncated or corrupt (a bag cut short loses its index at the end); re-copy it, or "
            "for MCAP storage pass salvage=True (--salvage) to read what precedes the damage",
            path=self.path,
        )

    def topics(self) -> list[TopicStats]:
        """Every topic with type, message count and log-time range (scans the timestamps)."""
        if self._stats is not None:
            return self._stats
        stats: dict[str, TopicStats] = {}
        for c in self._conns:
            enc = (
                "ros1"
                if self.format == "ros1bag"
                else getattr(c.ext, "serialization_format", "cdr")
            )
            stats.setdefault(c.topic, TopicStats(c.topic, normalize_type(c.msgtype), enc))
        try:
            for c, t, _ in self._reader.messages():
                st = stats[c.topic]
                if st.count == 0:
                    st.first_ns = st.last_ns = t
                st.first_ns, st.last_ns = min(st.first_ns, t), max(st.last_ns, t)
                st.count += 1
        except self._errors as err:
            raise self._error(err) from err
        self._stats = sorted(stats.values(), key=lambda s: s.name)
        return self._stats

    def batches(self, topic: str) -> Iterator[RawBatch]:
        """Raw messages of ``topic`` in batches of about :data:`BATCH_BYTES`, log-time order."""
        conns = [c for c in self._conns if c.topic == topic]
        if not conns:
            return
        batch = RawBatch()
        try:
            for _, t, data in self._reader.messages(connections=conns):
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
        conns = [c for c in self._conns if c.topic == topic]
        if not conns:
            raise IngestError(f"{self.path}: no topic named {topic!r}", path=self.path, field=topic)
        msgtype, reader, errors = conns[0].msgtype, self._reader, self._errors

        def decode(data: bytes) -> object:
            try:
                return reader.deserialize(data, msgtype)
            except errors as err:
                raise IngestError(
                    f"{self.path}: a {msgtype} message on {topic} does not deserialise ({err}); "
                    "the bag is damaged or its definition does not match",
                    path=self.path,
                    field=topic,
                ) from err

        return decode

    def close(self) -> None:
        """Close the underlying reader."""
        self._reader.close()
