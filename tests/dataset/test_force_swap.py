"""`convert --force` replaces a dataset in a way that survives a kill at any instant.

The kill is injected by a launcher written here (the hook lives in the test, not in the package):
it wraps the swap step of :mod:`gesturedata.util.files` in the child process, then runs the CLI, and
the wrapper ends the process with ``os._exit`` before or after a step. With the one atomic
exchange (``renameat2(RENAME_EXCHANGE)``) the target holds the complete old or the complete new
dataset after every kill; on a system without it (``renameat2`` hidden from the child) the two
renames can leave no target, and the next write puts the old one back. Either way the next
convert removes every leftover.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from gesturedata.dataset.conversion import convert
from gesturedata.dataset.folder import read_dataset
from gesturedata.errors import DatasetError
from gesturedata.ingest.animations.library import write_reference_library
from gesturedata.util import files as _files
from gesturedata.util.files import recover_target

# several seconds each (child processes, real conversions): in the fuller target, which CI runs
pytestmark = pytest.mark.slow

KILLED = 137

_LAUNCHER = """\
import os
import sys

from gesturedata.util import files as _files

mode, when = sys.argv[1], sys.argv[2]
if mode == "exchange":  # kill just before or just after the one atomic exchange
    real_exchange = _files._exchange

    def exchange(a, b):
        if when == "before":
            os._exit(137)
        done = real_exchange(a, b)
        assert done, "renameat2(RENAME_EXCHANGE) is not supported here"
        os._exit(137)

    _files._exchange = exchange
else:  # a system without renameat2: two renames; kill after the first or the second
    _files._libc_renameat2 = lambda: None
    real_replace = os.replace
    calls = []

    def replace(src, dst):
        real_replace(src, dst)
        calls.append(dst)
        if len(calls) == int(when):
            os._exit(137)

    os.replace = replace

from gesturedata.cli import main  # noqa: E402

sys.exit(main(sys.argv[3:]))
"""


@pytest.fixture(scope="module")
def animations(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    lib = tmp_path_factory.mktemp("lib") / "anims"
    return write_reference_library(lib, variants=1)[:3]


@pytest.fixture(scope="module")
def launcher(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("launcher") / "kill_at_swap.py"
    path.write_text(_LAUNCHER, encoding="utf-8")
    return path


def _exchange_or_skip(tmp_path: Path) -> None:
    a, b = tmp_path / "swap-a", tmp_path / "swap-b"
    a.mkdir()
    b.mkdir()
    (a / "a").touch()
    if not _files._exchange(a, b):
        pytest.skip("renameat2(RENAME_EXCHANGE) is not available on this system or file system")
    assert (b / "a").exists()
    (b / "a").unlink()
    a.rmdir()
    b.rmdir()


def _hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".ds."))


def _kill_during_force(launcher: Path, mode: str, when: str, new: list[Path], out: Path) -> None:
    argv = ["convert", *map(str, new), "-o", str(out), "--force", "-j", "1", "-q"]
    run = subprocess.run(
        [sys.executable, str(launcher), mode, when, *argv], capture_output=True, text=True
    )
    assert run.returncode == KILLED, run.stderr


@pytest.mark.parametrize("when", ["before", "after"])
def test_killed_at_the_exchange_the_target_holds_old_or_new(animations, tmp_path, launcher, when):
    _exchange_or_skip(tmp_path)
    out = tmp_path / "ds"
    old, new = animations[:1], animations[1:]
    convert(old, out, jobs=1)
    _kill_during_force(launcher, "exchange", when, new, out)
    expected = old if when == "before" else new
    assert read_dataset(out).recording_names() == [p.stem for p in expected]
    assert len(_hidden(tmp_path)) == 1  # the partial new one, or the swapped-out old one
    # the next write removes the leftover; here, without --force, it refuses and still cleans
    with pytest.raises(DatasetError, match="already exists"):
        convert(old, out, jobs=1)
    assert _hidden(tmp_path) == []
    assert read_dataset(out).recording_names() == [p.stem for p in expected]


def test_killed_between_the_two_renames_the_next_write_restores_the_old(
    animations, tmp_path, launcher
):
    out = tmp_path / "ds"
    old, new = animations[:1], animations[1:]
    convert(old, out, jobs=1)
    _kill_during_force(launcher, "renames", "1", new, out)
    assert not out.exists()  # the one instant the fallback has no target ...
    moved, partial = _hidden(tmp_path)  # the old one moved away, and the complete new one
    assert moved.startswith(".ds.old-") and partial.startswith(".ds.partial-")
    assert read_dataset(tmp_path / moved / "ds").recording_names() == [old[0].stem]
    # ... and the next write to it (this one without --force) puts the complete old one back
    with pytest.raises(DatasetError, match="already exists"):
        convert(new, out, jobs=1)
    assert read_dataset(out).recording_names() == [old[0].stem]
    assert _hidden(tmp_path) == []
    convert(new, out, jobs=1, force=True)
    assert read_dataset(out).recording_names() == [p.stem for p in new]
    assert _hidden(tmp_path) == []


def test_killed_after_the_second_rename_the_new_one_is_in_place(animations, tmp_path, launcher):
    out = tmp_path / "ds"
    old, new = animations[:1], animations[1:]
    convert(old, out, jobs=1)
    _kill_during_force(launcher, "renames", "2", new, out)
    assert read_dataset(out).recording_names() == [p.stem for p in new]
    (moved,) = _hidden(tmp_path)  # the old one, moved away and not yet removed
    assert moved.startswith(".ds.old-")
    recover_target(out)  # what the next write runs first
    assert _hidden(tmp_path) == []
    assert read_dataset(out).recording_names() == [p.stem for p in new]


def test_force_swaps_in_one_exchange_here(animations, tmp_path, monkeypatch):
    _exchange_or_skip(tmp_path)
    out = tmp_path / "ds"
    convert(animations[:1], out, jobs=1)
    swaps: list[tuple[Path, Path]] = []
    real = _files._exchange

    def exchange(a: Path, b: Path) -> bool:
        swaps.append((a, b))
        return real(a, b)

    monkeypatch.setattr(_files, "_exchange", exchange)
    convert(animations[1:], out, jobs=1, force=True)
    assert [b for _, b in swaps] == [out]
    assert read_dataset(out).recording_names() == [p.stem for p in animations[1:]]
    assert _hidden(tmp_path) == []


def test_a_live_writers_leftovers_are_kept(tmp_path):
    out = tmp_path / "ds"
    writer = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        live_old = tmp_path / f".ds.old-{writer.pid}-abc_12"
        (live_old / "ds").mkdir(parents=True)
        live_partial = tmp_path / f".ds.partial-{writer.pid}-xyz_34"
        live_partial.mkdir()
        dead_partial = tmp_path / ".ds.partial-k2j4_x9"  # an earlier version's, no pid file
        dead_partial.mkdir()
        other = tmp_path / ".dsx.partial-1-abc"  # another target's
        other.mkdir()
        recover_target(out)
        # a live writer between its two renames: neither restored nor removed
        assert not out.exists()
        assert _hidden(tmp_path) == sorted([live_old.name, live_partial.name])
        assert other.is_dir()
    finally:
        writer.kill()
        writer.wait()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and _files._alive(writer.pid):
        time.sleep(0.05)
    recover_target(out)  # now dead: its old folder is put back, its partial removed
    assert out.is_dir() and _hidden(tmp_path) == []
