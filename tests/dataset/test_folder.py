"""The dataset folder: write, read back, determinism, reader errors, atomicity."""

from __future__ import annotations

import json
import warnings

import numpy as np
import polars as pl
import pytest
from _factories import JOINTS, make_keypoints, make_trajectory

from gesturedata.dataset.folder import DatasetRecording, read_dataset, write_dataset
from gesturedata.dataset.units import cut_units
from gesturedata.errors import DatasetError, GestureDataWarning
from gesturedata.util.files import sha256_path

PARAMS = {"robot": "pepper", "rate_hz": 15.0, "mirror": False, "fps": None, "method": "closed_form"}


def _recordings(tmp_path, *, with_sources=True):
    recs = []
    for i, (segs, speaker) in enumerate([([30, 9], "anna"), ([25], "ben"), ([14, 14], "anna")]):
        src = tmp_path / f"rec{i}.bin"
        src.write_bytes(bytes([i]) * 100)
        traj = make_trajectory(segs, seed=i, file=str(src), clip_every=5)
        kp = make_keypoints(traj, layout="BODY_25" if i != 1 else "COCO_18")
        source = (
            {"path": str(src), "sha256": sha256_path(src), "topic": "/humans", "layout": kp.layout,
             "format": "mcap", "frames": traj.n_frames}
            if with_sources else {}
        )  # fmt: skip
        recs.append(DatasetRecording(f"rec{i}", speaker, traj, kp, source))
    return recs


def test_round_trip_gives_identical_arrays(tmp_path):
    recs = _recordings(tmp_path)
    out = write_dataset(tmp_path / "ds", recs, params=PARAMS)
    ds = read_dataset(out)
    assert ds.recording_names() == ["rec0", "rec1", "rec2"]
    trajs = ds.trajectories()
    expected_units = []
    for rec in recs:
        got = trajs[rec.name]
        np.testing.assert_array_equal(got.q, rec.trajectory.q)
        np.testing.assert_array_equal(got.times, rec.trajectory.times)
        np.testing.assert_array_equal(got.segment_ids(), rec.trajectory.segment_ids())
        np.testing.assert_array_equal(got.clipped, rec.trajectory.clipped)
        assert got.start_ns == rec.trajectory.start_ns
        kp = ds.keypoints(rec.name)
        assert kp is not None and kp.layout == rec.keypoints.layout
        np.testing.assert_array_equal(kp.points, rec.keypoints.points)  # NaN in the same places
        np.testing.assert_array_equal(kp.confidence, rec.keypoints.confidence)
        u, _ = cut_units(rec.trajectory, recording=rec.name, speaker=rec.speaker)
        expected_units.append(u.units)
    np.testing.assert_array_equal(ds.units.units, np.concatenate(expected_units))
    assert ds.units.joints == JOINTS
    idx = ds.units.index
    assert idx["unit_id"].to_list() == list(range(ds.units.n_units))
    assert idx.group_by("speaker").len().sort("speaker")["len"].to_list() == [
        sum(len(cut_units(r.trajectory)[0].index) for r in recs if r.speaker == s)
        for s in ("anna", "ben")
    ]
    # a COCO recording has nulls in BODY_25-only columns and vice versa
    frames = ds.frames
    assert frames.filter(pl.col("recording") == "rec1")["kp.MidHip.x"].null_count() == 25


def test_manifest_lists_sources_and_parameters(tmp_path):
    recs = _recordings(tmp_path)
    out = write_dataset(tmp_path / "ds", recs, unit_length=4, stride=2, params=PARAMS)
    man = json.loads((out / "manifest.json").read_text())
    assert man["format"] == {"name": "gesturedata.dataset", "version": 1}
    assert man["robot"] == "pepper" and man["joints"] == list(JOINTS)
    assert man["rate_hz"] == 15.0 and man["unit_length"] == 4 and man["stride"] == 2
    assert man["params"] == PARAMS
    assert [s["sha256"] for s in man["sources"]] == [r.source["sha256"] for r in recs]
    for s, r in zip(man["sources"], recs, strict=True):
        assert {s["path"], s["topic"], s["layout"], s["frames"]} == {
            r.source["path"], "/humans", r.keypoints.layout, r.trajectory.n_frames}  # fmt: skip
    counts = man["counts"]
    assert counts["recordings"] == 3 and counts["speakers"] == 2
    assert counts["frames"] == sum(r.trajectory.n_frames for r in recs)
    assert counts["segments"] == 5
    assert counts["units"] == pl.read_parquet(out / "units.parquet").height
    assert counts["clipped_frames"]["LShoulderRoll"] == sum(
        int(r.trajectory.clipped[:, 3].sum()) for r in recs
    )
    assert man["recordings"][0]["steps"][0]["step"] == "retarget"
    assert "gesturedata_version" in man


def test_same_inputs_give_byte_identical_files(tmp_path):
    a = write_dataset(tmp_path / "a", _recordings(tmp_path), params=PARAMS)
    b = write_dataset(tmp_path / "b", _recordings(tmp_path), params=PARAMS)
    for name in ("units.parquet", "frames.parquet", "manifest.json"):
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_refuses_to_overwrite_without_force(tmp_path):
    recs = _recordings(tmp_path)
    out = write_dataset(tmp_path / "ds", recs, params=PARAMS)
    with pytest.raises(DatasetError, match="--force"):
        write_dataset(out, recs[:1], params=PARAMS)
    write_dataset(out, recs[:1], params=PARAMS, force=True)
    assert read_dataset(out).recording_names() == ["rec0"]
    notds = tmp_path / "notds"
    notds.mkdir()
    (notds / "keep.txt").write_text("x")
    with pytest.raises(DatasetError, match="not a gesturedata dataset"):
        write_dataset(notds, recs, params=PARAMS, force=True)
    assert (notds / "keep.txt").exists()


def test_reader_errors(tmp_path):
    with pytest.raises(DatasetError, match="is not a folder"):
        read_dataset(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match=r"no manifest\.json"):
        read_dataset(tmp_path / "empty")
    recs = _recordings(tmp_path)
    out = write_dataset(tmp_path / "ds", recs, params=PARAMS)
    man_path = out / "manifest.json"
    original = man_path.read_text()
    man = json.loads(original)
    man["format"]["version"] = 99
    man_path.write_text(json.dumps(man))
    with pytest.raises(DatasetError, match="version 99"):
        read_dataset(out)
    man_path.write_text("{not json")
    with pytest.raises(DatasetError, match="not valid JSON"):
        read_dataset(out)
    man_path.write_text(original)
    # a source changed since conversion: name the file
    src = recs[1].source["path"]
    with open(src, "ab") as fh:
        fh.write(b"more")
    with pytest.raises(DatasetError, match=r"rec1\.bin.*changed since conversion"):
        read_dataset(out)
    assert read_dataset(out, check_sources=False).units.n_units > 0
    # a source gone: warn, not fail
    for r in recs:
        (tmp_path / f"{r.name}.bin").unlink()
    with pytest.warns(GestureDataWarning, match="no longer exist"):
        read_dataset(out)
    (out / "units.parquet").unlink()
    with pytest.raises(DatasetError, match=r"lacks units\.parquet"):
        read_dataset(out, check_sources=False)


def test_generated_data_without_sources_or_keypoints(tmp_path):
    traj = make_trajectory([16])
    out = write_dataset(tmp_path / "gen", [DatasetRecording("gmm", "gmm", traj)], params={})
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ds = read_dataset(out)
    assert ds.keypoints("gmm") is None
    assert ds.units.n_units == 4
    with pytest.raises(DatasetError, match="no recording 'x'"):
        ds.trajectory("x")


def test_recordings_must_agree(tmp_path):
    a = make_trajectory([8])
    from dataclasses import replace

    b = replace(a, robot="nao")
    with pytest.raises(DatasetError, match="one robot"):
        write_dataset(
            tmp_path / "x", [DatasetRecording("a", "a", a), DatasetRecording("b", "b", b)]
        )
    with pytest.raises(DatasetError, match="unique name"):
        write_dataset(
            tmp_path / "x", [DatasetRecording("a", "a", a), DatasetRecording("a", "b", a)]
        )
    with pytest.raises(DatasetError, match="no recordings"):
        write_dataset(tmp_path / "x", [])
    assert not (tmp_path / "x").exists()
