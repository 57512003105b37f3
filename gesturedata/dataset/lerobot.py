"""Export a dataset in the LeRobot v3 dataset layout (``codebase_version`` ``"v3.0"``).

Layout written (episodes = recordings, one task per speaker)::

    OUT/meta/info.json                          fps, features, totals, path templates
    OUT/meta/stats.json                         per feature: mean, std, min, max, count,
                                                q01, q10, q50, q90, q99
    OUT/meta/tasks.parquet                      task (str), task_index (int64)
    OUT/meta/episodes/chunk-000/file-000.parquet  one row per episode
    OUT/data/chunk-000/file-000.parquet         one row per frame

Frame columns: ``observation.state`` (J float32, the joint positions at the frame, radians;
hands 0..1), ``action`` (J float32, the positions of the next frame of the same segment: the
command that moves the robot there; the last frame of a segment repeats its own state),
``timestamp`` (float32, ``frame_index / fps`` s), ``frame_index``, ``episode_index``, ``index``
(over the whole dataset), ``task_index`` and ``segment_index`` (int64; it changes where the
recording had a gap: timestamps run on across a gap, so split on it if your policy must not
learn across gaps). Feature names follow LeRobot's ``features`` schema (dtype, shape, names).

Quantiles (``q01 q10 q50 q90 q99``, what LeRobot's QUANTILES and QUANTILE10 normalisations read)
are computed as LeRobot 0.4's ``compute_stats`` does, per feature dimension: per episode from a
5000-bin histogram between the episode's minimum and maximum (``RunningQuantileStats``: the bin
where the cumulative count reaches ``q x count``, linear within the bin; the first bin gives its
lower edge; an episode of one frame gives its mean), on the values as stored (float32 states and
actions, int64 indices); ``stats.json`` holds the frame-count-weighted mean of the episodes'
quantiles (``aggregate_stats``). They are approximations of the exact order statistics: within
one bin width, ``(max - min) / 5000``, of them for an episode.

References
----------
LeRobot ``LeRobotDataset`` v3.0 (Hugging Face): ``meta/info.json`` with ``codebase_version``,
``fps``, ``features`` and the ``data_path`` template
``data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet``. Quantile statistics: LeRobot
0.4 ``lerobot/datasets/compute_stats.py`` (``RunningQuantileStats``, ``get_feature_stats``,
``aggregate_feature_stats``), added in huggingface/lerobot pull request #1985.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import polars as pl

from gesturedata.dataset.export import as_dataset
from gesturedata.dataset.folder import Dataset
from gesturedata.util.files import atomic_dir

__all__ = ["LEROBOT_VERSION", "QUANTILES", "export_lerobot", "lerobot_quantiles"]

LEROBOT_VERSION = "v3.0"
_DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
_EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
_SCALARS = ("timestamp", "frame_index", "episode_index", "index", "task_index", "segment_index")
QUANTILES: tuple[float, ...] = (0.01, 0.10, 0.50, 0.90, 0.99)
"""The quantiles LeRobot's statistics hold, written as ``q01 q10 q50 q90 q99``."""
_QUANTILE_BINS = 5000


def _features(joints: list[str]) -> dict[str, dict[str, Any]]:
    vec = {"dtype": "float32", "shape": [len(joints)], "names": joints}
    feats: dict[str, dict[str, Any]] = {"observation.state": dict(vec), "action": dict(vec)}
    feats["timestamp"] = {"dtype": "float32", "shape": [1], "names": None}
    for name in _SCALARS[1:]:
        feats[name] = {"dtype": "int64", "shape": [1], "names": None}
    return feats


def _stats(values: npt.NDArray[Any]) -> dict[str, list[float] | list[int]]:
    """mean, std, min, max (per dimension) and count of (T, D) values."""
    v = values.astype(np.float64).reshape(values.shape[0], -1)
    return {
        "mean": v.mean(axis=0).tolist(),
        "std": v.std(axis=0).tolist(),
        "min": v.min(axis=0).tolist(),
        "max": v.max(axis=0).tolist(),
        "count": [int(v.shape[0])],
    }


def _quantile_key(q: float) -> str:
    return f"q{int(q * 100):02d}"


def lerobot_quantiles(values: npt.NDArray[Any]) -> dict[str, npt.NDArray[np.float64]]:
    """LeRobot 0.4's per-dimension quantile estimates of one episode's values.

    Parameters
    ----------
    values
        (T, D) values of one feature in one episode, in the dtype stored (float32 joint values,
        radians and hand openings; int64 indices); (T,) is taken as (T, 1).

    Returns
    -------
    dict
        ``q01 q10 q50 q90 q99`` -> (D,) float64: from a 5000-bin histogram spanning
        ``[min - 1e-10, max + 1e-10]`` (in the values' precision), the bin where the cumulative
        count first reaches ``q * T``, interpolated linearly inside it (its lower edge in the
        first bin, the upper end past the last); the mean for T < 2. Within one bin width of
        the order statistic of rank ``ceil(q * T)``.
    """
    v = values.reshape(values.shape[0], -1)
    if v.shape[0] < 2:
        mean = np.mean(v, axis=0).astype(np.float64)
        return {_quantile_key(q): mean.copy() for q in QUANTILES}
    lo, hi = np.min(v, axis=0), np.max(v, axis=0)
    out: dict[str, list[float]] = {_quantile_key(q): [] for q in QUANTILES}
    for d in range(v.shape[1]):
        edges = np.linspace(lo[d] - 1e-10, hi[d] + 1e-10, _QUANTILE_BINS + 1)
        counts, _ = np.histogram(v[:, d], bins=edges)
        cumsum = np.cumsum(np.zeros(_QUANTILE_BINS) + counts)
        for q in QUANTILES:
            out[_quantile_key(q)].append(_bin_quantile(cumsum, edges, q * v.shape[0]))
    return {k: np.array(x, dtype=np.float64) for k, x in out.items()}


def _bin_quantile(cumsum: npt.NDArray[np.float64], edges: npt.NDArray[Any], target: float) -> float:
    idx = int(np.searchsorted(cumsum, target))
    if idx == 0:
        return float(edges[0])
    if idx >= len(cumsum):
        return float(edges[-1])
    before = cumsum[idx - 1]
    inside = cumsum[idx] - before
    if inside == 0:
        return float(edges[idx])
    fraction = (target - before) / inside
    return float(edges[idx] + fraction * (edges[idx + 1] - edges[idx]))


def _weighted_quantiles(
    per_episode: list[dict[str, npt.NDArray[np.float64]]], counts: list[int]
) -> dict[str, list[float]]:
    """LeRobot 0.4's ``aggregate_stats`` of quantiles: the count-weighted mean over episodes."""
    n = np.array([[c] for c in counts])
    total = n.sum(axis=0)
    return {
        key: ((np.stack([e[key] for e in per_episode]) * n).sum(axis=0) / total).tolist()
        for key in map(_quantile_key, QUANTILES)
    }


def _column(table: pl.DataFrame, name: str) -> npt.NDArray[Any]:
    """(T, D) values of a scalar or fixed-size-list column."""
    values: npt.NDArray[Any] = table[name].to_numpy()
    return values.reshape(table.height, -1)


def _actions(q: npt.NDArray[np.float32], seg: npt.NDArray[np.int64]) -> npt.NDArray[np.float32]:
    """Next frame's positions within a segment; the segment's last frame keeps its own."""
    act = q.copy()
    if q.shape[0] > 1:
        same = seg[1:] == seg[:-1]
        act[:-1][same] = q[1:][same]
    return act


def _frame_table(ds: Dataset, fps: float) -> tuple[pl.DataFrame, list[str], dict[str, int]]:
    joints = list(ds.joints)
    names = ds.recording_names()
    speakers = [r["speaker"] for r in ds.manifest["recordings"]]
    tasks = list(dict.fromkeys(f"co-speech gestures of speaker {s}" for s in speakers))
    task_of = {
        n: tasks.index(f"co-speech gestures of speaker {s}")
        for n, s in zip(names, speakers, strict=True)
    }
    order = {n: i for i, n in enumerate(names)}
    frames = ds.frames.with_columns(
        pl.col("recording").replace_strict(order, return_dtype=pl.Int64).alias("episode_index")
    ).sort(["episode_index", "frame"])
    q = frames.select(joints).to_numpy().astype(np.float32)
    ep = frames["episode_index"].to_numpy().astype(np.int64)
    seg = frames["segment"].to_numpy().astype(np.int64)
    # a segment id is unique within a recording; combine with the episode for the action shift
    act = _actions(q, ep * (int(seg.max(initial=0)) + 1) + seg)
    frame_index = frames["frame"].to_numpy().astype(np.int64)
    table = pl.DataFrame(
        {
            "observation.state": pl.Series(q, dtype=pl.Array(pl.Float32, len(joints))),
            "action": pl.Series(act, dtype=pl.Array(pl.Float32, len(joints))),
            "timestamp": pl.Series((frame_index / fps).astype(np.float32)),
            "frame_index": pl.Series(frame_index),
            "episode_index": pl.Series(ep),
            "index": pl.Series(np.arange(frames.height, dtype=np.int64)),
            "task_index": pl.Series(
                np.array([task_of[n] for n in names], dtype=np.int64)[ep]
                if frames.height
                else np.zeros(0, dtype=np.int64)
            ),
            "segment_index": pl.Series(seg),
        }
    )
    return table, tasks, task_of


def export_lerobot(dataset: str | Path | Dataset, out: str | Path, *, force: bool = False) -> Path:
    """Write a dataset in the LeRobot v3.0 layout (see the module docstring).

    Parameters
    ----------
    dataset
        Dataset folder or a :class:`Dataset` read already.
    out
        Folder to create (atomically).
    force
        Replace an existing folder.

    Returns
    -------
    Path
        ``out``.
    """
    ds = as_dataset(dataset)
    fps = float(ds.rate_hz)
    joints = list(ds.joints)
    table, tasks, task_of = _frame_table(ds, fps)
    features = _features(joints)
    stats: dict[str, dict[str, Any]] = {name: _stats(_column(table, name)) for name in features}
    episodes: list[dict[str, Any]] = []
    ep_quantiles: dict[str, list[dict[str, npt.NDArray[np.float64]]]] = {f: [] for f in features}
    ep_counts: list[int] = []
    start = 0
    for e, name in enumerate(ds.recording_names()):
        part = table.filter(pl.col("episode_index") == e)
        if part.height:
            ep_counts.append(part.height)
            for feat in features:
                ep_quantiles[feat].append(lerobot_quantiles(_column(part, feat)))
        row: dict[str, Any] = {
            "episode_index": e,
            "tasks": [tasks[task_of[name]]],
            "length": part.height,
            "data/chunk_index": 0,
            "data/file_index": 0,
            "dataset_from_index": start,
            "dataset_to_index": start + part.height,
            "meta/episodes/chunk_index": 0,
            "meta/episodes/file_index": 0,
            "recording": name,
        }
        for feat in ("observation.state", "action"):
            if part.height:
                for stat, value in _stats(_column(part, feat)).items():
                    row[f"stats/{feat}/{stat}"] = value
                for stat, qv in ep_quantiles[feat][-1].items():
                    row[f"stats/{feat}/{stat}"] = qv.tolist()
        episodes.append(row)
        start += part.height
    if ep_counts:
        for feat in features:
            stats[feat].update(_weighted_quantiles(ep_quantiles[feat], ep_counts))
    info = {
        "codebase_version": LEROBOT_VERSION,
        "robot_type": str(ds.manifest["robot"]),
        "total_episodes": len(episodes),
        "total_frames": table.height,
        "total_tasks": len(tasks),
        "chunks_size": 1000,
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 500,
        "fps": round(fps) if abs(fps - round(fps)) < 1e-9 else fps,
        "splits": {"train": f"0:{len(episodes)}"},
        "data_path": _DATA_PATH,
        "video_path": None,
        "features": features,
    }
    task_table = pl.DataFrame({"task": tasks, "task_index": np.arange(len(tasks), dtype=np.int64)})
    with atomic_dir(out, force=force) as tmp:
        (tmp / "meta").mkdir()
        (tmp / "meta" / "info.json").write_text(json.dumps(info, indent=4) + "\n")
        (tmp / "meta" / "stats.json").write_text(json.dumps(stats, indent=4) + "\n")
        _write_tasks(task_table, tmp / "meta" / "tasks.parquet")
        ep_path = tmp / _EPISODES_PATH.format(chunk_index=0, file_index=0)
        ep_path.parent.mkdir(parents=True)
        pl.DataFrame(episodes).write_parquet(ep_path)
        data_path = tmp / _DATA_PATH.format(chunk_index=0, file_index=0)
        data_path.parent.mkdir(parents=True)
        table.write_parquet(data_path)
    return Path(out)


def _write_tasks(table: pl.DataFrame, path: Path) -> None:
    """Write ``tasks.parquet``. LeRobot reads it with pandas and looks tasks up by the index, so
    with pyarrow available (LeRobot's own dependency) the pandas metadata marking ``task`` as the
    index goes into the Arrow schema, where pandas looks; without it, into the file's key-value
    metadata (``task`` then reads back as an ordinary column)."""
    try:
        import pyarrow.parquet as pq
    except ImportError:
        table.write_parquet(path, metadata={"pandas": _pandas_index_meta()})
        return
    arrow = table.to_arrow()
    arrow = arrow.replace_schema_metadata({"pandas": _pandas_index_meta()})
    pq.write_table(arrow, path)


def _pandas_index_meta() -> str:
    """pandas schema metadata marking ``task`` as the index of ``tasks.parquet`` (LeRobot reads
    the tasks table with pandas and looks tasks up by that index)."""
    cols = [
        {
            "name": "task_index",
            "field_name": "task_index",
            "pandas_type": "int64",
            "numpy_type": "int64",
            "metadata": None,
        },
        {
            "name": "task",
            "field_name": "task",
            "pandas_type": "unicode",
            "numpy_type": "object",
            "metadata": None,
        },
    ]
    return json.dumps(
        {
            "index_columns": ["task"],
            "column_indexes": [],
            "columns": cols,
            "creator": {"library": "gesturedata"},
            "pandas_version": "2.2.0",
        }
    )
