"""Joint trajectories as parquet files (``gesturedata retarget -o X.parquet`` and friends).

Layout: one row per frame; columns ``time_s`` (float64, seconds from the recording start),
``segment`` (int32), ``clipped`` (a comma-separated list of joints clipped in that frame, empty when
none; only when the trajectory has a clip mask), then one float64 column per joint in the robot's
own joint names (radians; hands 0..1). The parquet key-value metadata ``gesturedata`` holds a JSON
document: format name and version, robot, ``start_ns`` and the provenance (file, sha256, topic,
time source, steps with their parameters).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import polars as pl

from gesturedata.errors import DatasetError
from gesturedata.types import JointTrajectory, Provenance
from gesturedata.util.files import atomic_file

__all__ = ["TRAJECTORY_FORMAT", "read_trajectory", "trajectory_frame", "write_trajectory"]

TRAJECTORY_FORMAT = {"name": "gesturedata.util.trajectory", "version": 1}
_META_KEY = "gesturedata"


def trajectory_frame(traj: JointTrajectory) -> pl.DataFrame:
    """The trajectory as a polars DataFrame in the file's column layout."""
    cols: dict[str, Any] = {
        "time_s": pl.Series(traj.times, dtype=pl.Float64),
        "segment": pl.Series(traj.segment_ids(), dtype=pl.Int32),
    }
    if traj.clipped is not None:
        names = np.array(traj.joints, dtype=object)
        cols["clipped"] = pl.Series([",".join(names[row]) for row in traj.clipped], dtype=pl.String)
    for j, name in enumerate(traj.joints):
        cols[name] = pl.Series(traj.q[:, j], dtype=pl.Float64)
    return pl.DataFrame(cols)


def write_trajectory(traj: JointTrajectory, path: str | Path) -> Path:
    """Write a trajectory to a parquet file atomically (see the module docstring for the layout)."""
    path = Path(path)
    meta = {
        "format": TRAJECTORY_FORMAT,
        "robot": traj.robot,
        "joints": list(traj.joints),
        "start_ns": int(traj.start_ns),
        "provenance": {
            "file": traj.provenance.file,
            "sha256": traj.provenance.sha256,
            "topic": traj.provenance.topic,
            "time_source": traj.provenance.time_source,
            "steps": list(traj.provenance.steps),
        },
    }
    with atomic_file(path) as tmp:
        trajectory_frame(traj).write_parquet(
            tmp, metadata={_META_KEY: json.dumps(meta, default=_json_default)}
        )
    return path


def read_trajectory(path: str | Path) -> JointTrajectory:
    """Read a trajectory written by :func:`write_trajectory`.

    Raises
    ------
    DatasetError
        When the file is missing, not parquet, or not a gesturedata trajectory of this version.
    """
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"{path} does not exist or is not a file", path=path)
    try:
        meta_raw = pl.read_parquet_metadata(path)
        frame = pl.read_parquet(path)
    except (OSError, pl.exceptions.PolarsError) as err:
        raise DatasetError(
            f"{path} is not a readable parquet file ({err}); write one with "
            "`gesturedata retarget ... -o FILE.parquet`",
            path=path,
        ) from err
    if _META_KEY not in meta_raw:
        raise DatasetError(
            f"{path} is a parquet file but not a gesturedata trajectory (no '{_META_KEY}' "
            "metadata); write one with `gesturedata retarget ... -o FILE.parquet`",
            path=path,
        )
    meta = json.loads(meta_raw[_META_KEY])
    fmt = meta.get("format", {})
    if (
        fmt.get("name") != TRAJECTORY_FORMAT["name"]
        or fmt.get("version") != TRAJECTORY_FORMAT["version"]
    ):
        raise DatasetError(
            f"{path} is trajectory format {fmt}, this gesturedata reads {TRAJECTORY_FORMAT}",
            path=path,
            field="format",
            value=fmt,
        )
    joints = tuple(meta["joints"])
    missing = [j for j in joints if j not in frame.columns]
    if missing or "time_s" not in frame.columns:
        raise DatasetError(
            f"{path} lacks columns {missing or ['time_s']} named in its metadata", path=path
        )
    q = frame.select(joints).to_numpy().astype(np.float64)
    clipped = None
    if "clipped" in frame.columns:
        sets = [set(s.split(",")) if s else set() for s in frame["clipped"].to_list()]
        clipped = np.array([[j in s for j in joints] for s in sets], dtype=bool).reshape(
            len(sets), len(joints)
        )
    prov = meta.get("provenance", {})
    return JointTrajectory(
        times=frame["time_s"].to_numpy().astype(np.float64),
        q=q,
        joints=joints,
        robot=str(meta.get("robot", "")),
        start_ns=int(meta.get("start_ns", 0)),
        segments=frame["segment"].to_numpy().astype(np.int32)
        if "segment" in frame.columns
        else None,
        clipped=clipped,
        provenance=Provenance(
            file=prov.get("file", ""),
            sha256=prov.get("sha256", ""),
            topic=prov.get("topic"),
            time_source=prov.get("time_source"),
            steps=tuple(prov.get("steps", ())),
        ),
    )


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")
