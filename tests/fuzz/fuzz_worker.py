"""Worker process of the reader fuzzer: reads the inputs it is sent, each under a CPU bound, a
wall-clock bound and a memory bound enforced here.

Run as ``python fuzz_worker.py MEM_BYTES CPU_S WALL_S LOG``; reads length-prefixed pickled
``(number, kind, path)`` requests on stdin and answers ``(number, outcome, detail, cpu_s,
peak_mb)`` (the request's number, so that the parent never takes an answer for another), where
outcome is ``ok``, ``error`` (a ``GestureDataError``; for ``questionnaire`` the CLI's exit 1),
``other`` (anything else: a bug), ``cpu`` (more than ``CPU_S`` seconds of CPU), ``timeout``
(more than ``WALL_S`` seconds) or ``memory`` (the resident set grew by more than
``MEM_BYTES / 2`` while reading it).

Bounds: before each input the address space is capped at ``MEM_BYTES`` above what the worker
holds then (``RLIMIT_AS``'s soft limit; the imports reserve about 1.4 GiB, mostly never touched,
and the allocators of polars and pyarrow keep what earlier inputs reserved; past the cap an
allocation fails, a MemoryError is ``other``, a native library's abort a ``crash``);
the peak resident set is reset before each input (``/proc/self/clear_refs``) and read after it
(``VmHWM``), less the resident set before it; ``ITIMER_PROF`` interrupts Python
code after ``CPU_S`` seconds of the process's CPU (all threads), and ``RLIMIT_CPU``, set to the
CPU used so far plus ``CPU_S + 5`` s before each input, kills the worker with SIGXCPU when
native code does not return (the parent reports it as ``cpu``); ``ITIMER_REAL`` interrupts after
``WALL_S`` seconds (a read that blocks). The protocol has its own copy of stdout: the readers'
and the CLI's output go to ``LOG`` (emptied before each input; the parent shows its end when the
worker dies, with faulthandler's traceback).
"""

from __future__ import annotations

import contextlib
import faulthandler
import io
import os
import pickle
import resource
import signal
import struct
import sys
import traceback
import warnings
from pathlib import Path
from typing import Any, BinaryIO

KP_TOPIC = "/gesturedata/keypoints"
OP_TOPIC = "/openpose/humans"


class _Timeout(BaseException):
    """The input took longer than the wall-clock bound (not an Exception on purpose)."""


class _CpuLimit(BaseException):
    """The input used more CPU than its bound (not an Exception on purpose)."""


def _alarm(*_: object) -> None:
    raise _Timeout


def _prof(*_: object) -> None:
    raise _CpuLimit


def _stats(path: Path) -> str:
    """``gesturedata stats`` on a questionnaire, as a user runs it: the table, then ``--json``
    with the other correction and zero method; exit 1 (an error the CLI printed) -> error."""
    from gesturedata.cli import main

    for args in ([], ["--json", "--correction", "holm", "--zero-method", "pratt"]):
        try:
            main(["stats", str(path), *args])
        except SystemExit as err:
            if err.code not in (0, None):
                return "error" if err.code == 1 else f"exit {err.code}"
    return "ok"


def run(kind: str, path: Path) -> str:
    """Read ``path`` the way the CLI's inspect and convert do for its kind; ``"ok"``, or what
    the CLI exit means for ``questionnaire``."""
    from gesturedata.ingest import inspect, read
    from gesturedata.ingest.animations import read_animation

    if kind in ("qianim", "xar"):
        read_animation(path)
    elif kind == "py":
        read_animation(path, rate_hz=25.0)
    elif kind == "openpose":
        inspect(path)
        read(path, fps=30.0)
    elif kind == "mcap":
        inspect(path)
        read(path, topic=KP_TOPIC)
        read(path, topic=OP_TOPIC)
    elif kind == "mcap_salvage":
        read(path, topic=KP_TOPIC, salvage=True)
        read(path, topic=OP_TOPIC, salvage=True)
    elif kind == "ros1_salvage":
        read(path, salvage=True)
    elif kind == "questionnaire":
        return _stats(path)
    else:  # ros1, rosbag2_*, mediapipe, bvh
        inspect(path)
        read(path)
    return "ok"


def _recv() -> Any:
    head = sys.stdin.buffer.read(4)
    if len(head) < 4:
        return None
    (n,) = struct.unpack("<I", head)
    return pickle.loads(sys.stdin.buffer.read(n))


def _send(out: BinaryIO, obj: object) -> None:
    data = pickle.dumps(obj)
    out.write(struct.pack("<I", len(data)) + data)
    out.flush()


def _cpu() -> float:
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def _reset_peak() -> None:
    with contextlib.suppress(OSError), open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")


def _status_mb(field: str) -> float:
    """A ``/proc/self/status`` size (``VmHWM``, ``VmRSS``, ``VmSize``) in MB; 0 elsewhere."""
    try:
        text = Path("/proc/self/status").read_text()
    except OSError:
        return 0.0
    line = next((ln for ln in text.splitlines() if ln.startswith(field + ":")), "x 0 kB")
    return int(line.split()[1]) / 1024


def main() -> None:
    mem, cpu_s, wall_s, log = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
    proto = os.fdopen(os.dup(1), "wb")
    fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    sys.stdout = io.TextIOWrapper(os.fdopen(1, "wb", buffering=0), write_through=True)
    sys.stderr = io.TextIOWrapper(os.fdopen(2, "wb", buffering=0), write_through=True)
    faulthandler.enable(sys.stderr)
    import gesturedata.cli
    import gesturedata.ingest
    import gesturedata.ingest.animations
    import gesturedata.metrics.stats  # noqa: F401
    from gesturedata.errors import GestureDataError

    _, as_hard = resource.getrlimit(resource.RLIMIT_AS)
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    _, cpu_hard = resource.getrlimit(resource.RLIMIT_CPU)
    signal.signal(signal.SIGALRM, _alarm)
    signal.signal(signal.SIGPROF, _prof)
    warnings.simplefilter("ignore")
    _send(proto, (-1, "ready", str(os.getpid()), 0.0, 0.0))
    while (req := _recv()) is not None:
        number, kind, path = req
        os.ftruncate(1, 0)
        os.lseek(1, 0, os.SEEK_SET)
        _reset_peak()
        rss0, cpu0 = _status_mb("VmRSS"), _cpu()
        cap = int(_status_mb("VmSize") * (1 << 20)) + mem
        if as_hard != resource.RLIM_INFINITY:
            cap = min(cap, as_hard)
        resource.setrlimit(resource.RLIMIT_AS, (cap, as_hard))
        soft = int(cpu0 + cpu_s + 5) + 1
        if cpu_hard != resource.RLIM_INFINITY:
            soft = min(soft, cpu_hard)
        try:
            resource.setrlimit(resource.RLIMIT_CPU, (soft, cpu_hard))
            signal.setitimer(signal.ITIMER_REAL, wall_s)
            signal.setitimer(signal.ITIMER_PROF, cpu_s)
            try:
                said = run(kind, Path(path))
            finally:
                signal.setitimer(signal.ITIMER_PROF, 0)
                signal.setitimer(signal.ITIMER_REAL, 0)
            out = (said, "") if said in ("ok", "error") else ("other", f"the CLI: {said}")
        except _Timeout:
            out = ("timeout", f"over {wall_s} s of wall-clock time")
        except _CpuLimit:
            out = ("cpu", f"over {cpu_s} s of CPU")
        except GestureDataError as err:
            out = ("error", str(err)[:200])
        except BaseException as err:
            tb = traceback.format_exception(type(err), err, err.__traceback__)
            out = ("other", f"{type(err).__name__}: {err}"[:300] + "\n" + "".join(tb[-6:]))
        finally:
            resource.setrlimit(resource.RLIMIT_CPU, (cpu_hard, cpu_hard))
            resource.setrlimit(resource.RLIMIT_AS, (as_hard, as_hard))
        used, peak = _cpu() - cpu0, _status_mb("VmHWM")
        if out[0] in ("ok", "error") and (peak - rss0) * (1 << 20) > mem // 2:
            grew = f"the resident set grew from {rss0:.0f} to {peak:.0f} MB"
            out = ("memory", f"{grew} (bound: {mem // 2 >> 20} MB more)")
        _send(proto, (number, *out, used, peak))


if __name__ == "__main__":
    main()
