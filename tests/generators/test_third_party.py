"""A third-party generator plugs in by entry point alone: listed, trained, sampled, evaluated.

The plug-in distribution is written into ``tmp_path`` (package + ``*.dist-info`` with
``entry_points.txt``, the layout ``pip install --target`` produces) and put on ``PYTHONPATH`` of
fresh ``gesturedata`` processes; nothing in gesturedata names it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from generator_helpers import make_dataset
from plugin_factory import build_plugin

from gesturedata.dataset import read_dataset

GESTUREDATA = [sys.executable, "-m", "gesturedata.cli"]


def _cli(args: list[str], site: Path, cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]),
    }
    return subprocess.run(
        [*GESTUREDATA, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=120
    )


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_third_party_generator_end_to_end(tmp_path: Path, dataset_path: Path) -> None:
    site = build_plugin(tmp_path / "site")

    listed = _cli(["generators", "--json"], site, tmp_path)
    assert listed.returncode == 0, listed.stderr
    gens = {g["name"]: g for g in json.loads(listed.stdout)["generators"]}
    assert gens["bootstrap"]["available"]
    assert (gens["bootstrap"]["package"], gens["bootstrap"]["version"]) == (
        "gd-plugin-test",
        "0.3.1",
    )
    assert not gens["needs_missing"]["available"]
    assert gens["needs_missing"]["missing"] == ["gd_surely_absent_module"]
    table = _cli(["generators"], site, tmp_path)
    assert "needs gd_surely_absent_module" in table.stdout
    assert "pip install 'gd-plugin-test[extra]'" in table.stdout

    model = tmp_path / "boot_model"
    trained = _cli(
        ["train", str(dataset_path), "-g", "bootstrap", "-o", str(model), "--set", "jitter=0.02",
         "--seed", "4", "--json"],
        site,
        tmp_path,
    )  # fmt: skip
    assert trained.returncode == 0, trained.stderr
    doc = json.loads(trained.stdout)
    assert doc["package"] == "gd-plugin-test" and doc["package_version"] == "0.3.1"
    assert doc["params"] == {"jitter": 0.02} and doc["training"]["n_units"] == 600
    assert (model / "generator" / "units.npy").is_file()

    out = tmp_path / "boot_data"
    made = _cli(
        ["generate", str(model), "--seconds", "40", "-o", str(out), "--seed", "2"], site, tmp_path
    )
    assert made.returncode == 0, made.stderr
    ds = read_dataset(out)
    assert ds.manifest["params"]["generate"]["package"] == "gd-plugin-test"
    traj = ds.trajectory("bootstrap")
    assert traj.n_frames == 1000  # 40 s × 25 Hz = 250 whole units of 4 poses
    real = read_dataset(dataset_path).units.units.reshape(-1, 14)
    # bootstrap of real poses + 0.02 jitter: each joint stays within the real range, padded
    assert np.all(traj.q.min(axis=0) >= real.min(axis=0) - 0.2)
    assert np.all(traj.q.max(axis=0) <= real.max(axis=0) + 0.2)

    # an independent reference set (other speakers' motion) for the FGD's mixture
    reference = make_dataset(tmp_path / "reference", recordings=1, first_seed=10)
    metrics = tmp_path / "metrics.json"
    evaluated = _cli(
        ["evaluate", "--reference", str(reference), "--real", str(dataset_path),
         "--system", f"bootstrap={out}", "-o", str(metrics), "--repeats", "2",
         "--n-components", "2", "--json"],
        site,
        tmp_path,
    )  # fmt: skip
    assert evaluated.returncode == 0, evaluated.stderr
    text = metrics.read_text()
    assert "bootstrap" in text


def test_without_the_plugin_path_it_is_unknown(tmp_path: Path, dataset_path: Path) -> None:
    run = subprocess.run(
        [*GESTUREDATA, "train", str(dataset_path), "-g", "bootstrap", "-o", str(tmp_path / "m")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 1
    assert "unknown generator 'bootstrap'" in run.stderr


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_generate_with_a_model_whose_plugin_is_gone(tmp_path: Path, dataset_path: Path) -> None:
    site = build_plugin(tmp_path / "site")
    model = tmp_path / "m"
    trained = _cli(
        ["train", str(dataset_path), "-g", "bootstrap", "-o", str(model)], site, tmp_path
    )
    assert trained.returncode == 0, trained.stderr
    run = subprocess.run(
        [*GESTUREDATA, "generate", str(model), "-s", "1", "-o", str(tmp_path / "d")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 1 and "Traceback" not in run.stderr
    assert "trained with generator 'bootstrap' from gd-plugin-test 0.3.1" in run.stderr
