"""`evaluate --split none` scores systems trained elsewhere against all of --real; `evaluate`
warns when a generated system was trained on recordings of the test part (the manifests'
hashes), on the demo speakers converted with the real pipeline."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from gesturedata.cli import _group
from gesturedata.dataset import ConvertOptions, convert, read_dataset
from gesturedata.evaluation.evaluate import windows_of

# several seconds each (child processes, real conversions): in the fuller target, which CI runs
pytestmark = pytest.mark.slow

SPEAKERS = ("speaker_a.mcap", "speaker_c_openpose", "speaker_d_openpose")
FAST = ["--space", "kinematic", "--repeats", "1", "--bootstrap", "20", "--reference", "builtin"]


def _cli(*args: str) -> Any:
    res = CliRunner().invoke(_group, list(args))
    assert res.exit_code == 0, res.output
    return res


def _generated(dataset: Path, out: Path) -> Path:
    """gmm trained on ``dataset`` and 60 s sampled from it."""
    _cli("train", str(dataset), "-g", "gmm", "-o", str(out / "model"), "--set",
         "n_components=4", "-q")  # fmt: skip
    _cli("generate", str(out / "model"), "-s", "60", "-o", str(out / "generated"))
    return out / "generated"


@pytest.fixture(scope="module")
def world(demo_recordings: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("overlap")
    human = root / "human"
    convert([demo_recordings / s for s in SPEAKERS], human, ConvertOptions(fps=30.0))
    return {"root": root, "human": human, "whole": _generated(human, root / "whole")}


def _evaluate(world: dict[str, Path], out: str, *args: str) -> tuple[dict[str, Any], str]:
    path = world["root"] / out / "metrics.json"
    res = _cli("evaluate", "--real", str(world["human"]), *FAST, "-o", str(path), *args)
    return json.loads(path.read_text()), res.stderr


def test_split_none_scores_against_every_unit_of_real(world: dict[str, Path]) -> None:
    doc, err = _evaluate(world, "none", "--split", "none", "--system", f"g={world['whole']}")
    real = read_dataset(world["human"])
    split = doc["protocol"]["split"]
    assert split["method"] == "none" and doc["protocol"]["scheme"] == "none"
    assert split["test_units"] == real.units.n_units and split["train_units"] == 0
    assert split["test_frames"] == real.frames.height
    assert split["test_speakers"] == sorted({r["speaker"] for r in real.manifest["recordings"]})
    assert "no split" in split["why"] and split["dataset"] == str(world["human"])
    # the feature space's test items are every window (or unit) of all of --real
    space = doc["spaces"]["kinematic"]
    if space["window"] is None:
        assert space["n_test_items"] == real.units.n_units
    else:
        trajs = list(real.trajectories().values())
        expected = windows_of(trajs, space["window"], real.units.unit_length).shape[0]
        assert space["n_test_items"] == expected > 0
    # no train part: no human row, no memorisation check, the battery without other people
    assert "human" not in doc["systems"] and doc["systems"]["g"]["status"] == "ok"
    assert "not checked" in doc["systems"]["g"]["memorisation"]["statement"]
    battery = next(iter(doc["sanity"]["kinematic"]["per_fold"].values()))
    assert battery["human_train"] is None and "noise_floor" in battery
    # ... and the generator was trained on all of it: the hashes say so
    assert "warning: system 'g' was trained on" in err and "every recording" in err
    assert doc["warnings"] and "motion it saw" in doc["warnings"][0]
    args = ["evaluate", "--real", str(world["human"]), *FAST, "-o", str(world["root"] / "x.json"),
            "--system", f"g={world['whole']}", "--split", "none",
            "--write-train-part", str(world["root"] / "part")]  # fmt: skip
    bad = CliRunner().invoke(_group, args)
    assert bad.exit_code == 2 and "--write-train-part" in bad.output


def test_overlap_warning_follows_the_hashes(world: dict[str, Path]) -> None:
    part = world["root"] / "part_a"
    doc, err = _evaluate(world, "held_a", "--split", "by-speaker", "--test-speaker",
                         "speaker_a", "--system", f"whole={world['whole']}",
                         "--write-train-part", str(part), "--no-sanity")  # fmt: skip
    # trained on the whole dataset: it saw the held-out speaker
    assert "system 'whole' was trained on" in err and "(speaker_a)" in err
    assert len(doc["warnings"]) == 1
    trained_on_part = _generated(part, world["root"] / "on_part")
    manifest = read_dataset(trained_on_part).manifest
    info = manifest["params"]["generate"]["trained_on"]
    assert info["split"]["part"] == "train" and info["split"]["test_speakers"] == ["speaker_a"]
    assert {s["name"] for s in info["sources"]} == {"speaker_c_openpose", "speaker_d_openpose"}
    # trained on the train part of the same split: no warning
    doc, err = _evaluate(world, "held_a_again", "--split", "by-speaker", "--test-speaker",
                         "speaker_a", "--system", f"part={trained_on_part}",
                         "--no-sanity")  # fmt: skip
    assert "was trained on" not in err and "warnings" not in doc
    # the same system scored on a speaker it was trained on: warned
    doc, err = _evaluate(world, "held_c", "--split", "by-speaker", "--test-speaker",
                         "speaker_c_openpose", "--system", f"part={trained_on_part}",
                         "--no-sanity")  # fmt: skip
    assert "system 'part' was trained on" in err and "(speaker_c_openpose)" in err
