"""`gesturedata audit` on a demo recording and on a converted dataset, checked with rerun."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from gesturedata.cli import _group
from gesturedata.dataset import ConvertOptions, convert, read_dataset
from gesturedata.errors import AuditError, OutputExistsError
from tests.audit._rrd import rows_by_entity

RERUN = Path(sys.executable).parent / "rerun"

# rerun recordings of whole datasets, checked with rerun: in the fuller target (make test-slow)
pytestmark = pytest.mark.slow


def test_audit_of_a_2d_recording_has_the_image_skeleton(demo_recordings, tmp_path):
    out = tmp_path / "a.rrd"
    res = CliRunner().invoke(
        _group, ["audit", str(demo_recordings / "speaker_a.mcap"), "-o", str(out), "--json"]
    )
    assert res.exit_code == 0, res.output
    # read back with the SDK; `rerun rrd verify` runs on the dataset audit below (it takes
    # ~70 us per bone per frame, so each test verifies one file)
    rows = rows_by_entity(out)
    frames = rows["/speaker_a/joints/head/HeadYaw"]
    assert frames > 1000
    assert rows["/speaker_a/world/human/points"] == frames
    assert rows["/speaker_a/world/robot/bones"] == frames
    assert rows["/speaker_a/image/people/person0/points"] > frames  # raw 30 Hz vs 15 Hz


def test_audit_of_a_dataset_every_recording_every_frame(demo_recordings, tmp_path):
    ds_dir = tmp_path / "ds"
    convert(
        [demo_recordings / "speaker_c_openpose", demo_recordings / "robot_joint_states.mcap"],
        ds_dir,
        # a person and the recorded robot, in one dataset on purpose
        ConvertOptions(fps=30.0, include_robot=True),
        jobs=2,
    )
    ds = read_dataset(ds_dir)
    out = tmp_path / "ds.rrd"
    res = CliRunner().invoke(_group, ["audit", str(ds_dir), "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert subprocess.run([str(RERUN), "rrd", "verify", str(out)], check=False).returncode == 0
    rows = rows_by_entity(out)
    for name, traj in ds.trajectories().items():
        assert rows[f"/{name}/world/robot/points"] == traj.n_frames
        for joint in ("HeadPitch", "LShoulderPitch", "RElbowRoll"):
            group = {"H": "head", "L": "left_arm", "R": "right_arm"}[joint[0]]
            assert rows[f"/{name}/joints/{group}/{joint}"] == traj.n_frames
    n_c = ds.trajectory("speaker_c_openpose").n_frames
    assert rows["/speaker_c_openpose/world/human/points"] == n_c
    assert rows["/speaker_c_openpose/world/human/bones"] == n_c
    assert "/robot_joint_states/world/human/points" not in rows  # joint states: no person
    res = CliRunner().invoke(_group, ["audit", str(ds_dir), "-o", str(out), "--robot", "nao"])
    assert isinstance(res.exception, OutputExistsError) and "--force" in str(res.exception)
    args = ["audit", str(ds_dir), "-o", str(out), "--robot", "nao", "--force"]
    res = CliRunner().invoke(_group, args)
    assert isinstance(res.exception, AuditError) and "--robot pepper" in str(res.exception)


def test_audit_of_a_trajectory_file_has_the_robot_and_its_joints(tmp_path):
    """A `speak`/`retarget`/`keypose` parquet output opens in rerun: robot skeleton and joints."""
    from gesturedata.dataset.trajectory_io import write_trajectory
    from gesturedata.speech import speak

    traj = speak("Hello, it is a big pleasure to be here. Goodbye!").trajectory
    src = write_trajectory(traj, tmp_path / "s.parquet")
    out = tmp_path / "s.rrd"
    res = CliRunner().invoke(_group, ["audit", str(src), "-o", str(out)])
    assert res.exit_code == 0, res.output
    verified = subprocess.run([str(RERUN), "rrd", "verify", str(out)], capture_output=True)
    assert verified.returncode == 0, verified.stderr
    rows = rows_by_entity(out)
    assert rows["/s/world/robot/bones"] == traj.n_frames
    assert rows["/s/joints/right_arm/RElbowRoll"] == traj.n_frames
    assert not any(path.startswith("/s/world/human") for path in rows)
    args = ["audit", str(src), "-o", str(out), "--robot", "nao", "--force"]
    res = CliRunner().invoke(_group, args)
    assert isinstance(res.exception, AuditError) and "--robot pepper" in str(res.exception)
