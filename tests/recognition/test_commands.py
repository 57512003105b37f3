"""End to end on the demo command recordings: segmentation, LAN vs baselines, CLI, bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gesturedata.cli import _group as main
from gesturedata.errors import ModelError, RecognitionError
from gesturedata.recognition.data import Recordings, match_segments, read_labels
from gesturedata.recognition.model import load_model
from gesturedata.recognition.workflow import evaluate, fit, predict

pytestmark = pytest.mark.filterwarnings("ignore::gesturedata.errors.GestureDataWarning")


@pytest.fixture(scope="module")
def commands(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from gesturedata.demo.commands import write_commands

    paths = write_commands(tmp_path_factory.mktemp("cmd"), seed=0)
    return paths[0]


@pytest.fixture(scope="module")
def recs() -> Recordings:
    return Recordings()


def test_write_commands_is_deterministic_and_labelled(commands: Path, tmp_path: Path) -> None:
    from gesturedata.demo.commands import COMMANDS, write_commands

    rows = read_labels(commands)
    assert len(rows) == 5 * 7 * 3
    assert {r.label for r in rows} == set(COMMANDS)
    again = write_commands(tmp_path, seed=0, users=1)
    assert again[1].read_bytes() == (commands.parent / "user_1_body_world.csv").read_bytes()


def test_segmentation_finds_every_performed_command(commands: Path, recs: Recordings) -> None:
    rows = read_labels(commands)
    errors = []
    for rec in sorted({r.recording for r in rows}):
        its = [r for r in rows if r.recording == rec]
        _, segs = recs.get(rec)
        assert len(segs) == len(its), rec.name
        idx = match_segments([(r.start_s or 0.0, r.stop_s or 0.0) for r in its], segs)
        assert None not in idx
        errors += [
            (segs[j].start_s - (r.start_s or 0.0), segs[j].stop_s - (r.stop_s or 0.0))
            for r, j in zip(its, idx, strict=True)
            if j is not None
        ]
    err = np.abs(np.array(errors))
    print(f"segment boundary errors (s): mean {err.mean(0)}, max {err.max(0)}")
    assert err.max() < 0.17  # the issue: all 105 found, ends within 0.17 s


def test_lan_on_held_out_users_beside_the_baseline(commands: Path) -> None:
    res = evaluate([commands])
    assert res["train_users"] == ["user_1", "user_2"]
    assert res["n_test"] == 63 and res["segmentation"]["missed"] == 0
    acc = {m: res[m]["accuracy"] for m in ("lan", "nearest_centroid", "knn")}
    print("held-out accuracy:", acc, "LAN iterations:", res["lan"]["iterations"])
    assert acc["lan"] > 0.8 and acc["nearest_centroid"] > 0.8 and acc["knn"] > 0.8
    conf = res["lan"]["confusion"]
    assert sum(sum(r.values()) for r in conf.values()) == 63
    assert sum(conf[g][g] for g in conf) == res["lan"]["correct"]
    assert set(res["lan"]["per_user"]) == {"user_3", "user_4", "user_5"}


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_cli_fit_predict_evaluate(commands: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    model = tmp_path / "model"
    r = runner.invoke(main, ["recognize", "fit", str(commands), "-o", str(model), "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.output)["labels"] == sorted(json.loads(r.output)["demos_per_label"])
    rec = commands.parent / "user_4_body_world.csv"
    r = runner.invoke(main, ["recognize", "predict", str(model), str(rec), "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.output)
    truth = [x.label for x in read_labels(commands) if x.recording.name == rec.name]
    got = [s["label"] for s in doc["segments"]]
    assert len(got) == len(truth)
    assert np.mean([a == b for a, b in zip(got, truth, strict=True)]) > 0.9  # seen user
    seg = doc["segments"][0]
    assert set(seg["distances"]) == set(doc["labels"]) and seg["iterations"] >= 1
    r = runner.invoke(main, ["recognize", "evaluate", str(commands)])
    assert r.exit_code == 0, r.output
    assert "Table 3" in r.output and "Table 4" in r.output and "k-NN" in r.output
    r = runner.invoke(main, ["recognize", "evaluate"])
    assert r.exit_code == 2


def test_recording_per_label_and_single_demonstrations(
    commands: Path, tmp_path: Path, recs: Recordings
) -> None:
    rec = commands.parent / "user_1_body_world.csv"
    one = tmp_path / "one.csv"
    rows = [r for r in read_labels(commands) if r.recording.name == rec.name]
    first = {}
    for r in rows:
        first.setdefault(r.label, r)
    shutil.copy(rec, tmp_path / rec.name)
    one.write_text(
        "recording,label,start_s,stop_s\n"
        + "".join(f"{rec.name},{r.label},{r.start_s},{r.stop_s}\n" for r in first.values())
    )
    with pytest.raises(ModelError, match="only one"):
        fit([one], sigma="per_class", recordings=recs)
    with pytest.raises(ModelError, match="every label"):
        fit([one], sigma="pooled", recordings=recs)
    model = fit([one], sigma=0.05, recordings=recs)  # a fixed width works with one each
    assert model.params["demos_per_label"] == dict.fromkeys(sorted(first), 1)
    # one recording per label: every detected segment is a demonstration of it
    m2 = fit([f"any={rec}"], sigma="pooled", recordings=recs)
    assert m2.labels == ("any",) and m2.demos.shape[0] == 21


def test_bad_input(commands: Path, tmp_path: Path, recs: Recordings) -> None:
    model = fit([commands], recordings=recs)
    folder = model.save(tmp_path / "m")
    meta = json.loads((folder / "model.json").read_text())
    meta["format_version"] = 99
    (folder / "model.json").write_text(json.dumps(meta))
    with pytest.raises(ModelError, match="format version 99"):
        load_model(folder)
    # a recording in which nothing moves: no segments, said plainly
    still = tmp_path / "still_body_world.csv"
    lines = (commands.parent / "user_1_body_world.csv").read_text().splitlines()
    still.write_text(
        "\n".join(
            [lines[0]]
            + [
                lines[1].split(",", 1)[0].replace(lines[1].split(",", 1)[0], f"{i * 33.333:.3f}")
                + ","
                + lines[1].split(",", 1)[1]
                for i in range(60)
            ]
        )
        + "\n"
    )
    with pytest.raises(RecognitionError, match="no segments"):
        predict(model, still)
    with pytest.raises(RecognitionError, match="start_s < stop_s"):
        bad = tmp_path / "bad.csv"
        bad.write_text("recording,label,start_s,stop_s\nx.csv,left,2.0,1.0\n")
        read_labels(bad)


def test_retarget_pantilt_cli_and_difference_to_closed_form(commands: Path, tmp_path: Path) -> None:
    from gesturedata.dataset.trajectory_io import read_trajectory
    from gesturedata.recognition import ARM_JOINTS

    rec = commands.parent / "user_1_body_world.csv"
    runner = CliRunner()
    out = {}
    for method in ("pantilt", "closed-form"):
        path = tmp_path / f"{method}.parquet"
        r = runner.invoke(
            main, ["retarget", str(rec), "-o", str(path), "--method", method, "--json"]
        )
        assert r.exit_code == 0, r.output
        out[method] = read_trajectory(path)
    a, b = out["pantilt"], out["closed-form"]
    assert any(s.get("method") == "pantilt" for s in a.provenance.steps)
    cols = [a.joints.index(j) for j in ARM_JOINTS]
    diff = np.degrees(np.abs(a.q[:, cols] - b.q[:, cols])).mean(axis=0)
    print(
        "mean |pantilt − closed form| per joint (deg):",
        dict(zip(ARM_JOINTS, diff.round(3), strict=True)),
    )
    assert (diff < 2.0).all()
