"""``gesturedata generators``, ``train`` and ``generate`` end to end on a real dataset folder."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from gesturedata.cli import main
from gesturedata.dataset import read_dataset
from gesturedata.generators.playback import play_units_smoothly
from gesturedata.robots import get_robot
from gesturedata.util.files import sha256_path


def _run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    try:
        main(args)
        code = 0
    except SystemExit as exit_:
        code = int(exit_.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def test_generators_table_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(["generators"], capsys)
    assert code == 0
    lines = out.splitlines()
    assert lines[0].split() == ["name", "package", "version", "status"]
    gan = next(line for line in lines if line.startswith("gan "))
    # the gan extra is optional: available exactly when torch can be imported here
    has_torch = importlib.util.find_spec("torch") is not None
    assert "gesturedata" in gan
    if has_torch:
        assert gan.rstrip().endswith(" available")
    else:
        assert "unavailable: needs torch" in gan and "gesturedata[gan]" in gan
    code, out, _ = _run(["generators", "--json"], capsys)
    assert code == 0
    doc = json.loads(out)
    names = {g["name"]: g for g in doc["generators"]}
    assert names["gmm"]["available"] and names["gan"]["available"] is has_torch
    assert set(names["gan"]) == {
        "name", "target", "package", "version", "available", "missing", "install_hint", "error"
    }  # fmt: skip


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_train_gan_then_generate(
    tmp_path: Path, dataset_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("torch", reason="the gan extra (torch) is not installed")
    model = tmp_path / "gan_model"
    args = ["train", str(dataset_path), "--generator", "gan", "-o", str(model), "--seed", "3"]
    code, out, err = _run([*args, "--set", "epochs=2", "--set", "width=16", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["generator"] == "gan" and doc["seed"] == 3 and doc["package"] == "gesturedata"
    assert doc["params"]["epochs"] == 2 and doc["params"]["width"] == 16
    assert doc["dataset"]["manifest_sha256"] == sha256_path(dataset_path / "manifest.json")
    assert doc["dataset"]["n_units"] == 600 and doc["unit_length"] == 4 and doc["rate_hz"] == 25.0
    assert len(doc["training"]["curves"]["g_loss"]) == 2
    assert (model / "loss.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (model / "generator" / "weights.pt").is_file()

    code, _, err = _run([*args, "--set", "epochs=1"], capsys)
    assert code == 1 and "already exists; pass --force" in err

    out_ds = tmp_path / "generated"
    code, out, err = _run(
        ["generate", str(model), "--seconds", "10", "-o", str(out_ds), "--seed", "1", "--json"],
        capsys,
    )
    assert code == 0, err
    gen_doc = json.loads(out)
    n_units = math.ceil(10 * 25.0 / 4)
    assert gen_doc["manifest"]["params"]["generate"]["units"] == n_units
    ds = read_dataset(out_ds)
    assert ds.manifest["rate_hz"] == 25.0 and ds.manifest["counts"]["units"] == n_units
    assert ds.manifest["sources"][0]["sha256"] == sha256_path(model)
    traj = ds.trajectory("gan")
    assert traj.n_frames == 4 * n_units
    np.testing.assert_allclose(np.diff(traj.times), 1 / 25.0)
    lower, upper, vmax = get_robot("pepper").limits(traj.joints)
    assert np.all((traj.q >= lower - 1e-9) & (traj.q <= upper + 1e-9))
    # the dataset stores the samples as sampled (position-clipped): its units are the frames;
    # the velocity limits are the playback's, which every unit-based system goes through once
    np.testing.assert_array_equal(ds.units.units.reshape(-1, 14), traj.q.astype(np.float32))
    played = play_units_smoothly(
        ds.units.units, rate_hz=25.0, joints=traj.joints, robot="pepper", transition="minjerk"
    ).trajectory
    assert np.all(np.abs(np.diff(played.q, axis=0)) * 25.0 <= vmax + 1e-6)

    # same model and seed: the same motion; another seed: other motion
    again = tmp_path / "again"
    _run(["generate", str(model), "-s", "10", "-o", str(again), "--seed", "1"], capsys)
    np.testing.assert_array_equal(read_dataset(again).trajectory("gan").q, traj.q)
    code, out, _ = _run(
        ["generate", str(model), "-s", "10", "-o", str(again), "--seed", "2", "--force"], capsys
    )
    assert code == 0 and "wrote" in out
    assert not np.array_equal(read_dataset(again).trajectory("gan").q, traj.q)


def test_train_gmm_and_generate_300_seconds(
    tmp_path: Path, dataset_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    model = tmp_path / "gmm_model"
    code, out, err = _run(
        ["train", str(dataset_path), "-g", "gmm", "-o", str(model), "--set", "n_components=4"],
        capsys,
    )
    assert code == 0, err
    assert "wrote" in out and not (model / "loss.png").exists()
    out_ds = tmp_path / "gmm_data"
    code, _, err = _run(["generate", str(model), "--seconds", "300", "-o", str(out_ds)], capsys)
    assert code == 0, err
    ds = read_dataset(out_ds)
    assert ds.trajectory("gmm").n_frames == 4 * math.ceil(300 * 25.0 / 4)
    assert ds.units.units.shape == (math.ceil(300 * 25.0 / 4), 4, 14)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["-g", "nosuch"], "unknown generator 'nosuch'; registered generators: gan, gmm"),
        (["-g", "gmm", "--set", "colour=red"], "has no parameter 'colour'; valid parameters: "),
        (["-g", "gmm", "--set", "n_components"], "not of the form key=value"),
        (["-g", "gmm", "--set", "n_components=many"], "n_components='many' is not a valid int"),
    ],
)
def test_train_bad_arguments_are_errors_not_tracebacks(
    tmp_path: Path,
    dataset_path: Path,
    capsys: pytest.CaptureFixture[str],
    extra: list[str],
    message: str,
) -> None:
    code, out, err = _run(["train", str(dataset_path), "-o", str(tmp_path / "m"), *extra], capsys)
    assert code == 1 and out == ""
    assert err.startswith("error: ") and message in err and "Traceback" not in err
    assert not (tmp_path / "m").exists()


def test_train_on_a_folder_that_is_not_a_dataset(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = _run(["train", str(tmp_path), "-g", "gmm", "-o", str(tmp_path / "m")], capsys)
    assert code == 1 and "not a gesturedata dataset" in err


def test_generate_bad_model_folders(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run(["generate", str(tmp_path / "none"), "-s", "1", "-o", "x"], capsys)
    assert code == 1 and "is not a model folder" in err
    (tmp_path / "m").mkdir()
    (tmp_path / "m" / "model.json").write_text('{"format": 99}')
    code, _, err = _run(["generate", str(tmp_path / "m"), "-s", "1", "-o", "x"], capsys)
    assert code == 1 and "format 99" in err
    code, _, err = _run(["generate", str(tmp_path / "m"), "-s", "0", "-o", "x"], capsys)
    assert code == 2  # usage error: --seconds must be > 0
