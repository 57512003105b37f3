"""Benchmark: `convert` on the local process pool and on a running Ray cluster, same inputs, same
run, and a scaling table that is measured, with a model of it checked in the same run.

Inputs (written first, not timed; MCAP of the project's JSON keypoint channel at 30 Hz, the writer
of :mod:`benchmarks.bench_convert`, every recording distinct: ``convert`` reads a file whose bytes
repeat an earlier input's only once):

- overhead: 10 six-minute recordings, converted alternately with ``local`` (2 workers) and
  ``ray`` against a running 2-CPU cluster (``ray start --head`` in its own process group, its
  own ``RAY_TMPDIR`` and token; this process attached once, its job's workers started by a
  warm-up conversion), ``PAIRS`` pairs; target: the median of the pairs' ray / local ratios
  <= 1.25, the datasets byte-identical. A fresh driver process's first conversion (a new Ray
  job: its workers start) and the start of an own in-process instance are printed apart.
- scaling: 5 recordings of 12-20 minutes (each task several seconds of work, so that the fixed
  costs of a run do not dominate), ``SCALING_PAIRS`` rounds of ``local`` with 1 worker, a
  calibration, and ``local`` with 2 workers; then ``ray`` on the running 2-CPU cluster and on a
  cluster of two 1-CPU nodes (two ``ray start`` nodes, separate process groups; a fresh driver,
  warmed up by one conversion).

The model, stated and checked in the same run. From each 1-worker run (every task in this
process, one after another) the benchmark reads, through an executor that clocks the stream of
outcomes: each task's wall seconds alone (the executor's own timing), the driver's seconds
storing each recording (from receiving an outcome to asking for the next), the set-up before the
tasks and the final merge after them. It times a 2-worker pool's start and stop with empty
tasks, and the calibration converts two of the scaling recordings on 2 workers beside companion
recordings of their kind (written for it alone), so that the other worker converts all the while
each runs: its task time there over its time in the round's 1-worker run is the slowdown of
tasks that run at once (two cores shared with each other, the driver and whatever else runs on
the machine), apart for a worker's first task (recording 2, converted first, in a freshly forked
worker, beside a longer companion) and its later ones (recording 4, converted third, in the
worker a short companion frees, beside companions of its length). One factor for every task,
from two equal recordings started together (the benchmark's earlier calibration), over-predicted
the 2-worker run by 24-25 %; companions of six minutes (a later calibration) under-predicted it
by 7-9 % in three runs of four: a task beside short ones is slowed less. The prediction for
``w`` workers replays these durations: the next free worker takes the next task in input order
(at most ``2 w`` ahead of the driver, as the executor submits them), tasks run their slowdown
times slower while two or more run, the driver stores each result in input order once it has
arrived, then the final merge. The components' medians over the rounds predict the 2-worker run,
which must fall within +-10 % of the median measured 2-worker run: the model checked is the one
that extrapolates (the same replay with the same medians, for a corpus of the five recordings
repeated, gives 8 and 64 workers). Each round's own components' prediction of that round's run
is printed beside it (a burst of load within a round moves it by up to 50 %; medians over
``SCALING_PAIRS`` rounds keep a burst out). The machine is shared (2 cores): the cores other
processes kept busy during each run are printed beside it.
"""

from __future__ import annotations

import json
import os
import resource
import secrets
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from multiprocessing import get_context
from pathlib import Path
from typing import Any, TypeVar

from gesturedata.executors import LocalExecutor
from gesturedata.executors._base import Outcome, TaskStream

N_FILES = 10
SHORT_S = 360.0
PAIRS = 3
TARGET_RATIO = 1.25
SCALING_MIN = (16.0, 12.0, 20.0, 12.0, 16.0)  # the scaling recordings, minutes, input order
SCALING_PAIRS = 5
# the calibration (indices into SCALING_MIN: the 2nd and 4th recordings): one converted first
# (in a fresh worker), the other third (in a worker that has converted before), each beside
# recordings of its kind on 2 workers; the companions' lengths as multiples of its own (written
# for the calibration alone, never converted elsewhere)
CALIBRATE_FIRST, CALIBRATE_LATER = 1, 3
FIRST_COMPANIONS = (4 / 3,)  # beside it from the start, longer: it runs beside another all along
LATER_COMPANIONS = (0.5, 1.0, 1.0)  # the short one frees its worker, then two of its length
MODEL_TOLERANCE = 0.10
EXTRAPOLATE = (8, 64)
CORPUS_REPEAT = 64  # the extrapolation's corpus: the scaling recordings this many times

T = TypeVar("T")
R = TypeVar("R")


def _same(a: Path, b: Path) -> bool:
    names = ("manifest.json", "frames.parquet", "units.parquet")
    return all((a / n).read_bytes() == (b / n).read_bytes() for n in names)


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _noop(x: int) -> int:
    return x


def _busy_s() -> float:
    """CPU seconds the whole machine has been busy (``/proc/stat``; 0 where there is none)."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()[1:]
    except OSError:
        return 0.0
    ticks = [int(v) for v in fields]
    idle = ticks[3] + (ticks[4] if len(ticks) > 4 else 0)
    return (sum(ticks[:7]) - idle) / os.sysconf("SC_CLK_TCK")  # steal left out


def _own_cpu_s() -> float:
    """CPU seconds of this process and its finished children."""
    me = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


@dataclass(frozen=True)
class _Step:
    """One outcome as the driver saw it (``perf_counter`` times)."""

    wall_s: float  # the task's wall seconds in its worker (the executor's own timing)
    asked: float  # when the driver asked for it
    got: float  # when it was handed to the driver


class _Clocked(LocalExecutor):
    """The local executor, clocking when the driver receives each outcome and asks for the next."""

    def __init__(self, workers: int) -> None:
        super().__init__(workers)
        self.steps: list[_Step] = []
        self.mapped = self.drained = 0.0

    def map_ordered(
        self, fn: Callable[[T], R], tasks: Iterable[T], *, window: int | None = None
    ) -> TaskStream[R]:
        self.steps = []
        self.mapped = time.perf_counter()
        return TaskStream(self._clock(super().map_ordered(fn, tasks, window=window)))

    def _clock(self, inner: TaskStream[R]) -> Iterator[Outcome[R]]:
        with inner:
            while True:
                asked = time.perf_counter()
                try:
                    out = next(inner)
                except StopIteration:
                    self.drained = asked
                    return
                self.steps.append(_Step(out.wall_s, asked, time.perf_counter()))
                yield out


@dataclass(frozen=True)
class _Run:
    """A clocked local conversion: its wall time and what it was made of (seconds)."""

    wall_s: float
    setup_s: float  # from the call to the first task's submission
    finish_s: float  # from the last outcome stored to the return: the final merge
    tasks: list[float]  # per recording: its task's wall seconds in its worker
    stores: list[float]  # per recording: the driver's storing it (outcome to the next ask)
    others_cpu_s: float  # CPU seconds other processes of the machine used during the run

    @property
    def load(self) -> float:
        """Cores other processes kept busy on average during the run."""
        return self.others_cpu_s / self.wall_s


def _local(files: Sequence[Path], out: Path, workers: int) -> _Run:
    from gesturedata.dataset import convert

    ex = _Clocked(workers)
    busy0, own0 = _busy_s(), _own_cpu_s()
    t0 = time.perf_counter()
    convert(files, out, executor=ex, force=True)
    t1 = time.perf_counter()
    others = max(0.0, (_busy_s() - busy0) - (_own_cpu_s() - own0))
    steps = ex.steps
    ends = [s.asked for s in steps[1:]] + [ex.drained]  # asking for the next: done storing
    stores = [e - s.got for s, e in zip(steps, ends, strict=True)]
    tasks = [s.wall_s for s in steps]
    return _Run(t1 - t0, ex.mapped - t0, t1 - ex.drained, tasks, stores, others)


def _pool_s() -> float:
    """Wall seconds of a 2-worker map of two empty tasks: the pool's start and stop."""
    ex = LocalExecutor(2)
    t0 = time.perf_counter()
    with ex.map_ordered(_noop, [0, 1]) as stream:
        for _ in stream:
            pass
    return time.perf_counter() - t0


def _replay(
    tasks: Sequence[float],
    stores: Sequence[float],
    workers: int,
    speed: Callable[[int, int], float],
) -> float:
    """Seconds from the first task's start to the end of the last store.

    ``tasks`` and ``stores``: per recording, the task's seconds alone on an idle machine and the
    driver's seconds storing it. A free worker takes the next task in input order, at most ``2 *
    workers`` ahead of the result the driver waits for (the executor's window); while ``k``
    tasks run, task ``i`` runs at ``speed(k, i)`` (1: as alone); the driver stores the results
    in input order, each once it has arrived and the one before is stored.
    """
    n, window = len(tasks), 2 * workers
    left: dict[int, float] = {}  # running task -> seconds of work left, as alone
    ends: dict[int, float] = {}
    stored: list[float] = []  # when the driver is done storing recording 0, 1, ...
    t, nxt = 0.0, 0
    while True:
        while len(stored) < n and len(stored) in ends:
            i = len(stored)
            stored.append(max(ends[i], stored[-1] if stored else 0.0) + stores[i])
        if len(stored) == n:
            return stored[-1]

        while len(left) < workers and nxt < n and (g := _gate(nxt, window, stored)) <= t:
            left[nxt] = tasks[nxt]
            nxt += 1
        rates = {i: speed(len(left), i) for i in left}
        events = [t + w / rates[i] for i, w in left.items()]
        if len(left) < workers and nxt < n and (g := _gate(nxt, window, stored)) < float("inf"):
            events.append(g)
        now = min(events)
        for i in list(left):
            left[i] -= (now - t) * rates[i]
            if left[i] <= 1e-9:
                del left[i]
                ends[i] = now
        t = now


def _gate(i: int, window: int, stored: Sequence[float]) -> float:
    """When task ``i`` may be submitted: once result ``i - window`` is stored (inf: not yet
    known)."""
    if i < window:
        return 0.0
    return stored[i - window] if i - window < len(stored) else float("inf")


@dataclass(frozen=True)
class _Model:
    """What the model replays: medians over the rounds (seconds)."""

    tasks: list[float]  # per recording: its task alone (the 1-worker runs)
    stores: list[float]  # per recording: the driver storing it
    setup_s: float
    finish_s: float  # the final merge
    pool_s: float  # a 2-worker pool's start and stop
    slowdown: float  # a task's wall while another runs / alone: a worker's later tasks
    first_slowdown: float  # the same for a worker's first task (a freshly forked process)

    @classmethod
    def of(
        cls,
        ones: Sequence[_Run],
        pools: Sequence[float],
        slowdowns: Sequence[tuple[float, float]],
    ) -> _Model:
        """Medians over rounds; ``slowdowns``: per round, (a worker's first task, later)."""
        med = statistics.median
        n = len(ones[0].tasks)
        return cls(
            [med(r.tasks[i] for r in ones) for i in range(n)],
            [med(r.stores[i] for r in ones) for i in range(n)],
            med(r.setup_s for r in ones),
            med(r.finish_s for r in ones),
            med(pools),
            med(s for _, s in slowdowns),
            med(f for f, _ in slowdowns),
        )

    def wall(self, workers: int, repeat: int = 1) -> float:
        """Predicted wall seconds on ``workers`` workers, the recordings ``repeat`` times over."""
        fixed = (self.setup_s + self.finish_s) * repeat  # both grow with the inputs
        tasks, stores = self.tasks * repeat, self.stores * repeat
        if workers == 1:  # in this process, one after another
            return fixed + sum(tasks) + sum(stores)

        def speed(k: int, i: int) -> float:  # the first w tasks are their workers' first
            if k < 2:
                return 1.0
            return 1.0 / (self.first_slowdown if i < workers else self.slowdown)

        return fixed + self.pool_s + _replay(tasks, stores, workers, speed)


class _Cluster:
    """Ray nodes started with ``ray start --block``, each in its own process group."""

    def __init__(self, root: Path, cpus: list[int]) -> None:
        ray = str(Path(sys.executable).with_name("ray"))
        (root / "rt").mkdir(parents=True)
        self.env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
        self.env |= {"RAY_TMPDIR": str(root / "rt"), "RAY_AUTH_TOKEN": secrets.token_hex(32)}
        self.address = f"127.0.0.1:{_port()}"
        port = self.address.rsplit(":", 1)[1]
        self.procs: list[subprocess.Popen[bytes]] = []
        for k, n in enumerate(cpus):
            head = ["--head", f"--port={port}", "--include-dashboard=false"]
            where = head if k == 0 else [f"--address={self.address}"]
            cmd = [ray, "start", *where, "--node-ip-address=127.0.0.1", f"--num-cpus={n}"]
            self.procs.append(
                subprocess.Popen(
                    [*cmd, "--block"],
                    env=self.env,
                    cwd=root,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    start_new_session=True,
                )
            )
            time.sleep(6.0 if k == 0 else 0.0)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            res = subprocess.run(
                [ray, "status", f"--address={self.address}"],
                env=self.env,
                capture_output=True,
                text=True,
            )
            if f"/{sum(cpus)}.0 CPU" in res.stdout:
                return
            time.sleep(1.0)
        self.stop()
        raise RuntimeError("the benchmark's Ray cluster did not start")

    def stop(self) -> None:
        for proc in reversed(self.procs):
            for sig in (signal.SIGTERM, signal.SIGKILL):
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    proc.wait(10)
                    break
                except subprocess.TimeoutExpired:
                    continue


def _attached(
    cluster: _Cluster, files: Sequence[Path], out: Path, warm: Sequence[Path] = ()
) -> float:
    """Wall seconds of a conversion in a fresh driver process attached to ``cluster``, after a
    conversion of ``warm`` (none: the timed one starts the job's workers)."""
    code = (
        "import json, sys, time\n"
        "from gesturedata.dataset import convert\n"
        "from gesturedata.executors._ray import RayExecutor\n"
        "ex = RayExecutor(sys.argv[1])\n"
        "warm, files = json.loads(sys.argv[3]), json.loads(sys.argv[4])\n"
        "if warm:\n"
        "    convert(warm, sys.argv[2] + '.warm', executor=ex)\n"
        "t0 = time.perf_counter()\n"
        "convert(files, sys.argv[2], executor=ex)\n"
        "print(time.perf_counter() - t0)\n"
        "ex.close()\n"
    )
    lists = [json.dumps([str(p) for p in ps]) for ps in (warm, files)]
    cmd = [sys.executable, "-c", code, cluster.address, str(out), *lists]
    res = subprocess.run(cmd, env=cluster.env, capture_output=True, text=True, timeout=1200)
    if res.returncode != 0:
        raise RuntimeError(res.stderr[-2000:])
    return float(res.stdout.strip().splitlines()[-1])


def _calibration_inputs(long_files: Sequence[Path], companions: Sequence[Path]) -> list[list[Path]]:
    """The calibration's two runs: scaling recording ``CALIBRATE_FIRST`` first, beside a longer
    companion; a short companion, one of the same length, scaling recording ``CALIBRATE_LATER``
    (third: it starts in the worker the short one frees, beside the other companion), one more
    of the same length. In both the other worker converts all the while it runs."""
    c = list(companions)
    first = [long_files[CALIBRATE_FIRST], *c[: len(FIRST_COMPANIONS)]]
    short, *same = c[len(FIRST_COMPANIONS) :]
    return [first, [short, same[0], long_files[CALIBRATE_LATER], *same[1:]]]


def _write_inputs(root: Path) -> tuple[list[Path], list[Path], list[Path]]:
    """The overhead part's, the scaling part's and the calibration's companion recordings,
    written on two processes."""
    from benchmarks.bench_convert import write_recording

    jobs = [(root / f"rec{i:02d}.mcap", SHORT_S, 100 + i) for i in range(N_FILES)]
    jobs += [(root / f"long{i}.mcap", m * 60.0, 200 + i) for i, m in enumerate(SCALING_MIN)]
    lengths = [SCALING_MIN[CALIBRATE_FIRST] * f for f in FIRST_COMPANIONS]
    lengths += [SCALING_MIN[CALIBRATE_LATER] * f for f in LATER_COMPANIONS]
    jobs += [(root / f"cal{i}.mcap", m * 60.0, 300 + i) for i, m in enumerate(lengths)]
    with ProcessPoolExecutor(2, mp_context=get_context("spawn")) as pool:
        futs = [pool.submit(write_recording, p, duration_s=d, seed=s) for p, d, s in jobs]
        paths = [f.result() for f in futs]
    k = N_FILES + len(SCALING_MIN)
    return paths[:N_FILES], paths[N_FILES:k], paths[k:]


def _ray_overhead(
    ex: Any, files: Sequence[Path], root: Path
) -> tuple[list[float], list[float], bool]:
    """Alternated pairs on the overhead inputs: (local walls, ray walls, identical datasets)."""
    from gesturedata.dataset import convert

    local_walls, ray_walls = [], []
    for k in range(PAIRS):
        t0 = time.perf_counter()
        convert(files, root / "ds_local", jobs=2, force=True)
        local_walls.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        convert(files, root / f"ds_ray{k}", executor=ex)
        ray_walls.append(time.perf_counter() - t0)
    return local_walls, ray_walls, _same(root / "ds_local", root / "ds_ray0")


def main() -> bool:
    from gesturedata.dataset import convert
    from gesturedata.executors._ray import RayExecutor

    ok = True
    med = statistics.median
    load0 = os.getloadavg()
    root = Path(tempfile.mkdtemp(prefix="gdbench", dir="/tmp"))
    try:
        files, long_files, companions = _write_inputs(root)

        # scaling, before any Ray runs on the machine: alternated 1- and 2-worker runs
        # untimed: the imports, a first pool, and a first conversion in this process (the
        # 1-worker runs convert here: lazy imports and first calls would land in round 1)
        _local(files[:2], root / "ds_w", 2)
        _local(files[:2], root / "ds_w", 1)
        ones: list[_Run] = []
        twos: list[_Run] = []
        calibrations: list[tuple[_Run, _Run]] = []  # per round: the calibration's two runs
        pools: list[float] = []
        first, later = _calibration_inputs(long_files, companions)
        for _ in range(SCALING_PAIRS):
            ones.append(_local(long_files, root / "ds_1", 1))
            pools.append(_pool_s())
            calibrations.append((_local(first, root / "ds_c", 2), _local(later, root / "ds_c", 2)))
            twos.append(_local(long_files, root / "ds_2", 2))
        scaling_same = _same(root / "ds_1", root / "ds_2")

        cluster = _Cluster(root / "c2", [2])
        saved = {k: os.environ.get(k) for k in ("RAY_TMPDIR", "RAY_AUTH_TOKEN")}
        os.environ.update({k: cluster.env[k] for k in saved})
        try:
            # a new driver (a new Ray job) starts its worker processes: measured apart, in a
            # fresh process; then this process attaches once and alternates with the pool
            cold_wall = _attached(cluster, files, root / "ds_cold")
            ex = RayExecutor(cluster.address)
            convert(files[:2], root / "ds_warm", executor=ex)  # the job's workers start
            local_walls, ray_walls, same = _ray_overhead(ex, files, root)
            t0 = time.perf_counter()
            convert(long_files, root / "ds_ray_long", executor=ex)
            ray_long = time.perf_counter() - t0
            ex.close()
        finally:
            cluster.stop()
            for name, v in saved.items():
                if v is None:
                    os.environ.pop(name, None)
                else:
                    os.environ[name] = v
        two = _Cluster(root / "c11", [1, 1])
        try:
            two_node = _attached(two, long_files, root / "ds_two", warm=files[:2])
        finally:
            two.stop()
        scaling_same &= _same(root / "ds_1", root / "ds_ray_long")
        scaling_same &= _same(root / "ds_1", root / "ds_two")
        # its own in-process instance, as without --ray-address (a fresh process: Ray keeps
        # the first token it loaded for the life of a process)
        code = (
            "import time\nfrom gesturedata.executors._ray import RayExecutor\n"
            "t0 = time.perf_counter()\nex = RayExecutor(num_cpus=2)\n"
            "print(time.perf_counter() - t0)\nex.close()\n"
        )
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        start_s = float(res.stdout.strip().splitlines()[-1]) if res.returncode == 0 else -1.0
    finally:
        shutil.rmtree(root, ignore_errors=True)
    load1 = os.getloadavg()

    ratios = [r / n for r, n in zip(ray_walls, local_walls, strict=True)]
    ratio = med(ratios)
    hit = ratio <= TARGET_RATIO and same
    ok &= hit
    two_local = med(local_walls)
    print(
        f"   {N_FILES} x {SHORT_S:.0f} s, {PAIRS} alternated pairs: ray (running 2-CPU "
        f"cluster) / local (2 workers) = {', '.join(f'{r:.2f}' for r in ratios)}; median "
        f"{ratio:.2f} (target <= {TARGET_RATIO}: {'ok' if hit else 'MISSED'}); identical "
        f"datasets: {same}"
    )
    print(
        f"   a fresh driver process (a new Ray job: its workers start) against the cluster: "
        f"{cold_wall / two_local:.2f} x the local 2-worker run"
    )
    print(
        f"   an own in-process Ray instance (no --ray-address) adds its start: {start_s:.1f} s "
        f"here, {start_s / two_local:.2f} x the local 2-worker run"
    )
    scaling = _Scaling(ones, twos, calibrations, pools, ray_long, two_node, scaling_same)
    ok &= _scaling_report(scaling)
    print(
        f"   load average (1/5/15 min) before {load0[0]:.1f}/{load0[1]:.1f}/{load0[2]:.1f}, "
        f"after {load1[0]:.1f}/{load1[1]:.1f}/{load1[2]:.1f} on {os.cpu_count()} cores"
    )
    return ok


@dataclass(frozen=True)
class _Scaling:
    """What the scaling part measured."""

    ones: list[_Run]
    twos: list[_Run]
    calibrations: list[tuple[_Run, _Run]]  # per round: the calibration's two runs
    pools: list[float]
    ray_s: float  # the 2-CPU cluster
    two_node_s: float  # two 1-CPU nodes
    same: bool


def _scaling_report(m: _Scaling) -> bool:
    """Print the scaling part; True when the model's 2-worker prediction is within tolerance."""
    med = statistics.median
    # per round: a calibrated recording's task among others over its task in the round's
    # 1-worker run, (first in a fresh worker, in a worker that has converted before)
    slowdowns = [
        (a.tasks[0] / one.tasks[CALIBRATE_FIRST], b.tasks[2] / one.tasks[CALIBRATE_LATER])
        for one, (a, b) in zip(m.ones, m.calibrations, strict=True)
    ]
    # each round's own components, for the per-round lines; the check and the extrapolation
    # take the components' medians over the rounds (one model)
    rounds = [_Model.of([a], [p], [s]) for a, p, s in zip(m.ones, m.pools, slowdowns, strict=True)]
    preds = [r.wall(2) for r in rounds]
    model = _Model.of(m.ones, m.pools, slowdowns)
    n = len(model.tasks)
    one_wall, two_wall = med(r.wall_s for r in m.ones), med(r.wall_s for r in m.twos)
    pred = {1: model.wall(1), 2: model.wall(2)}
    mins = "/".join(f"{x:.0f}" for x in SCALING_MIN)
    print(
        f"   scaling: {n} recordings of {mins} min, {len(m.ones)} rounds of local 1 worker, "
        f"calibration, local 2 workers; identical datasets (local 1 and 2 workers, ray, two "
        f"nodes): {m.same}"
    )
    print(
        "   model: wall(w) = set-up + pool start and stop + a replay of the tasks' times alone "
        "(the next free worker takes the next task in input order, at most 2w ahead of the "
        "driver; while two or more run, each runs the calibration's slowdown times slower, the "
        "slowdown of a recording converted while the other worker converts others, one for "
        "each worker's first task and one for its later tasks; "
        "the driver stores each result in input order once it has arrived) + final merge; "
        "wall(1) = set-up + tasks + storing + final merge"
    )
    print(
        "   measured (medians of the rounds): tasks alone "
        "(1-worker runs) "
        + "/".join(f"{t:.2f}" for t in model.tasks)
        + f" s (sum {sum(model.tasks):.1f} s); the driver storing each recording "
        + "/".join(f"{t:.2f}" for t in model.stores)
        + f" s; set-up {model.setup_s:.2f} s; final merge {model.finish_s:.2f} s; a 2-worker "
        + f"pool's start and stop {model.pool_s:.2f} s; slowdown of tasks that run at once "
        + f"(against the 1-worker run; recording {CALIBRATE_FIRST + 1} converted first beside "
        + "a longer one on 2 workers, a worker's first task) "
        + f"{model.first_slowdown:.2f} x ("
        + ", ".join(f"{f:.2f}" for f, _ in slowdowns)
        + f"), (recording {CALIBRATE_LATER + 1} converted third, beside recordings of its "
        + "length, a worker's later task) "
        + f"{model.slowdown:.2f} x ("
        + ", ".join(f"{x:.2f}" for _, x in slowdowns)
        + ")"
    )
    for k, (a, b) in enumerate(zip(m.ones, m.twos, strict=True)):
        own = preds[k]
        print(
            f"   round {k + 1}: 1 worker {a.wall_s:.2f} s (other processes kept {a.load:.2f} "
            f"cores busy), 2 workers {b.wall_s:.2f} s ({b.load:.2f}); this round's components "
            f"predict {own:.2f} s ({own / b.wall_s - 1:+.1%})"
        )
    print(f"   {'run':<36}  {'wall s':>7}  {'x 1-worker':>10}  {'model s':>8}")
    rows = [
        ("local, 1 worker (measured)", one_wall, pred[1]),
        ("local, 2 workers (measured)", two_wall, pred[2]),
        ("ray, 2-CPU cluster (measured)", m.ray_s, pred[2]),
        ("ray, two 1-CPU nodes (measured)", m.two_node_s, pred[2]),
    ]
    for name, wall, p in rows:
        print(f"   {name:<36}  {wall:>7.2f}  {wall / one_wall:>10.2f}  {p:>8.2f}")
    big = n * CORPUS_REPEAT
    base = model.wall(1, CORPUS_REPEAT)
    for w in EXTRAPOLATE:
        p = model.wall(w, CORPUS_REPEAT)
        label = f"{w} workers, {big} recordings (model)"
        print(f"   {label:<36}  {'':>7}  {p / base:>10.2f}  {p:>8.1f}")
    serial = model.setup_s + sum(model.stores) + model.finish_s
    print(
        f"   extrapolation: the same replay for {big} recordings (these {n}, {CORPUS_REPEAT} "
        f"times over), while others run a worker's first task {model.first_slowdown:.2f} x and "
        f"its later ones {model.slowdown:.2f} x slower as here (nodes of a cluster may slow "
        f"each other less), set-up and merge in proportion; what stays "
        f"serial (set-up, storing, merge: {serial:.1f} s per {n} recordings) bounds the "
        f"speed-up at {pred[1] / serial:.1f} x"
    )
    err = pred[2] / two_wall - 1.0
    fits = abs(err) <= MODEL_TOLERANCE
    unslowed = replace(model, slowdown=1.0, first_slowdown=1.0).wall(2)
    one_factor = replace(model, first_slowdown=model.slowdown).wall(2)
    per_round = med(preds)
    tasks_s = sum(model.tasks)
    naive = (one_wall - tasks_s) + tasks_s / 2
    print(
        f"   model vs measured 2-worker local run (the components' medians over the rounds "
        f"against the median run): predicted {pred[2]:.2f} s, measured {two_wall:.2f} s, "
        f"{err:+.1%} (target within +-{MODEL_TOLERANCE:.0%}: {'ok' if fits else 'MISSED'}); "
        f"for comparison: the median of the rounds' own predictions {per_round:.2f} s "
        f"({per_round / two_wall - 1:+.1%}), one slowdown for every task {one_factor:.2f} s "
        f"({one_factor / two_wall - 1:+.1%}), the replay without the slowdown "
        f"{unslowed:.2f} s ({unslowed / two_wall - 1:+.1%}), the earlier serial + tasks / w "
        f"{naive:.2f} s ({naive / two_wall - 1:+.1%})"
    )
    return fits


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
