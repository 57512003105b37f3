"""Inputs of a conversion without Ray: relative paths (PATHS relative to the working directory,
lines of --from-list relative to the list) resolved before tasks are sent; the shipped-bytes
path (``ship_inputs="always"``, here through the local executor) gives the same dataset as
reading in place; and the final merge's peak memory does not grow with the number of parts."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from gesturedata.cli import _group
from gesturedata.dataset.conversion import ConvertOptions, RunOptions, convert

ROOT = Path(__file__).resolve().parents[2]
FILES = ("manifest.json", "frames.parquet", "units.parquet")


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from gesturedata.demo import write_demo

    out = tmp_path_factory.mktemp("demo20")
    write_demo(out, duration_s=20.0)
    return out


def _same(a: Path, b: Path) -> None:
    for name in FILES:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_shipped_inputs_give_the_dataset_read_in_place(demo, tmp_path):
    # a file, a ROS 1 bag, an OpenPose folder (several files), a MediaPipe trial
    inputs = [demo / "speaker_a.mcap", demo / "speaker_b.bag", demo / "speaker_c_openpose",
              demo / "commands" / "user_2_body_world.csv"]  # fmt: skip
    opts = ConvertOptions(fps=30.0)
    here = convert(inputs, tmp_path / "here", opts, jobs=2, run=RunOptions(ship_inputs="never"))
    shipped = convert(
        inputs, tmp_path / "shipped", opts, jobs=2, run=RunOptions(ship_inputs="always")
    )
    assert here.files == shipped.files == 4 and not shipped.failures
    _same(tmp_path / "here", tmp_path / "shipped")
    # the copies' paths never reach the dataset: sources and warnings name the inputs
    text = (tmp_path / "shipped" / "manifest.json").read_text()
    assert "gesturedata-input-" not in text and str(demo / "speaker_a.mcap") in text


def test_relative_paths_and_a_relative_list_from_another_directory(demo, tmp_path, monkeypatch):
    (tmp_path / "lists").mkdir()
    (tmp_path / "lists" / "corpus.txt").write_text(
        f"# one a line\n{os.path.relpath(demo / 'speaker_b.bag', tmp_path / 'lists')}\n"
    )
    absolute = convert([demo / "speaker_a.mcap", demo / "speaker_b.bag"], tmp_path / "abs", jobs=1)
    monkeypatch.chdir(demo)
    listed = os.path.relpath(tmp_path / "lists" / "corpus.txt", demo)  # relative to the cwd
    out = str(tmp_path / "rel")
    args = ["convert", "speaker_a.mcap", "--from-list", listed, "-o", out, "--json", "-j", "1"]
    res = CliRunner().invoke(_group, args)
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["files"] == absolute.files == 2
    # the same recordings, read from the same absolute places
    rel = json.loads((tmp_path / "rel" / "manifest.json").read_text())
    ref = json.loads((tmp_path / "abs" / "manifest.json").read_text())
    assert [s["path"] for s in rel["sources"]] == [s["path"] for s in ref["sources"]]
    assert [s["sha256"] for s in rel["sources"]] == [s["sha256"] for s in ref["sources"]]
    assert (tmp_path / "rel" / "frames.parquet").read_bytes() == (
        tmp_path / "abs" / "frames.parquet"
    ).read_bytes()


_MERGE = """
import sys, tempfile
from pathlib import Path
import numpy as np, pyarrow as pa, pyarrow.parquet as pq
from gesturedata.dataset._stream import DatasetStream
from gesturedata.dataset.folder import DatasetRecording
from gesturedata.types import JointTrajectory

def hwm_mb():
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM"):
            return int(line.split()[1]) / 1024

n, frames = int(sys.argv[1]), 10800  # parts of six minutes at 30 Hz, 14 joints, 25 keypoints
joints = tuple(f"J{j}" for j in range(14))
t = np.arange(frames) / 30.0
traj = JointTrajectory(times=t, q=np.zeros((frames, 14)), joints=joints, robot="pepper",
                       sample_rate_hz=30.0)
with tempfile.TemporaryDirectory() as d:
    ds = DatasetStream(Path(d), unit_length=4, stride=4)
    rng = np.random.default_rng(0)
    for i in range(n):
        cols = {"recording": pa.array([f"r{i}"] * frames), "speaker": pa.array([f"s{i}"] * frames),
                "frame": pa.array(np.arange(frames, dtype=np.int32)), "time_s": pa.array(t)}
        phase = rng.uniform(0, 6.28, 114)
        for j, name in enumerate(joints):
            cols[name] = pa.array(np.sin(t * (1 + j / 7) + phase[j]))
        for k in range(100):
            cols[f"kp.p{k // 4}.{'xyzc'[k % 4]}"] = pa.array(
                np.round(np.sin(t * 0.7 + phase[14 + k]), 3).astype(np.float32))
        buf = pa.BufferOutputStream()
        pq.write_table(pa.table(cols), buf, compression="lz4")
        ds.add(DatasetRecording(f"r{i}", f"s{i}", traj, None, {}), bytes(buf.getvalue()))
    before = hwm_mb()
    ds.finish({"rate_hz": 30.0})
    rows = pq.ParquetFile(Path(d) / "frames.parquet").metadata.num_rows
    print(before, hwm_mb(), rows)
"""


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc/self/status")
def test_the_final_merge_memory_does_not_grow_with_the_parts(tmp_path):
    """Peak resident memory of a child process that adds and then merges 10 and 160 six-minute
    parts (the issue measured 170 / 474 MB for 10 / 160 with polars' concat-and-sink)."""
    peaks = {}
    for n in (10, 160):
        env = {**os.environ, "PYTHONPATH": str(ROOT)}
        cmd = [sys.executable, "-c", _MERGE, str(n)]
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=env)
        assert res.returncode == 0, res.stderr[-2000:]
        _before, peak, rows = map(float, res.stdout.split())
        assert rows == n * 10800
        peaks[n] = peak
    assert peaks[160] <= 1.2 * peaks[10], peaks
