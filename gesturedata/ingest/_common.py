"""Shared pieces of the readers: topic descriptions, message-type roles, batches of raw messages."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

from gesturedata.ingest.msgdefs import OPENPOSE_HUMAN_LIST, SKELETON_2D

__all__ = [
    "BATCH_BYTES",
    "KEYPOINTS_SCHEMA",
    "KEYPOINT_TYPES",
    "RawBatch",
    "Source",
    "TopicStats",
    "normalize_type",
    "role_of",
]

KEYPOINTS_SCHEMA = "gesturedata/Keypoints"
"""Schema name of the project's own JSON keypoint channel (see ``docs/ingest.md``)."""

KEYPOINT_TYPES = (OPENPOSE_HUMAN_LIST, SKELETON_2D, KEYPOINTS_SCHEMA)
DEPTH_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
JOINT_STATE = "sensor_msgs/msg/JointState"

BATCH_BYTES = 1 << 20
"""Raw payload bytes gathered before a batch is decoded (about one default MCAP chunk)."""


def normalize_type(name: str) -> str:
    """``pkg/Type`` or ``pkg/msg/Type`` -> ``pkg/msg/Type`` (other names unchanged)."""
    parts = name.split("/")
    if len(parts) == 2 and parts[0] != "gesturedata":
        return f"{parts[0]}/msg/{parts[1]}"
    return name


def role_of(topic: str, msgtype: str) -> str | None:
    """What the toolkit can read a topic as: keypoints, depth, camera_info, joint_states or None.

    Images count as depth when the topic name says ``depth`` (drivers publish depth under
    ``.../depth/...`` or ``..._depth...``); other images are listed but not read.
    """
    if msgtype in KEYPOINT_TYPES:
        return "keypoints"
    if msgtype in DEPTH_TYPES and "depth" in topic.lower():
        return "depth"
    if msgtype == CAMERA_INFO:
        return "camera_info"
    if msgtype == JOINT_STATE:
        return "joint_states"
    return None


@dataclass
class TopicStats:
    """One topic or channel of a container, as found in its index or by a scan.

    ``first_ns`` / ``last_ns`` are log times in ns since the Unix epoch (0 when empty);
    ``encoding`` is ``"cdr"``, ``"ros1"``, ``"json"`` or what the file says.
    """

    name: str
    msgtype: str
    encoding: str
    count: int = 0
    first_ns: int = 0
    last_ns: int = 0


@dataclass
class RawBatch:
    """Raw messages of one topic: log times (ns) and serialised payloads, in file order."""

    log_ns: list[int] = field(default_factory=list)
    data: list[bytes] = field(default_factory=list)
    nbytes: int = 0


class Source(Protocol):
    """What every container reader offers to :func:`gesturedata.ingest.read`."""

    path: Path
    format: str

    @property
    def lost(self) -> dict[str, int]:
        """Counts of what salvage skipped."""
        ...

    def topics(self) -> list[TopicStats]:
        """Every topic with type, encoding, count and first/last log time."""
        ...

    def batches(self, topic: str) -> Iterator[RawBatch]:
        """Raw messages of ``topic`` in batches of about :data:`BATCH_BYTES`."""
        ...

    def decoder(self, topic: str) -> GenericDecoder:
        """Generic decoder (payload -> message object) for ``topic``."""
        ...


class GenericDecoder(Protocol):
    def __call__(self, data: bytes) -> object: ...
