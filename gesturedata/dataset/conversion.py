"""Recordings to a dataset folder: ingest, normalise, retarget, cut units, write.

:func:`convert` runs one task per file on an executor (:mod:`gesturedata.executors`: a local
process pool by default, or Ray): :func:`gesturedata.pipeline.recording_to_trajectory` for
recordings, Choregraphe animations (``.qianim``, ``.xar``, ``.py``) and robot ``/joint_states``
recordings taken as they are (no retargeting). Results come back in input order and are
streamed into the dataset folder one recording at a time (:mod:`gesturedata.dataset._stream`),
so this process holds one recording's arrays at a time and the bytes do not depend on the
executor or on scheduling. Robot ``/joint_states`` recordings among human keypoint recordings
are left out, with a note, unless ``options.include_robot``
(:mod:`gesturedata.dataset._robot_hold`).
A file that fails is reported with its reason; converting nothing is an error listing every
file's reason. Inputs reach every node (:mod:`gesturedata.dataset._remote_inputs`): relative
paths are resolved here, and an input a node cannot see travels as bytes (``run.ship_inputs``);
a node that cannot read an input fails the whole run with nothing written, naming the node,
unless ``run.skip_unreachable``: never a dataset of whatever landed on the other nodes. The folder
appears atomically, and never replaces one that another process wrote meanwhile unless
``force``. What the dataset holds is one :class:`ConvertOptions`, how the run goes one
:class:`RunOptions` (:mod:`gesturedata.dataset.convert_options`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from gesturedata.dataset._convert_one import (
    ANIMATION_SUFFIXES,
    convert_one,
    convert_task,
    given_speech,
    not_recordings,
    pipeline_defaults,
    recording_names,
)
from gesturedata.dataset._convert_tally import ConvertTally
from gesturedata.dataset._inputs import Inputs, expand_inputs
from gesturedata.dataset._remote_inputs import (
    InputTasks,
    convert_input_task,
    input_spec,
    plan_shipping,
)
from gesturedata.dataset._stream import streaming_dataset
from gesturedata.dataset.convert_options import ConvertOptions, RunOptions
from gesturedata.dataset.file_report import FileReport, warning_kind
from gesturedata.errors import DatasetError
from gesturedata.executors import Executor, LocalExecutor
from gesturedata.ingest import ReadOptions

__all__ = [
    "ANIMATION_SUFFIXES",
    "ConvertOptions",
    "ConvertSummary",
    "FileReport",
    "RunOptions",
    "convert",
    "convert_one",
    "convert_task",
    "warning_kind",
]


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
        Tasks that could run at once (local: worker processes, 1 = this process; ray: the
        cluster's CPUs).
    warnings
        Every warning a file's conversion emitted: ``{"path", "kind", "message"}``, files in
        input order (also in the manifest's ``warnings``).
    executor
        ``"local"`` or ``"ray"``.
    wall_s
        Per file (input order, converted or failed): wall seconds its task ran in its worker.
    tracebacks
        ``(path, traceback)`` for each file that failed with an internal error (a bug, not a
        problem of the file).
    write_s
        Wall seconds this process spent writing the dataset (streaming each recording in, then
        the final files): the serial part of a conversion, whatever the executor.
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
    warnings: tuple[dict[str, str], ...] = ()
    executor: str = "local"
    wall_s: tuple[float, ...] = ()
    tracebacks: tuple[tuple[str, str], ...] = ()
    write_s: float = 0.0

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
            "executor": self.executor,
            "warnings": list(self.warnings),
            "task_wall_s": list(self.wall_s),
            "write_s": self.write_s,
        }


def convert(
    paths: Sequence[str | Path],
    out: str | Path,
    options: ConvertOptions | None = None,
    *,
    speakers: Sequence[str] | None = None,
    force: bool = False,
    jobs: int | None = None,
    executor: Executor | None = None,
    run: RunOptions | None = None,
) -> ConvertSummary:
    """Convert recordings into one dataset folder of units of movement.

    Parameters
    ----------
    paths
        Recordings (MCAP, ROS 1 bag, rosbag2 folder, OpenPose JSON folder, MediaPipe CSV, and
        whatever else :func:`gesturedata.ingest.read` reads), robot ``/joint_states`` recordings,
        or Choregraphe animations.
    out
        Dataset folder to write (atomically).
    options
        What the dataset holds (:class:`~gesturedata.dataset.convert_options.ConvertOptions`:
        topic, robot, rate_hz, unit_length, stride, fps, mirror, moving_only, include_robot,
        speech, reader options and retarget parameters); default all at their defaults. A
        conversion with robot ``/joint_states`` recordings among human keypoint recordings
        leaves them out (each noted in ``skipped`` and the manifest's ``skipped``) unless
        ``include_robot``: a recorded robot is no speaker of a human dataset (``convert
        recordings/*`` of the demo would otherwise train and score on it as a fourth person).
    speakers
        One speaker label per path (default: the recording name).
    force
        Replace an existing dataset (also one another process wrote while this one converted).
    jobs
        Local worker processes when no ``executor`` is given (default ``min(files, cpu
        count)``; 1 converts in this process).
    executor
        Where the per-file tasks run (default: a :class:`~gesturedata.executors.LocalExecutor`
        of ``jobs`` processes, closed at the end; a given executor is left open).
    run
        How the run goes (:class:`~gesturedata.dataset.convert_options.RunOptions`: strict,
        ship_inputs, skip_unreachable, progress and on_file callbacks); default its defaults.

    Returns
    -------
    ConvertSummary
        Counts, and the files that failed with their reasons.

    Raises
    ------
    DatasetError
        When no file converts (the message lists each file's reason), or ``run.strict`` and one
        fails, or the output exists without ``force``.
    GestureDataError
        When the output appeared while converting (another process wrote it) without ``force``.
    ExecutorError
        When a node cannot read an input (not shipped) and not ``run.skip_unreachable``: nothing
        is written.
    """
    opts = options if options is not None else ConvertOptions()
    how = run if run is not None else RunOptions()
    _check_rates(opts.rate_hz, opts.fps)
    given, files, labels, skipped = _inputs(paths, speakers, Path(out))
    target = Path(out)
    if jobs is not None and jobs < 1:
        raise DatasetError(f"--jobs must be >= 1, got {jobs}", field="jobs", value=jobs)
    # what every task receives: the rate a float, a BVH mapping file and the speech sidecar
    # made absolute (a task may run elsewhere)
    opts = replace(
        opts,
        rate_hz=float(opts.rate_hz),
        read=_resolved(opts.read),
        speech=given_speech(opts.speech, files),
    )
    own = executor is None
    ex = LocalExecutor(min(len(files), jobs or LocalExecutor().workers)) if own else executor
    assert ex is not None
    names = recording_names(files)
    # relative paths resolved here, on the driver; a BVH mapping file goes where its input goes
    mapping = opts.read.mapping
    extra = [Path(mapping)] if mapping is not None else []
    specs = [input_spec(f, extra if f.suffix.lower() == ".bvh" else []) for f in files]
    ship = plan_shipping(ex, specs, how.ship_inputs)
    spoken = labels if labels is not None else names
    args = [(opts, names[i], spoken[i]) for i in range(len(files))]
    tally = ConvertTally(files, names, spoken, specs, opts, how)
    notes = [*skipped, *given.notes]  # with the robot recordings left out, the manifest's skipped
    try:
        with (
            streaming_dataset(
                target, unit_length=opts.unit_length, stride=opts.stride, force=force
            ) as ds,
            ex.map_ordered(
                convert_input_task, InputTasks(ex, specs, ship, convert_task, args)
            ) as stream,
        ):
            for outcome in stream:
                tally.take(outcome, ds)
            tally.add(ds, tally.hold.release())  # no human recording came: the robot ones stay
            if not tally.info:
                lines = "\n".join(f"  {p}: {r}" for p, r in [*tally.failures, *skipped])
                raise DatasetError(f"no file converted into a dataset:\n{lines}", path=target)
            t0 = time.perf_counter()
            left_out = [*notes, *tally.robot_out]
            ds.finish(
                _params(opts, files),
                {
                    "warnings": tally.warns,
                    "skipped": [{"path": p, "reason": r} for p, r in left_out],
                },
            )
            tally.write_s += time.perf_counter() - t0
            clipped = dict(ds.clipped)
    finally:
        if own:
            ex.close()
    info = tally.info
    return ConvertSummary(
        out=target,
        files=len(info),
        frames=sum(d["frames"] for d in info),
        segments=sum(d["segments"] for d in info),
        units=sum(d["units"] for d in info),
        dropped_frames=tally.dropped,
        dropped_tail_frames=sum(r["dropped_tail_frames"] for r in ds.recordings),
        clipped_frames=clipped,
        failures=tuple(tally.failures),
        recordings=tuple(info),
        skipped=(*notes, *tally.robot_out),
        cpu_s=tally.cpu_s,
        jobs=ex.workers,
        warnings=tuple(tally.warns),
        executor=ex.name,
        wall_s=tuple(tally.walls),
        tracebacks=tuple(tally.tracebacks),
        write_s=tally.write_s,
    )


def _inputs(
    paths: Sequence[str | Path], speakers: Sequence[str] | None, out: Path
) -> tuple[Inputs, list[Path], list[str] | None, list[tuple[str, str]]]:
    """The inputs as files to convert: folders opened, a MediaPipe trial's files as one
    recording, duplicates read once (noted), and the files that are no recordings left out
    (with why), with their speaker labels.

    Raises
    ------
    DatasetError
        A URL among ``paths``; a speaker label count that is not one per input (or per file);
        no input; no input that is a recording.
    """
    for p in paths:
        if isinstance(p, str) and "://" in p:
            raise DatasetError(
                f"{p} is a URL; convert reads files: copy the recordings to a disk the "
                "converting machine sees (or mount the bucket, e.g. with s3fs or gcsfuse) and "
                "pass those paths; with --executor ray the bytes then reach every node",
                path=p,
                field="paths",
            )
    if speakers is not None and len(speakers) != len(paths):
        raise DatasetError(
            f"{len(speakers)} speaker labels for {len(paths)} inputs; give one per input",
            field="speakers",
        )
    given = expand_inputs([Path(p) for p in paths], speakers)
    files, labels = given.paths, given.speakers
    if not files:
        raise DatasetError("no input files given; pass recordings to convert", field="paths")
    skipped = not_recordings(files)
    if skipped and len(skipped) == len(files):
        lines = "\n".join(f"  {p}: {r}" for p, r in skipped)
        raise DatasetError(f"no input is a recording:\n{lines}", path=out)
    if skipped:
        keep = [i for i, f in enumerate(files) if str(f) not in dict(skipped)]
        files = [files[i] for i in keep]
        if labels is not None:
            labels = [labels[i] for i in keep]
    if labels is not None and len(labels) != len(files):
        raise DatasetError(
            f"{len(labels)} speaker labels for {len(files)} files; give one per file",
            field="speakers",
        )
    return given, files, labels, skipped


def _params(opts: ConvertOptions, files: list[Path]) -> dict[str, Any]:
    """The manifest's ``params``: the options that shape the dataset, the pipeline's defaults,
    the retarget parameters changed from theirs, and the inputs."""
    changed = opts.retarget.changed()
    return {
        "robot": opts.robot,
        "rate_hz": opts.rate_hz,
        "unit_length": int(opts.unit_length),
        "stride": int(opts.stride),
        "topic": opts.topic,
        "fps": opts.fps,
        "mirror": bool(opts.mirror),
        "moving_only": bool(opts.moving_only),
        "include_robot": bool(opts.include_robot),
        **pipeline_defaults(),
        **({"retarget": dict(sorted(changed.items()))} if changed else {}),
        "inputs": [str(f) for f in files],
    }


def _resolved(read: ReadOptions) -> ReadOptions:
    """``read`` with a BVH ``mapping`` file made absolute (a task may run elsewhere)."""
    if read.mapping is None:
        return read
    return replace(read, mapping=os.path.abspath(read.mapping))


def _check_rates(rate_hz: Any, fps: Any) -> None:
    """The one rate rule (:func:`gesturedata.types.rate_hz_problem`) for ``rate_hz`` and
    ``fps``."""
    from gesturedata.types import rate_hz_problem

    for key, value in (("rate_hz", rate_hz), ("fps", fps)):
        why = None if value is None and key == "fps" else rate_hz_problem(value)
        if why is not None:
            raise DatasetError(f"{key} {value!r} {why}", field=key, value=value)
