"""Dataset exports for training code (NumPy ``.npz``) and spreadsheets (CSV).

``.npz`` (:func:`export_npz`)
    ``units`` (N, L, J) float32 joint values (radians; hands 0..1), ``joints`` (J,) names,
    ``rate_hz`` (Hz), ``robot``, ``unit_length``, ``stride``, and the unit index as arrays
    ``unit_id`` (N,) int64, ``recording`` (N,) str, ``speaker`` (N,) str, ``segment`` (N,) int32,
    ``start_s`` (N,) float64 seconds. Loads with ``numpy.load(path)`` (no pickles).
CSV (:func:`export_csv`)
    One row per frame: ``recording``, ``speaker``, ``frame``, ``segment``, ``time_s`` (s), one
    column per joint (radians; hands 0..1), and ``clipped`` (joints clipped to a limit in that
    frame, separated by ``;``, empty when none). With ``keypoints=True`` the ``kp.*`` columns of
    ``frames.parquet`` follow (body-frame metres and confidences).

The LeRobot v3 layout is in :mod:`gesturedata.dataset.lerobot`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import polars as pl

from gesturedata.dataset.folder import Dataset, read_dataset
from gesturedata.util.files import atomic_file

__all__ = ["as_dataset", "export_csv", "export_npz"]


def as_dataset(dataset: str | Path | Dataset) -> Dataset:
    """A :class:`Dataset`, reading the folder when given a path."""
    return dataset if isinstance(dataset, Dataset) else read_dataset(dataset)


def export_npz(dataset: str | Path | Dataset, out: str | Path) -> Path:
    """Write the units of a dataset as a NumPy ``.npz`` file (layout in the module docstring).

    Parameters
    ----------
    dataset
        Dataset folder or a :class:`Dataset` read already.
    out
        ``.npz`` file to write (atomically; replaced if present).

    Returns
    -------
    Path
        ``out``.
    """
    ds = as_dataset(dataset)
    idx = ds.units.index
    out = Path(out)
    with atomic_file(out) as tmp, tmp.open("wb") as fh:
        np.savez(
            fh,
            units=ds.units.units.astype(np.float32),
            joints=np.array(ds.joints, dtype=np.str_),
            rate_hz=np.float64(ds.rate_hz),
            robot=np.str_(ds.manifest["robot"]),
            unit_length=np.int64(ds.manifest["unit_length"]),
            stride=np.int64(ds.manifest["stride"]),
            unit_id=idx["unit_id"].to_numpy().astype(np.int64),
            recording=np.array(idx["recording"].to_list(), dtype=np.str_),
            speaker=np.array(idx["speaker"].to_list(), dtype=np.str_),
            segment=idx["segment"].to_numpy().astype(np.int32),
            start_s=idx["start_s"].to_numpy().astype(np.float64),
        )
    return out


def export_csv(dataset: str | Path | Dataset, out: str | Path, *, keypoints: bool = False) -> Path:
    """Write the frames of a dataset as one CSV table (layout in the module docstring).

    Parameters
    ----------
    dataset
        Dataset folder or a :class:`Dataset` read already.
    out
        ``.csv`` file to write (atomically; replaced if present).
    keypoints
        Also write the normalised human keypoint columns.

    Returns
    -------
    Path
        ``out``.
    """
    ds = as_dataset(dataset)
    joints = list(ds.joints)
    frames = ds.frames
    clip_cols = [f"clip.{j}" for j in joints]
    clipped = pl.concat_str(
        [
            pl.when(pl.col(c)).then(pl.lit(j)).otherwise(None)
            for c, j in zip(clip_cols, joints, strict=True)
        ],
        separator=";",
        ignore_nulls=True,
    ).alias("clipped")
    cols: list[pl.Expr | str] = ["recording", "speaker", "frame", "segment", "time_s", *joints]
    table = frames.select([*cols, clipped])
    if keypoints:
        table = pl.concat(
            [table, frames.select([c for c in frames.columns if c.startswith("kp.")])],
            how="horizontal",
        )
    out = Path(out)
    with atomic_file(out) as tmp:
        table.write_csv(tmp, float_precision=9)
    return out
