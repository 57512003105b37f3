"""``inspect()``: what a recording holds, without decoding keypoints."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from gesturedata.ingest._boundary import reader_boundary
from gesturedata.ingest._common import TopicStats, role_of

__all__ = ["InspectResult", "TopicInfo", "inspect"]


@dataclass(frozen=True)
class TopicInfo:
    """One topic: name, message type, message count, mean rate (Hz; NaN below 2 messages) and
    the role gesturedata can read it as (keypoints, depth, camera_info, joint_states or None)."""

    name: str
    type: str
    count: int
    rate_hz: float
    role: str | None


@dataclass(frozen=True)
class InspectResult:
    """What :func:`inspect` found.

    Attributes
    ----------
    path, format
        The path and its format (a key of ``SUPPORTED_FORMATS``).
    duration_s
        Last minus first message time, seconds.
    start_time_ns
        First message time, ns since the Unix epoch (0 when the format has no clock).
    topics
        Every topic or stream.
    counts_from
        Where the counts come from: ``message_index``, ``statistics`` or ``scan`` (MCAP),
        ``metadata.yaml`` (rosbag2, cross-checked with the storage), ``index`` (ROS 1 bag),
        ``files`` (OpenPose JSON frames), ``rows`` (MediaPipe CSV).
    """

    path: str
    format: str
    duration_s: float
    start_time_ns: int
    topics: tuple[TopicInfo, ...]
    counts_from: str = ""

    @property
    def start_time(self) -> str | None:
        """ISO 8601 UTC start time, None when unknown."""
        if self.start_time_ns <= 0:
            return None
        return datetime.fromtimestamp(self.start_time_ns / 1e9, tz=UTC).isoformat()

    def keypoint_topics(self) -> list[str]:
        """Names of the topics readable as keypoints."""
        return [t.name for t in self.topics if t.role == "keypoints"]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict: path, format, duration_s, start_time_ns, start_time, topics."""
        return {
            "path": self.path,
            "format": self.format,
            "duration_s": self.duration_s,
            "start_time_ns": self.start_time_ns,
            "start_time": self.start_time,
            "topics": [asdict(t) for t in self.topics],
            "counts_from": self.counts_from,
        }


def _rate(count: int, first: int, last: int) -> float:
    if count < 2 or last <= first:
        return float("nan")
    return (count - 1) / ((last - first) / 1e9)


def _from_stats(
    path: Path, fmt: str, stats: list[TopicStats], counts_from: str = ""
) -> InspectResult:
    used = [s for s in stats if s.count > 0]
    start = min((s.first_ns for s in used), default=0)
    end = max((s.last_ns for s in used), default=0)
    topics = tuple(
        TopicInfo(
            s.name,
            s.msgtype,
            s.count,
            _rate(s.count, s.first_ns, s.last_ns),
            role_of(s.name, s.msgtype),
        )
        for s in stats
    )
    return InspectResult(str(path), fmt, (end - start) / 1e9, start, topics, counts_from)


@reader_boundary
def inspect(path: str | Path) -> InspectResult:
    """See :func:`gesturedata.ingest.inspect`."""
    from gesturedata.ingest._formats import detect
    from gesturedata.ingest._read import open_source, read

    p = Path(path)
    fmt = detect(p)
    if fmt in ("mcap", "ros1bag", "rosbag2"):
        src = open_source(p, fmt, salvage=False)
        try:
            stats = src.topics()
            return _from_stats(p, src.format, stats, str(getattr(src, "counts_from", "")))
        finally:
            close = getattr(src, "close", None)
            if close is not None:
                close()
    if fmt == "openpose_json":
        from gesturedata.ingest._openpose_json import frame_files

        n = len(frame_files(p))
        info = TopicInfo("keypoints", "openpose/json BODY_25+HANDS", n, float("nan"), "keypoints")
        return InspectResult(str(p), fmt, float("nan"), 0, (info,), "files")
    rec = read(p)
    seq = rec.people
    n = 0 if seq is None else seq.n_frames
    dur = float(seq.times[-1]) if seq is not None and n else 0.0
    rate = float((n - 1) / dur) if dur > 0 else float("nan")
    info = TopicInfo(
        "keypoints", f"mediapipe/csv {seq.layout if seq else ''}", n, rate, "keypoints"
    )
    return InspectResult(str(p), fmt, dur, 0, (info,), "rows")
