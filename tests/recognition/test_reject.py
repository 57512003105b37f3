"""``recognize predict --reject``: a gesture of a class the model never saw is "unknown", the
known ones keep their labels; each label carries a confidence. Demo command recordings of five
users: trained on users 1-3 without one class, tested on users 4-5 (new people)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from gesturedata.cli import _group as main
from gesturedata.recognition.data import Recordings, read_labels
from gesturedata.recognition.workflow import fit, predict

# several seconds each (child processes, real conversions): in the fuller target, which CI runs
pytestmark = [
    pytest.mark.slow,
    pytest.mark.filterwarnings("ignore::gesturedata.errors.GestureDataWarning"),
]


@pytest.fixture(scope="module")
def commands(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from gesturedata.demo.commands import write_commands

    return write_commands(tmp_path_factory.mktemp("cmd"), seed=0)[0]


def _without(labels_csv: Path, held: str, users: tuple[str, ...]) -> Path:
    lines = labels_csv.read_text().splitlines()
    keep = [
        ln
        for ln in lines[1:]
        if f",{held}," not in ln and any(ln.startswith(f"{u}_") for u in users)
    ]
    out = labels_csv.parent / f"train_without_{held}.csv"
    out.write_text("\n".join([lines[0], *keep]) + "\n")
    return out


@pytest.mark.parametrize("held", ["backward", "stop"])
def test_a_held_back_class_is_rejected_and_known_ones_kept(commands: Path, held: str) -> None:
    recs = Recordings()
    model = fit([_without(commands, held, ("user_1", "user_2", "user_3"))], recordings=recs)
    assert held not in model.labels
    limit = model.reject_distance()
    assert (limit > 0).all()
    rows = read_labels(commands)
    held_hits, held_n, kept, known_n, plain_held = 0, 0, 0, 0, []
    for user in ("user_4", "user_5"):
        rec = commands.parent / f"{user}_body_world.csv"
        truth = [r.label for r in rows if r.recording.name == rec.name]
        with_reject = [s["label"] for s in predict(model, rec, recs, reject=limit)["segments"]]
        plain = predict(model, rec, recs)["segments"]
        assert len(with_reject) == len(truth) == len(plain)
        for got, want, p in zip(with_reject, truth, plain, strict=True):
            if want == held:
                held_n += 1
                held_hits += got == "unknown"
                plain_held.append(p["label"])
            else:
                known_n += 1
                kept += got == want
        assert all(0.0 <= s["confidence"] <= 1.0 for s in plain)
    print(held, "rejected", held_hits, "/", held_n, "known kept", kept, "/", known_n)
    # without --reject the unseen class always gets one of the known labels
    assert all(lb in model.labels for lb in plain_held)
    assert held_hits / held_n >= 0.8
    assert kept / known_n >= 0.8


def test_cli_reject_and_confidence(commands: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    model = tmp_path / "model"
    train = _without(commands, "stop", ("user_1", "user_2", "user_3"))
    r = runner.invoke(main, ["recognize", "fit", str(train), "-o", str(model)])
    assert r.exit_code == 0, r.output
    rec = commands.parent / "user_5_body_world.csv"
    r = runner.invoke(main, ["recognize", "predict", str(model), str(rec), "--reject", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert min(doc["reject_distance"].values()) > 0
    labels = [s["label"] for s in doc["segments"]]
    assert "unknown" in labels and np.mean([s["rejected"] for s in doc["segments"]]) < 0.5
    r = runner.invoke(main, ["recognize", "predict", str(model), str(rec)])
    assert r.exit_code == 0 and "confidence" in r.stdout and "unknown" not in r.stdout
