"""Output-side failures of `convert` as one-line `OutputError`s: a file where a folder should be, a
folder without write permission, a full disk, a read-only file system; the `--json` error
document; nothing left behind and an old dataset kept.

The permission test runs as a user without the rights (as root: with the capabilities that
override file permissions dropped, through `setpriv`); the full-disk and read-only tests mount a
small tmpfs or a read-only bind mount in a private mount namespace (`unshare -m`, root only). Each
skips with the reason where the machine does not allow it. A real ENOSPC is also produced without
any privilege, through a symlink to `/dev/full`.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import polars as pl
import pytest
from _factories import make_keypoints, make_trajectory

from gesturedata.cli import main
from gesturedata.dataset._stream import streaming_dataset
from gesturedata.dataset.folder import DatasetRecording, read_dataset
from gesturedata.errors import OutputError
from gesturedata.ingest.animations.library import write_reference_library
from gesturedata.util.files import atomic_dir, output_error

# several seconds each (child processes, real conversions): in the fuller target, which CI runs
pytestmark = pytest.mark.slow

GESTUREDATA = Path(sys.executable).parent / "gesturedata"
_DROP_CAPS = "--bounding-set=-dac_override,-dac_read_search,-fowner"


@pytest.fixture(scope="module")
def animations(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    lib = tmp_path_factory.mktemp("lib") / "anims"
    return write_reference_library(lib, variants=1)[:3]


def _convert_argv(inputs: list[Path], out: Path, *extra: str) -> list[str]:
    return ["convert", *map(str, inputs), "-o", str(out), "-j", "1", "-q", *extra]


def _hidden(folder: Path, name: str = "ds") -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(f".{name}."))


def _one_error_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), stderr
    assert "Traceback" not in stderr
    return lines[0]


@pytest.mark.parametrize("below", ["x", "sub/x"])
def test_output_below_a_file_is_one_line_error_and_json_document(
    animations, tmp_path, capsys, below
):
    afile = tmp_path / "afile"
    afile.write_text("not a folder")
    out = afile / below
    with pytest.raises(SystemExit) as exc:
        main(_convert_argv(animations[:1], out, "--json"))
    assert exc.value.code == 1
    captured = capsys.readouterr()
    line = _one_error_line(captured.err)
    assert f"{afile} is a file, not a folder" in line and "pick another output path" in line
    doc = json.loads(captured.out)  # the JSON error document, alone on stdout
    assert doc == {"error": line.removeprefix("error: "), "kind": "OutputError", "path": str(out)}
    assert afile.read_text() == "not a folder"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def _unprivileged_prefix(probe: Path) -> list[str]:
    """The argv prefix that runs a command without the right to write into a 0o500 folder, or
    skip with the reason."""
    if os.geteuid() != 0:
        return []
    if shutil.which("setpriv") is None:
        pytest.skip("running as root and setpriv is missing: cannot drop the capabilities")
    probe.mkdir()
    probe.chmod(0o500)
    try:
        run = subprocess.run(
            ["setpriv", _DROP_CAPS, "touch", str(probe / "x")], capture_output=True, check=False
        )
    finally:
        probe.chmod(0o700)
    if run.returncode == 0:
        pytest.skip("root still writes into a 0o500 folder with capabilities dropped")
    if b"Permission denied" not in run.stderr:
        pytest.skip(f"setpriv cannot drop capabilities here: {run.stderr.decode().strip()}")
    return ["setpriv", _DROP_CAPS]


@pytest.mark.parametrize("force", [False, True])
def test_folder_without_write_permission_keeps_the_old_dataset(animations, tmp_path, force):
    prefix = _unprivileged_prefix(tmp_path / "probe")
    folder = tmp_path / "locked"
    folder.mkdir()
    assert main(_convert_argv(animations[:1], folder / "ds")) is None
    before = sorted(p.name for p in folder.iterdir())
    folder.chmod(0o500)
    try:
        target = folder / ("ds" if force else "new")
        argv = _convert_argv(animations[1:], target, "--json", *(["--force"] if force else []))
        run = subprocess.run([*prefix, str(GESTUREDATA), *argv], capture_output=True, text=True)
    finally:
        folder.chmod(0o700)
    assert run.returncode == 1, run.stderr
    line = _one_error_line(run.stderr)
    assert f"permission denied in {folder}" in line, line
    assert json.loads(run.stdout)["kind"] == "OutputError"
    assert sorted(p.name for p in folder.iterdir()) == before  # nothing left behind
    assert read_dataset(folder / "ds").recording_names() == [animations[0].stem]


def _namespace_or_skip(tmp_path: Path) -> None:
    """Skip unless this process may mount in a private mount namespace."""
    if sys.platform != "linux" or shutil.which("unshare") is None:
        pytest.skip("needs Linux and unshare for a private mount namespace")
    probe = tmp_path / "probe"
    probe.mkdir()
    run = subprocess.run(
        ["unshare", "-m", "sh", "-c", f"mount -t tmpfs -o size=64k tmpfs '{probe}'"],
        capture_output=True,
        text=True,
        check=False,
    )
    probe.rmdir()
    if run.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs in a private namespace: {run.stderr.strip()}")


def _in_namespace(script: str, tmp_path: Path) -> dict[str, str]:
    """Run a shell script in a private mount namespace; returns the files it wrote to
    ``$R`` (results, outside any mount), by name."""
    results = tmp_path / "results"
    results.mkdir()
    env = {**os.environ, "R": str(results), "G": str(GESTUREDATA), "PY": sys.executable}
    run = subprocess.run(
        ["unshare", "-m", "sh", "-c", script], env=env, capture_output=True, text=True
    )
    assert run.returncode == 0, run.stderr
    return {p.name: p.read_text() for p in results.iterdir()}


_NAMES = (
    "import sys; from gesturedata.dataset.folder import read_dataset as r; "
    "print(r(sys.argv[1]).recording_names())"
)


def test_full_tmpfs_of_64_kb(animations, tmp_path):
    _namespace_or_skip(tmp_path)
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    inputs = " ".join(map(str, animations))
    got = _in_namespace(
        f"""
        mount -t tmpfs -o size=64k tmpfs '{mnt}' || exit 3
        "$G" convert {inputs} -o '{mnt}/ds' -j 1 --json >"$R/out" 2>"$R/err"; echo $? >"$R/rc"
        ls -A '{mnt}' >"$R/ls"
        """,
        tmp_path,
    )
    assert got["rc"].strip() == "1", got["err"]
    line = _one_error_line(got["err"])
    assert f"no space left on device ({mnt})" in line, line
    assert json.loads(got["out"])["kind"] == "OutputError"
    assert got["ls"] == ""  # no partial folder left


def test_full_tmpfs_of_5_mb_with_force_keeps_the_old_dataset(animations, tmp_path):
    _namespace_or_skip(tmp_path)
    mnt = tmp_path / "mnt"
    mnt.mkdir()
    old, new = animations[0], " ".join(map(str, animations))
    got = _in_namespace(
        f"""
        mount -t tmpfs -o size=5m tmpfs '{mnt}' || exit 3
        "$G" convert {old} -o '{mnt}/ds' -j 1 -q >/dev/null || exit 4
        avail=$(df -k '{mnt}' | tail -1 | awk '{{print $4}}')
        dd if=/dev/zero of='{mnt}/fill' bs=1k count=$((avail - 100)) 2>/dev/null
        "$G" convert {new} -o '{mnt}/ds' -j 1 --force -q >/dev/null 2>"$R/err"; echo $? >"$R/rc"
        ls -A '{mnt}' >"$R/ls"
        "$PY" -c "{_NAMES}" '{mnt}/ds' >"$R/names"
        """,
        tmp_path,
    )
    assert got["rc"].strip() == "1", got["err"]
    assert "no space left on device" in _one_error_line(got["err"])
    assert got["ls"].split() == ["ds", "fill"]
    assert got["names"].strip() == repr([old.stem])


def test_read_only_bind_mount_keeps_the_old_dataset(animations, tmp_path):
    _namespace_or_skip(tmp_path)
    folder = tmp_path / "ro"
    folder.mkdir()
    assert main(_convert_argv(animations[:1], folder / "ds")) is None
    got = _in_namespace(
        f"""
        mount --bind '{folder}' '{folder}' && mount -o remount,bind,ro '{folder}' || exit 3
        for out in ds new/ds; do
          "$G" convert {animations[1]} -o "{folder}/$out" -j 1 --force --json -q \\
            >>"$R/out" 2>>"$R/err"; echo $? >>"$R/rc"
        done
        """,
        tmp_path,
    )
    assert got["rc"].split() == ["1", "1"], got["err"]
    lines = got["err"].splitlines()
    assert len(lines) == 2 and all(f"{folder} is on a read-only file system" in x for x in lines)
    assert "Traceback" not in got["err"]
    assert sorted(p.name for p in folder.iterdir()) == ["ds"]
    assert read_dataset(folder / "ds").recording_names() == [animations[0].stem]


# --- a real ENOSPC without privileges: /dev/full -------------------------------------------


def _dev_full_or_skip() -> Path:
    full = Path("/dev/full")
    if not full.exists():
        pytest.skip("/dev/full is missing (not Linux?)")
    return full


def test_dev_full_errors_of_python_and_polars_read_as_no_space(tmp_path):
    full = _dev_full_or_skip()
    with pytest.raises(OSError) as py_err, full.open("w") as fh:
        fh.write("x")
    with pytest.raises(Exception) as pl_err:  # polars: ComputeError "... (os error 28)"
        pl.DataFrame({"a": [1.0]}).write_parquet(full)
    for err in (py_err.value, pl_err.value):
        got = output_error(err, tmp_path / "ds")
        assert isinstance(got, OutputError) and got.value == "ENOSPC"
        assert str(got) == (
            f"cannot write {tmp_path / 'ds'}: no space left on device ({tmp_path}); "
            "free some space there or write to another disk"
        )


def _recording() -> DatasetRecording:
    traj = make_trajectory([20])
    return DatasetRecording("rec", "anna", traj, make_keypoints(traj), {})


def test_no_space_while_streaming_keeps_the_old_dataset_and_leaves_nothing(tmp_path):
    full = _dev_full_or_skip()
    target = tmp_path / "ds"
    with streaming_dataset(target, unit_length=4, stride=4) as ds:
        ds.add(_recording())
        ds.finish({"rate_hz": 15.0})
    before = read_dataset(target).manifest
    with (
        pytest.raises(OutputError, match="no space left on device"),
        streaming_dataset(target, unit_length=4, stride=4, force=True) as ds,
    ):
        # the spilled units part of the first recording is written into /dev/full
        (ds.tmp / ".parts" / "units-0000000.parquet").symlink_to(full)
        ds.add(_recording())
    assert read_dataset(target).manifest == before
    assert _hidden(tmp_path) == []


def test_atomic_dir_leaves_other_errors_alone(tmp_path):
    # an OS error about some other file (an input, say) is not an output error
    with pytest.raises(FileNotFoundError), atomic_dir(tmp_path / "out"):
        (tmp_path / "missing-input").read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == []
