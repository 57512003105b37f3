"""A recording's frames table as a worker encodes it (pyarrow) against the writer's (polars).

``convert``'s workers send each recording's rows of ``frames.parquet`` as parquet bytes
(:func:`frames_part`); the oracle is :func:`frames_table`, the polars table that
``write_dataset`` writes: read back, the bytes must give it exactly (names, dtypes, values, NaN
in the same places), with and without keypoints, clipping or names that need quoting; and a
dataset streamed from such parts must read back as the one ``write_dataset`` writes.
"""

from __future__ import annotations

import io
import multiprocessing
from dataclasses import replace
from pathlib import Path

import numpy as np
import polars as pl
import pytest
from _factories import make_keypoints, make_trajectory
from polars.testing import assert_frame_equal

from gesturedata.dataset._parquet import DatasetRecording, frames_part, frames_table
from gesturedata.dataset._stream import streaming_dataset
from gesturedata.dataset.folder import read_dataset, write_dataset


def _recordings() -> list[DatasetRecording]:
    recs = []
    for i, (segs, layout, clip) in enumerate(
        [([30, 9], "BODY_25", 5), ([25], "COCO_18", 0), ([14, 14], None, 3), ([1], "BODY_25", 0)]
    ):
        traj = make_trajectory(segs, seed=i, clip_every=clip)
        kp = make_keypoints(traj, layout=layout, seed=i) if layout else None
        recs.append(DatasetRecording(f"rec {i} 'é'", f"speaker{i % 2}", traj, kp))
    # keypoints on other frames than the trajectory's (matched by time, NaN where none is near)
    traj = make_trajectory([40], seed=9)
    kp = make_keypoints(traj, seed=9)
    kp = replace(kp, times=kp.times[::2] + 0.01, points=kp.points[::2],
                 confidence=kp.confidence[::2], segments=kp.segments[::2])  # fmt: skip
    recs.append(DatasetRecording("shifted", "speaker0", traj, kp))
    return recs


@pytest.mark.parametrize("k", range(5))
def test_the_encoded_part_reads_back_as_the_frames_table(k: int) -> None:
    rec = _recordings()[k]
    want = frames_table(rec)
    got = pl.read_parquet(io.BytesIO(frames_part(rec)))
    assert got.schema == want.schema
    assert_frame_equal(got, want, check_exact=True)
    if rec.keypoints is not None:
        assert any(got[c].is_nan().any() for c in got.columns if c.startswith("kp."))


def test_a_dataset_streamed_from_parts_reads_as_the_one_written_at_once(tmp_path: Path) -> None:
    recs = _recordings()
    whole = read_dataset(write_dataset(tmp_path / "whole", recs, params={"rate_hz": 15.0}))
    with streaming_dataset(tmp_path / "streamed", unit_length=4, stride=4) as ds:
        for rec in recs:
            ds.add(rec, frames_part(rec))
        ds.finish({"rate_hz": 15.0})
    streamed = read_dataset(tmp_path / "streamed")
    assert_frame_equal(streamed.frames, whole.frames, check_exact=True)
    assert_frame_equal(streamed.units.index, whole.units.index, check_exact=True)
    np.testing.assert_array_equal(streamed.units.units, whole.units.units)


def _part_in_child(rec: DatasetRecording) -> bytes:
    return frames_part(rec)


def test_a_forked_worker_encodes_after_its_parent_used_polars_threads() -> None:
    """polars' thread pool does not survive a fork (a forked child that writes with polars after
    its parent did waits forever); the worker's encoder must not depend on it."""
    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("no fork start method on this platform")
    rec = _recordings()[0]
    frames_table(rec).write_parquet(io.BytesIO())  # the parent's polars threads are in use
    pl.DataFrame({"x": np.arange(100_000)}).sort("x", descending=True)
    with multiprocessing.get_context("fork").Pool(1) as pool:
        got = pool.apply_async(_part_in_child, (rec,)).get(timeout=60)
    assert got == frames_part(rec)
