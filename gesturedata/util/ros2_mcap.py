"""Messages of a rosbags typestore into an MCAP file: the ``ros2`` profile's channels and messages.

Schemas are ``ros2msg`` text generated from the typestore (dependencies appended after ``===``
separators, as rosbag2 writes them), messages CDR; each topic gets one channel at its first
message and its own sequence numbers from 0.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, Protocol

from mcap.writer import Writer

__all__ = ["Ros2Message", "add_ros2_messages"]


class Ros2Message(Protocol):
    """One message to write: its topic, ROS type name, log time (ns) and typestore object."""

    @property
    def topic(self) -> str: ...

    @property
    def msgtype(self) -> str: ...

    @property
    def log_ns(self) -> int: ...

    @property
    def msg(self) -> Any: ...


def add_ros2_messages(
    writer: Writer, messages: Iterable[Ros2Message], store: Any
) -> dict[str, int]:
    """Add ``messages`` (ROS 2 objects of the rosbags typestore ``store``) to a started
    ``writer``; the message count per topic."""
    channels: dict[str, int] = {}
    counts: dict[str, int] = {}
    for m in messages:
        if m.topic not in channels:
            text, _ = store.generate_msgdef(m.msgtype, ros_version=2)
            schema = writer.register_schema(m.msgtype, "ros2msg", text.encode())
            channels[m.topic] = writer.register_channel(m.topic, "cdr", schema)
        seq = counts.get(m.topic, 0)
        writer.add_message(
            channels[m.topic],
            log_time=m.log_ns,
            data=bytes(store.serialize_cdr(m.msg, m.msgtype)),
            publish_time=m.log_ns,
            sequence=seq,
        )
        counts[m.topic] = seq + 1
    return counts
