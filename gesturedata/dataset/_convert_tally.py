"""The driver's side of a conversion: each file's outcome taken as it arrives, in input order,
into the dataset being written (:class:`ConvertTally`).

A converted file goes into the dataset (a robot recording waits until a human one shows the
dataset is human, :class:`~gesturedata.dataset._robot_hold.RobotHold`); a failed one is listed
with its reason as the user reads it; every warning, time and callback is recorded here, so
that :func:`gesturedata.dataset.convert` only sets the run up and writes the summary.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gesturedata.dataset._remote_inputs import UNREACHABLE, InputSpec
from gesturedata.dataset._robot_hold import RobotHold, robot_note
from gesturedata.dataset._stream import DatasetStream
from gesturedata.dataset.convert_options import ConvertOptions, RunOptions
from gesturedata.dataset.file_report import FileReport
from gesturedata.dataset.folder import DatasetRecording
from gesturedata.dataset.units import unit_starts
from gesturedata.errors import DatasetError
from gesturedata.executors import WORKER_DIED, ExecutorError, Outcome, TaskError

__all__ = ["ConvertTally"]


@dataclass(eq=False)
class ConvertTally:
    """What a conversion has seen so far, and the dataset it writes into.

    Attributes
    ----------
    files, names, speakers, specs
        The files converted, in input order, with their recording names, speaker labels and
        input specs.
    opts, how
        The conversion's options and how the run goes.
    failures, tracebacks
        (file, reason) of each failed file; (file, traceback) of those that failed inside
        gesturedata (not the file's fault).
    warns
        Every warning a task emitted: ``{"path", "kind", "message"}``.
    info
        One summary dict per recording added (name, speaker, path, kind, frames, segments,
        units, duration_s).
    walls
        Each task's wall time, s.
    robot_out
        (file, note) of the robot recordings left out of a human dataset.
    dropped
        Frames the pipeline dropped, over the recordings added.
    cpu_s, write_s
        The tasks' CPU time and the driver's time writing the dataset, s.
    """

    files: list[Path]
    names: list[str]
    speakers: list[str]
    specs: list[InputSpec]
    opts: ConvertOptions
    how: RunOptions
    failures: list[tuple[str, str]] = field(default_factory=list)
    tracebacks: list[tuple[str, str]] = field(default_factory=list)
    warns: list[dict[str, str]] = field(default_factory=list)
    info: list[dict[str, Any]] = field(default_factory=list)
    walls: list[float] = field(default_factory=list)
    robot_out: list[tuple[str, str]] = field(default_factory=list)
    dropped: int = 0
    cpu_s: float = 0.0
    write_s: float = 0.0
    hold: RobotHold = field(init=False)

    def __post_init__(self) -> None:
        self.hold = RobotHold(self.opts.include_robot)

    def take(self, out: Outcome[Any], ds: DatasetStream) -> None:
        """One file's outcome: added to ``ds`` (or held, or listed as failed), its warnings and
        times recorded, the callbacks called.

        Raises
        ------
        ExecutorError
            The file's node could not read it and the run does not skip unreachable inputs.
        DatasetError
            The file failed and the run is strict.
        """
        how, i = self.how, out.index
        f = self.files[i]
        self.cpu_s += out.cpu_s
        self.walls.append(out.wall_s)
        self.warns.extend(
            {"path": str(f), "kind": w.kind, "message": w.message} for w in out.warnings
        )
        reason = "" if out.error is None else _reason(out.error, self.opts, f, how.hints == "cli")
        if out.error is not None and out.error.kind == UNREACHABLE and not how.skip_unreachable:
            raise ExecutorError(
                f"{reason}\nnothing was written: a node that cannot read an input "
                "fails the run (skip_unreachable / --skip-unreachable converts the "
                "others and lists it as failed)",
                path=f,
                field="node",
            )
        if out.error is not None:
            self.failures.append((str(f), reason))
            if not out.error.user_error and out.error.traceback:
                self.tracebacks.append((str(f), out.error.traceback))
        else:
            ready, left_out = self.hold.offer(i, out)
            self.robot_out.extend((str(self.files[j]), robot_note()) for j in left_out)
            self.add(ds, ready)
        if how.on_file is not None:
            pairs = tuple((w.kind, w.message) for w in out.warnings)
            how.on_file(FileReport(str(f), out.error is None, reason, pairs))
        if how.progress is not None:
            how.progress(i + 1, len(self.files), str(f))
        if out.error is not None and how.strict:
            raise DatasetError(f"{f}: {reason} (--strict stops at the first failure)", path=f)

    def add(self, ds: DatasetStream, ready: list[tuple[int, Outcome[Any]]]) -> None:
        """Stream the converted files ``ready`` (input index, outcome) into ``ds``."""
        for j, o in ready:
            t0 = time.perf_counter()
            self.dropped += _add(ds, o, self.names[j], self.speakers[j], self.specs[j], self.info)
            self.write_s += time.perf_counter() - t0


def _reason(err: TaskError, opts: ConvertOptions, path: Path, cli_hints: bool) -> str:
    """A failed file's reason as the user reads it."""
    if err.field == "fps" and opts.fps is None and err.kind == "IngestError":
        how = "--fps, e.g. --fps 30" if cli_hints else "fps=..., e.g. fps=30"
        return (
            f"IngestError: {path} holds no timestamps (an OpenPose JSON folder); give its "
            f"frame rate with {how}"
        )
    if err.kind == WORKER_DIED:
        return str(err)
    if not err.user_error:
        return f"{err} (an internal error of gesturedata, not of the file; -v shows the traceback)"
    return str(err)


def _add(
    ds: DatasetStream,
    out: Outcome[Any],
    name: str,
    speaker: str,
    spec: InputSpec,
    info: list[dict[str, Any]],
) -> int:
    """Stream one converted file into the dataset; returns the frames the pipeline dropped.
    The source's ``path`` is resolved here (a task that read a shipped copy resolved the copy)."""
    assert out.value is not None
    traj, kp, source, frames_part = out.value
    source["path"] = str(Path(spec.path).resolve())
    dropped = int(source.pop("dropped_frames", 0))
    kind = source.pop("kind")
    entry = ds.add(DatasetRecording(name, speaker, traj, kp, source), frames_part)
    starts, _ = unit_starts(traj.segment_ids(), length=ds.unit_length, stride=ds.stride)
    info.append(
        {
            "name": name,
            "speaker": speaker,
            "path": spec.given,
            "kind": kind,
            "frames": traj.n_frames,
            "segments": int(np.unique(traj.segment_ids()).size),
            "units": int(starts.size),
            "duration_s": entry["duration_s"],
        }
    )
    return dropped
