"""``inspect()``: what a recording holds, without decoding keypoints."""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from gesturedata.ingest._bvh import BvhInfoRecord
from gesturedata.ingest._common import TopicStats, role_of
from gesturedata.ingest._formats import detect
from gesturedata.ingest._inspect_storage import storage_info
from gesturedata.ingest._openpose_reader import _is_3d as openpose_is_3d
from gesturedata.ingest._openpose_reader import _load as load_openpose_frame
from gesturedata.ingest._openpose_reader import frame_files
from gesturedata.ingest._read import open_source, read
from gesturedata.ingest._reader_boundary import reader_boundary
from gesturedata.ingest._reader_limits import check_reachable
from gesturedata.ingest.animations import read_animation
from gesturedata.types import DEFAULT_RATE_HZ, PeopleSequence

__all__ = ["ANIMATION_FORMATS", "InspectResult", "TopicInfo", "inspect"]


@dataclass(frozen=True)
class TopicInfo:
    """One topic: name, message type, message count, mean rate (Hz; NaN below 2 messages) and
    the role gesturedata can read it as (keypoints, depth, camera_info, joint_states, animation or
    None)."""

    name: str
    type: str
    count: int
    rate_hz: float
    role: str | None


ANIMATION_FORMATS: dict[str, str] = {
    ".qianim": "qianim",
    ".xar": "xar",
    ".py": "choregraphe_py",
}
"""Robot animation suffixes (what ``convert`` takes as joint values) and their format names."""
_OPENPOSE_PROBE = 50
"""Frames of an OpenPose folder opened to tell 2D from 3D (the first that holds a person)."""


@dataclass(frozen=True)
class InspectResult:
    """What :func:`inspect` found, in the manner of ``mcap info`` / ``ros2 bag info``.

    Attributes
    ----------
    path, format
        The path and its format (a key of ``SUPPORTED_FORMATS``, or ``qianim``, ``xar``,
        ``choregraphe_py`` for a robot animation).
    duration_s
        Last minus first message time, seconds (NaN when the file has no clock).
    start_time_ns
        First message time, ns since the Unix epoch (0 when the format has no clock).
    topics
        Every topic or stream.
    end_time_ns
        Last message time, ns since the Unix epoch (0 when the format has no clock).
    storage, files, size_bytes, compression
        How it is stored: ``"mcap"``, ``"rosbag2 sqlite3"``, ``"ros1 bag"``, ...; the number of
        files and their total size in bytes; the chunk or file compression.
    readable_as
        What ``read``/``convert`` take from it, in the order they use: ``"keypoints"`` (a person,
        retargeted), ``"joint_states"`` (the robot's own trajectory), ``"animation"`` (robot key
        frames); empty when nothing.
    needs
        Options a reader needs for this file on the command line (e.g. ``"--fps"``).
    notes
        One line each: how it is read, what it lacks.
    bvh
        For a BVH file: joints, frames, rate, unit guess, up axis, matched mapping, T-pose
        (:meth:`gesturedata.ingest._bvh.BvhInfo.to_dict`); None otherwise.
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
    end_time_ns: int = 0
    storage: str = ""
    files: int = 1
    size_bytes: int = 0
    compression: str = "unknown"
    readable_as: tuple[str, ...] = ()
    needs: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    bvh: BvhInfoRecord | None = None
    counts_from: str = ""

    @property
    def start_time(self) -> str | None:
        """ISO 8601 UTC start time, None when unknown."""
        return _iso(self.start_time_ns)

    @property
    def end_time(self) -> str | None:
        """ISO 8601 UTC end time, None when unknown."""
        return _iso(self.end_time_ns)

    @property
    def message_count(self) -> int:
        """Messages (frames, key frames) over all topics."""
        return sum(t.count for t in self.topics)

    def keypoint_topics(self) -> list[str]:
        """Names of the topics readable as keypoints."""
        return [t.name for t in self.topics if t.role == "keypoints"]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict of every field (the ``inspect --json`` document)."""
        return {
            "path": self.path,
            "format": self.format,
            "storage": self.storage,
            "files": self.files,
            "size_bytes": self.size_bytes,
            "compression": self.compression,
            "start_time_ns": self.start_time_ns,
            "start_time": self.start_time,
            "end_time_ns": self.end_time_ns,
            "end_time": self.end_time,
            "duration_s": self.duration_s,
            "message_count": self.message_count,
            "topics": [asdict(t) for t in self.topics],
            "readable_as": list(self.readable_as),
            "needs": list(self.needs),
            "notes": list(self.notes),
            **({"bvh": self.bvh} if self.bvh is not None else {}),
            "counts_from": self.counts_from,
        }


def _iso(ns: int) -> str | None:
    if ns <= 0:
        return None
    return datetime.fromtimestamp(ns / 1e9, tz=UTC).isoformat()


def _rate(count: int, first: int, last: int) -> float:
    if count < 2 or last <= first:
        return float("nan")
    return (count - 1) / ((last - first) / 1e9)


def _readable(topics: tuple[TopicInfo, ...]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    roles = {t.role for t in topics if t.count > 0}
    readable = tuple(r for r in ("keypoints", "joint_states") if r in roles)
    notes: list[str] = []
    if readable[:1] == ("joint_states",):
        notes.append(
            "a robot /joint_states recording: convert and retarget take its joint values as the "
            "robot's own trajectory (no retargeting; --robot names the robot)"
        )
    elif not readable:
        notes.append("no keypoint or joint_states stream: nothing gesturedata can convert")
    if len([t for t in topics if t.role == "keypoints"]) > 1:
        notes.append("several keypoint topics: pick one with --topic")
    return readable, tuple(notes)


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
    readable, notes = _readable(topics)
    return _with_storage(
        InspectResult(
            str(path),
            fmt,
            (end - start) / 1e9,
            start,
            topics,
            end_time_ns=end,
            readable_as=readable,
            notes=notes,
            counts_from=counts_from,
        ),
        path,
    )


def _with_storage(res: InspectResult, path: Path) -> InspectResult:
    st = storage_info(path, res.format)
    return replace(
        res,
        storage=st.storage,
        files=st.files,
        size_bytes=st.size_bytes,
        compression=st.compression,
    )


def _animation(path: Path, fmt: str) -> InspectResult:
    """A robot animation, as ``convert`` reads it (joint values, no retargeting)."""
    needs_rate = fmt == "choregraphe_py"
    traj = read_animation(path, rate_hz=DEFAULT_RATE_HZ if needs_rate else None)
    n = traj.n_frames
    dur = float(traj.times[-1] - traj.times[0]) if n else 0.0
    rate = float("nan") if needs_rate else traj.rate_hz()
    info = TopicInfo(
        "animation", f"{fmt} joint key curves ({len(traj.joints)} joints)", n, rate, "animation"
    )
    notes = ["a robot animation: convert takes its joint values as they are (no retargeting)"]
    if needs_rate:
        notes.append(
            "a Choregraphe Python export has key times but no frame rate: convert samples it at "
            f"--rate (default {DEFAULT_RATE_HZ:g} Hz); frames counted here at that default"
        )
    res = InspectResult(
        str(path), fmt, dur, 0, (info,), readable_as=("animation",), notes=tuple(notes)
    )
    return _with_storage(res, path)


def _openpose(folder: Path) -> InspectResult:
    """An OpenPose folder: frames counted; 2D or 3D from the first frames that hold a person."""
    files = frame_files(folder)
    dims = "2d"
    for _, f in files[:_OPENPOSE_PROBE]:
        doc = load_openpose_frame(f)
        if doc["people"]:
            dims = "3d" if openpose_is_3d(doc) else "2d"
            break
    info = TopicInfo(
        "keypoints",
        f"openpose/json BODY_25+HANDS {dims.upper()}",
        len(files),
        float("nan"),
        "keypoints",
    )
    notes = [
        "OpenPose JSON frames carry no timestamps: give their frame rate with --fps "
        "(convert, retarget, audit)"
    ]
    if dims == "2d":
        notes.append(
            "2D pixel keypoints and no depth images: read() takes them, but convert and retarget "
            "cannot lift them to 3D (they need pose_keypoints_3d, or a recording with depth and "
            "camera info)"
        )
    res = InspectResult(
        str(folder),
        "openpose_json",
        float("nan"),
        0,
        (info,),
        readable_as=("keypoints",),
        needs=("--fps",),
        notes=tuple(notes),
    )
    return _with_storage(res, folder)


@reader_boundary
def inspect(path: str | Path, **bvh_options: Any) -> InspectResult:
    """See :func:`gesturedata.ingest.inspect`; ``bvh_options`` are the BVH reader's ``units``,
    ``up`` and ``mapping``."""
    p = Path(path)
    check_reachable(p)  # a symlink loop or a folder without permission is said as such
    anim = ANIMATION_FORMATS.get(p.suffix.lower())
    if anim is not None and p.is_file():
        return _animation(p, anim)
    fmt = detect(p)
    if fmt == "bvh":
        from gesturedata.ingest._bvh import bvh_info

        b = bvh_info(p, **bvh_options)
        kind = f"bvh {b.mapping} rig -> BODY_25+HANDS"
        info = TopicInfo("keypoints", kind, b.n_frames, b.rate_hz, "keypoints")
        dur = (b.n_frames - 1) * b.frame_time_s
        res = InspectResult(
            str(p),
            fmt,
            dur,
            0,
            (info,),
            readable_as=("keypoints",),
            notes=("motion capture: read through the rig mapping shown under bvh",),
            bvh=b.to_dict(),
            counts_from="frames",
        )
        return _with_storage(res, p)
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
        return replace(_openpose(p), counts_from="files")
    rec = read(p)
    seq = rec.people
    n = 0 if seq is None else seq.n_frames
    dur = float(seq.times[-1] - seq.times[0]) if seq is not None and n else 0.0
    rate = float((n - 1) / dur) if dur > 0 else float("nan")
    info = TopicInfo(
        "keypoints", f"mediapipe/csv {seq.layout if seq else ''}", n, rate, "keypoints"
    )
    res = InspectResult(
        str(p), fmt, dur, 0, (info,), readable_as=("keypoints",) if n else (), counts_from="rows",
        notes=_mediapipe_notes(seq),
    )  # fmt: skip
    return _with_storage(res, p)


def _mediapipe_notes(seq: PeopleSequence | None) -> tuple[str, ...]:
    """What a MediaPipe trial's points are: world landmarks, or image landmarks lifted."""
    if seq is None:
        return ()
    lift = next((s for s in seq.provenance.steps if s.get("step") == "monocular_lift"), None)
    if lift is None:
        return ("world landmarks (metres)",) if seq.space == "metric" else ()
    lo, hi = lift["aspect_range"]
    return (
        f"image landmarks lifted to 3-D (monocular depth): image aspect {lift['aspect']:.3g} "
        f"({lift['aspect_source']}, range {lo:.3g}-{hi:.3g}, {lift['confidence']} confidence), "
        f"depth scale {lift['depth_scale']:.3g} ({lift['depth_source']}), metric scale from "
        f"{lift['scale_prior']}; --image-size WxH gives the video's size",
    )
