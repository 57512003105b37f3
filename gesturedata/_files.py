"""File helpers shared by the stages: content hashes and atomic writes."""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from gesturedata.errors import GestureDataError

__all__ = ["atomic_dir", "atomic_file", "sha256_path"]

_CHUNK = 1 << 20


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _publish_mode(path: Path, *, folder: bool) -> None:
    """Give a temporary file/folder (0600/0700 from mkstemp/mkdtemp) the usual umask-based mode."""
    os.chmod(path, (0o777 if folder else 0o666) & ~_umask())


def sha256_path(path: str | Path) -> str:
    """Hex sha256 of a file, or of a folder (digest of ``name\\0digest\\n`` lines of its files,
    recursively, in sorted relative-path order)."""
    p = Path(path)
    if p.is_dir():
        h = hashlib.sha256()
        for f in sorted(q for q in p.rglob("*") if q.is_file()):
            h.update(f"{f.relative_to(p).as_posix()}\0{_sha256_file(f)}\n".encode())
        return h.hexdigest()
    return _sha256_file(p)


def _sha256_file(p: Path) -> str:
    h = hashlib.sha256()
    with p.open("rb") as fh:
        while chunk := fh.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


@contextlib.contextmanager
def atomic_dir(target: str | Path, *, force: bool = False) -> Iterator[Path]:
    """Write a folder atomically: yield a temporary folder beside ``target``, rename it into place
    when the block ends without error, delete it otherwise.

    An existing ``target`` is refused unless ``force``; with ``force`` it is replaced only after the
    new folder is complete (the old one stays intact if anything fails or the process is killed).
    """
    target = Path(target)
    if target.exists() and not force:
        raise GestureDataError(f"{target} already exists; pass --force to replace it", path=target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.partial-", dir=target.parent))
    try:
        yield tmp
        _publish_mode(tmp, folder=True)
        if target.exists() and force:
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-", dir=target.parent))
            os.replace(target, old / target.name)
            os.replace(tmp, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            _rename_no_replace(tmp, target)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _rename_no_replace(tmp: Path, target: Path) -> None:
    """Rename ``tmp`` to ``target`` unless ``target`` exists — also one that appeared while
    ``tmp`` was being written (another writer finished first): that one is kept and this is a
    :class:`GestureDataError`."""
    appeared = GestureDataError(
        f"{target} appeared while this one was being written (another process wrote it); "
        "it is kept — pass --force to replace it, or pick another output folder",
        path=target,
    )
    if os.path.lexists(target):
        raise appeared
    try:
        # rename refuses to replace a non-empty folder (ENOTEMPTY/EEXIST), which closes the
        # race between the check above and this rename for any folder with files in it
        os.rename(tmp, target)
    except OSError as err:
        if err.errno in (errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR, errno.EISDIR):
            raise appeared from err
        raise


@contextlib.contextmanager
def atomic_file(target: str | Path) -> Iterator[Path]:
    """Write a file atomically: yield a temporary path beside ``target``, rename on success."""
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.partial-", dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        _publish_mode(tmp, folder=False)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
