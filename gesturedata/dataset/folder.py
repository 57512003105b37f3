"""The dataset folder: ``manifest.json``, ``frames.parquet`` and ``units.parquet``.

Layout (format ``gesturedata.dataset`` version 1)
-------------------------------------------------
``manifest.json``
    ``format`` (name, version), ``gesturedata_version``, ``robot``, ``joints`` (J names, in
    column order), ``rate_hz``, ``unit_length`` (L), ``stride``, ``counts`` (recordings, frames,
    segments, units, dropped_tail_frames, clipped_frames per joint), ``sources`` (one per
    recording: name, speaker, path, sha256, topic, layout, format, frames read), ``recordings``
    (per recording: frames, segments, units, dropped_tail_frames, start_ns, keypoint layout and
    the processing steps with their parameters) and ``params`` (every conversion parameter).
    No timestamps, so the same inputs give the same manifest.
``frames.parquet``
    One row per resampled frame, recordings one after another: ``recording``, ``speaker``
    (str), ``frame`` (int32, index within the recording), ``segment`` (int32), ``time_s``
    (float64, s from the recording start), one float64 column per joint (radians; hands 0..1),
    ``clip.<joint>`` (bool, True where retargeting clipped the value to a limit), then the
    normalised body-frame human keypoints of that frame as float32 columns ``kp.<point>.x``,
    ``kp.<point>.y``, ``kp.<point>.z`` (m, body frame: X forward, Y left, Z up) and
    ``kp.<point>.c`` (confidence 0..1); NaN where a point is missing, null where the recording's
    layout lacks the point (or it has no keypoints at all, e.g. a Choregraphe animation).
``units.parquet``
    One row per unit: ``unit_id`` (int64, 0..N-1 over the dataset), ``recording``, ``speaker``,
    ``segment`` (int32), ``start_s`` (float64, s), then L x J float32 columns ``p{i}_{joint}``
    (pose ``i`` of the unit, pose-major: all joints of pose 0, then pose 1, ...).

The folder is written atomically (:func:`gesturedata.util.files.atomic_dir`): into a hidden
temporary folder beside the target, renamed into place when complete; ``force`` swaps it with the
old dataset in one atomic step where the system allows it. A process killed at any instant leaves
the complete old or the complete new dataset at the target; the next write to the same target puts
back a dataset a killed replacement moved away and removes the hidden folders dead writers left.
An output the operating system refuses (permission, space, read-only) is an
:class:`~gesturedata.errors.OutputError`.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from collections.abc import Set as AbstractSet
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from gesturedata.dataset._parquet import (
    DATASET_FORMAT,
    DatasetRecording,
    frames_table,
    unit_columns,
    units_table,
)

# the reader lives in its own module; re-exported here, where the folder format is documented
from gesturedata.dataset.reader import Dataset, read_dataset
from gesturedata.dataset.units import cut_units
from gesturedata.errors import DatasetError
from gesturedata.types import JointTrajectory, UnitSet
from gesturedata.util.files import atomic_dir, open_output, recover_target
from gesturedata.util.json_round import json_default

__all__ = [
    "DATASET_FORMAT",
    "Dataset",
    "DatasetRecording",
    "check_next_recording",
    "check_target",
    "read_dataset",
    "recording_entry",
    "shape_error_of",
    "unit_columns",
    "write_dataset",
]


def _check_recordings(recordings: Sequence[DatasetRecording]) -> tuple[tuple[str, ...], str]:
    if not recordings:
        raise DatasetError("no recordings to write into the dataset", field="recordings")
    first = recordings[0].trajectory
    names: set[str] = set()
    for rec in recordings:
        check_next_recording(rec, names, first.joints, first.robot)
        names.add(rec.name)
    return first.joints, first.robot


def check_next_recording(
    rec: DatasetRecording,
    names: AbstractSet[str],
    joints: tuple[str, ...],
    robot: str,
) -> None:
    """Refuse a recording whose name one of ``names`` (those already in the dataset) is, or whose
    robot and joints are not the first recording's ``robot`` and ``joints``."""
    t = rec.trajectory
    if rec.name in names:
        raise DatasetError(
            f"two recordings are named {rec.name!r}; give each recording a unique name",
            field="name",
            value=rec.name,
        )
    if t.joints != joints or t.robot != robot:
        raise DatasetError(
            f"recording {rec.name!r} has robot {t.robot!r} joints {list(t.joints)}, the first "
            f"has {robot!r} {list(joints)}; a dataset holds one robot's joints",
            field="joints",
            value=rec.name,
        )


def check_target(target: Path, force: bool) -> None:
    """Refuse to write a dataset into ``target`` when it exists without ``force``, or exists and
    is not a dataset (no ``manifest.json``: never replaced, even with ``force``).

    First recovers from a writer killed while replacing ``target``
    (:func:`gesturedata.util.files.recover_target`): a dataset it moved away is put back, what dead
    writers left beside it is removed.

    Raises
    ------
    DatasetError
        Naming the folder and what to do.
    """
    recover_target(target)
    if target.exists() and not force:
        raise DatasetError(f"{target} already exists; pass --force to replace it", path=target)
    if target.exists() and not (target / "manifest.json").is_file():
        raise DatasetError(
            f"{target} exists and is not a gesturedata dataset; refusing to replace it even with "
            "--force; pick another output folder",
            path=target,
        )


def _dataset_rate(recordings: Sequence[DatasetRecording], params: dict[str, Any] | None) -> float:
    """The dataset's frame rate, Hz: the rate the trajectories carry (``sample_rate_hz``), else
    the one rate their timestamps show; a ``params["rate_hz"]`` that says otherwise is an error
    (it documents the rate, it never overrides the data)."""
    carried = {
        r.trajectory.sample_rate_hz for r in recordings if r.trajectory.sample_rate_hz is not None
    }
    if len(carried) > 1:
        raise DatasetError(
            f"the recordings are sampled at different rates {sorted(carried)} Hz; resample them "
            "to one rate first",
            field="rate_hz",
            value=sorted(carried),
        )
    if carried:
        rate_hz = float(next(iter(carried)))
    else:
        rates = {round(r.trajectory.rate_hz(), 6) for r in recordings if r.trajectory.n_frames > 1}
        rate_hz = float(next(iter(rates))) if len(rates) == 1 else float("nan")
    stated = None if not params or "rate_hz" not in params else float(params["rate_hz"])
    if stated is not None:
        if np.isfinite(rate_hz) and not np.isclose(stated, rate_hz, rtol=1e-6, atol=0.0):
            raise DatasetError(
                f"params say rate_hz = {stated:g} Hz but the recordings are at {rate_hz:g} Hz",
                field="rate_hz",
                value=stated,
            )
        rate_hz = stated if not np.isfinite(rate_hz) else rate_hz
    return rate_hz


def shape_error_of(t: JointTrajectory) -> Any:
    """Per-arm shape error of the retargeting (the last ``retarget`` provenance step's; None for
    joint-state recordings and animations)."""
    steps = [s for s in t.provenance.steps if s.get("step") == "retarget"]
    return steps[-1].get("shape_error") if steps else None


def recording_entry(rec: DatasetRecording, units: UnitSet, dropped: int) -> dict[str, Any]:
    """The manifest's entry of one recording (both dataset writers use it): counts, timing,
    keypoint source, retargeting shape error and provenance steps."""
    t = rec.trajectory
    return {
        "name": rec.name,
        "speaker": rec.speaker,
        "frames": t.n_frames,
        "segments": int(np.unique(t.segment_ids()).shape[0]) if t.n_frames else 0,
        "units": units.n_units,
        "dropped_tail_frames": dropped,
        "start_ns": int(t.start_ns),
        "duration_s": float(t.times[-1] - t.times[0]) if t.n_frames else 0.0,
        "keypoint_layout": rec.keypoints.layout if rec.keypoints is not None else None,
        "person": rec.keypoints.person if rec.keypoints is not None else None,
        "shape_error": shape_error_of(t),
        "steps": list(t.provenance.steps),
    }


def write_dataset(
    out: str | Path,
    recordings: Sequence[DatasetRecording],
    *,
    unit_length: int = 4,
    stride: int = 4,
    params: dict[str, Any] | None = None,
    force: bool = False,
) -> Path:
    """Write recordings as a dataset folder (layout in the module docstring), atomically.

    Parameters
    ----------
    out
        Dataset folder to create.
    recordings
        Recordings at one common rate, with the same robot and joints.
    unit_length, stride
        Unit length L and stride, frames.
    params
        Every conversion parameter, recorded in the manifest.
    force
        Replace an existing folder (only once the new one is complete).

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    DatasetError
        When ``out`` exists without ``force``, or the recordings disagree on robot or joints.
    OutputError
        When the operating system refuses the write (see :func:`gesturedata.util.files.atomic_dir`).
    """
    from gesturedata import __version__

    target = Path(out)
    joints, robot = _check_recordings(recordings)
    check_target(target, force)
    rate_hz = _dataset_rate(recordings, params)
    unit_sets: list[UnitSet] = []
    per_rec: list[dict[str, Any]] = []
    clipped_total = dict.fromkeys(joints, 0)
    for rec in recordings:
        units, dropped = cut_units(
            rec.trajectory,
            length=unit_length,
            stride=stride,
            recording=rec.name,
            speaker=rec.speaker,
        )
        unit_sets.append(units)
        t = rec.trajectory
        if t.clipped is not None:
            for j, name in enumerate(joints):
                clipped_total[name] += int(t.clipped[:, j].sum())
        per_rec.append(recording_entry(rec, units, dropped))
    units_frame = pl.concat([units_table(u) for u in unit_sets], how="vertical")
    units_frame = units_frame.with_columns(
        pl.int_range(0, units_frame.height, dtype=pl.Int64).alias("unit_id")
    )
    frames = pl.concat([frames_table(r) for r in recordings], how="diagonal_relaxed")
    manifest = {
        "format": DATASET_FORMAT,
        "gesturedata_version": __version__,
        "robot": robot,
        "joints": list(joints),
        "rate_hz": rate_hz,
        "unit_length": int(unit_length),
        "stride": int(stride),
        "counts": {
            "recordings": len(recordings),
            "speakers": len({r.speaker for r in recordings}),
            "frames": int(frames.height),
            "segments": int(sum(r["segments"] for r in per_rec)),
            "units": int(units_frame.height),
            "dropped_tail_frames": int(sum(r["dropped_tail_frames"] for r in per_rec)),
            "clipped_frames": clipped_total,
        },
        "sources": [{"name": r.name, "speaker": r.speaker, **r.source} for r in recordings],
        "recordings": per_rec,
        "params": dict(params or {}),
    }
    with atomic_dir(target, force=force) as tmp:
        (tmp / "manifest.json").write_text(
            json.dumps(manifest, indent=2, sort_keys=False, default=json_default) + "\n"
        )
        with open_output(tmp / "frames.parquet") as fh:
            frames.write_parquet(fh)
        with open_output(tmp / "units.parquet") as fh:
            units_frame.write_parquet(fh)
    return target
