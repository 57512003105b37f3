"""Choosing topics: the topic asked for must exist, and the error lists what does."""

from __future__ import annotations

from pathlib import Path

import pytest

from gesturedata.errors import IngestError
from gesturedata.ingest._common import KEYPOINTS_SCHEMA, TopicStats
from gesturedata.ingest._pick import aux_topic, keypoint_topics

_STATS = [
    TopicStats("/chatter", "std_msgs/msg/String", "cdr", 3, 0, 1),
    TopicStats("/camera/depth/image_rect_raw", "sensor_msgs/msg/Image", "cdr", 2, 0, 1),
]


def test_missing_keypoint_topic_lists_the_topics() -> None:
    with pytest.raises(IngestError) as err:
        keypoint_topics(Path("a.mcap"), _STATS, "/nope")
    assert str(err.value) == (
        "a.mcap has no topic '/nope'; it has /chatter (std_msgs/msg/String), "
        "/camera/depth/image_rect_raw (sensor_msgs/msg/Image)"
    )
    assert (err.value.field, err.value.value) == ("topic", "/nope")


def test_missing_extra_stream_says_which_option_asked() -> None:
    with pytest.raises(IngestError) as err:
        aux_topic(Path("a.mcap"), _STATS, "/nope", "depth")
    assert str(err.value).startswith("a.mcap has no topic '/nope' (asked as depth); it has ")
    assert (err.value.field, err.value.value) == ("depth", "/nope")


def test_asked_topics_are_returned() -> None:
    assert aux_topic(Path("a.mcap"), _STATS, "/chatter", "depth") == "/chatter"
    with pytest.raises(IngestError, match="cannot read as keypoints"):
        keypoint_topics(Path("a.mcap"), _STATS, "/chatter")
    json_stats = [TopicStats("/kp", "(json without schema)", "json", 4, 0, 1)]
    (got,) = keypoint_topics(Path("a.mcap"), json_stats, "/kp")
    assert (got.name, got.msgtype, got.count) == ("/kp", KEYPOINTS_SCHEMA, 4)
