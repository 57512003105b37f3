"""Choosing which topics of a container to read, with errors that list what exists."""

from __future__ import annotations

from pathlib import Path

from gesturedata.errors import IngestError
from gesturedata.ingest._common import KEYPOINT_TYPES, KEYPOINTS_SCHEMA, TopicStats, role_of
from gesturedata.ingest.msgdefs import SKELETON_2D

SCHEMALESS_JSON = "(json without schema)"

__all__ = ["aux_topic", "group_name", "keypoint_topics", "list_topics", "no_keypoints_error"]


def list_topics(stats: list[TopicStats]) -> str:
    """``/a (pkg/msg/A), /b (pkg/msg/B)`` or ``no topics``."""
    if not stats:
        return "no topics"
    return ", ".join(f"{s.name} ({s.msgtype})" for s in stats)


def no_keypoints_error(path: Path, stats: list[TopicStats]) -> IngestError:
    """The error for a container without a keypoint (or joint-state) stream."""
    return IngestError(
        f"{path} has no keypoint stream; it has {list_topics(stats)}. gesturedata reads "
        f"keypoints from {', '.join(KEYPOINT_TYPES)}; pass --topic to pick one of these if it "
        "holds keypoints",
        path=path,
        field="topic",
    )


def _asked(path: Path, stats: list[TopicStats], name: str, field: str) -> TopicStats:
    """The topic ``name`` given by option ``field`` (``"topic"`` or an extra stream's role);
    an error that lists the topics when the container has none of that name."""
    by_name = {s.name: s for s in stats}
    if name in by_name:
        return by_name[name]
    asked_as = "" if field == "topic" else f" (asked as {field})"
    raise IngestError(
        f"{path} has no topic {name!r}{asked_as}; it has {list_topics(stats)}",
        path=path,
        field=field,
        value=name,
    )


def group_name(topics: list[TopicStats]) -> str:
    """Name for several ROS4HRI per-body topics read as one stream."""
    return "/humans/bodies/*/skeleton2d" if len(topics) > 1 else topics[0].name


def keypoint_topics(path: Path, stats: list[TopicStats], topic: str | None) -> list[TopicStats]:
    """The keypoint topic(s) to read: the one asked for, or the only candidate.

    Several ``hri_msgs/Skeleton2D`` topics (one per body) form one stream, a person slot each.
    """
    if topic is not None:
        st = _asked(path, stats, topic, "topic")
        if st.msgtype == SCHEMALESS_JSON:
            # a JSON channel without a schema: read as the project's keypoint channel when asked
            return [
                TopicStats(
                    st.name, KEYPOINTS_SCHEMA, st.encoding, st.count, st.first_ns, st.last_ns
                )
            ]
        if role_of(st.name, st.msgtype) != "keypoints":
            raise IngestError(
                f"{path}: topic {topic} carries {st.msgtype}, which gesturedata cannot read as "
                f"keypoints (it reads {', '.join(KEYPOINT_TYPES)})",
                path=path,
                field="topic",
                value=topic,
            )
        return [st]
    cands = [s for s in stats if role_of(s.name, s.msgtype) == "keypoints"]
    if not cands:
        return []
    skeletons = [s for s in cands if s.msgtype == SKELETON_2D]
    if len(skeletons) == len(cands):
        return skeletons
    if len(cands) > 1:
        raise IngestError(
            f"{path} has several keypoint streams: {list_topics(cands)}; pass topic=... "
            "(--topic) to pick one",
            path=path,
            field="topic",
        )
    return cands


def aux_topic(
    path: Path, stats: list[TopicStats], asked: str | None, role: str, *, near: str | None = None
) -> str | None:
    """The depth / camera_info / joint_states topic: the one asked for, else the first present
    (for camera info: preferably beside ``near``, the depth topic)."""
    if asked is not None:
        return _asked(path, stats, asked, role).name
    cands = [s.name for s in stats if role_of(s.name, s.msgtype) == role and s.count > 0]
    if not cands:
        return None
    if near is not None:
        base = near.rsplit("/", 1)[0]
        close = [c for c in cands if c.startswith(base + "/")]
        if close:
            return close[0]
    return cands[0]
