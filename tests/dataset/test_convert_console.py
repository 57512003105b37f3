"""`convert` on the console: --from-list, per-file warning summaries and the end table (checked
against the manifest's full list), -v, --json, and the missing --fps error in CLI wording."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import pytest
from click.testing import CliRunner

from gesturedata.cli import _group
from gesturedata.dataset.conversion import convert, warning_kind
from gesturedata.errors import DatasetError

FILES = ("manifest.json", "frames.parquet", "units.parquet")


@pytest.fixture(scope="module")
def real(shared_data: Path) -> dict[str, object]:
    kp = shared_data / "keypoints"
    return {
        "mediapipe": sorted((kp / "mediapipe_flesh").glob("*_body_world.csv"))[:2],
        "openpose": kp / "openpose_json",
    }


def _run(args: list[str]):
    return CliRunner().invoke(_group, args)


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_from_list_converts_the_listed_paths(real, tmp_path):
    mp = real["mediapipe"]
    (tmp_path / "sub").mkdir()
    listing = tmp_path / "sub" / "corpus.txt"
    link_dir = tmp_path / "mediapipe_flesh"
    link_dir.symlink_to(mp[1].parent)
    rel = f"../mediapipe_flesh/{mp[1].name}"  # relative to the list's folder
    listing.write_text(f"# the corpus\n\n{mp[0]}   # first\n  {rel}\n")
    res = _run(["convert", "--from-list", str(listing), "-o", str(tmp_path / "cli"), "--json"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["files"] == 2
    convert([mp[0], link_dir / mp[1].name], tmp_path / "api", jobs=1)
    for name in ("frames.parquet", "units.parquet"):
        assert (tmp_path / "cli" / name).read_bytes() == (tmp_path / "api" / name).read_bytes()
    empty = tmp_path / "empty.txt"
    empty.write_text("# nothing\n\n")
    res = _run(["convert", "--from-list", str(empty), "-o", str(tmp_path / "none")])
    assert isinstance(res.exception, DatasetError) and "names no paths" in str(res.exception)
    res = _run(["convert", "-o", str(tmp_path / "none")])
    assert res.exit_code == 2 and "--from-list" in res.output


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_warnings_one_line_per_file_and_one_table(real, tmp_path):
    inputs = [str(p) for p in real["mediapipe"]]
    res = _run(["convert", *inputs, "--fps", "30", "-o", str(tmp_path / "ds")])
    assert res.exit_code == 0, res.output
    manifest = json.loads((tmp_path / "ds" / "manifest.json").read_text())
    full = manifest["warnings"]
    assert full, "precondition: these real files give warnings"
    per_file = Counter(w["path"] for w in full)
    lines = [
        ln for ln in res.stderr.splitlines() if " warning" in ln and ln.split(":")[0] in inputs
    ]
    assert len(lines) == len(per_file)  # one line per file with warnings, none for the others
    for line in lines:
        path = line.split(":")[0]
        kinds = Counter(warning_kind(w["kind"], w["message"]) for w in full if w["path"] == path)
        assert f"{per_file[path]} warning" in line
        assert all(f"{n} {k}" in line for k, n in kinds.items()), line
    # every message is in the manifest, none printed raw; the table totals the kinds
    assert not any(w["message"] in res.stderr for w in full)
    totals = Counter(warning_kind(w["kind"], w["message"]) for w in full)
    table = res.stdout[res.stdout.index("warnings:") :].splitlines()[2:]
    got = {row.split()[0]: (int(row.split()[1]), int(row.split()[2])) for row in table if row}
    files_by_kind = Counter(
        k for k in {(w["path"], warning_kind(w["kind"], w["message"])) for w in full}
    )
    assert got == {
        k: (len([1 for p, kk in files_by_kind if kk == k]), n) for k, n in totals.items()
    }
    verbose = _run(["convert", *inputs, "--fps", "30", "-o", str(tmp_path / "v"), "-v"])
    assert all(w["message"] in verbose.stderr for w in full)
    quiet = _run(["convert", *inputs, "--fps", "30", "-o", str(tmp_path / "j"), "--json"])
    assert json.loads(quiet.stdout)["warnings"] == full and " warnings (" not in quiet.stderr


def test_missing_fps_is_worded_for_the_command_line(real, tmp_path):
    res = _run(
        ["convert", str(real["openpose"]), str(real["mediapipe"][0]), "-o", str(tmp_path / "d")]
    )
    assert res.exit_code == 1
    assert "give its frame rate with --fps, e.g. --fps 30" in res.stderr
    assert "fps=" not in res.stderr
    api = convert([real["openpose"], real["mediapipe"][0]], tmp_path / "api", jobs=1)
    assert "fps=..., e.g. fps=30" in api.failures[0][1]
