"""What `convert` reads from the paths given: one recording per MediaPipe trial however its files
are named or globbed, folders of MediaPipe CSVs and of robot animations, duplicates read once.

Oracle: the trial read on its own from its body file (the reader's own result), and file counts
one can see in the folder.
"""

from __future__ import annotations

import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

from gesturedata.dataset import convert, read_dataset
from gesturedata.dataset._inputs import expand_inputs
from gesturedata.errors import GestureDataWarning

TRIALS = (
    "0_1_trial_24_p0_lopen_combinatie_video_raw_cam2.avi",
    "0_1_trial_25_p0_bang_combinatie_video_raw_cam2.avi",
)
TAILS = ("_body.csv", "_body_world.csv", "_hands.csv", "_hands_world.csv")


@pytest.fixture
def trials(shared_data: Path, tmp_path: Path) -> Path:
    folder = tmp_path / "exports"
    folder.mkdir()
    for trial in TRIALS:
        for tail in TAILS:
            shutil.copy(shared_data / "keypoints" / "mediapipe_flesh" / f"{trial}{tail}", folder)
    return folder


@pytest.mark.parametrize(
    "shape",
    ["body", "hands_world", "all four", "glob", "folder", "prefix"],
)
def test_every_way_of_naming_a_trial_gives_one_recording(trials: Path, shape: str) -> None:
    trial = trials / TRIALS[0]
    given = {
        "body": [Path(f"{trial}_body.csv")],
        "hands_world": [Path(f"{trial}_hands_world.csv")],
        "all four": [Path(f"{trial}{t}") for t in TAILS],
        "glob": sorted(trials.glob("*.csv")),
        "folder": [trials],
        "prefix": [trial],
    }[shape]
    got = expand_inputs(given)
    n_trials = 2 if shape in ("glob", "folder") else 1
    assert len(got.paths) == n_trials and not got.notes
    # world landmarks preferred: the trial's body_world file stands for it
    assert got.paths[0] == Path(f"{trial}_body_world.csv")


def test_a_glob_of_trials_converts_to_one_recording_and_speaker_per_trial(
    trials: Path, tmp_path: Path
) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GestureDataWarning)
        alone = convert([Path(f"{trials / TRIALS[0]}_body_world.csv")], tmp_path / "alone")
        both = convert(sorted(trials.glob("*.csv")), tmp_path / "glob", jobs=1)
        folder = convert([trials], tmp_path / "folder", jobs=1)
    assert alone.files == 1 and both.files == 2 and folder.files == 2
    ds = read_dataset(tmp_path / "glob")
    names = ds.recording_names()
    assert len(names) == 2 and len({r["speaker"] for r in ds.manifest["sources"]}) == 2
    one = read_dataset(tmp_path / "alone")
    name = one.recording_names()[0]
    np.testing.assert_array_equal(ds.trajectory(name).q, one.trajectory(name).q)
    assert read_dataset(tmp_path / "folder").recording_names() == names


def test_a_duplicate_file_is_read_once_with_a_note(trials: Path, tmp_path: Path) -> None:
    src = Path(f"{trials / TRIALS[0]}_body_world.csv")
    other = tmp_path / "copy"
    other.mkdir()
    twin = other / "renamed_body_world.csv"
    shutil.copy(src, twin)
    got = expand_inputs([src, twin])
    assert got.paths == [src]
    assert got.notes == [(str(twin), f"the same content as {src}: read once")]


def test_a_folder_of_animations_is_its_files(shared_data: Path) -> None:
    folder = shared_data / "robot_animations" / "qianim_softbank_solitaries"
    got = expand_inputs([folder])
    want = sorted(p for p in folder.iterdir() if p.suffix == ".qianim")
    # a real quirk of the export: LookBumpersRight_01 is byte for byte LookBumpersLeft_01
    twin = folder / "LookBumpersRight_01.qianim"
    assert got.paths == [p for p in want if p != twin] and len(want) == 20
    left = twin.with_name("LookBumpersLeft_01.qianim")
    assert got.notes == [(str(twin), f"the same content as {left}: read once")]
