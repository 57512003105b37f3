"""The fuzz harness: worker processes that read one input each under CPU, wall-clock and memory
bounds (:mod:`fuzz_worker`), and the loop that hands the inputs of one kind to the free workers.

Used by :mod:`test_fuzz_readers` (the long run, ``-m fuzz``) and :mod:`test_fuzz_quick` (a few
inputs of every kind at the fixed seed, in ``make test``).
"""

from __future__ import annotations

import os
import pickle
import select
import shutil
import signal
import struct
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
from fuzz_inputs import Inputs
from fuzz_seeds import Seed

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
MEM_CAP = 2 << 30
CPU_S = float(os.environ.get("GESTUREDATA_FUZZ_CPU_S", "10"))
WALL_S = 60.0
"""Wall-clock bound per input, s: a guard against reads that block, six times the CPU bound so
that a busy machine (inputs of a few CPU seconds at a load of 4 per core) does not trip it."""
BUDGET_S = float(os.environ.get("GESTUREDATA_FUZZ_BUDGET_S", "250"))
INPUTS_PER_KIND = int(os.environ.get("GESTUREDATA_FUZZ_INPUTS", "20000"))
WORKERS = 2

Answer = tuple[str, str, float, float]


class Worker:
    """One fuzz_worker.py process (restarted after a crash, a hang or a bound exceeded)."""

    def __init__(self, log: Path) -> None:
        self.log = log
        self.proc: subprocess.Popen[bytes] | None = None
        self.number = 0  # of the last request sent
        self.start()

    def start(self) -> None:
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
        env["POLARS_MAX_THREADS"] = "2"
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
        args = [str(MEM_CAP), str(CPU_S), str(WALL_S), str(self.log)]
        self.proc = subprocess.Popen(
            [sys.executable, str(HERE / "fuzz_worker.py"), *args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
        )
        self.number = -1
        got = self.answer(120.0)
        assert got[0] == "ready", got

    def fileno(self) -> int:
        assert self.proc is not None and self.proc.stdout is not None
        return self.proc.stdout.fileno()

    def answer(self, timeout: float) -> Answer:
        """The answer to the last request (an answer to an earlier one is dropped)."""
        assert self.proc is not None and self.proc.stdout is not None
        out = self.proc.stdout
        end = time.monotonic() + timeout
        while True:
            if not select.select([out], [], [], max(0.0, end - time.monotonic()))[0]:
                return ("hang", f"no answer within {timeout:.0f} s", 0.0, 0.0)
            got = self._read(out)
            if got[0] != self.number:
                continue
            outcome, detail, cpu, mb = got[1:]
            return (str(outcome), str(detail), float(cpu), float(mb))

    def _read(self, out: Any) -> tuple[Any, ...]:
        assert self.proc is not None
        head = out.read(4)
        if len(head) < 4:
            code = self.proc.wait()
            what = f"signal {signal.Signals(-code).name}" if code < 0 else f"exit {code}"
            kind = "cpu" if code == -signal.SIGXCPU else "crash"
            try:
                text = self.log.read_text(errors="replace")
            except OSError:
                text = ""
            # faulthandler's report (or a native library's last words) rather than its module list
            at = max(0, len(text) - 1500)
            for mark in ("memory allocation", "panicked", "Fatal Python error"):
                if mark in text:
                    at = max(0, text.index(mark) - 300)
                    break
            tail = text[at : at + 1500]
            return (self.number, kind, f"worker died ({what})\n{tail}", 0.0, 0.0)
        (n,) = struct.unpack("<I", head)
        got: tuple[Any, ...] = pickle.loads(out.read(n))
        return got

    def send(self, kind: str, path: Path) -> None:
        assert self.proc is not None and self.proc.stdin is not None
        self.number += 1
        data = pickle.dumps((self.number, kind, str(path)))
        self.proc.stdin.write(struct.pack("<I", len(data)) + data)
        self.proc.stdin.flush()

    def restart(self) -> None:
        self.stop()
        self.start()

    def stop(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None


def places(tmp_path: Path, seed: Seed) -> list[tuple[Path, Path]]:
    """Per worker: its own copy of the seed's folder; (what it reads, the file mutated)."""
    out = []
    for i in range(WORKERS):
        copy = tmp_path / f"w{i}" / seed.root.name
        shutil.copytree(seed.root, copy)
        out.append((copy / seed.reader.relative_to(seed.root), copy / seed.target))
    return out


def check_seeds(kind: str, seed: Seed, w: Worker, reader: Path, target: Path) -> None:
    for k, data in enumerate(seed.contents):
        target.write_bytes(data)
        w.send(kind, reader)
        got = w.answer(WALL_S + 30.0)
        if got[0] not in ("ok", "error"):
            w.restart()
        assert got[0] == "ok", f"the {kind} seed {k} does not read: {got[1]}"


@dataclass
class Tally:
    """What the inputs of one kind gave."""

    done: int = 0
    outcomes: dict[str, int] = field(default_factory=dict)
    bad: list[tuple[int, str, str, bytes]] = field(default_factory=list)
    slowest: tuple[float, int] = (0.0, -1)  # CPU seconds, input
    peak: tuple[float, int] = (0.0, -1)  # MB, input
    make_s: float = 0.0

    def add(self, i: int, how: str, data: bytes, answer: Answer) -> bool:
        """Count one answer; whether it is a failure."""
        outcome, detail, cpu, mb = answer
        self.outcomes[outcome] = self.outcomes.get(outcome, 0) + 1
        self.done += 1
        self.slowest = max(self.slowest, (cpu, i))
        self.peak = max(self.peak, (mb, i))
        if outcome in ("ok", "error"):
            return False
        self.bad.append((i, outcome, f"{how}: {detail}", data))
        return True


def read_all(
    kind: str,
    inputs: Inputs,
    todo: list[int],
    budget: float,
    workers: list[Worker],
    places: list[tuple[Path, Path]],
) -> Tally:
    """Inputs ``todo`` of ``kind``, each to the first free worker, until the budget is spent."""
    tally = Tally()
    t0 = time.monotonic()
    busy: dict[int, tuple[int, str, bytes, float]] = {}  # worker -> (input, how, data, sent)
    pending = iter(todo)
    exhausted = False
    try:
        while busy or not exhausted:
            for wi in range(len(workers)):
                if wi in busy or exhausted:
                    continue
                i = next(pending, None) if time.monotonic() - t0 < budget else None
                if i is None:
                    exhausted = True
                    break
                tm = time.monotonic()
                data, how = inputs.make(i)
                tally.make_s += time.monotonic() - tm
                places[wi][1].write_bytes(data)
                workers[wi].send(kind, places[wi][0])
                busy[wi] = (i, how, data, time.monotonic())
            if not busy:
                break
            oldest = min(sent for *_, sent in busy.values())
            wait = max(0.0, oldest + WALL_S + 30.0 - time.monotonic())
            ready = select.select([workers[wi] for wi in busy], [], [], wait)[0]
            # nothing ready within the wait: the oldest request hangs
            finished = [workers.index(w) for w in ready] or [min(busy, key=lambda k: busy[k][3])]
            for wi in finished:
                i, how, data, _ = busy.pop(wi)
                if tally.add(i, how, data, workers[wi].answer(0.0)):
                    workers[wi].restart()
    finally:
        for wi in busy:  # an input still being read when the test stopped: never reused
            workers[wi].restart()
    return tally


def fuzz_kind(
    kind: str,
    seed: Seed,
    run: int,
    source: str,
    todo: list[int],
    budget: float,
    workers: list[Worker],
    tmp_path: Path,
) -> Tally:
    """Read inputs ``todo`` of ``kind`` made at seed ``run`` (after checking that the seed inputs
    read), print the tally, and fail the test naming the inputs that went wrong (kept on disk
    with a replay line)."""
    where = places(tmp_path, seed)
    check_seeds(kind, seed, workers[0], *where[0])
    t0 = time.monotonic()
    tally = read_all(kind, Inputs(kind, seed, run), todo, budget, workers, where)
    print(
        f"\nfuzz {kind} (seed {run}, {source}): {tally.done} inputs in "
        f"{time.monotonic() - t0:.1f} s ({tally.make_s:.1f} s making them): {tally.outcomes}; "
        f"most CPU {tally.slowest[0]:.2f} s (input {tally.slowest[1]}), peak memory "
        f"{tally.peak[0]:.0f} MB (input {tally.peak[1]})"
    )
    if tally.bad:
        keep = Path(os.environ.get("GESTUREDATA_FUZZ_KEEP", tmp_path / "failing"))
        keep.mkdir(parents=True, exist_ok=True)
        for i, _, _, data in tally.bad[:20]:
            (keep / f"{kind}_{run}_{i}{seed.target.suffix}").write_bytes(data)
        lines = "\n".join(f"- input {i}: {o}: {d}" for i, o, d, _ in tally.bad[:5])
        which = ",".join(str(i) for i, *_ in tally.bad[:20])
        pytest.fail(
            f"{len(tally.bad)} of {tally.done} {kind} inputs (seed {run}) went wrong; kept in "
            f"{keep}; replay with GESTUREDATA_FUZZ_SEED={run} "
            f"GESTUREDATA_FUZZ_REPLAY={kind}:{which} pytest -m fuzz tests/fuzz -k {kind}\n{lines}",
            pytrace=False,
        )
    return tally
