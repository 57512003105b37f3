"""Recordings to a dataset folder: ingest, normalise, retarget, cut units, write.

:func:`convert` runs :func:`gesturedata.pipeline.recording_to_trajectory` on each file (files in
parallel, one process each), takes Choregraphe animations (``.qianim``, ``.xar``, ``.py``) and
robot ``/joint_states`` recordings as they are (no retargeting), and writes every recording that
converted into one dataset folder (:func:`gesturedata.dataset.folder.write_dataset`). A file that
fails is reported with its reason; converting nothing is an error listing every file's reason.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from gesturedata.dataset.folder import DatasetRecording, write_dataset
from gesturedata.dataset.units import unit_starts
from gesturedata.errors import DatasetError, GestureDataError
from gesturedata.types import DEFAULT_RATE_HZ, JointTrajectory

__all__ = ["ANIMATION_SUFFIXES", "ConvertSummary", "convert", "convert_one"]

ANIMATION_SUFFIXES = (".qianim", ".xar", ".py")
"""File suffixes read as Choregraphe animations (joint values, no retargeting)."""

_MEDIAPIPE_TAILS = ("_body_world", "_hands_world", "_body", "_hands")

Progress = Callable[[int, int, str], None]
"""``progress(done, total, path)`` called after each file."""


@dataclass(frozen=True)
class ConvertSummary:
    """What :func:`convert` did.

    Attributes
    ----------
    out
        The dataset folder written.
    files
        Files converted.
    frames
        Frames written (at the dataset rate), over all recordings.
    segments
        Continuous segments over all recordings.
    units
        Units of movement cut.
    dropped_frames
        Frames the pipeline dropped (undetected person, gaps too long to fill), over all files.
    dropped_tail_frames
        Frames at segment ends that did not fill a unit.
    clipped_frames
        Per joint: frames where retargeting clipped the value to a joint limit.
    failures
        ``(path, reason)`` for each recording that did not convert.
    skipped
        ``(path, reason)`` for each input that is not a recording at all (e.g. a questionnaire
        CSV or a manifest caught by ``recordings/*``); skipping one is not a failure.
    recordings
        Per converted file: name, speaker, path, kind, frames, segments, units, duration_s.
    cpu_s
        CPU seconds the per-file conversions took, summed over the worker processes.
    jobs
        Worker processes used (1: converted in this process).
    """

    out: Path | None
    files: int
    frames: int
    segments: int
    units: int
    dropped_frames: int
    dropped_tail_frames: int
    clipped_frames: dict[str, int]
    failures: tuple[tuple[str, str], ...] = ()
    recordings: tuple[dict[str, Any], ...] = field(default=())
    skipped: tuple[tuple[str, str], ...] = ()
    cpu_s: float = 0.0
    jobs: int = 1

    def to_dict(self) -> dict[str, Any]:
        """The summary as a JSON-ready dict."""
        return {
            "out": None if self.out is None else str(self.out),
            "files": self.files,
            "frames": self.frames,
            "segments": self.segments,
            "units": self.units,
            "dropped_frames": self.dropped_frames,
            "dropped_tail_frames": self.dropped_tail_frames,
            "clipped_frames": dict(self.clipped_frames),
            "failures": [{"path": p, "reason": r} for p, r in self.failures],
            "skipped": [{"path": p, "reason": r} for p, r in self.skipped],
            "recordings": list(self.recordings),
            "cpu_s": self.cpu_s,
            "jobs": self.jobs,
        }


@dataclass(frozen=True)
class _Options:
    topic: str | None
    robot: str
    rate_hz: float
    fps: float | None
    mirror: bool
    moving_only: bool
    read_options: tuple[tuple[str, Any], ...] = ()  # BVH units/up/mapping/keep_tpose (issue 14)


def _rest_pose(joints: Sequence[str]) -> dict[str, float]:
    """Values for joints an animation does not move: the library's relaxed talking pose."""
    from gesturedata.reference_library import REST_POSE_DEG

    return {
        j: (v if j.endswith("Hand") else float(np.deg2rad(v)))
        for j, v in REST_POSE_DEG.items()
        if j in joints
    }


def convert_one(path: str | Path, opts: _Options) -> tuple[JointTrajectory, Any, dict[str, Any]]:
    """Convert one file to ``(trajectory at the dataset rate, keypoints or None, source info)``.

    Raises
    ------
    GestureDataError
        Whatever the reader, normaliser or retargeter raises for this file.
    """
    from gesturedata.robots import get_robot
    from gesturedata.trajectory import resample_trajectory, select_joints

    p = Path(path)
    robot = get_robot(opts.robot)
    joints = tuple(robot.unit_joints)
    if p.is_file() and p.suffix.lower() in ANIMATION_SUFFIXES:
        from gesturedata.animations import read_animation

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
        from gesturedata.pipeline import recording_to_trajectory

        res = recording_to_trajectory(
            p,
            topic=opts.topic,
            fps=opts.fps,
            robot=opts.robot,
            rate_hz=opts.rate_hz,
            mirror=opts.mirror,
            read_options=dict(opts.read_options),
        )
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
    from gesturedata.ingest._read import source_sha256

    source["sha256"] = source_sha256(p)
    source["path"] = str(p.resolve())
    return traj, keypoints, source


def _moving_only(traj: JointTrajectory) -> JointTrajectory:
    try:
        from gesturedata import recognition
    except ImportError as err:
        raise DatasetError(
            "--moving-only needs gesturedata.recognition (gesture segmentation), which is not "
            "available in this installation; convert without --moving-only",
            field="moving_only",
        ) from err
    fn = getattr(recognition, "moving_segments", None)
    if fn is None:
        raise DatasetError(
            "--moving-only needs gesturedata.recognition.moving_segments, which this version of "
            "gesturedata.recognition does not provide; convert without --moving-only",
            field="moving_only",
        )
    out: JointTrajectory = fn(traj)
    return out


def _pipeline_defaults() -> dict[str, Any]:
    """The normalisation and retargeting parameters :func:`convert` leaves at their defaults,
    read from the pipeline's signature so the manifest records what actually ran."""
    import inspect

    from gesturedata.pipeline import recording_to_trajectory

    sig = inspect.signature(recording_to_trajectory)
    keep = ("person", "method", "salvage", "confidence_threshold", "max_gap_s", "cutoff_hz")
    return {k: sig.parameters[k].default for k in keep if k in sig.parameters}


def _worker(path: str, opts: _Options) -> tuple[str, Any]:
    """Process-pool entry: ``("ok", (trajectory, keypoints, source))`` or ``("error", reason)``
    for a user error; the source info carries the CPU seconds the conversion took."""
    cpu0 = time.process_time()
    try:
        traj, kp, source = convert_one(path, opts)
    except GestureDataError as err:
        return "error", f"{type(err).__name__}: {err}"
    source["cpu_s"] = time.process_time() - cpu0
    return "ok", (traj, kp, source)


def _names(paths: Sequence[Path]) -> list[str]:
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


_NEVER_SKIPPED = (*ANIMATION_SUFFIXES, ".mcap", ".bag", ".db3")


def _not_recordings(files: Sequence[Path]) -> list[tuple[str, str]]:
    """Inputs that are no recording at all (their format is not one the readers know).

    Existing paths only: a missing path, or a damaged file with a recording's suffix (``.mcap``,
    ``.bag``, ``.db3``), is a failure, not a skip.
    """
    from gesturedata.errors import IngestError
    from gesturedata.ingest._formats import detect

    out: list[tuple[str, str]] = []
    for f in files:
        if not f.exists() or (f.is_file() and f.suffix.lower() in _NEVER_SKIPPED):
            continue
        try:
            detect(f)
        except IngestError:
            kind = "folder" if f.is_dir() else f"{f.suffix or 'suffix-less'} file"
            out.append((str(f), f"not a recording ({kind} of no supported format)"))
    return out


def _pool(jobs: int) -> cf.ProcessPoolExecutor:
    """A process pool for the per-file conversions.

    ``fork`` where the platform has it: workers start at once with everything already imported,
    and a user's script is not re-imported (``spawn`` and ``forkserver`` re-run an unguarded
    ``__main__``). The workers use numpy and scipy only, never polars, whose thread pool is the
    usual reason to avoid ``fork``.
    """
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    return cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx)


def convert(
    paths: Sequence[str | Path],
    out: str | Path,
    *,
    topic: str | None = None,
    robot: str = "pepper",
    rate_hz: float = DEFAULT_RATE_HZ,
    unit_length: int = 4,
    stride: int = 4,
    fps: float | None = None,
    mirror: bool = False,
    force: bool = False,
    strict: bool = False,
    jobs: int | None = None,
    moving_only: bool = False,
    speakers: Sequence[str] | None = None,
    progress: Progress | None = None,
    read_options: dict[str, Any] | None = None,
) -> ConvertSummary:
    """Convert recordings into one dataset folder of units of movement.

    Parameters
    ----------
    paths
        Recordings (MCAP, ROS 1 bag, rosbag2 folder, OpenPose JSON folder, MediaPipe CSV), robot
        ``/joint_states`` recordings, or Choregraphe animations.
    out
        Dataset folder to write (atomically).
    topic, fps, mirror
        Passed to the pipeline (keypoint topic; frame rate of a file without timestamps, Hz;
        mirror left and right).
    robot
        Robot model name (``"pepper"`` or ``"nao"``); the dataset holds its ``unit_joints``.
    rate_hz
        Dataset frame rate, Hz.
    unit_length, stride
        Unit length L and stride, frames.
    force
        Replace an existing dataset.
    strict
        Stop at the first file that fails (raise) instead of converting the others.
    jobs
        Worker processes (default ``min(files, cpu count)``; 1 converts in this process).
    moving_only
        Keep only moving stretches (needs :mod:`gesturedata.recognition`).
    speakers
        One speaker label per path (default: the recording name).
    progress
        Called as ``progress(done, total, path)`` after each file.
    read_options
        Further :func:`gesturedata.ingest.read` options (BVH ``units``, ``up``, ``mapping``).

    Returns
    -------
    ConvertSummary
        Counts, and the files that failed with their reasons.

    Raises
    ------
    DatasetError
        When no file converts (the message lists each file's reason), or ``strict`` and one fails,
        or the output exists without ``force``.
    """
    from gesturedata.ingest._bvh import expand_bvh_folders

    files = expand_bvh_folders([Path(p) for p in paths])
    if not files:
        raise DatasetError("no input files given; pass recordings to convert", field="paths")
    skipped = _not_recordings(files)
    if skipped and len(skipped) == len(files):
        lines = "\n".join(f"  {p}: {r}" for p, r in skipped)
        raise DatasetError(f"no input is a recording:\n{lines}", path=Path(out))
    if skipped:
        keep = [i for i, f in enumerate(files) if str(f) not in dict(skipped)]
        files = [files[i] for i in keep]
        if speakers is not None:
            speakers = [speakers[i] for i in keep]
    if speakers is not None and len(speakers) != len(files):
        raise DatasetError(
            f"{len(speakers)} speaker labels for {len(files)} files; give one per file",
            field="speakers",
        )
    target = Path(out)
    if target.exists() and not force:
        raise DatasetError(f"{target} already exists; pass --force to replace it", path=target)
    if jobs is not None and jobs < 1:
        raise DatasetError(f"--jobs must be >= 1, got {jobs}", field="jobs", value=jobs)
    opts = _Options(topic, robot, float(rate_hz), fps, mirror, moving_only,
                    tuple(sorted((read_options or {}).items())))  # fmt: skip
    n_jobs = min(len(files), jobs or os.cpu_count() or 1)
    results: dict[int, tuple[str, Any]] = {}
    failures: list[tuple[str, str]] = []

    def record(i: int, outcome: tuple[str, Any]) -> None:
        results[i] = outcome
        if progress is not None:
            progress(len(results), len(files), str(files[i]))
        if outcome[0] == "error" and strict:
            raise DatasetError(
                f"{files[i]}: {outcome[1]} (--strict stops at the first failure)",
                path=files[i],
            )

    if n_jobs == 1:
        for i, f in enumerate(files):
            record(i, _worker(str(f), opts))
    else:
        with _pool(n_jobs) as pool:
            futures = {pool.submit(_worker, str(f), opts): i for i, f in enumerate(files)}
            try:
                for fut in cf.as_completed(futures):
                    record(futures[fut], fut.result())
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise
    names = _names(files)
    recs: list[DatasetRecording] = []
    info: list[dict[str, Any]] = []
    dropped = 0
    cpu_s = 0.0
    for i, f in enumerate(files):
        status, value = results[i]
        if status == "error":
            failures.append((str(f), str(value)))
            continue
        traj, kp, source = value
        dropped += int(source.pop("dropped_frames", 0))
        cpu_s += float(source.pop("cpu_s", 0.0))
        kind = source.pop("kind")
        speaker = speakers[i] if speakers is not None else names[i]
        recs.append(DatasetRecording(names[i], speaker, traj, kp, source))
        starts, _ = unit_starts(traj.segment_ids(), length=unit_length, stride=stride)
        info.append(
            {
                "name": names[i],
                "speaker": speaker,
                "path": str(f),
                "kind": kind,
                "frames": traj.n_frames,
                "segments": int(np.unique(traj.segment_ids()).size),
                "units": int(starts.size),
                "duration_s": float(traj.times[-1] - traj.times[0]) if traj.n_frames else 0.0,
            }
        )
    if not recs:
        lines = "\n".join(f"  {p}: {r}" for p, r in [*failures, *skipped])
        raise DatasetError(f"no file converted into a dataset:\n{lines}", path=target)
    params = {
        "robot": robot,
        "rate_hz": float(rate_hz),
        "unit_length": int(unit_length),
        "stride": int(stride),
        "topic": topic,
        "fps": fps,
        "mirror": bool(mirror),
        "moving_only": bool(moving_only),
        **_pipeline_defaults(),
        "inputs": [str(f) for f in files],
    }
    write_dataset(target, recs, unit_length=unit_length, stride=stride, params=params, force=force)
    joints = recs[0].trajectory.joints
    clipped = dict.fromkeys(joints, 0)
    for r in recs:
        if r.trajectory.clipped is not None:
            for j, name in enumerate(joints):
                clipped[name] += int(r.trajectory.clipped[:, j].sum())
    tail = 0
    for r in recs:
        tail += unit_starts(r.trajectory.segment_ids(), length=unit_length, stride=stride)[1]
    return ConvertSummary(
        out=target,
        files=len(recs),
        frames=sum(r.trajectory.n_frames for r in recs),
        segments=sum(d["segments"] for d in info),
        units=sum(d["units"] for d in info),
        dropped_frames=dropped,
        dropped_tail_frames=tail,
        clipped_frames=clipped,
        failures=tuple(failures),
        recordings=tuple(info),
        skipped=tuple(skipped),
        cpu_s=cpu_s,
        jobs=n_jobs,
    )
