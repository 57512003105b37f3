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

The folder is written atomically (:func:`gesturedata._files.atomic_dir`): into a hidden temporary
folder beside the target, renamed into place when complete. A process killed while writing leaves
the previous dataset intact; the hidden folder it leaves is removed by the next write to the same
target. For tests, the environment variable ``GESTUREDATA_TEST_WRITE_DELAY_S`` makes the writer
sleep that many seconds between files (so a test can kill it halfway).
"""

from __future__ import annotations

import json
import os
import shutil
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from gesturedata._files import atomic_dir, sha256_path
from gesturedata.dataset.units import INDEX_SCHEMA, cut_units, empty_units
from gesturedata.errors import DatasetError, GestureDataWarning
from gesturedata.layouts import layout_points
from gesturedata.types import JointTrajectory, KeypointSequence, Provenance, UnitSet

__all__ = [
    "DATASET_FORMAT",
    "Dataset",
    "DatasetRecording",
    "read_dataset",
    "unit_columns",
    "write_dataset",
]

DATASET_FORMAT: dict[str, Any] = {"name": "gesturedata.dataset", "version": 1}
_FILES = ("manifest.json", "frames.parquet", "units.parquet")
_PID_FILE = ".writer.pid"
_DELAY_ENV = "GESTUREDATA_TEST_WRITE_DELAY_S"


@dataclass(frozen=True, eq=False)
class DatasetRecording:
    """One recording going into a dataset.

    Attributes
    ----------
    name
        Recording name (unique within the dataset), e.g. the file's stem.
    speaker
        Speaker label (several recordings may share one).
    trajectory
        (T, J) joint trajectory at the dataset rate.
    keypoints
        Normalised body-frame 3-D keypoints on the same frames (matched by time), or None.
    source
        ``path``, ``sha256``, ``topic``, ``layout``, ``format``, ``frames`` (frames read) of the
        source file; empty for generated data.
    """

    name: str
    speaker: str
    trajectory: JointTrajectory
    keypoints: KeypointSequence | None = None
    source: dict[str, Any] = field(default_factory=dict)


def unit_columns(length: int, joints: Sequence[str]) -> list[str]:
    """Value column names of ``units.parquet``: ``p{i}_{joint}``, pose-major."""
    return [f"p{i}_{j}" for i in range(length) for j in joints]


def _check_recordings(recordings: Sequence[DatasetRecording]) -> tuple[tuple[str, ...], str]:
    if not recordings:
        raise DatasetError("no recordings to write into the dataset", field="recordings")
    first = recordings[0].trajectory
    names: set[str] = set()
    for rec in recordings:
        t = rec.trajectory
        if rec.name in names:
            raise DatasetError(
                f"two recordings are named {rec.name!r}; give each recording a unique name",
                field="name",
                value=rec.name,
            )
        names.add(rec.name)
        if t.joints != first.joints or t.robot != first.robot:
            raise DatasetError(
                f"recording {rec.name!r} has robot {t.robot!r} joints {list(t.joints)}, the first "
                f"has {first.robot!r} {list(first.joints)}; a dataset holds one robot's joints",
                field="joints",
                value=rec.name,
            )
    return first.joints, first.robot


def _frames_table(rec: DatasetRecording) -> pl.DataFrame:
    t = rec.trajectory
    n = t.n_frames
    cols: dict[str, pl.Series] = {
        "recording": pl.Series([rec.name] * n, dtype=pl.String),
        "speaker": pl.Series([rec.speaker] * n, dtype=pl.String),
        "frame": pl.Series(np.arange(n, dtype=np.int32)),
        "segment": pl.Series(t.segment_ids().astype(np.int32)),
        "time_s": pl.Series(t.times.astype(np.float64)),
    }
    for j, name in enumerate(t.joints):
        cols[name] = pl.Series(t.q[:, j].astype(np.float64))
    clipped = t.clipped if t.clipped is not None else np.zeros((n, len(t.joints)), dtype=bool)
    for j, name in enumerate(t.joints):
        cols[f"clip.{name}"] = pl.Series(clipped[:, j].astype(bool))
    kp = rec.keypoints
    if kp is not None and kp.n_frames > 0:
        pts, conf = _keypoints_on_frames(kp, t.times)
        axes = "xyz"[: pts.shape[2]]
        for k, point in enumerate(layout_points(kp.layout)):
            for a, axis in enumerate(axes):
                cols[f"kp.{point}.{axis}"] = pl.Series(pts[:, k, a], dtype=pl.Float32)
            cols[f"kp.{point}.c"] = pl.Series(conf[:, k], dtype=pl.Float32)
    return pl.DataFrame(cols)


def _keypoints_on_frames(
    kp: KeypointSequence, times: np.ndarray[Any, Any]
) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]:
    """Keypoints (T, K, D) and confidence (T, K) at the trajectory's frames, nearest in time
    within half a frame; NaN (confidence 0) where none is that close."""
    if kp.n_frames == times.shape[0] and np.allclose(kp.times, times, atol=1e-6):
        return kp.points.astype(np.float32), kp.confidence.astype(np.float32)
    step = float(np.median(np.diff(times))) if times.shape[0] > 1 else 1.0
    right = np.clip(np.searchsorted(kp.times, times), 0, kp.n_frames - 1)
    left = np.clip(right - 1, 0, kp.n_frames - 1)
    pick = np.where(np.abs(kp.times[left] - times) <= np.abs(kp.times[right] - times), left, right)
    near = np.abs(kp.times[pick] - times) <= step / 2 + 1e-9
    pts = kp.points[pick].astype(np.float32)
    conf = kp.confidence[pick].astype(np.float32)
    pts[~near] = np.nan
    conf[~near] = 0.0
    return pts, conf


def _units_table(units: UnitSet) -> pl.DataFrame:
    flat = units.flat()
    names = unit_columns(units.unit_length, units.joints)
    values = pl.DataFrame({c: pl.Series(flat[:, i], dtype=pl.Float32) for i, c in enumerate(names)})
    index: pl.DataFrame = units.index.cast(INDEX_SCHEMA)
    return pl.concat([index, values], how="horizontal")


def _remove_stale_partials(target: Path) -> None:
    """Remove hidden temporary folders a killed writer left beside ``target``."""
    for stale in target.parent.glob(f".{target.name}.partial-*"):
        pid_file = stale / _PID_FILE
        try:
            pid = int(pid_file.read_text())
        except (OSError, ValueError):
            pid = None
        if pid is not None and pid != os.getpid() and _alive(pid):
            continue  # another live writer
        shutil.rmtree(stale, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _pause() -> None:
    delay = os.environ.get(_DELAY_ENV)
    if delay:
        time.sleep(float(delay))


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
    """
    from gesturedata import __version__

    target = Path(out)
    joints, robot = _check_recordings(recordings)
    if target.exists() and not force:
        raise DatasetError(f"{target} already exists; pass --force to replace it", path=target)
    if target.exists() and not (target / "manifest.json").is_file():
        raise DatasetError(
            f"{target} exists and is not a gesturedata dataset; refusing to replace it even with "
            "--force; pick another output folder",
            path=target,
        )
    rates = {round(r.trajectory.rate_hz(), 6) for r in recordings if r.trajectory.n_frames > 1}
    rate_hz = float(next(iter(rates))) if len(rates) == 1 else float("nan")
    if params and "rate_hz" in params:
        rate_hz = float(params["rate_hz"])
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
        per_rec.append(
            {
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
                "steps": list(t.provenance.steps),
            }
        )
    units_frame = pl.concat([_units_table(u) for u in unit_sets], how="vertical")
    units_frame = units_frame.with_columns(
        pl.int_range(0, units_frame.height, dtype=pl.Int64).alias("unit_id")
    )
    frames = pl.concat([_frames_table(r) for r in recordings], how="diagonal_relaxed")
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
    _remove_stale_partials(target)
    with atomic_dir(target, force=force) as tmp:
        (tmp / _PID_FILE).write_text(str(os.getpid()))
        (tmp / "manifest.json").write_text(
            json.dumps(manifest, indent=2, sort_keys=False, default=_json_default) + "\n"
        )
        _pause()
        frames.write_parquet(tmp / "frames.parquet")
        _pause()
        units_frame.write_parquet(tmp / "units.parquet")
        _pause()
        (tmp / _PID_FILE).unlink()
    return target


@dataclass(frozen=True, eq=False)
class Dataset:
    """A dataset folder read back.

    Attributes
    ----------
    path
        The folder.
    manifest
        ``manifest.json`` as a dict.
    frames
        ``frames.parquet`` (one row per frame).
    units
        The units (N, L, J) with their index table.
    """

    path: Path
    manifest: dict[str, Any]
    frames: pl.DataFrame
    units: UnitSet

    @property
    def joints(self) -> tuple[str, ...]:
        """Joint names, in column order."""
        return tuple(self.manifest["joints"])

    @property
    def rate_hz(self) -> float:
        """Frame rate, Hz."""
        return float(self.manifest["rate_hz"])

    def recording_names(self) -> list[str]:
        """Recording names, in dataset order."""
        return [r["name"] for r in self.manifest["recordings"]]

    def _rows(self, name: str) -> pl.DataFrame:
        if name not in self.recording_names():
            raise DatasetError(
                f"{self.path} has no recording {name!r}; it has {self.recording_names()}",
                path=self.path,
                field="recording",
                value=name,
            )
        return self.frames.filter(pl.col("recording") == name).sort("frame")

    def trajectory(self, name: str) -> JointTrajectory:
        """The joint trajectory of one recording."""
        rows = self._rows(name)
        meta = next(r for r in self.manifest["recordings"] if r["name"] == name)
        src: dict[str, Any] = next((s for s in self.manifest["sources"] if s["name"] == name), {})
        clip_cols = [f"clip.{j}" for j in self.joints]
        return JointTrajectory(
            times=rows["time_s"].to_numpy().astype(np.float64),
            q=rows.select(self.joints).to_numpy().astype(np.float64),
            joints=self.joints,
            robot=str(self.manifest["robot"]),
            start_ns=int(meta.get("start_ns", 0)),
            segments=rows["segment"].to_numpy().astype(np.int32),
            clipped=rows.select(clip_cols).to_numpy().astype(bool),
            provenance=Provenance(
                file=str(src.get("path", "")),
                sha256=str(src.get("sha256", "")),
                topic=src.get("topic"),
                steps=tuple(meta.get("steps", ())),
            ),
        )

    def trajectories(self) -> dict[str, JointTrajectory]:
        """Every recording's joint trajectory, by name."""
        return {name: self.trajectory(name) for name in self.recording_names()}

    def keypoints(self, name: str) -> KeypointSequence | None:
        """Normalised body-frame keypoints (T, K, 3) of one recording, or None if it had none."""
        rows = self._rows(name)
        meta = next(r for r in self.manifest["recordings"] if r["name"] == name)
        layout = meta.get("keypoint_layout")
        if not layout:
            return None
        points = layout_points(layout)
        axes = [a for a in "xyz" if f"kp.{points[0]}.{a}" in rows.columns]
        xyz = rows.select([f"kp.{p}.{a}" for p in points for a in axes]).to_numpy()
        conf = rows.select([f"kp.{p}.c" for p in points]).to_numpy()
        return KeypointSequence(
            times=rows["time_s"].to_numpy().astype(np.float64),
            start_ns=int(meta.get("start_ns", 0)),
            points=xyz.astype(np.float32).reshape(rows.height, len(points), len(axes)),
            confidence=conf.astype(np.float32),
            layout=layout,
            space="metric",
            frame_id="body",
            person=meta.get("person"),
            segments=rows["segment"].to_numpy().astype(np.int32),
        )


def read_dataset(path: str | Path, *, check_sources: bool = True) -> Dataset:
    """Read a dataset folder written by :func:`write_dataset`.

    Parameters
    ----------
    path
        The dataset folder.
    check_sources
        Compare each source file's sha256 with the manifest's (a source that no longer exists
        only warns: generated datasets and moved recordings have none).

    Raises
    ------
    DatasetError
        Not a dataset folder, another format version, a missing file, or a changed source.
    """
    root = Path(path)
    if not root.is_dir():
        raise DatasetError(
            f"{root} is not a folder; a dataset is a folder written by `gesturedata convert`",
            path=root,
        )
    if not (root / "manifest.json").is_file():
        raise DatasetError(
            f"{root} is not a gesturedata dataset (no manifest.json); write one with "
            "`gesturedata convert RECORDING... -o DATASET`",
            path=root,
        )
    try:
        manifest = json.loads((root / "manifest.json").read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise DatasetError(
            f"{root / 'manifest.json'} is not valid JSON ({err})", path=root
        ) from err
    fmt = manifest.get("format") if isinstance(manifest, dict) else None
    if not isinstance(fmt, dict) or fmt.get("name") != DATASET_FORMAT["name"]:
        raise DatasetError(
            f"{root / 'manifest.json'} is not a gesturedata dataset manifest (format {fmt!r})",
            path=root,
            field="format",
            value=fmt,
        )
    if fmt.get("version") != DATASET_FORMAT["version"]:
        raise DatasetError(
            f"{root} is dataset format version {fmt.get('version')!r}; this gesturedata reads "
            f"version {DATASET_FORMAT['version']}; convert the recordings again with this version",
            path=root,
            field="format.version",
            value=fmt.get("version"),
        )
    missing = [f for f in _FILES if not (root / f).is_file()]
    if missing:
        raise DatasetError(f"{root} lacks {', '.join(missing)}; convert again", path=root)
    if check_sources:
        _check_sources(root, manifest)
    try:
        frames = pl.read_parquet(root / "frames.parquet")
        units_frame = pl.read_parquet(root / "units.parquet")
    except (OSError, pl.exceptions.PolarsError) as err:
        raise DatasetError(f"{root} has an unreadable parquet file ({err})", path=root) from err
    return Dataset(root, manifest, frames, _unit_set(root, manifest, units_frame))


def _unit_set(root: Path, manifest: dict[str, Any], frame: pl.DataFrame) -> UnitSet:
    joints = tuple(manifest["joints"])
    length = int(manifest["unit_length"])
    cols = unit_columns(length, joints)
    lacking = [c for c in (*INDEX_SCHEMA, *cols) if c not in frame.columns]
    if lacking:
        raise DatasetError(
            f"{root / 'units.parquet'} lacks columns {lacking[:5]} named by the manifest",
            path=root,
        )
    if frame.height == 0:
        return empty_units(joints, manifest["robot"], manifest["rate_hz"], length)
    values = frame.select(cols).to_numpy().astype(np.float32)
    return UnitSet(
        units=np.ascontiguousarray(values.reshape(frame.height, length, len(joints))),
        joints=joints,
        robot=str(manifest["robot"]),
        rate_hz=float(manifest["rate_hz"]),
        index=frame.select(list(INDEX_SCHEMA)),
    )


def _check_sources(root: Path, manifest: dict[str, Any]) -> None:
    gone: list[str] = []
    for src in manifest.get("sources", []):
        path, digest = src.get("path"), src.get("sha256")
        if not path or not digest:
            continue
        if not Path(path).exists():
            gone.append(str(path))
            continue
        now = sha256_path(path)
        if now != digest:
            raise DatasetError(
                f"source {path} of dataset {root} changed since conversion (sha256 {now[:12]}…, "
                f"the manifest has {digest[:12]}…); convert again with --force, or read with "
                "check_sources=False",
                path=path,
                field="sha256",
                value=now,
            )
    if gone:
        warnings.warn(
            f"{len(gone)} source(s) of dataset {root} no longer exist ({', '.join(gone[:3])}); "
            "their hashes were not checked",
            GestureDataWarning,
            stacklevel=3,
        )


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
