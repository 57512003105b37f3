"""Exports: NumPy .npz, CSV and the LeRobot v3 layout, read back independently."""

from __future__ import annotations

import json

import numpy as np
import polars as pl
import pyarrow.parquet as pq
import pytest
from _factories import JOINTS, make_keypoints, make_trajectory

from gesturedata.dataset.export import export_csv, export_npz
from gesturedata.dataset.folder import DatasetRecording, read_dataset, write_dataset
from gesturedata.dataset.lerobot import export_lerobot
from gesturedata.dataset.units import cut_units
from gesturedata.errors import GestureDataError


@pytest.fixture
def dataset(tmp_path):
    recs = []
    for i, (segs, spk) in enumerate([([21, 10], "anna"), ([17], "ben"), ([12], "anna")]):
        traj = make_trajectory(segs, seed=i, clip_every=4)
        recs.append(DatasetRecording(f"r{i}", spk, traj, make_keypoints(traj)))
    return write_dataset(tmp_path / "ds", recs, params={"rate_hz": 15.0}), recs


def test_npz_holds_the_units(dataset, tmp_path):
    path, _ = dataset
    ds = read_dataset(path)
    out = export_npz(path, tmp_path / "u.npz")
    with np.load(out, allow_pickle=False) as z:
        assert z["units"].dtype == np.float32
        np.testing.assert_array_equal(z["units"], ds.units.units)
        assert tuple(z["joints"]) == JOINTS
        assert float(z["rate_hz"]) == 15.0 and str(z["robot"]) == "pepper"
        assert list(z["recording"]) == ds.units.index["recording"].to_list()
        assert list(z["speaker"]) == ds.units.index["speaker"].to_list()
        np.testing.assert_array_equal(z["start_s"], ds.units.index["start_s"].to_numpy())


def test_csv_one_row_per_frame(dataset, tmp_path):
    path, recs = dataset
    out = export_csv(path, tmp_path / "f.csv")
    table = pl.read_csv(out)
    assert table.height == sum(r.trajectory.n_frames for r in recs)
    assert table.columns[:5] == ["recording", "speaker", "frame", "segment", "time_s"]
    r0 = table.filter(pl.col("recording") == "r0")
    np.testing.assert_allclose(r0.select(JOINTS).to_numpy(), recs[0].trajectory.q, atol=1e-8)
    # clipped every 4th frame on LShoulderRoll (the factory's clip mask)
    assert r0["clipped"].fill_null("").to_list()[:5] == [
        "LShoulderRoll",
        "",
        "",
        "",
        "LShoulderRoll",
    ]
    wide = pl.read_csv(export_csv(path, tmp_path / "k.csv", keypoints=True))
    assert "kp.RWrist.z" in wide.columns and "kp.RWrist.c" in wide.columns


def test_lerobot_v3_layout_read_back_by_polars(dataset, tmp_path):
    path, recs = dataset
    ds = read_dataset(path)
    out = export_lerobot(path, tmp_path / "lr")
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0"
    assert info["fps"] == 15
    assert info["total_episodes"] == 3 and info["total_tasks"] == 2
    assert info["total_frames"] == sum(r.trajectory.n_frames for r in recs)
    state = info["features"]["observation.state"]
    assert state == {"dtype": "float32", "shape": [14], "names": list(JOINTS)}
    assert info["features"]["action"]["shape"] == [14]
    assert (
        info["data_path"].format(chunk_index=0, file_index=0) == "data/chunk-000/file-000.parquet"
    )

    data = pl.read_parquet(out / "data" / "chunk-000" / "file-000.parquet")
    assert data.schema["observation.state"] == pl.Array(pl.Float32, 14)
    assert data["index"].to_list() == list(range(data.height))
    # cut the exported frames into units again: the same units as the dataset
    units = []
    for e, rec in enumerate(recs):
        ep = data.filter(pl.col("episode_index") == e).sort("frame_index")
        q = ep["observation.state"].to_numpy()
        assert ep["timestamp"].to_numpy()[1] == pytest.approx(1 / 15)
        from dataclasses import replace

        t = replace(
            rec.trajectory,
            q=q.astype(np.float64),
            segments=ep["segment_index"].to_numpy().astype(np.int32),
        )
        units.append(cut_units(t)[0].units)
        # action = the next frame's state inside a segment
        seg = ep["segment_index"].to_numpy()
        act = ep["action"].to_numpy()
        same = seg[1:] == seg[:-1]
        np.testing.assert_array_equal(act[:-1][same], q[1:][same])
        np.testing.assert_array_equal(act[:-1][~same], q[:-1][~same])
    np.testing.assert_array_equal(np.concatenate(units), ds.units.units)

    eps = pl.read_parquet(out / "meta" / "episodes" / "chunk-000" / "file-000.parquet")
    assert eps["length"].to_list() == [r.trajectory.n_frames for r in recs]
    assert eps["dataset_to_index"].to_list()[-1] == data.height
    assert eps["tasks"].to_list()[1] == ["co-speech gestures of speaker ben"]
    tasks = pl.read_parquet(out / "meta" / "tasks.parquet")
    assert tasks["task_index"].to_list() == [0, 1]
    assert pq.read_schema(out / "meta" / "tasks.parquet").pandas_metadata["index_columns"] == [
        "task"
    ]
    stats = json.loads((out / "meta" / "stats.json").read_text())
    q_all = np.stack(data["observation.state"].to_numpy())
    np.testing.assert_allclose(stats["observation.state"]["mean"], q_all.mean(axis=0), rtol=1e-6)
    np.testing.assert_allclose(stats["observation.state"]["max"], q_all.max(axis=0))
    assert stats["timestamp"]["count"] == [data.height]
    with pytest.raises(GestureDataError, match="--force"):
        export_lerobot(path, out)
