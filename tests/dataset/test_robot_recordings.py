"""Robot /joint_states recordings stay out of a human dataset unless asked (--include-robot);
a conversion of robot recordings alone keeps them."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from click.testing import CliRunner

from gesturedata.cli import _group
from gesturedata.dataset import read_dataset
from gesturedata.dataset._robot_hold import RobotHold
from gesturedata.executors import Outcome

# several seconds each (child processes, real conversions): in the fuller target, which CI runs
pytestmark = pytest.mark.slow

ROBOT = "robot_joint_states.mcap"


def _convert(*args: str) -> Any:
    return CliRunner().invoke(_group, ["convert", *args])


def test_a_human_convert_of_the_demo_folder_leaves_the_robot_out(
    demo_recordings: Path, tmp_path: Path
) -> None:
    # what the README's `convert recordings/*` passes: every entry of the folder, sorted
    inputs = sorted(str(p) for p in demo_recordings.iterdir())
    out = tmp_path / "human"
    res = _convert(*inputs, "--fps", "30", "-o", str(out), "--json", "-q")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    names = [r["name"] for r in doc["recordings"]]
    assert "robot_joint_states" not in names
    assert {"speaker_a", "speaker_b", "speaker_c_openpose", "speaker_d_openpose"} <= set(names)
    assert {r["kind"] for r in doc["recordings"]} == {"keypoints"}
    robot = str(demo_recordings / ROBOT)
    reasons = {s["path"]: s["reason"] for s in doc["skipped"]}
    assert "--include-robot" in reasons[robot] and "joint_states" in reasons[robot]
    assert f"skipped: {robot}: a robot /joint_states recording" in res.stderr
    ds = read_dataset(out)
    assert "robot_joint_states" not in ds.recording_names()
    assert robot in {s["path"] for s in ds.manifest["skipped"]}
    assert ds.manifest["params"]["include_robot"] is False
    assert len({r["speaker"] for r in ds.manifest["recordings"]}) == len(names)


def test_include_robot_keeps_it_in_input_order(demo_recordings: Path, tmp_path: Path) -> None:
    inputs = [str(demo_recordings / ROBOT), str(demo_recordings / "speaker_a.mcap")]
    res = _convert(*inputs, "-o", str(tmp_path / "both"), "--include-robot", "--json", "-q")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert [r["name"] for r in doc["recordings"]] == ["robot_joint_states", "speaker_a"]
    assert doc["skipped"] == []
    ds = read_dataset(tmp_path / "both")
    assert ds.manifest["params"]["include_robot"] is True
    # the same inputs without the flag: the robot (first) is held back, then left out
    res = _convert(*inputs, "-o", str(tmp_path / "human"), "--json", "-q")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert [r["name"] for r in doc["recordings"]] == ["speaker_a"]
    human = read_dataset(tmp_path / "human")
    np.testing.assert_array_equal(human.trajectory("speaker_a").q, ds.trajectory("speaker_a").q)


def test_a_convert_of_robot_recordings_only_keeps_them(
    demo_recordings: Path, tmp_path: Path
) -> None:
    res = _convert(str(demo_recordings / ROBOT), "-o", str(tmp_path / "robot"), "--json", "-q")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert [r["name"] for r in doc["recordings"]] == ["robot_joint_states"]
    assert doc["skipped"] == [] and doc["units"] > 0


def _outcome(i: int, kind: str) -> Outcome[Any]:
    return Outcome(i, (None, None, {"kind": kind}, b""))


def test_the_hold_keeps_input_order_and_decides_at_the_first_person() -> None:
    kinds = ["animation", "joint_states", "animation", "keypoints", "joint_states", "animation"]
    hold = RobotHold(include_robot=False)
    added, left = [], []
    for i, k in enumerate(kinds):
        ready, out = hold.offer(i, _outcome(i, k))
        added += [j for j, _ in ready]
        left += out
    assert added == [0, 2, 3, 5] and left == [1, 4] and hold.release() == []
    # no person: everything, robot included, in input order
    hold = RobotHold(include_robot=False)
    for i, k in enumerate(["joint_states", "animation", "joint_states"]):
        assert hold.offer(i, _outcome(i, k)) == ([], [])
    assert [j for j, _ in hold.release()] == [0, 1, 2]
    hold = RobotHold(include_robot=True)
    assert [j for j, _ in hold.offer(0, _outcome(0, "joint_states"))[0]] == [0]
