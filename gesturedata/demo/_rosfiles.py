"""Write message streams to a ROS 2 MCAP file (mcap's writer, CDR) or a ROS 1 bag (rosbags).

Both write atomically: into a temporary file beside the target, renamed into place at the end.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer
from rosbags.rosbag1 import Writer as Bag1Writer

from gesturedata.demo._stream_writers import Message
from gesturedata.util.files import atomic_file
from gesturedata.util.ros2_mcap import add_ros2_messages

__all__ = ["make_readable", "write_bag1", "write_mcap"]

_LIBRARY = "gesturedata demo"


def make_readable(path: Path) -> None:
    """Give a temporary file (created 0600 / folder 0700) the usual 0644 / 0755 permissions."""
    path.chmod(0o755 if path.is_dir() else 0o644)


def write_mcap(path: Path, messages: Iterable[Message], store: Any) -> dict[str, int]:
    """Write ``messages`` (ROS 2 objects of ``store``) as a ``ros2`` profile MCAP.

    Schemas are ``ros2msg`` text generated from the typestore (dependencies appended after
    ``===`` separators, as rosbag2 writes them); chunks are zstd-compressed.

    Returns
    -------
    Message count per topic.
    """
    with atomic_file(path) as tmp, tmp.open("wb") as fh:
        writer = Writer(fh, chunk_size=1 << 20, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library=_LIBRARY)
        counts = add_ros2_messages(writer, messages, store)
        writer.finish()  # type: ignore[no-untyped-call]  # mcap's writer lacks annotations
        make_readable(tmp)
    return counts


def write_bag1(path: Path, messages: Iterable[Message], store: Any) -> dict[str, int]:
    """Write ``messages`` (ROS 1 objects of ``store``) as a ROS 1 bag with LZ4 chunks.

    Returns
    -------
    Message count per topic.
    """
    counts: dict[str, int] = {}
    with atomic_file(path) as tmp:
        tmp.unlink()  # rosbags creates the file itself and refuses an existing one
        writer = Bag1Writer(tmp)
        writer.set_compression(Bag1Writer.CompressionFormat.LZ4)
        with writer:
            conns: dict[str, Any] = {}
            for m in messages:
                if m.topic not in conns:
                    conns[m.topic] = writer.add_connection(
                        m.topic, m.msgtype, typestore=store, callerid="/gesturedata_demo"
                    )
                writer.write(conns[m.topic], m.log_ns, store.serialize_ros1(m.msg, m.msgtype))
                counts[m.topic] = counts.get(m.topic, 0) + 1
        make_readable(tmp)
    return counts
