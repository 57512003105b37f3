"""`convert` end to end on Choregraphe animations and bad files, the CLI, and kill -9 atomicity."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import polars as pl
import pytest
from click.testing import CliRunner

from gesturedata.cli import _group
from gesturedata.dataset.conversion import ConvertOptions, RunOptions, convert
from gesturedata.dataset.folder import read_dataset
from gesturedata.dataset.units import cut_units
from gesturedata.errors import DatasetError
from gesturedata.ingest.animations import read_animation
from gesturedata.ingest.animations.library import write_reference_library
from gesturedata.util.trajectory import resample_trajectory

GESTUREDATA = Path(sys.executable).parent / "gesturedata"


@pytest.fixture(scope="module")
def animations(tmp_path_factory) -> list[Path]:
    lib = tmp_path_factory.mktemp("lib") / "anims"
    return write_reference_library(lib, variants=1)[:6]


def test_convert_animations(animations, tmp_path):
    summary = convert(animations, tmp_path / "ds", jobs=1, speakers=["a", "b"] * 3)
    assert summary.files == 6 and not summary.failures
    ds = read_dataset(tmp_path / "ds")
    assert ds.manifest["counts"]["units"] == summary.units == ds.units.n_units
    assert set(ds.units.index["speaker"]) == {"a", "b"}
    expected = 0
    for path, name in zip(animations, ds.recording_names(), strict=True):
        traj = resample_trajectory(read_animation(path), 15.0)
        got = ds.trajectory(name)
        assert got.n_frames == traj.n_frames
        for j in traj.joints:
            if j in got.joints:
                np.testing.assert_allclose(got.column(j), traj.column(j))
        expected += cut_units(got)[0].n_units
    assert summary.units == expected
    src = ds.manifest["sources"][0]
    assert src["path"] == str(animations[0].resolve()) and len(src["sha256"]) == 64
    assert src["format"] == "qianim"
    params = ds.manifest["params"]
    assert params["rate_hz"] == 15.0 and params["unit_length"] == 4 and params["robot"] == "pepper"
    assert "confidence_threshold" in params and "method" in params


def test_same_inputs_twice_give_byte_identical_units_in_parallel(animations, tmp_path):
    convert(animations, tmp_path / "one", jobs=1)
    convert(animations, tmp_path / "two", jobs=2)
    for name in ("units.parquet", "frames.parquet"):
        assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "two" / name).read_bytes()


def test_one_bad_file_among_many(animations, tmp_path):
    bad = tmp_path / "broken.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n this is not an mcap file")
    summary = convert([animations[0], bad, animations[1]], tmp_path / "ds", jobs=1)
    assert summary.files == 2
    assert [p for p, _ in summary.failures] == [str(bad)]
    assert summary.failures[0][1].startswith("IngestError: ")
    assert "truncated or corrupt" in summary.failures[0][1]
    assert read_dataset(tmp_path / "ds").recording_names() == [
        animations[0].stem,
        animations[1].stem,
    ]
    with pytest.raises(DatasetError, match="--strict"):
        convert(
            [animations[0], bad, animations[1]], tmp_path / "strict", jobs=1,
            run=RunOptions(strict=True),
        )  # fmt: skip
    assert not (tmp_path / "strict").exists()


def test_inputs_that_are_not_recordings_are_skipped_not_failed(animations, tmp_path):
    """`convert recordings/*` also meets the demo's manifest and questionnaire: skipped, exit 0."""
    manifest = tmp_path / "demo_manifest.json"
    manifest.write_text('{"generator": "gesturedata demo"}')
    quest = tmp_path / "questionnaire.csv"
    quest.write_text("participant,naturalness_A,naturalness_B\np1,3,4\n")
    folder = tmp_path / "notes"
    folder.mkdir()
    (folder / "readme.txt").write_text("hello")
    summary = convert([animations[0], manifest, quest, folder], tmp_path / "ds", jobs=1)
    assert summary.files == 1 and not summary.failures
    assert [p for p, _ in summary.skipped] == [str(manifest), str(quest), str(folder)]
    assert all("not a recording" in r for _, r in summary.skipped)
    res = CliRunner().invoke(
        _group, ["convert", str(animations[1]), str(manifest), "-o", str(tmp_path / "ds2")]
    )
    assert res.exit_code == 0, res.output
    assert "skipped:" in res.output
    with pytest.raises(DatasetError, match="no input is a recording"):
        convert([manifest, quest], tmp_path / "ds3")


def test_nothing_readable_lists_every_file(tmp_path):
    a = tmp_path / "a.mcap"
    a.write_bytes(b"garbage")
    b = tmp_path / "b.qianim"
    b.write_text("<not xml")
    with pytest.raises(DatasetError, match=r"no file converted") as info:
        convert([a, b], tmp_path / "ds", jobs=2)
    assert "a.mcap" in str(info.value) and "b.qianim" in str(info.value)
    assert not (tmp_path / "ds").exists()


def test_refusals(animations, tmp_path):
    convert(animations[:1], tmp_path / "ds", jobs=1)
    with pytest.raises(DatasetError, match="--force"):
        convert(animations[:1], tmp_path / "ds")
    with pytest.raises(DatasetError, match="speaker labels"):
        convert(animations[:2], tmp_path / "x", speakers=["a"])


def test_cli_json_summary_and_exit_code(animations, tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"nope")
    runner = CliRunner()
    args = ["convert", *map(str, animations[:2]), str(bad), "-o", str(tmp_path / "ds"), "--json"]
    res = runner.invoke(_group, args)
    assert res.exit_code == 1
    doc = json.loads(res.stdout)
    assert doc["files"] == 2 and doc["failures"][0]["path"] == str(bad)
    assert doc["units"] == read_dataset(tmp_path / "ds").units.n_units
    res = runner.invoke(
        _group,
        ["export", str(tmp_path / "ds"), "--to", "npz", "-o", str(tmp_path / "u.npz"), "--json"],
    )
    assert res.exit_code == 0, res.output
    with np.load(tmp_path / "u.npz") as z:
        assert z["units"].shape[0] == doc["units"]


def test_kill_during_write_keeps_the_previous_dataset(animations, tmp_path, slow_write_cli):
    out = tmp_path / "ds"
    convert(animations[:1], out, jobs=1)
    before = (out / "units.parquet").read_bytes()
    args = ["convert", *map(str, animations), "-o", str(out), "--force", "-j", "1"]
    cmd = [*slow_write_cli(30.0), *args]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        partial = []
        while time.monotonic() < deadline:
            # the streaming writer's partial folder, with a recording being written into it
            partial = [p for p in tmp_path.glob(".ds.partial-*") if any(p.rglob("*.parquet*"))]
            if partial:
                break
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.05)
        assert partial, "the writer never started"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    # the previous dataset is intact and readable; the half-written one is hidden beside it
    assert (out / "units.parquet").read_bytes() == before
    assert read_dataset(out).recording_names() == [animations[0].stem]
    assert not (partial[0] / "units.parquet").exists()
    # the next write to the same target removes what the killed writer left
    convert(animations[:2], out, force=True, jobs=1)
    assert not list(tmp_path.glob(".ds.partial-*"))
    assert pl.read_parquet(out / "units.parquet")["recording"].n_unique() == 2


def test_moving_only_keeps_moving_stretches(animations, tmp_path):
    full = convert(animations[:3], tmp_path / "full", jobs=1)
    moving = convert(animations[:3], tmp_path / "moving", ConvertOptions(moving_only=True), jobs=1)
    assert moving.files == 3 and not moving.failures
    assert 0 < moving.frames <= full.frames and moving.units <= full.units
    ds = read_dataset(tmp_path / "moving")
    assert ds.manifest["params"]["moving_only"] is True
    steps = [s["step"] for s in ds.manifest["recordings"][0]["steps"]]
    assert "moving_segments" in steps


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_recorded_digests_are_of_the_inputs_as_given(demo_recordings, shared_data, tmp_path):
    """Each source's ``sha256`` is the digest of the path given (the reader's digest is reused
    where it is of that path, a MediaPipe trial file is hashed on its own) and a trial's
    ``content_sha256`` covers all of its files: checked against hashlib directly."""
    import hashlib

    def file_sha(p: Path) -> str:
        return hashlib.sha256(p.read_bytes()).hexdigest()

    trial = sorted((shared_data / "keypoints" / "mediapipe_flesh").glob("*_body_world.csv"))[0]
    prefix = str(trial)[: -len("_body_world.csv")]
    inputs = [
        demo_recordings / "speaker_a.mcap",
        demo_recordings / "speaker_b.bag",
        trial,
    ]
    summary = convert(inputs, tmp_path / "ds", jobs=1)
    assert not summary.failures
    sources = {Path(s["path"]).name: s for s in read_dataset(tmp_path / "ds").manifest["sources"]}
    for p in inputs:
        assert sources[p.name]["sha256"] == file_sha(p), p
    suffixes = ("_body_world.csv", "_hands_world.csv", "_body.csv", "_hands.csv")  # its order
    h = hashlib.sha256()
    for suffix in suffixes:
        if Path(prefix + suffix).is_file():
            h.update(file_sha(Path(prefix + suffix)).encode())
    assert sources[trial.name]["content_sha256"] == h.hexdigest() != file_sha(trial)
