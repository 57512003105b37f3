"""File helpers shared by the stages: content hashes and atomic writes.

Atomic writes
-------------
:func:`atomic_dir` and :func:`atomic_file` write into a hidden sibling of the target,
``.NAME.partial-PID-XXXXXXXX`` (PID: the writing process), and rename it into place when it is
complete, so a reader never sees a half-written output.

Replacing an existing folder (``force``) is one atomic step where the system allows it: on Linux
``renameat2(RENAME_EXCHANGE)`` swaps the new folder and the old one, then removes the old one (now
at the hidden name). Elsewhere (no ``renameat2``, or a file system without the flag) it takes two
renames: the old target into ``.NAME.old-PID-XXXXXXXX/NAME``, then the new one into place. A process
killed between these two leaves no target; :func:`recover_target`, which every later write to the
target runs first, renames the old one back. So after a kill at any instant the target holds the
complete old or the complete new folder, and the next write removes what a dead writer left (its
partial folder, a swapped-out old one).

Output-side failures of the operating system (permission denied, no space left on device, a
read-only file system, a file where a folder should be) are raised as :class:`OutputError`, one
line naming the output and what to do, with nothing left behind and an old target untouched.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import functools
import hashlib
import io
import os
import re
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, BinaryIO

from gesturedata.errors import GestureDataError, OutputError

__all__ = [
    "atomic_dir",
    "atomic_file",
    "open_output",
    "output_error",
    "recover_target",
    "sha256_path",
]

_CHUNK = 1 << 20
_PID_FILE = (
    ".writer.pid"  # written by dataset writers of earlier versions (the pid was not in the name)
)

_AT_FDCWD = -100
_RENAME_NOREPLACE = 1
_RENAME_EXCHANGE = 2
_UNSUPPORTED = {errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP, errno.ENOTSUP}
_TAKEN = {errno.EEXIST, errno.ENOTEMPTY, errno.ENOTDIR, errno.EISDIR}
_SWAP_TRIES = 3

# errors that only a write can cause: translated wherever in an atomic write they come from
_WRITE_ONLY = {errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG}
_OS_ERROR_TEXT = re.compile(r"\(os error (\d+)\)(?::\s*(.+))?")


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


# --- output-side errors ---------------------------------------------------------------------


def _errno_and_path(err: BaseException) -> tuple[int | None, str | None]:
    """The OS error number and path of ``err``: an :class:`OSError`'s own, or those a library
    (polars) wrote into its message as ``... (os error 28)`` / ``(os error 30): /the/path``."""
    if isinstance(err, GestureDataError):
        return None, None
    code = err.errno if isinstance(err, OSError) and isinstance(err.errno, int) else None
    where = getattr(err, "filename", None) if isinstance(err, OSError) else None
    if code is None:
        m = _OS_ERROR_TEXT.search(str(err))
        if m is None:
            return None, None
        code, where = int(m.group(1)), where or m.group(2)
    return code, None if where is None else os.fsdecode(where)


def _existing_folder(path: Path) -> Path:
    """``path`` or its nearest ancestor that exists."""
    while not os.path.lexists(path) and path.parent != path:
        path = path.parent
    return path


def _file_in_the_way(target: Path) -> Path | None:
    """The nearest ancestor of ``target`` that exists and is not a folder, if any."""
    for p in target.parents:
        if os.path.lexists(p):
            return None if p.is_dir() else p
    return None


def output_error(err: BaseException, target: str | Path) -> OutputError:
    """``err`` (an OS error met while writing ``target``) as an :class:`OutputError` whose message
    says, in words, what happened where and what to do.

    Parameters
    ----------
    err
        An :class:`OSError`, or a library error whose message carries ``(os error N)``.
    target
        The output being written (file or folder).
    """
    target = Path(target)
    code, where = _errno_and_path(err)
    near = _existing_folder(Path(where).parent if where else target.parent)
    name = errno.errorcode.get(code, str(code)) if code is not None else None
    head = f"cannot write {target}"
    if code in (errno.ENOTDIR, errno.EEXIST) and (blocker := _file_in_the_way(target)) is not None:
        message = f"{head}: {blocker} is a file, not a folder; pick another output path"
    elif code in (errno.EACCES, errno.EPERM):
        message = (
            f"{head}: permission denied in {near}; pick an output folder you can write to, "
            f"or change the permissions of {near}"
        )
    elif code in (errno.ENOSPC, errno.EDQUOT):
        what = "no space left on device" if code == errno.ENOSPC else "disk quota exceeded"
        message = f"{head}: {what} ({near}); free some space there or write to another disk"
    elif code == errno.EROFS:
        message = f"{head}: {near} is on a read-only file system; write to a writable folder"
    elif code == errno.EFBIG:
        message = f"{head}: a file is too large for the file system of {near}; write elsewhere"
    else:
        what = os.strerror(code).lower() if code is not None else str(err)
        message = f"{head}: {what} ({where or near}); check the output path"
    return OutputError(message, path=target, value=name)


def _ours(where: str | None, target: Path) -> bool:
    """Whether ``where`` lies in ``target`` or one of its hidden siblings (``.NAME.*``)."""
    if where is None:
        return False
    try:
        first = Path(os.path.abspath(where)).relative_to(os.path.abspath(target.parent)).parts
    except ValueError:
        return False
    return bool(first) and (first[0] == target.name or first[0].startswith(f".{target.name}."))


def _translated(err: BaseException, target: Path) -> OutputError | None:
    """``err`` from inside an atomic write as an :class:`OutputError`, or None when it is not an
    output-side OS error (it is then re-raised as it is)."""
    if not isinstance(err, Exception):
        return None
    code, where = _errno_and_path(err)
    if code is None or (code not in _WRITE_ONLY and not _ours(where, target)):
        return None
    return output_error(err, target)


class _KeptErrors(io.RawIOBase):
    """A file open for writing that keeps the first :class:`OSError` its writes met."""

    def __init__(self, raw: io.FileIO) -> None:
        super().__init__()
        self.raw = raw
        self.error: OSError | None = None

    def writable(self) -> bool:
        return True

    def write(self, b: Any, /) -> int | None:
        try:
            return self.raw.write(b)
        except OSError as err:
            self.error = self.error or err
            raise

    def close(self) -> None:
        self.raw.close()
        super().close()


@contextlib.contextmanager
def open_output(path: str | Path) -> Iterator[BinaryIO]:
    """Open ``path`` to write bytes into; when the block fails after a write met an
    :class:`OSError`, that error is raised (from the block's) in its place.

    A library writing into the file can report a full disk in words of its own (polars' parquet
    writer says "Invalid thrift: transport error" when the footer is the first write to fail);
    this keeps the operating system's answer, which :func:`atomic_dir` turns into an
    :class:`OutputError`.
    """
    kept = _KeptErrors(io.FileIO(path, "wb"))
    fh = io.BufferedWriter(kept)
    try:
        yield fh
        fh.close()
    except BaseException as err:
        with contextlib.suppress(OSError):
            fh.close()
        kept.close()
        if kept.error is not None and kept.error is not err:
            raise kept.error from err
        raise


# --- renames --------------------------------------------------------------------------------


@functools.cache
def _libc_renameat2() -> Callable[..., int] | None:
    """libc's ``renameat2`` (Linux, glibc >= 2.28), or None."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        fn: Any = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    return fn  # type: ignore[no-any-return]


def _renameat2(src: Path, dst: Path, flags: int) -> bool:
    """``renameat2(src, dst, flags)``: True when done, False when this system or file system
    lacks it; any other failure is an :class:`OSError`."""
    fn = _libc_renameat2()
    if fn is None:
        return False
    if fn(_AT_FDCWD, os.fsencode(src), _AT_FDCWD, os.fsencode(dst), flags) == 0:
        return True
    code = ctypes.get_errno()
    if code in _UNSUPPORTED:
        return False
    raise OSError(code, os.strerror(code), str(src), None, str(dst))


def _exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` in one atomic step; False where the system cannot."""
    return _renameat2(a, b, _RENAME_EXCHANGE)


def _rename_noreplace(src: Path, dst: Path) -> None:
    """Rename ``src`` to ``dst``; :class:`FileExistsError` when ``dst`` exists (atomically with
    ``renameat2(RENAME_NOREPLACE)``, else checked first; rename still refuses a non-empty
    folder)."""
    if _renameat2(src, dst, _RENAME_NOREPLACE):
        return
    if os.path.lexists(dst):
        raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(dst))
    os.rename(src, dst)


def _remove(path: Path) -> None:
    """Remove a file or folder, as far as possible (leftovers are removed by a later write)."""
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            path.unlink()


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _owner(leftover: Path, pid: str | None) -> int | None:
    """The process that made a hidden sibling: the pid in its name, else in its pid file."""
    if pid:
        return int(pid)
    try:
        return int((leftover / _PID_FILE).read_text())
    except (OSError, ValueError):
        return None


def recover_target(target: str | Path) -> None:
    """Undo what a killed writer left beside ``target``; every atomic write runs this first.

    When ``target`` is missing and a hidden ``.NAME.old-*`` sibling holds the folder a replacing
    writer moved away (killed before the new one took its place), it is renamed back to
    ``target``. Then the hidden siblings of writers no longer running are removed: partial
    folders or files (``.NAME.partial-*``) and old folders (``.NAME.old-*``). Those of another
    live writer are kept; this process's own count as dead (a pid in a fresh container is often
    the one of the killed writer before it).

    Raises
    ------
    OutputError
        When the old folder cannot be renamed back.
    """
    target = Path(target)
    pattern = re.compile(rf"\.{re.escape(target.name)}\.(partial|old)-(?:(\d+)-)?[a-z0-9_]+")
    try:
        names = os.listdir(target.parent)
    except OSError:
        return  # no such folder, not a folder or unreadable: nothing to recover
    dead: list[tuple[str, Path]] = []
    for name in names:
        m = pattern.fullmatch(name)
        if m is None:
            continue
        leftover = target.parent / name
        pid = _owner(leftover, m.group(2))
        if pid is None or pid == os.getpid() or not _alive(pid):
            dead.append((m.group(1), leftover))
    olds = [
        p / target.name for kind, p in dead if kind == "old" and os.path.lexists(p / target.name)
    ]
    if olds and not os.path.lexists(target):
        newest = max(olds, key=lambda p: p.lstat().st_ctime_ns)
        try:
            _rename_noreplace(newest, target)
        except OSError as err:
            raise output_error(err, target) from err
    for _, leftover in dead:
        _remove(leftover)


def _make_temp(target: Path, *, folder: bool) -> Path:
    """A new hidden sibling of ``target`` to write into (its parents made first)."""
    prefix = f".{target.name}.partial-{os.getpid()}-"
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        if folder:
            return Path(tempfile.mkdtemp(prefix=prefix, dir=target.parent))
        fd, name = tempfile.mkstemp(prefix=prefix, dir=target.parent)
        os.close(fd)
        return Path(name)
    except OSError as err:
        raise output_error(err, target) from err


def _replace(tmp: Path, target: Path) -> None:
    """Put the complete ``tmp`` at ``target``, replacing what is there (see the module
    docstring: one atomic exchange, or two renames that :func:`recover_target` can undo)."""
    for _ in range(_SWAP_TRIES):
        if not os.path.lexists(target):
            try:
                _rename_noreplace(tmp, target)
                return
            except OSError as err:
                if err.errno not in _TAKEN:
                    raise
                continue  # one appeared meanwhile: replace it
        try:
            exchanged = _exchange(tmp, target)
        except FileNotFoundError:
            continue  # it vanished meanwhile: rename into the free place
        if exchanged:
            _remove(tmp)  # the old one
            return
        _replace_in_two_renames(tmp, target)
        return
    raise OutputError(
        f"cannot write {target}: other processes keep replacing it; try again",
        path=target,
    )


def _replace_in_two_renames(tmp: Path, target: Path) -> None:
    old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old-{os.getpid()}-", dir=target.parent))
    os.replace(target, old / target.name)
    # killed here: no target; the next write's recover_target renames the old one back
    try:
        os.replace(tmp, target)
    except OSError:
        with contextlib.suppress(OSError):
            _rename_noreplace(old / target.name, target)
        raise
    _remove(old)


@contextlib.contextmanager
def atomic_dir(target: str | Path, *, force: bool = False) -> Iterator[Path]:
    """Write a folder atomically: yield a temporary folder beside ``target``, rename it into place
    when the block ends without error, delete it otherwise.

    An existing ``target`` is refused unless ``force``; with ``force`` it is replaced only after
    the new folder is complete, in one atomic exchange where the system has one (Linux
    ``renameat2``), so a process killed at any instant leaves the complete old or the complete new
    folder at ``target``. Before anything, :func:`recover_target` restores an old folder a killed
    writer moved away and removes dead writers' leftovers.

    Raises
    ------
    GestureDataError
        When ``target`` exists without ``force``, or appeared while this one was written.
    OutputError
        When the operating system refuses the write (permission denied, no space left, read-only
        file system, a file where a folder should be); nothing is left behind, the old target is
        kept.
    """
    target = Path(target)
    recover_target(target)
    if target.exists() and not force:
        raise GestureDataError(f"{target} already exists; pass --force to replace it", path=target)
    tmp = _make_temp(target, folder=True)
    try:
        yield tmp
        _publish_mode(tmp, folder=True)
        if force:
            _replace(tmp, target)
        else:
            _rename_no_replace(tmp, target)
    except BaseException as err:
        _remove(tmp)
        translated = _translated(err, target)
        if translated is not None:
            raise translated from err
        raise


def _rename_no_replace(tmp: Path, target: Path) -> None:
    """Rename ``tmp`` to ``target`` unless ``target`` exists — also one that appeared while
    ``tmp`` was being written (another writer finished first): that one is kept and this is a
    :class:`GestureDataError`."""
    try:
        _rename_noreplace(tmp, target)
    except OSError as err:
        if err.errno in _TAKEN:
            raise GestureDataError(
                f"{target} appeared while this one was being written (another process wrote it); "
                "it is kept — pass --force to replace it, or pick another output folder",
                path=target,
            ) from err
        raise


@contextlib.contextmanager
def atomic_file(target: str | Path) -> Iterator[Path]:
    """Write a file atomically: yield a temporary path beside ``target``, rename on success.

    Raises
    ------
    OutputError
        When the operating system refuses the write (see :func:`atomic_dir`); the temporary file
        is removed and an existing ``target`` kept.
    """
    target = Path(target)
    tmp = _make_temp(target, folder=False)
    try:
        yield tmp
        _publish_mode(tmp, folder=False)
        os.replace(tmp, target)
    except BaseException as err:
        tmp.unlink(missing_ok=True)
        translated = _translated(err, target)
        if translated is not None:
            raise translated from err
        raise
