"""Resource limits of the readers, and the checks that apply them before anything is allocated.

Every number read from a file that decides how much memory is used (a chunk's decompressed size,
an array length, a message count, a key-frame time) is checked against these limits, or against
the file's own size, first. The limits are far above what a real recording needs (a default
MCAP chunk is 1 MiB, an OpenPose message ~10 KB) and low enough that a hostile file stays well
under a 2 GB memory cap.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from gesturedata.errors import IngestError

__all__ = [
    "MAX_CHUNK_BYTES",
    "MAX_JSON_DEPTH",
    "MAX_KEYFRAME",
    "bounded_capacity",
    "check_regular",
    "path_bytes",
]

MAX_CHUNK_BYTES = 256 << 20
"""Largest decompressed MCAP chunk or ROS 1 bag chunk, bytes (256 MiB)."""

MAX_JSON_DEPTH = 1024
"""Deepest JSON nesting (orjson's own limit; a deeper document is an IngestError)."""

MAX_KEYFRAME = 20_000_000
"""Most samples (frames x curves) of a robot animation's grid (160 MB of float64); the frames
are also at most ``max(100000, 100 x file bytes)`` (see
:func:`gesturedata.animations._curves.trajectory_from_curves`)."""


def check_regular(path: Path, what: str = "recording") -> None:
    """Refuse FIFOs, devices and sockets before they are opened (opening a FIFO blocks).

    Raises
    ------
    IngestError
        ``path`` exists and is neither a regular file nor a folder.
    """
    try:
        mode = os.stat(path).st_mode
    except OSError as err:
        raise IngestError(f"cannot read {path}: {err.strerror or err}", path=path) from err
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return
    kind = (
        "a FIFO (named pipe)"
        if stat.S_ISFIFO(mode)
        else "a device"
        if stat.S_ISCHR(mode) or stat.S_ISBLK(mode)
        else "a socket"
        if stat.S_ISSOCK(mode)
        else "not a regular file"
    )
    raise IngestError(
        f"{path} is {kind}, not a file: gesturedata reads a {what} only from regular files; "
        "copy the data into a file first",
        path=path,
    )


def bounded_capacity(count: int, nbytes: int, min_bytes: int) -> int:
    """A buffer capacity from a count stated in a file, never more than ``nbytes // min_bytes``
    (what ``nbytes`` of the file can really hold at ``min_bytes`` per item) and never negative."""
    return max(0, min(int(count), nbytes // max(1, min_bytes)))


def path_bytes(path: Path) -> int:
    """Bytes of a file, or of the files directly inside a folder (a split bag)."""
    try:
        if path.is_dir():
            return sum(p.stat().st_size for p in path.iterdir() if p.is_file())
        return path.stat().st_size
    except OSError:
        return 0
