"""Reading a dataset folder back (layout in :mod:`gesturedata.dataset.folder`), with checks of the
format version, the files and the sources' sha256."""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from gesturedata.dataset._parquet import DATASET_FORMAT, FILES, unit_columns
from gesturedata.dataset.units import INDEX_SCHEMA, empty_units
from gesturedata.errors import DatasetError, GestureDataWarning
from gesturedata.layouts import layout_points
from gesturedata.types import JointTrajectory, KeypointSequence, Provenance, UnitSet
from gesturedata.util.versioned import check_format_version

__all__ = ["Dataset", "read_dataset"]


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
            sample_rate_hz=self.rate_hz if np.isfinite(self.rate_hz) else None,
        )

    def speech(self, name: str) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]] | None:
        """The speech timing of one recording on its frames, or None where it has none.

        Returns
        -------
        envelope, onset
            (T,) float64 envelope at each frame (NaN where the speech does not reach, and
            everywhere for a word grid) and (T,) bool: a word starts within the frame; the
            frames of :meth:`trajectory`.
        """
        src: dict[str, Any] = next(
            (s for s in self.manifest.get("sources", []) if s["name"] == name), {}
        )
        if not src.get("speech") or "speech.envelope" not in self.frames.columns:
            return None
        rows = self._rows(name)
        env = rows["speech.envelope"].cast(pl.Float64).fill_null(float("nan")).to_numpy()
        onset = rows["speech.onset"].fill_null(False).to_numpy().astype(bool)
        return env.astype(np.float64), onset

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
    check_format_version(
        fmt,
        "version",
        DATASET_FORMAT["version"],
        path=root,
        remedy="convert the recordings again with this version",
        error=DatasetError,
        field="format.version",
        what="is dataset format version",
    )
    missing = [f for f in FILES if not (root / f).is_file()]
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
        from gesturedata.ingest import source_sha256

        exists = Path(path).exists() or any(Path(path).parent.glob(Path(path).name + "_*.csv"))
        if not exists:
            gone.append(str(path))
            continue
        now = source_sha256(Path(path))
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
