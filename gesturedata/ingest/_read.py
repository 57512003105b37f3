"""``read()``: open a recording, pick its streams, decode them into core types."""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import warnings
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from contextvars import ContextVar
from pathlib import Path
from typing import Any

import numpy as np

from gesturedata.errors import DroppedFramesWarning, IngestError
from gesturedata.ingest import _pick, _split_read
from gesturedata.ingest._assemble import PeopleAccumulator, Stacked, choose_times, order_frames
from gesturedata.ingest._common import KEYPOINTS_SCHEMA, Source, TopicStats
from gesturedata.ingest._generic import WrongPointCountError
from gesturedata.ingest._reader_boundary import reader_boundary
from gesturedata.ingest._reader_limits import bounded_capacity, check_reachable, path_bytes
from gesturedata.ingest._streams import camera_info_from_msg, decode_depth, infer_robot, joint_rows
from gesturedata.ingest.msgdefs import OPENPOSE_HUMAN_LIST, SKELETON_2D
from gesturedata.types import (
    CameraInfo,
    DepthStream,
    JointTrajectory,
    PeopleSequence,
    Provenance,
    Recording,
)
from gesturedata.util.files import sha256_path

__all__ = ["open_source", "read", "read_mediapipe"]


def open_source(path: Path, fmt: str, *, salvage: bool) -> Source:
    """The container reader for an MCAP file/folder, ROS 1 bag or rosbag2 folder."""
    from gesturedata.ingest._bags import BagSource
    from gesturedata.ingest._formats import rosbag2_files
    from gesturedata.ingest._mcap import McapSource
    from gesturedata.ingest._rosbag2 import metadata, storage_files, yaml_counts

    if fmt == "mcap":
        files = rosbag2_files(path, ".mcap") if path.is_dir() else [path]
        return McapSource(files, path, salvage=salvage)
    if fmt == "ros1bag":
        return BagSource(path, 1, salvage=salvage)
    folder = path.parent if path.is_file() else path
    info = metadata(folder)
    compressed = str(info.get("compression_mode") or "").lower() not in ("", "none")
    if info.get("storage_identifier") == "mcap" and not compressed:
        # MCAP storage read directly: every channel whatever its QoS, embedded schemas and all
        mcaps = storage_files(folder, info, ".mcap")
        src = McapSource(mcaps, folder, salvage=salvage, stated=yaml_counts(info))
        src.format = "rosbag2"
        return src
    return BagSource(folder, 2)


@reader_boundary
def read(
    path: str | Path,
    *,
    topic: str | None = None,
    fps: float | None = None,
    salvage: bool = False,
    depth_topic: str | None = None,
    camera_info_topic: str | None = None,
    joint_states_topic: str | None = None,
    units: str | None = None,
    up: str | None = None,
    mapping: str | Path | None = None,
    keep_tpose: bool = False,
    image_coords: bool = False,
    image_size: tuple[int, int] | None = None,
) -> Recording:
    """See :func:`gesturedata.ingest.read` (the public docstring lives there)."""
    from gesturedata.ingest._formats import detect

    p = Path(path)
    check_reachable(p)  # a symlink loop or a folder without permission is said as such
    fmt = detect(p)
    if fmt == "bvh":
        from gesturedata.ingest._bvh import read_bvh

        return read_bvh(p, units=units, up=up, mapping=mapping, keep_tpose=keep_tpose)
    if fmt == "openpose_json":
        from gesturedata.ingest._openpose_reader import read_openpose_folder

        stacked, d = read_openpose_folder(p, fps)
        space = "metric" if d == 3 else "pixel"
        frame = "camera_optical" if d == 3 else ""
        people, counts = _people(stacked, p, None, "BODY_25+HANDS", space, frame, "file", "frames")
        return Recording(str(path), fmt, people=people, counts=counts)
    if fmt == "mediapipe_csv":
        return read_mediapipe(p, image_coords=image_coords, image_size=image_size)
    source = open_source(p, fmt, salvage=salvage)
    try:
        # the digest starts once the reader knows whether it forks (see _read_container)
        with _hashing(source.path, deferred=True):
            return _read_container(
                source, str(path), topic, salvage, depth_topic, camera_info_topic,
                joint_states_topic,
            )  # fmt: skip
    finally:
        close = getattr(source, "close", None)
        if close is not None:
            close()


@reader_boundary
def read_mediapipe(
    path: Path,
    *,
    world: bool = True,
    image_coords: bool = False,
    image_size: tuple[int, int] | None = None,
) -> Recording:
    """A MediaPipe CSV trial as a Recording (see :func:`gesturedata.ingest.read_mediapipe`)."""
    from gesturedata.ingest._mediapipe import read_mediapipe_trial, trial_prefix

    named = trial_prefix(path)
    with _hashing(named) if named is not None else contextlib.nullcontext():
        stacked, space, prefix, lift = read_mediapipe_trial(
            path, world=world, image_coords=image_coords, image_size=image_size
        )
        frame = "mediapipe_world" if space == "metric" else ""
        people, counts = _people(
            stacked, path, None, "MEDIAPIPE_33+HANDS", space, frame, "column", "rows",
            sha_of=prefix,
        )  # fmt: skip
    if lift is not None:
        prov = people.provenance.with_step("monocular_lift", **lift.step())
        people = dataclasses.replace(people, provenance=prov)
    return Recording(str(path), "mediapipe_csv", people=people, counts=counts)


def _read_container(
    source: Source,
    shown: str,
    topic: str | None,
    salvage: bool,
    depth_topic: str | None,
    camera_info_topic: str | None,
    joint_states_topic: str | None,
) -> Recording:
    stats = source.topics()
    kp = _pick.keypoint_topics(source.path, stats, topic)
    joints_t = _pick.aux_topic(source.path, stats, joint_states_topic, "joint_states")
    if not kp and joints_t is None:
        raise _pick.no_keypoints_error(source.path, stats)
    counts: dict[str, int] = {}
    people = None
    if not (kp and _split_read.may_split(source, kp, salvage)):
        start_hashing()  # else once the two-process read has forked
    if kp:
        people, counts = _read_people(source, kp, salvage)
    depth_t = _pick.aux_topic(source.path, stats, depth_topic, "depth")
    info_t = _pick.aux_topic(source.path, stats, camera_info_topic, "camera_info", near=depth_t)
    depth = _read_depth(source, depth_t) if depth_t else None
    info = _read_camera_info(source, info_t) if info_t else None
    joints = _read_joints(source, joints_t) if joints_t else None
    if people is not None and people.image_size is None and info is not None:
        # pixel streams are as large as the camera image: speaker centrality needs the size
        from dataclasses import replace

        people = replace(people, image_size=(int(info.width), int(info.height)))
    counts.update(source.lost)
    if source.lost.get("salvaged_lost") or source.lost.get("salvaged_bytes_lost"):
        warnings.warn(
            f"{source.path}: salvaged the readable part; lost "
            f"{source.lost.get('salvaged_lost', 0)} message(s) in damaged chunks and "
            f"{source.lost.get('salvaged_bytes_lost', 0)} byte(s) after the damage",
            DroppedFramesWarning,
            stacklevel=3,
        )
    return Recording(shown, source.format, people, depth, info, joints, counts)


def _messages(source: Source, topic: str) -> Iterator[Any]:
    decode = source.decoder(topic)
    for batch in source.batches(topic):
        for log_ns, data in zip(batch.log_ns, batch.data, strict=True):
            yield log_ns, decode(data)


def _read_people(
    source: Source, topics: list[TopicStats], salvage: bool
) -> tuple[PeopleSequence, dict[str, int]]:
    msgtype = topics[0].msgtype
    empty = 0
    meta: dict[str, Any] = {"layout": "BODY_25+HANDS", "space": "pixel", "frame_id": ""}
    if msgtype == SKELETON_2D:
        meta = {"layout": "COCO_18", "space": "normalized", "frame_id": ""}
    k = 67 if msgtype == OPENPOSE_HUMAN_LIST else 18
    parts: list[Stacked] = []
    for st in topics:
        got = None
        if _split_read.may_split(source, topics, salvage):
            read_part = functools.partial(_read_topic, source, st, salvage, meta, k)
            got = _split_read.read_in_two(source, st, read_part, start_hashing)
        start_hashing()
        if got is None:  # one process (or the two-process read found something to report)
            got = _read_topic(source, st, salvage, meta, k, None)
        stacked_st, meta, k, empty_st = got
        empty += empty_st
        if stacked_st is None:
            raise IngestError(
                f"{source.path}: keypoint topic {st.name} has no messages; record again or pick "
                "another topic",
                path=source.path,
                field=st.name,
            )
        parts.append(stacked_st)
    stacked = parts[0] if len(parts) == 1 else _merge_slots(parts)
    name = topics[0].name if len(topics) == 1 else _pick.group_name(topics)
    seq, counts = _people(
        stacked,
        source.path,
        name,
        meta["layout"],
        meta["space"],
        meta["frame_id"],
        None,
        "messages",
    )
    if meta.get("image_size"):
        from dataclasses import replace

        seq = replace(seq, image_size=meta["image_size"])
    if empty:
        counts["empty_messages"] = empty
    return seq, counts


def _read_topic(
    source: Source,
    st: TopicStats,
    salvage: bool,
    meta: dict[str, Any],
    k: int,
    part: tuple[int, int] | None,
) -> tuple[Stacked | None, dict[str, Any], int, int]:
    """One keypoint topic's messages (``part``: see :meth:`McapSource.batches`) decoded into
    arrays: (the stacked arrays or None without messages, the channel's meta and point count,
    the empty messages skipped). ``meta`` and ``k`` are the defaults of the message type."""
    from gesturedata.ingest._fastdecode import decode_openpose, decode_skeleton2d
    from gesturedata.ingest._jsonkp import JsonKeypointError, JsonKeypointLimitError
    from gesturedata.ingest._jsonkp_fast import SkeletonDecoder
    from gesturedata.ingest._jsonkp_parts import Parts
    from gesturedata.ingest._mcap import McapSource

    msgtype, empty = st.msgtype, 0
    if part is None:
        batches = source.batches(st.name)
    else:
        assert isinstance(source, McapSource)
        batches = source.batches(st.name, part)
    _nbytes = path_bytes(source.path)
    acc: PeopleAccumulator | None = None
    decode = source.decoder(st.name)
    json_batch = SkeletonDecoder(decode)
    seen = 0
    for batch in batches:
        data = batch.data
        try:
            log_ns = np.asarray(batch.log_ns, np.int64)
        except OverflowError:
            raise IngestError(
                f"{source.path}: a message on {st.name} has a log time past 2^63 ns (year "
                "2262); the recording is damaged",
                path=source.path,
                field=st.name,
            ) from None
        if any(len(b) == 0 for b in data):
            if not salvage:
                i = seen + next(i for i, b in enumerate(data) if len(b) == 0)
                raise IngestError(
                    f"{source.path}: message {i} on {st.name} is empty (0 bytes); the "
                    "recording is damaged. Pass salvage=True (--salvage) to skip such messages",
                    path=source.path,
                    field=st.name,
                )
            keep = [i for i, b in enumerate(data) if len(b) > 0]
            empty += len(data) - len(keep)
            data, log_ns = [data[i] for i in keep], log_ns[keep]
        json_parts: Parts | None = None
        try:
            if msgtype == OPENPOSE_HUMAN_LIST:
                values, stamps, people = decode_openpose(data, st.encoding, decode)
            elif msgtype == SKELETON_2D:
                values, stamps, people = decode_skeleton2d(data, st.encoding, decode)
            else:
                json_parts = json_batch.decode_parts(data, seen)
                meta1 = json_parts.meta
                if acc is None:
                    meta, k = meta1, meta1["k"]
                elif (meta1["layout"], meta1["space"], meta1["d"]) != (
                    meta["layout"],
                    meta["space"],
                    meta["d"],
                ):
                    raise JsonKeypointError(
                        f"from message {seen} on, layout {meta1['layout']} / space "
                        f"{meta1['space']} / {meta1['d']}-D points, earlier "
                        f"{meta['layout']} / {meta['space']} / {meta['d']}-D; one channel "
                        "must keep one layout"
                    )
        except JsonKeypointLimitError as err:
            raise IngestError(
                f"{source.path}: {st.name} ({msgtype}): {err}; no real recording comes near "
                "this: the file is damaged or hostile",
                path=source.path,
                field=st.name,
            ) from err
        except (WrongPointCountError, JsonKeypointError) as err:
            raise IngestError(
                f"{source.path}: {st.name} ({msgtype}): {err}; this reader needs the layout's "
                "full point count (BODY_25 + 2 x 21 hand points for OpenPose)",
                path=source.path,
                field=st.name,
            ) from err
        if acc is None:
            d = meta.get("d", 2) if msgtype == KEYPOINTS_SCHEMA else 2
            # the count comes from the file (index or Statistics): never more slots than
            # its bytes can hold at the smallest message record
            acc = PeopleAccumulator(k, d, capacity=bounded_capacity(st.count, _nbytes, 64))
        if json_parts is not None:
            json_parts.add_to(acc, log_ns)
        else:
            acc.add(values, people, stamps, log_ns)
        seen += len(data)
    if acc is None or acc.n == 0:
        return None, meta, k, empty
    return acc.finish(), meta, k, empty


def _merge_slots(parts: list[Stacked]) -> Stacked:
    """One person slot per topic (ROS4HRI: a topic per body), frames = union of times."""
    use_header = all(np.all(p.stamps > 0) for p in parts)
    times = [p.stamps if use_header else p.log_ns for p in parts]
    allt = np.unique(np.concatenate(times))
    k, d = parts[0].points.shape[2], parts[0].points.shape[3]
    pts = np.full((allt.size, len(parts), k, d), np.nan, np.float32)
    conf = np.zeros((allt.size, len(parts), k), np.float32)
    for j, (p, t) in enumerate(zip(parts, times, strict=True)):
        at = np.searchsorted(allt, t)
        pts[at, j] = p.points[:, 0]
        conf[at, j] = p.confidence[:, 0]
    nonfinite = sum(p.nonfinite for p in parts)
    stamps = allt if use_header else np.zeros_like(allt)
    return Stacked(pts, conf, stamps, allt, nonfinite)


def _people(
    stacked: Stacked,
    path: Path,
    topic: str | None,
    layout: str,
    space: Any,
    frame_id: str,
    time_source: str | None,
    what: str,
    sha_of: Path | None = None,
) -> tuple[PeopleSequence, dict[str, int]]:
    if time_source is None:
        t_ns, time_source = choose_times(stacked.stamps, stacked.log_ns)
    else:
        t_ns = stacked.log_ns
    order, counts = order_frames(t_ns, what=f"{topic or path.name} {what}", path=path)
    pts, conf = stacked.points, stacked.confidence
    if order is not None:
        pts, conf, t_ns = pts[order], conf[order], t_ns[order]
    if stacked.nonfinite:
        counts["nonfinite_points"] = stacked.nonfinite
        warnings.warn(
            f"{path}: {stacked.nonfinite} point(s) with NaN or infinite values were treated "
            "as missing",
            DroppedFramesWarning,
            stacklevel=3,
        )
    if not np.any(conf > 0):
        raise IngestError(
            f"{path}: nobody was detected in any of the {t_ns.size} frames of "
            f"{topic or 'the recording'}; check the detector's output or pick another topic",
            path=path,
            field=topic,
        )
    start = int(t_ns[0])
    sha_src = sha_of if sha_of is not None else path
    sha = _sha(sha_src)
    prov = Provenance(str(path), sha, topic, time_source)
    times = (t_ns - start).astype(np.float64) / 1e9
    seq = PeopleSequence(
        times, start if time_source != "file" else 0, pts, conf, layout, space, frame_id, prov
    )
    return seq, counts


def source_sha256(path: Path) -> str:
    """sha256 of a recording as given: its file or folder, or for a MediaPipe trial named by its
    prefix (``.../trial`` for ``trial_body.csv`` ...) the digest of the trial's own files."""
    if path.exists():
        return sha256_path(path)
    import hashlib

    from gesturedata.ingest._mediapipe import SUFFIXES

    h = hashlib.sha256()
    for suffix in SUFFIXES:
        f = Path(f"{path}{suffix}")
        if f.is_file():
            h.update(sha256_path(f).encode())
    return h.hexdigest()


_HASHING: ContextVar[_Digest | None] = ContextVar("_HASHING", default=None)
"""The recording being read and its sha256 being computed in a thread (set by :func:`_hashing`)."""


class _Digest:
    """The :func:`source_sha256` of one path, computed in a thread once started."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.pool = ThreadPoolExecutor(1, thread_name_prefix="gesturedata-sha256")
        self.future: Future[str] | None = None

    def start(self) -> None:
        if self.future is None:
            self.future = self.pool.submit(source_sha256, self.path)

    def result(self) -> str:
        self.start()
        assert self.future is not None
        return self.future.result()


@contextlib.contextmanager
def _hashing(path: Path, *, deferred: bool = False) -> Iterator[None]:
    """Compute the :func:`source_sha256` of ``path`` (provenance) in a thread while the block
    reads it; :func:`_sha` of that path inside the block waits for it. hashlib and file reads
    release the GIL, so on a second core the digest costs no wall time. ``deferred``: the thread
    starts at :func:`start_hashing` (or when the digest is asked for), so that a two-process
    read can fork first (:mod:`gesturedata.ingest._split_read`). A digest not asked for (the
    block raised early) is cancelled or left to finish on its own."""
    digest = _Digest(path)
    if not deferred:
        digest.start()
    token = _HASHING.set(digest)
    try:
        yield
    finally:
        _HASHING.reset(token)
        # a finished digest's thread is joined (no thread outlives the read: a later one may
        # fork); one still running after an early error is left to finish on its own
        done = digest.future is None or digest.future.done()
        digest.pool.shutdown(wait=done, cancel_futures=True)


def start_hashing() -> None:
    """Start the digest of a deferred :func:`_hashing` block (nothing when there is none)."""
    digest = _HASHING.get()
    if digest is not None:
        digest.start()


def _sha(path: Path) -> str:
    """:func:`source_sha256` of ``path``: the one :func:`read` started in a thread when it is
    for this path, else computed now."""
    started = _HASHING.get()
    if started is not None and started.path == path:
        return started.result()
    return source_sha256(path)


def _read_depth(source: Source, topic: str) -> DepthStream:
    images, times, scale, frame = [], [], 1.0, ""
    for log_ns, msg in _messages(source, topic):
        img, scale, frame = decode_depth(msg, where=f"{source.path} {topic}")
        images.append(img)
        stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        times.append(stamp if stamp > 0 else log_ns)
    if not images:
        raise IngestError(f"{source.path}: depth topic {topic} has no messages", path=source.path)
    shapes = {im.shape for im in images}
    if len(shapes) > 1:
        raise IngestError(
            f"{source.path}: depth images on {topic} change size ({sorted(shapes)})",
            path=source.path,
            field=topic,
        )
    t_ns = np.asarray(times, np.int64)
    order, _ = order_frames(t_ns, what=f"{topic} depth images", path=source.path)
    stack = np.stack(images)
    if order is not None:
        stack, t_ns = stack[order], t_ns[order]
    start = int(t_ns[0])
    prov = Provenance(str(source.path), "", topic, "header")
    return DepthStream((t_ns - start) / 1e9, start, stack, scale, frame, prov)


def _read_camera_info(source: Source, topic: str) -> CameraInfo:
    for _, msg in _messages(source, topic):
        return CameraInfo(**camera_info_from_msg(msg))
    raise IngestError(f"{source.path}: camera info topic {topic} has no messages", path=source.path)


def _read_joints(source: Source, topic: str) -> JointTrajectory:
    msgs = list(_messages(source, topic))
    names, q = joint_rows((m for _, m in msgs), where=f"{source.path} {topic}")
    stamps = np.array(
        [int(m.header.stamp.sec) * 1_000_000_000 + int(m.header.stamp.nanosec) for _, m in msgs],
        np.int64,
    )
    log_ns = np.array([t for t, _ in msgs], np.int64)
    t_ns, src = choose_times(stamps, log_ns)
    order, _ = order_frames(t_ns, what=f"{topic} joint states", path=source.path)
    if order is not None:
        q, t_ns = q[order], t_ns[order]
    start = int(t_ns[0])
    prov = Provenance(str(source.path), sha256_path(source.path), topic, src)
    return JointTrajectory(
        (t_ns - start) / 1e9, q, names, infer_robot(names), start, provenance=prov
    )
