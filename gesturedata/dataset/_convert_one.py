"""One recording to a dataset recording: the work of one :func:`~.conversion.convert` task.

Everything here runs in a worker (a pool process, a Ray task) and must pickle: the options are a
frozen dataclass (:class:`~gesturedata.dataset.convert_options.ConvertOptions`) and
:func:`convert_task` a module-level function.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from gesturedata.dataset.convert_options import ConvertOptions
from gesturedata.errors import DatasetError
from gesturedata.types import JointTrajectory

__all__ = [
    "ANIMATION_SUFFIXES",
    "convert_one",
    "convert_task",
    "given_speech",
    "not_recordings",
    "pipeline_defaults",
    "recording_names",
    "speech_of",
]

ANIMATION_SUFFIXES = (".qianim", ".xar", ".py")
"""File suffixes read as Choregraphe animations (joint values, no retargeting)."""

_MEDIAPIPE_TAILS = ("_body_world", "_hands_world", "_body", "_hands")


def _rest_pose(joints: Sequence[str]) -> dict[str, float]:
    """Values for joints an animation does not move: the library's relaxed talking pose."""
    from gesturedata.ingest.animations.library import REST_POSE_DEG

    return {
        j: (v if j.endswith("Hand") else float(np.deg2rad(v)))
        for j, v in REST_POSE_DEG.items()
        if j in joints
    }


@contextlib.contextmanager
def _trial_file_digest(p: Path) -> Iterator[Future[str] | None]:
    """The :func:`source_sha256` of a MediaPipe trial file ``p``, computed in a thread while the
    block converts it (hashlib releases the GIL): the trial's reader hashes the whole trial, not
    ``p``. None for other inputs, whose reader's digest is of ``p`` itself."""
    from gesturedata.ingest import mediapipe_trial_prefix as trial_prefix
    from gesturedata.ingest import source_sha256

    if not (p.is_file() and trial_prefix(p) is not None):
        yield None
        return
    pool = ThreadPoolExecutor(1, thread_name_prefix="gesturedata-sha256")
    future = pool.submit(source_sha256, p)
    try:
        yield future
    finally:  # a finished digest's thread is joined; one still running after an error is not
        pool.shutdown(wait=future.done(), cancel_futures=True)


def convert_one(
    path: str | Path, opts: ConvertOptions
) -> tuple[JointTrajectory, Any, dict[str, Any]]:
    """Convert one file to ``(trajectory at the dataset rate, keypoints or None, source info)``.

    Raises
    ------
    GestureDataError
        Whatever the reader, normaliser or retargeter raises for this file.
    """
    from gesturedata.robots import get_robot
    from gesturedata.util.trajectory import resample_trajectory, select_joints

    p = Path(path)
    digest: str | None = None  # the sha256 of ``p``, when known before the end
    robot = get_robot(opts.robot)
    joints = tuple(robot.unit_joints)
    if p.is_file() and p.suffix.lower() in ANIMATION_SUFFIXES:
        from gesturedata.ingest.animations import read_animation

        anim = read_animation(p, rate_hz=opts.rate_hz)  # a Python export samples at --rate
        traj = resample_trajectory(anim, opts.rate_hz)
        traj = select_joints(traj, joints, fill=_rest_pose(joints))
        traj = replace(traj, robot=opts.robot)
        keypoints = None
        source = {
            "topic": None,
            "layout": None,
            "format": p.suffix.lower().lstrip("."),
            "frames": anim.n_frames,
            "kind": "animation",
            "dropped_frames": 0,
        }
    else:
        from gesturedata.pipeline import PipelineOptions, recording_to_trajectory

        with _trial_file_digest(p) as trial_digest:
            res = recording_to_trajectory(
                p,
                PipelineOptions(read=opts.read, retarget=opts.retarget),
                topic=opts.topic,
                fps=opts.fps,
                robot=opts.robot,
                rate_hz=opts.rate_hz,
                mirror=opts.mirror,
            )
            digest = trial_digest.result() if trial_digest is not None else None
        prov = (res.keypoints if res.keypoints is not None else res.trajectory).provenance
        if digest is None and prov.sha256 and prov.file == str(p):
            digest = prov.sha256  # the reader hashed this very path: not twice
        traj = select_joints(res.trajectory, joints, fill=_rest_pose(joints))
        keypoints = res.keypoints
        raw, rec = res.raw, res.recording
        read_frames = raw.n_frames if raw is not None else rec.joints.n_frames if rec.joints else 0
        src = res.summary.get("source", {})
        source = {
            "topic": src.get("topic") or opts.topic,
            "layout": raw.layout if raw is not None else None,
            "format": rec.format,
            "frames": int(read_frames),
            "kind": "keypoints" if raw is not None else "joint_states",
            "dropped_frames": int(res.summary.get("dropped_frames", 0)),
        }
        if src.get("sha256"):
            # the reader's digest of what it read (for a MediaPipe trial: all of its files)
            source["content_sha256"] = str(src["sha256"])
    if opts.moving_only:
        traj = _moving_only(traj)
    # what read_dataset checks: the digest of the path as given (a MediaPipe trial may be named
    # by its prefix, which is no file: then the digest of the trial's files)
    from gesturedata.ingest import source_sha256

    source["sha256"] = digest if digest is not None else source_sha256(p)
    source["path"] = str(p.resolve())
    return traj, keypoints, source


def _moving_only(traj: JointTrajectory) -> JointTrajectory:
    """The moving stretches of ``traj`` (``--moving-only``): recognition's segmentation, a layer
    below this one (imported on use: most conversions never need it)."""
    from gesturedata.recognition import moving_segments

    return moving_segments(traj)


def pipeline_defaults() -> dict[str, Any]:
    """The normalisation and retargeting parameters :func:`convert` leaves at their defaults,
    read from :class:`~gesturedata.pipeline.PipelineOptions` so the manifest records what
    actually ran."""
    from gesturedata.pipeline import PipelineOptions

    d = PipelineOptions()
    return {
        "person": d.normalize.person,
        "method": d.method,
        "salvage": d.salvage,
        "confidence_threshold": d.normalize.confidence_threshold,
        "max_gap_s": d.normalize.max_gap_s,
        "cutoff_hz": d.normalize.cutoff_hz,
    }


def convert_task(
    task: tuple[str, ConvertOptions, str, str],
) -> tuple[JointTrajectory, Any, dict[str, Any], bytes]:
    """Executor task: convert one file, ``task = (path, options, recording name, speaker)``.

    Returns :func:`convert_one`'s ``(trajectory, keypoints, source)`` and the recording's frames
    table encoded as parquet (:func:`~gesturedata.dataset._parquet.frames_part`), keypoints
    included: built here, in the worker, so the dataset writer (one process for all workers)
    only stores it. The keypoints returned are the sequence without its frames (layout, person,
    provenance), so their arrays are not sent back a second time."""
    from gesturedata.dataset._parquet import DatasetRecording, frames_part

    path, opts, name, speaker = task
    traj, keypoints, source = convert_one(path, opts)
    speech = speech_of(Path(path), traj, source, opts.speech)
    part = frames_part(DatasetRecording(name, speaker, traj, keypoints, speech=speech))
    if keypoints is not None:
        segments = keypoints.segments
        keypoints = replace(
            keypoints,
            times=keypoints.times[:0].copy(),
            points=keypoints.points[:0].copy(),
            confidence=keypoints.confidence[:0].copy(),
            segments=None if segments is None else segments[:0].copy(),
        )
    return traj, keypoints, source, part


def given_speech(speech: str | Path | None, files: Sequence[Path]) -> str | None:
    """``convert``'s ``speech`` checked: an existing file (for one recording) or folder, as an
    absolute path; None when not given.

    Raises
    ------
    DatasetError
        A path that does not exist, or a file given for several recordings.
    """
    if speech is None:
        return None
    p = Path(speech)
    if not p.exists():
        raise DatasetError(
            f"the speech sidecar {p} does not exist; give a .wav, .envelope.csv or .TextGrid "
            "file, or a folder of them named like the recordings",
            path=p,
            field="speech",
        )
    if p.is_file() and len(files) > 1:
        raise DatasetError(
            f"--speech {p} is one file for {len(files)} recordings; give a folder of sidecars "
            "named like the recordings (talk.mcap -> talk.wav), or convert one recording",
            path=p,
            field="speech",
        )
    return str(p.resolve())


def speech_of(
    p: Path, traj: JointTrajectory, source: dict[str, Any], given: str | Path | None = None
) -> Any:
    """The speech sidecar of recording ``p`` (``given``: a sidecar file, or a folder where it
    is found by the recording's name; else found by name beside the recording,
    :func:`gesturedata.ingest.find_speech`), read as a
    :class:`~gesturedata.ingest.SpeechTrack`, and described in ``source["speech"]`` (file,
    sha256, kind, duration, word intervals); None without one. An unreadable sidecar is warned
    about, naming the file, and the motion converts without speech; one of another length than
    the motion is warned about with both durations (aligned by their starts)."""
    import warnings

    from gesturedata.errors import GestureDataWarning, IngestError
    from gesturedata.ingest import check_alignment, find_speech, read_speech, source_sha256

    if given is not None and Path(given).is_file():
        side: Path | None = Path(given)
    elif given is not None:
        side = find_speech(Path(given) / p.name)
    else:
        side = find_speech(p)
    if side is None:
        return None
    try:
        track = read_speech(side)
    except IngestError as err:
        warnings.warn(
            f"{p.name}: its speech sidecar cannot be read ({err}); the motion converts without "
            "speech",
            GestureDataWarning,
            stacklevel=2,
        )
        return None
    span = float(traj.times[-1] - traj.times[0]) if traj.n_frames else 0.0
    check_alignment(track, span, p.name)
    source["speech"] = {
        "path": str(side.resolve()),
        "sha256": source_sha256(side),
        "kind": track.kind,
        "duration_s": float(track.duration_s),
        "aligned": "by start",
        "words": [[float(a), float(b), w] for a, b, w in track.words],
    }
    return track


def recording_names(paths: Sequence[Path]) -> list[str]:
    """Recording names: the file stem (a folder's name; a MediaPipe trial's prefix), made unique
    with ``-2``, ``-3``..."""
    out: list[str] = []
    seen: dict[str, int] = {}
    for p in paths:
        base = p.name if p.is_dir() or p.suffix == "" else p.stem
        if p.suffix.lower() == ".csv":
            for tail in _MEDIAPIPE_TAILS:
                if base.endswith(tail) and len(base) > len(tail):
                    base = base[: -len(tail)]
                    break
        n = seen.get(base, 0) + 1
        seen[base] = n
        out.append(base if n == 1 else f"{base}-{n}")
    return out


_NEVER_SKIPPED = (*ANIMATION_SUFFIXES, ".mcap", ".bag", ".db3", ".bvh")


def not_recordings(files: Sequence[Path]) -> list[tuple[str, str]]:
    """Inputs that are no recording at all (their format is not one the readers know).

    Existing paths only: a missing path, or a damaged file with a recording's suffix (``.mcap``,
    ``.bag``, ``.db3``), is a failure, not a skip.
    """
    from gesturedata.errors import IngestError
    from gesturedata.ingest import SPEECH_SUFFIXES, check_reachable
    from gesturedata.ingest import detect_format as detect

    out: list[tuple[str, str]] = []
    for f in files:
        if not f.exists() or (not f.is_dir() and f.suffix.lower() in _NEVER_SKIPPED):
            continue  # a FIFO named like a recording fails as unreadable, never a quiet skip
        try:
            check_reachable(f)  # the readers' check: a symlink loop is said as such
            detect(f)
        except IngestError as err:
            if isinstance(err.__cause__, OSError) or (err.path and Path(err.path) != f):
                # unreachable (a symlink loop, permission denied) or a file inside that is
                # (a looping link, a FIFO): a failure the reader reports in these words
                continue
            if f.is_file() and f.name.endswith(SPEECH_SUFFIXES):
                out.append((str(f), "a speech sidecar (read with the recording of its name)"))
                continue
            kind = "folder" if f.is_dir() else f"{f.suffix or 'suffix-less'} file"
            out.append((str(f), f"not a recording ({kind} of no supported format)"))
    return out
