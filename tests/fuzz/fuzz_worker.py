"""Worker process of the reader fuzzer: reads the inputs it is sent, under a memory cap.

Run as ``python fuzz_worker.py MEM_BYTES TIMEOUT_S``; reads length-prefixed pickled
``(kind, path)`` requests on stdin and answers ``(outcome, detail)`` on stdout, where outcome is
``ok``, ``error`` (a ``GestureDataError``), ``other`` (anything else: a bug) or ``timeout``.
The address space is capped with ``resource.setrlimit(RLIMIT_AS)`` before the first input.
"""

from __future__ import annotations

import os
import pickle
import resource
import signal
import struct
import sys
import traceback
import warnings
from pathlib import Path
from typing import Any


class _Timeout(BaseException):
    """Raised by the interval timer: the input took too long (not an Exception on purpose)."""


def _alarm(*_: object) -> None:
    raise _Timeout


def run(kind: str, path: Path) -> None:
    """Read ``path`` the way the CLI's inspect and convert do for its format."""
    from gesturedata.animations import read_animation
    from gesturedata.ingest import inspect, read

    if kind in ("qianim", "xar"):
        read_animation(path)
    elif kind == "py":
        read_animation(path, rate_hz=25.0)
    elif kind == "openpose":
        inspect(path)
        read(path, fps=30.0)
    elif kind == "mediapipe":
        inspect(path)
        read(path)
    elif kind == "mcap":
        inspect(path)
        read(path, topic="/gesturedata/keypoints")
        read(path, topic="/openpose/humans")
    else:
        inspect(path)
        read(path)


def _recv() -> Any:
    head = sys.stdin.buffer.read(4)
    if len(head) < 4:
        return None
    (n,) = struct.unpack("<I", head)
    return pickle.loads(sys.stdin.buffer.read(n))


def _send(obj: object) -> None:
    data = pickle.dumps(obj)
    sys.stdout.buffer.write(struct.pack("<I", len(data)) + data)
    sys.stdout.buffer.flush()


def main() -> None:
    mem, timeout = int(sys.argv[1]), float(sys.argv[2])
    import gesturedata.animations
    import gesturedata.ingest  # noqa: F401
    from gesturedata.errors import GestureDataError

    resource.setrlimit(resource.RLIMIT_AS, (mem, mem))
    signal.signal(signal.SIGALRM, _alarm)
    warnings.simplefilter("ignore")
    _send(("ready", str(os.getpid())))
    while (req := _recv()) is not None:
        kind, path = req
        try:
            signal.setitimer(signal.ITIMER_REAL, timeout)
            try:
                run(kind, Path(path))
            finally:
                signal.setitimer(signal.ITIMER_REAL, 0)
            out: tuple[str, str] = ("ok", "")
        except _Timeout:
            out = ("timeout", f"over {timeout} s")
        except GestureDataError as err:
            out = ("error", str(err)[:200])
        except BaseException as err:
            tb = traceback.format_exception(type(err), err, err.__traceback__)
            out = ("other", f"{type(err).__name__}: {err}"[:300] + "\n" + "".join(tb[-6:]))
        _send(out)


if __name__ == "__main__":
    main()
