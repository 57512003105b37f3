"""`gesturedata report` end to end on the demo recordings, checked in a real browser."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HUMAN = "human, other speakers (train part)"

# the whole report, several times, in subprocesses: in the fuller target (make test-slow)
pytestmark = pytest.mark.slow


def _config(tmp: Path, recordings: Path, generators: list[str]) -> Path:
    from gesturedata.metrics.stats.example import write_example_questionnaire

    qcsv = tmp / "questionnaire_example.csv"
    write_example_questionnaire(qcsv, seed=0)
    gens = ", ".join(f'"{g}"' for g in generators)
    text = f"""
[data]
recordings = ["{recordings / "speaker_a.mcap"}", "{recordings / "speaker_c_openpose"}",
              "{recordings / "speaker_d_openpose"}"]
fps = 30.0
robot_recording = "{recordings / "robot_joint_states.mcap"}"
[reference]
animations = "builtin"
[generators]
names = [{gens}]
seconds = 60.0
seed = 0
[generators.params.gan]
epochs = 5
[fgd]
spaces = ["kinematic", "posvel", "gmm_posterior"]
n_components = 8
repeats = 2
bootstrap = 100
seed = 0
[questionnaire]
files = ["{qcsv}"]
simulated = true
systems = ["OpenPose_GAN", "OpenNI_GAN"]
"""
    path = tmp / "report.toml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory: pytest.TempPathFactory, demo_recordings: Path) -> Path:
    tmp = tmp_path_factory.mktemp("report")
    cfg = _config(tmp, demo_recordings, ["gmm", "gan"])
    out = tmp / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "gesturedata.cli", "report", "--config", str(cfg), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp,
    )
    assert proc.returncode == 0, proc.stderr
    assert "report.html" in proc.stdout
    (tmp / "stderr.txt").write_text(proc.stderr, encoding="utf-8")
    return out


def test_report_files_and_tables_match_metrics(report_dir: Path) -> None:
    for name in ("report.md", "report.html", "metrics.json", "tables/table1.csv",
                 "tables/table2.csv", "tables/table3.csv", "figures/elbow_clouds.png"):  # fmt: skip
        assert (report_dir / name).exists(), name
    doc = json.loads((report_dir / "metrics.json").read_text())
    ok = [n for n, s in doc["systems"].items() if s["status"] == "ok"]
    assert {"human", "human (units shuffled)", "robot", "gmm", "gan", "random"} <= set(ok)
    protocol = doc["protocol"]
    # three speakers: leave-one-speaker-out, one fold per speaker, each with its own entry
    assert protocol["scheme"] == "leave-one-speaker-out" and protocol["n_folds"] == 3
    speakers = {"speaker_a", "speaker_c_openpose", "speaker_d_openpose"}
    assert sorted(f["test_speakers"][0] for f in doc["folds"]) == sorted(speakers)
    for fold in doc["folds"]:
        assert set(fold["train_speakers"]) == speakers - set(fold["test_speakers"])
        assert set(fold["systems"]["gmm"]["fgd"]) == set(doc["spaces"])
        assert set(fold["sanity"]) == set(doc["spaces"])
    # the smallest bootstrap p, 2 / (B + 1), is below Holm's first threshold alpha / pairs
    pairs = len(ok) * (len(ok) - 1) / 2
    assert 2 / (protocol["n_boot"] + 1) < 0.05 / pairs
    assert -1.0 <= protocol["rank_agreement"] <= 1.0
    # the tables name the human row by what it is: the other speakers' train part
    key_of = {HUMAN: "human", **{n: n for n in ok if n != "human"}}
    table2 = (report_dir / "tables" / "table2.csv").read_text().splitlines()
    assert len(table2) == 1 + len(ok)
    for line in csv.reader(table2[1:]):
        label, _what, mean, lo, hi = line[:5]
        name = key_of[label]
        f = doc["systems"][name]["fgd"]
        assert f["space"] == protocol["default_space"] and f["n_folds"] == 3
        assert f["mean"] == pytest.approx(sum(f["fold_values"]) / 3)
        # the table prints 4 decimals (3 significant digits below 1e-3)
        assert float(mean) == pytest.approx(f["mean"], rel=1e-3, abs=5e-5)
        assert float(lo) == pytest.approx(f["ci95"][0], rel=1e-3, abs=5e-5)
        assert float(hi) == pytest.approx(f["ci95"][1], rel=1e-3, abs=5e-5)
        assert set(doc["systems"][name]["fgd_spaces"]) == set(doc["spaces"])
    assert "other speakers" in doc["systems"]["human"]["kind"]
    table1 = (report_dir / "tables" / "table1.csv").read_text().splitlines()
    assert next(csv.reader(table1[:1]))[2:] == [HUMAN if n == "human" else n for n in ok]
    assert "jerk within units" in table1[2] and "unit boundaries" in table1[3]
    for system in ok:
        assert system in doc["audits"] and (report_dir / doc["audits"][system]).exists()
    # the human audit shows the people (their 3-D keypoints) beside the robot
    import rerun as rr

    human_rrd = report_dir / doc["audits"]["human"]
    assert human_rrd.name == "human_recordings.rrd"
    entities = {c.entity_path for c in rr.chunk.RrdReader(human_rrd).stream()}
    for sp in speakers:
        assert f"/{sp}/world/human/points" in entities and f"/{sp}/world/robot/points" in entities
    # the battery in every fold: still motion and random values score worse than other people
    # in the default space; a space ranks (has a pairwise table) only if it passes everywhere
    sanity = doc["sanity"][protocol["default_space"]]
    assert set(sanity["per_fold"]) == speakers
    for fold_sanity in sanity["per_fold"].values():
        for k in ("frozen_first_pose", "mean_pose", "uniform_random"):
            assert fold_sanity[k] > fold_sanity["human_train"], k
    md = (report_dir / "report.md").read_text()
    for space, s in doc["sanity"].items():
        assert (space in doc["pairwise_spaces"]) == s["passed"], space
        if not s["passed"]:
            assert s["failed"] and "greyed" in (report_dir / "report.html").read_text()
    if not sanity["passed"]:
        assert not doc["pairwise"] and "No pairwise table" in md
    else:
        assert doc["pairwise"] and all("decision" in r for r in doc["pairwise"])
    diag = doc["spaces"]["gmm_posterior"]["diagnostics"]["all"]
    assert {"mean_max_posterior", "components_used", "mean_entropy"} <= set(diag)
    assert doc["systems"]["human (units shuffled)"]["memorisation"]["flagged"]
    for text in ("matched_n", "human (units shuffled)", "Noise floor", "Sanity battery",
                 "Pairwise", "Memorisation", "SIMULATED", "How to read these tables",
                 f"B = {protocol['n_boot']}"):  # fmt: skip
        assert text in md, text
    assert doc["figures"]["loss_curves"] == "figures/loss_curves.png"  # the GAN's curves
    assert (report_dir / "figures" / "loss_curves.png").exists()
    assert doc["timings_s"]
    # issue 29: rows say what they are, counts what they count, symbols are defined
    assert f"| {HUMAN} |" in md and "joint-frames changed by a limit" in md
    assert "mean ± SD: the mean rating" in md and "clipped frames (all joints)" not in md
    assert "the space is fitted once" in md  # kinematic and posvel: no random numbers
    assert "Rerun audits (open with" not in md
    # issue 12: the data section has the retargeting's shape-error table, per recording and arm
    assert "Shape error of the retargeting" in (report_dir / "report.md").read_text()
    assert len(doc["data"]["shape_error"][1]) >= 2


def test_same_inputs_and_seeds_give_the_same_numbers(report_dir: Path) -> None:
    cfg = report_dir.parent / "report.toml"
    again = report_dir.parent / "again"
    proc = subprocess.run(
        [sys.executable, "-m", "gesturedata.cli", "report", "--config", str(cfg), "-o", str(again),
         "--no-audits", "-q"],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    first = json.loads((report_dir / "metrics.json").read_text())
    second = json.loads((again / "metrics.json").read_text())
    for key in ("systems", "data", "sanity", "pairwise", "protocol", "questionnaire", "parameters"):
        assert first[key] == second[key], key


def test_report_opens_in_chromium(report_dir: Path, tmp_path: Path) -> None:
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed in CI (.ci/run installs it)")
        pytest.skip("chromium is not installed (apt-get install chromium); browser test skipped")
    flags = [
        "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
    ]  # fmt: skip
    url = (report_dir / "report.html").resolve().as_uri()
    dom = subprocess.run(
        [chromium, *flags, "--dump-dom", url], capture_output=True, text=True, timeout=120
    ).stdout
    for ident in ("table-1", "table-2", "table-3"):
        assert f'id="{ident}"' in dom, ident
    assert dom.count("data:image/png;base64,") >= 3
    shot = tmp_path / "shot.png"
    subprocess.run(
        [chromium, *flags, f"--screenshot={shot}", "--window-size=1200,2400", url],
        capture_output=True,
        timeout=120,
    )
    assert shot.exists() and shot.stat().st_size > 10_000


def test_ctrl_c_leaves_the_previous_report_intact(report_dir: Path, tmp_path: Path) -> None:
    import signal

    out = tmp_path / "out"
    shutil.copytree(report_dir, out)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    cfg = report_dir.parent / "report.toml"
    proc = subprocess.Popen(
        [sys.executable, "-m", "gesturedata.cli", "report", "--config", str(cfg), "-o", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # wait for the report to say that its first stage began (a stage line on stderr), not for a
    # fixed time: the interrupt then lands inside the stages however fast the machine is
    assert proc.stderr is not None
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if line.startswith("[report] "):
            break
    assert seen and seen[-1].startswith("[report] "), "".join(seen)
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=120)
    err = "".join(seen) + rest
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    after = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    assert after == before
    assert not [p for p in out.iterdir() if p.name.startswith(".report-")]


def test_provenance_names_final_paths(report_dir: Path) -> None:
    """Models and generated datasets name the report's final folders, never the temporary one
    the report was written in (whose paths `evaluate` then warned no longer exist)."""
    import warnings

    from gesturedata.dataset import read_dataset
    from gesturedata.errors import GestureDataWarning

    manifests = sorted((report_dir / "work").rglob("manifest.json"))
    models = sorted((report_dir / "work").rglob("model.json"))
    assert manifests and models
    named: list[str] = []
    for path in [*manifests, *models]:
        assert ".report-partial" not in path.read_text(encoding="utf-8"), path
        doc = json.loads(path.read_text(encoding="utf-8"))
        named += [s["path"] for s in doc.get("sources", []) if s.get("path")]
        generate = doc.get("params", {}).get("generate", {})
        named += [p for p in (generate.get("model"), generate.get("trained_on", {}).get("path"))
                  if p]  # fmt: skip
        if path.name == "model.json":
            named.append(doc["dataset"]["path"])
    generated = [m.parent for m in manifests if "generate" in json.loads(m.read_text())["params"]]
    assert {"gmm", "gan"} <= {g.name for g in generated}
    assert len(named) > len(generated)
    for p in named:
        assert Path(p).exists(), p
    for folder in generated:
        with warnings.catch_warnings():
            warnings.simplefilter("error", GestureDataWarning)
            read_dataset(folder)  # sources exist and their hashes match


def test_no_progress_lines_off_a_terminal(report_dir: Path) -> None:
    """The fixture's report ran with stderr to a pipe: stage lines, and no progress inside them
    (the GAN's epochs, the evaluation's tasks)."""
    err = (report_dir.parent / "stderr.txt").read_text(encoding="utf-8")
    assert "[report] train and generate gan" in err
    assert "[report]   " not in err and "/5" not in err and "\r" not in err


def test_progress_on_a_terminal_over_the_previous_report(report_dir: Path, tmp_path: Path) -> None:
    """On a terminal the stages report progress as they run (each fold's GAN epochs and
    evaluation tasks, from the fold worker processes); run over an existing report (a second
    `make report`), every generator still trains and scores."""
    pty = pytest.importorskip("pty")
    out = tmp_path / "out"
    shutil.copytree(report_dir, out)
    cfg = report_dir.parent / "report.toml"
    master, slave = pty.openpty()
    try:
        proc = subprocess.Popen(
            [sys.executable, "-m", "gesturedata.cli", "report", "--config", str(cfg), "-o",
             str(out), "--no-audits"],
            stdout=subprocess.PIPE, stderr=slave, text=True,
        )  # fmt: skip
        os.close(slave)
        chunks = []
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:  # the terminal closed: the report exited
                break
            if not data:
                break
            chunks.append(data)
        stdout, _ = proc.communicate(timeout=600)
    finally:
        os.close(master)
    err = b"".join(chunks).decode("utf-8", "replace")
    assert proc.returncode == 0, err
    assert "report.html" in stdout
    # worker folds print lines; a single process (one CPU) draws tqdm bars: both name the task
    assert "train gan" in err and "feature spaces" in err, err
    if "[report]   " in err:
        assert "train gan (fold 1/3: test speaker_a): 5/5" in err, err
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["systems"]["gan"]["status"] == "ok", doc["systems"]["gan"]
