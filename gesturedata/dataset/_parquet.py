"""Building the parquet tables of a dataset folder (layout in :mod:`gesturedata.dataset.folder`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import polars as pl

from gesturedata.dataset.units import INDEX_SCHEMA
from gesturedata.layouts import layout_points
from gesturedata.types import JointTrajectory, KeypointSequence, UnitSet

if TYPE_CHECKING:
    from gesturedata.ingest import SpeechTrack

DATASET_FORMAT: dict[str, Any] = {"name": "gesturedata.dataset", "version": 1}
"""Format name and version written to, and required in, ``manifest.json``."""
FILES = ("manifest.json", "frames.parquet", "units.parquet")
"""The files of a dataset folder."""

__all__ = [
    "DATASET_FORMAT",
    "FILES",
    "DatasetRecording",
    "frames_columns",
    "frames_part",
    "frames_table",
    "keypoints_on_frames",
    "unit_columns",
    "units_table",
]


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
    speech
        The recording's speech sidecar (aligned by start), or None: its envelope and word onsets
        become the ``speech.envelope`` and ``speech.onset`` columns of ``frames.parquet``.
    """

    name: str
    speaker: str
    trajectory: JointTrajectory
    keypoints: KeypointSequence | None = None
    source: dict[str, Any] = field(default_factory=dict)
    speech: SpeechTrack | None = None


def unit_columns(length: int, joints: Sequence[str]) -> list[str]:
    """Value column names of ``units.parquet``: ``p{i}_{joint}``, pose-major."""
    return [f"p{i}_{j}" for i in range(length) for j in joints]


def frames_columns(rec: DatasetRecording) -> dict[str, np.ndarray[Any, Any]]:
    """The numeric columns of ``rec``'s rows of ``frames.parquet``, in order, after
    ``recording`` and ``speaker``: ``frame``, ``segment`` (int32), ``time_s`` (float64, s), one
    float64 column a joint (rad), ``clip.{joint}`` (bool), and for keypoints
    ``kp.{point}.{x,y,z}`` and ``kp.{point}.c`` (float32; body frame, m)."""
    t = rec.trajectory
    n = t.n_frames
    cols: dict[str, np.ndarray[Any, Any]] = {
        "frame": np.arange(n, dtype=np.int32),
        "segment": t.segment_ids().astype(np.int32),
        "time_s": t.times.astype(np.float64),
    }
    for j, name in enumerate(t.joints):
        cols[name] = t.q[:, j].astype(np.float64)
    clipped = t.clipped if t.clipped is not None else np.zeros((n, len(t.joints)), dtype=bool)
    for j, name in enumerate(t.joints):
        cols[f"clip.{name}"] = clipped[:, j].astype(bool)
    kp = rec.keypoints
    if kp is not None and kp.n_frames > 0:
        pts, conf = keypoints_on_frames(kp, t.times)
        axes = "xyz"[: pts.shape[2]]
        for k, point in enumerate(layout_points(kp.layout)):
            for a, axis in enumerate(axes):
                cols[f"kp.{point}.{axis}"] = pts[:, k, a]
            cols[f"kp.{point}.c"] = conf[:, k]
    if rec.speech is not None:
        cols.update(speech_columns(rec.speech, t.times))
    return cols


def speech_columns(
    speech: SpeechTrack, times: np.ndarray[Any, Any]
) -> dict[str, np.ndarray[Any, Any]]:
    """``speech.envelope`` (float32: the envelope at each frame's time, NaN outside the speech or
    for a TextGrid) and ``speech.onset`` (bool: a word starts within the frame, i.e. in
    [t - dt/2, t + dt/2)) for frames at ``times`` (s, the recording's clock, speech aligned by
    start)."""
    env = speech.envelope_at(times).astype(np.float32)
    onset = np.zeros(times.shape[0], dtype=bool)
    words = speech.onsets_s()
    if words.size and times.size:
        dt = float(np.median(np.diff(times))) if times.size > 1 else 1.0
        edges = np.append(times - dt / 2, times[-1] + dt / 2)
        at = np.searchsorted(edges, words, side="right") - 1
        onset[at[(at >= 0) & (at < times.size)]] = True
    return {"speech.envelope": env, "speech.onset": onset}


def frames_table(rec: DatasetRecording) -> pl.DataFrame:
    """``rec``'s rows of ``frames.parquet`` (columns as :func:`frames_columns`)."""
    n = rec.trajectory.n_frames
    cols: dict[str, pl.Series] = {
        "recording": pl.Series([rec.name] * n, dtype=pl.String),
        "speaker": pl.Series([rec.speaker] * n, dtype=pl.String),
    }
    cols.update((name, pl.Series(v)) for name, v in frames_columns(rec).items())
    return pl.DataFrame(cols)


def frames_part(rec: DatasetRecording) -> bytes:
    """:func:`frames_table` of ``rec`` as one parquet file in memory (lz4): what an executor's
    worker sends the dataset writer (:meth:`~gesturedata.dataset._stream.DatasetStream.add`),
    which stores it as a part, so the table is built and compressed where the recording was
    converted, not in the one process that writes the dataset. Encoded by pyarrow, whose thread
    pool survives a fork (polars' does not: a forked worker that writes with polars after its
    parent did waits forever); the writer reads it back with polars as the same table."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    n = rec.trajectory.n_frames
    names = ["recording", "speaker"]
    arrays = [pa.array([rec.name] * n, pa.string()), pa.array([rec.speaker] * n, pa.string())]
    for name, v in frames_columns(rec).items():
        names.append(name)
        arrays.append(pa.array(v))
    buf = pa.BufferOutputStream()
    pq.write_table(pa.Table.from_arrays(arrays, names=names), buf, compression="lz4")
    return bytes(buf.getvalue())


def keypoints_on_frames(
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


def units_table(units: UnitSet) -> pl.DataFrame:
    flat = units.flat()
    names = unit_columns(units.unit_length, units.joints)
    values = pl.DataFrame({c: pl.Series(flat[:, i], dtype=pl.Float32) for i, c in enumerate(names)})
    index: pl.DataFrame = units.index.cast(INDEX_SCHEMA)
    return pl.concat([index, values], how="horizontal")
