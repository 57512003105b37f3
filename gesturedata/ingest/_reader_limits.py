"""Resource limits of the readers, and the checks that apply them before anything is allocated.

Every number read from a file that decides how much memory is used (a chunk's decompressed size,
an array length, a message count, a key-frame time) is checked against these limits, or against
the file's own size, first. The limits are far above what a real recording needs (a default
MCAP chunk is 1 MiB, an OpenPose message ~10 KB) and low enough that a hostile file stays well
under a 2 GB memory cap.

Counts that decide how much *work* a small file causes (people in one message, records in one
chunk, connections in one bag) are limited too, so that the cost of a read stays bounded by the
input's size: a 7.5 KB file of one message of 200,000 people, or of chunks that decompress to 30
million empty records, is refused in milliseconds instead of running for minutes. Each error
names the limit and its value.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from gesturedata.errors import IngestError

__all__ = [
    "MAX_BAG_CONNECTIONS",
    "MAX_CHUNK_BYTES",
    "MAX_CHUNK_OTHER_RECORDS",
    "MAX_CHUNK_RECORDS",
    "MAX_JSON_DEPTH",
    "MAX_JSON_MESSAGE_BYTES",
    "MAX_KEYFRAME",
    "MAX_PEOPLE_PER_MESSAGE",
    "MAX_POINTS_PER_PERSON",
    "bounded_capacity",
    "check_reachable",
    "check_regular",
    "os_error_text",
    "path_bytes",
]

MAX_CHUNK_BYTES = 256 << 20
"""Largest decompressed MCAP chunk or ROS 1 bag chunk, bytes (256 MiB)."""

MAX_JSON_DEPTH = 1024
"""Deepest JSON nesting (orjson's own limit; a deeper document is an IngestError)."""

MAX_PEOPLE_PER_MESSAGE = 1024
"""Most people in one JSON keypoint message. A detector sees a few people in a gesture recording
and about a hundred in a dense crowd (OpenPose keeps every one); a message claiming more is refused
before it is parsed (its ``{`` count bounds the people) and again after."""

MAX_POINTS_PER_PERSON = 1024
"""Most points of one person in a JSON keypoint message; the largest layout has 75
(``MEDIAPIPE_33+HANDS``). Before a message is parsed, its ``[`` and ``null`` count bounds its
points: more than :data:`MAX_PEOPLE_PER_MESSAGE` people of this many points is refused."""

MAX_JSON_MESSAGE_BYTES = 16 << 20
"""Largest JSON keypoint message, bytes (16 MiB). A person of 75 3D points with 17-digit numbers
takes about 6 KB, so 1,024 of them about 6 MiB; parsing 16 MiB of hostile JSON stays under about
250 MB of Python objects."""

MAX_CHUNK_RECORDS = 1 << 20
"""Most records in one MCAP chunk (1,048,576). A message record is at least 31 bytes: a default
1 MiB chunk holds at most about 34,000, a 64 MiB chunk of 150-byte ``/tf`` messages 450,000, and
1 Mi records need 32 MiB of nothing but empty messages. Walking that many costs 0.3-1 s."""

MAX_CHUNK_OTHER_RECORDS = 1024
"""Most records in one MCAP chunk that are not Schema, Channel or Message records (the only kinds
the MCAP specification puts in a chunk; writers write no others, readers skip them). A chunk of
zero bytes is 30 million such records of 9 bytes each; a large compressed chunk is refused from
its first 64 KiB, before the whole of it is decompressed."""

MAX_BAG_CONNECTIONS = 10_000
"""Most connections (topic x publisher pairs) in one ROS 1 bag, checked in the bag header before
the index is read. ``rosbag record -a`` on a large robot gives hundreds to a few thousand;
rosbags parses each one's message definition (0.1-0.3 ms apiece, so the limit costs 1-3 s)."""

MAX_KEYFRAME = 20_000_000
"""Most samples (frames x curves) of a robot animation's grid (160 MB of float64); the frames
are also at most ``max(100000, 100 x file bytes)`` (see
:func:`gesturedata.ingest.animations._curves.trajectory_from_curves`)."""


def os_error_text(path: Path, err: OSError) -> str:
    """What an operating-system error on ``path`` means, in words, with what to do."""
    if err.errno == errno.ELOOP:
        return (
            f"{path} is a symlink loop (symbolic links that lead back to themselves: "
            f"{err.strerror}); point the link at the recording"
        )
    if err.errno in (errno.EACCES, errno.EPERM):
        return (
            f"{path}: permission denied: this user may not read it; grant read permission "
            "(chmod/chown) or read it as a user who may"
        )
    return f"cannot read {path}: {err.strerror or err}"


def check_reachable(path: Path) -> None:
    """Refuse a path that exists but cannot be reached: a symlink loop, a folder on the way
    without permission. A missing path passes (the caller says it does not exist).

    Raises
    ------
    IngestError
        ``os.stat`` fails for another reason than a missing file.
    """
    try:
        os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        return
    except OSError as err:
        raise IngestError(os_error_text(path, err), path=path) from err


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
        raise IngestError(os_error_text(path, err), path=path) from err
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
