"""The report writes into a temporary folder and moves it into place: what its models and
generated datasets record are the final paths (:func:`gesturedata.report.stages.final_path`)."""

from __future__ import annotations

import json
import os
import sys
import warnings
from pathlib import Path

from gesturedata.dataset import read_dataset
from gesturedata.errors import GestureDataWarning
from gesturedata.generators.train import generate, train
from gesturedata.report.stages import final_path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "generators"))

from generator_helpers import make_dataset


def test_final_path_maps_the_temporary_folder_only(tmp_path: Path) -> None:
    tmp, final = tmp_path / "out" / ".report-partial-x", tmp_path / "out"
    assert final_path(tmp / "work" / "models" / "gmm", (tmp, final)) == final / "work/models/gmm"
    assert final_path(tmp_path / "recordings" / "a.mcap", (tmp, final)) == (
        tmp_path / "recordings" / "a.mcap"
    )
    assert final_path(tmp / "x", None) == tmp / "x"


def test_a_moved_model_and_its_dataset_name_where_they_end_up(tmp_path: Path) -> None:
    out = tmp_path / "reports"
    tmp = out / ".report-partial-test"
    work = tmp / "work"
    moved = (tmp, out.resolve())
    data = make_dataset(work / "datasets" / "human_train", recordings=2)
    model = work / "models" / "gmm"
    train(data, "gmm", model, params={"n_components": 2},
          dataset_recorded_as=final_path(data, moved))  # fmt: skip
    generate(model, seconds=10.0, out=work / "datasets" / "gmm",
             model_recorded_as=final_path(model, moved))  # fmt: skip
    os.replace(work, out / "work")
    os.rmdir(tmp)
    gen = out / "work" / "datasets" / "gmm"
    manifest = json.loads((gen / "manifest.json").read_text())
    assert manifest["sources"][0]["path"] == str(out.resolve() / "work" / "models" / "gmm")
    assert manifest["params"]["generate"]["model"] == manifest["sources"][0]["path"]
    info = json.loads((out / "work" / "models" / "gmm" / "model.json").read_text())["dataset"]
    assert info["path"] == str(out.resolve() / "work" / "datasets" / "human_train")
    assert manifest["params"]["generate"]["trained_on"] == info
    for p in (manifest["sources"][0]["path"], info["path"]):
        assert Path(p).exists()
    with warnings.catch_warnings():
        warnings.simplefilter("error", GestureDataWarning)
        read_dataset(gen)  # the source exists and its sha256 is the one recorded


def test_a_report_over_a_previous_one_reads_its_new_generated_datasets(tmp_path: Path) -> None:
    """A second `make report` into the same folder: the generated dataset names its model's
    final path, which still holds the previous report's model (a GAN's differs run to run,
    its training time is in model.json); reading it inside the temporary folder must not check
    it against that (it did, and every GAN fold failed with 'changed since conversion')."""
    from gesturedata.report.config import ReportConfig
    from gesturedata.report.stages import train_and_generate

    out = tmp_path / "reports"
    tmp = out / ".report-partial-test"
    work = tmp / "work"
    moved = (tmp, out.resolve())
    previous = out / "work" / "models" / "gmm"
    previous.mkdir(parents=True)
    (previous / "model.json").write_text('{"the previous report": "a different model"}')
    data = make_dataset(work / "datasets" / "human_train", recordings=2)
    config = ReportConfig(
        source=None, recordings=(), fps=None, robot="pepper", rate_hz=15.0, unit_length=4,
        stride=4, robot_recording=None, reference="builtin", generators=("gmm",),
        generator_params={"gmm": {"n_components": 2}}, seconds=10.0,
    )  # fmt: skip
    run = train_and_generate(config, "gmm", data, work, moved=moved)
    assert run.error is None, run.error
    assert run.dataset is not None and run.dataset.units.n_units > 0
    manifest = json.loads((work / "datasets" / "gmm" / "manifest.json").read_text())
    assert manifest["sources"][0]["path"] == str(previous.resolve())
