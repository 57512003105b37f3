"""The local executor: ordered outcomes, failures as data, retries after a worker dies, workers
that die with the driver, cancellation by Ctrl-C, and two converts racing for one output."""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import signal
import subprocess
import sys
import time
import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest
from hooks import AlwaysCrash, CrashOnce, WrappedExecutor

from gesturedata.dataset.folder import read_dataset
from gesturedata.executors import WORKER_DIED, LocalExecutor, TaskFailedError
from gesturedata.ingest.animations.library import write_reference_library

HOOKS = Path(__file__).with_name("hooks.py")
ROOT = Path(__file__).resolve().parents[2]


def _work(x: int) -> float:
    """A task with a result, a failure and a warning, whose time varies with x."""
    if x % 7 == 3:
        raise ValueError(f"no {x}")
    if x % 5 == 0:
        warnings.warn(f"five divides {x}", UserWarning, stacklevel=1)
    time.sleep(0.01 * (x % 4))
    return math.sqrt(x) * 1.5


def _expected(x: int) -> float | None:
    return None if x % 7 == 3 else math.sqrt(x) * 1.5


@pytest.fixture(scope="module")
def animations(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    return write_reference_library(tmp_path_factory.mktemp("lib") / "anims", variants=1)[:4]


@pytest.mark.parametrize("workers", [1, 2])
def test_outcomes_in_input_order_with_failures_and_warnings_as_data(workers):
    with LocalExecutor(workers) as ex:
        outs = list(ex.map_ordered(_work, range(20), window=3))
    assert [o.index for o in outs] == list(range(20))
    assert [o.value for o in outs] == [_expected(x) for x in range(20)]  # oracle: plain Python
    failed = [o.index for o in outs if not o.ok]
    assert failed == [x for x in range(20) if x % 7 == 3]
    assert all(o.error.kind == "ValueError" and "no " in o.error.message for o in outs if not o.ok)
    assert [o.index for o in outs if o.warnings] == [0, 5, 15]  # 10 fails before it warns
    assert outs[5].warnings[0].kind == "UserWarning"
    with pytest.raises(ValueError, match="no 3"):  # as the built-in map would raise it
        LocalExecutor(workers)(_work, range(5))
    assert LocalExecutor(workers)(_work, [1, 2, 4]) == [_expected(x) for x in (1, 2, 4)]


def test_a_task_whose_worker_dies_is_retried_and_one_that_always_kills_it_fails(tmp_path):
    tasks = [f"t{i}" for i in range(8)]
    ex = LocalExecutor(2)
    crash = WrappedExecutor(ex, lambda fn: CrashOnce(fn, "t5", str(tmp_path / "m")))
    assert [o.value for o in crash.map_ordered(str.upper, tasks)] == [t.upper() for t in tasks]
    assert (tmp_path / "m").exists()  # it did die once
    assert ex.pool_starts == 2  # the broken pool was replaced once
    always = WrappedExecutor(LocalExecutor(2, max_retries=2), lambda fn: AlwaysCrash(fn, "t2"))
    outs = list(always.map_ordered(str.upper, tasks))
    assert [o.value for o in outs if o.ok] == [t.upper() for t in tasks if t != "t2"]
    (dead,) = [o for o in outs if not o.ok]
    assert dead.index == 2 and dead.error.kind == WORKER_DIED and dead.error.attempts == 3
    with pytest.raises(TaskFailedError, match="task 2 failed: WorkerDied"):
        always(str.upper, tasks)


def _children(pid: int) -> set[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return set()
    return {int(p) for p in text.split()}


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def _start(out: Path, files: list[Path], pid_dir: Path, seconds: float = 30.0):
    pid_dir.mkdir(exist_ok=True)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(HOOKS.parent)])}
    cmd = [sys.executable, str(HOOKS), "convert", str(out), str(seconds), "2", str(pid_dir)]
    return subprocess.Popen(
        [*cmd, *map(str, files)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )


def _wait_for_workers(proc: subprocess.Popen, pid_dir: Path, n: int) -> set[int]:
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        pids = {int(p.name) for p in pid_dir.iterdir()}
        if len(pids) >= n:
            return pids
        assert proc.poll() is None, proc.stderr.read().decode()
        time.sleep(0.05)
    raise AssertionError("the workers never started")


@contextlib.contextmanager
def _running_convert(
    out: Path, files: list[Path], pid_dir: Path
) -> Iterator[tuple[subprocess.Popen, set[int]]]:
    """A convert of ``files`` into ``out`` and its two pool workers, once they run; the convert is
    killed on leaving when it still runs."""
    proc = _start(out, files, pid_dir)
    try:
        yield proc, _wait_for_workers(proc, pid_dir, 2)
    finally:
        if proc.poll() is None:
            proc.kill()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_die_with_a_killed_driver_and_no_dataset_is_left(animations, tmp_path):
    out = tmp_path / "ds"
    with _running_convert(out, animations, tmp_path / "pids") as (proc, workers):
        assert workers <= _children(proc.pid)  # they are its pool processes
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
    deadline = time.monotonic() + 10
    while any(_alive(p) for p in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_alive(p) for p in workers), "pool workers outlived the killed driver"
    assert not out.exists()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_cancels_the_tasks_and_leaves_no_partial_dataset(animations, tmp_path):
    out = tmp_path / "ds"
    with _running_convert(out, animations, tmp_path / "pids") as (proc, workers):
        t0 = time.monotonic()
        os.kill(proc.pid, signal.SIGINT)
        proc.wait(20)
        stopped_s = time.monotonic() - t0
    assert proc.returncode == 130, proc.stderr.read().decode()
    assert stopped_s < 15  # the 30 s tasks were cancelled, not waited for
    assert not any(_alive(p) for p in workers)
    assert not out.exists() and not list(tmp_path.glob(".ds.partial-*"))


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_of_two_concurrent_converts_to_one_output_one_fails_clearly(animations, tmp_path):
    out = tmp_path / "ds"
    a = _start(out, animations[:2], tmp_path / "pa", seconds=6.0)
    b = _start(out, animations[2:], tmp_path / "pb", seconds=6.0)
    results = [(p.wait(120), p.stdout.read().decode(), p.stderr.read().decode()) for p in (a, b)]
    codes = sorted(r[0] for r in results)
    assert codes == [0, 1], results
    winner = next(i for i, r in enumerate(results) if r[0] == 0)
    loser_err = results[1 - winner][2]
    assert "appeared while this one was being written" in loser_err and "--force" in loser_err
    names = read_dataset(out).recording_names()  # the winner's dataset, whole
    assert names == [p.stem for p in (animations[:2], animations[2:])[winner]]
    assert json.loads(results[winner][1])["files"] == 2
    assert not list(tmp_path.glob(".ds.partial-*"))


def test_with_force_the_later_one_replaces_it(animations, tmp_path):
    from gesturedata.dataset.conversion import convert

    out = tmp_path / "ds"
    first = functools.partial(convert, animations[:1], out, jobs=1)
    first()
    convert(animations[1:2], out, jobs=1, force=True)
    assert read_dataset(out).recording_names() == [animations[1].stem]


_SEND_THEN_FAIL = """
import os, sys, time
from gesturedata.executors import LocalExecutor
BIG = b"y" * 300_000_000
FLAG = sys.argv[1]
def task(i):
    if i == 0:
        return b"x"
    open(FLAG, "w").close()
    return BIG  # pickled and sent for a few tenths of a second
ex = LocalExecutor(2)
try:
    with ex.map_ordered(task, [0, 1]) as stream:
        for out in stream:
            while not os.path.exists(FLAG):
                time.sleep(0.005)
            time.sleep(float(sys.argv[2]))
            raise RuntimeError("the driver fails while task 1's result is being sent")
except RuntimeError:
    pass
ex.close()
print("closed")
"""


@pytest.mark.slow  # several seconds: the fuller target (make test-slow, CI)
def test_a_map_that_fails_while_a_worker_sends_its_result_still_shuts_down(tmp_path):
    """The driver raises while a worker is in the middle of sending a large result: the worker
    is killed, and the pool must shut down instead of waiting forever for the rest of the
    message (a sweep of moments, so that some of them fall inside the send)."""
    for k, delay in enumerate((0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8)):
        flag = tmp_path / f"sending{k}"
        try:
            res = subprocess.run(
                [sys.executable, "-c", _SEND_THEN_FAIL, str(flag), str(delay)],
                capture_output=True,
                text=True,
                timeout=30,
            )
        except subprocess.TimeoutExpired:
            pytest.fail(f"the pool did not shut down (the driver failed {delay} s into the send)")
        assert res.returncode == 0 and res.stdout.strip() == "closed", res.stderr[-2000:]


_DIE_WHILE_SENDING = """
import os, signal, sys, time
from gesturedata.executors import LocalExecutor
BIG = b"y" * 300_000_000
def task(i):
    if i == 1:
        me = os.getpid()
        if os.fork() == 0:  # the killer: another process, so no lock of this one delays it
            time.sleep(float(sys.argv[1]))
            os.kill(me, signal.SIGKILL)
            os._exit(0)
        return BIG  # pickled and sent for a few tenths of a second
    time.sleep(0.3)
    return i
ex = LocalExecutor(2, max_retries=1)  # tasks running beside it are suspects: one retry
with ex.map_ordered(task, [0, 1, 2]) as stream:
    for out in stream:
        print(out.index, out.error.kind if out.error else out.value)
ex.close()
print("closed")
"""


@pytest.mark.slow
def test_a_worker_that_dies_as_it_sends_its_result_is_charged_and_the_map_ends(tmp_path):
    """A worker killed while it pickles or sends a result (a sweep of moments): the task is
    charged with the death (it had run, so it was not charged before, and it was retried
    forever), and a death in the middle of the message, which the pool never notices (its
    manager thread waits for the rest), is caught by the map's watchdog: the map ends with
    the task failed as WorkerDied and the others done. On a fast or idle machine the last
    moments may come after the whole result was sent: then the task's value is the right
    answer (it arrived); at least the early deaths must be charged."""
    died = []
    for delay in (0.05, 0.2, 0.4, 0.6, 0.8):
        try:
            res = subprocess.run(
                [sys.executable, "-c", _DIE_WHILE_SENDING, str(delay)],
                capture_output=True,
                text=True,
                timeout=60,
            )
        except subprocess.TimeoutExpired:
            pytest.fail(f"the map did not end (the worker was killed {delay} s into the task)")
        assert res.returncode == 0, res.stderr[-2000:]
        lines = res.stdout.split("\n")[:4]
        sent = "1 b'" + "y" * 20  # the whole 300 MB value arrived before the kill
        assert lines[0] == "0 0" and lines[2:] == ["2 2", "closed"], (delay, res.stdout[:200])
        assert lines[1] == f"1 {WORKER_DIED}" or lines[1].startswith(sent), (delay, lines[1][:80])
        died.append(lines[1] == f"1 {WORKER_DIED}")
    assert died[0] and died[1], died  # killed while pickling: always charged


def _die_soon_after_returning(i: int) -> int:
    """Task 0 returns at once, and a forked killer kills its idle worker 0.2 s later."""
    if i == 0:
        me = os.getpid()
        if os.fork() == 0:
            time.sleep(0.2)
            os.kill(me, signal.SIGKILL)
            os._exit(0)
    return i * 10


@pytest.mark.skipif(not hasattr(os, "fork"), reason="the killer is a forked process")
def test_a_pool_that_breaks_between_two_submits_is_restarted_and_no_task_is_charged():
    """The race CI met: a worker dies while the driver is away (here the consumer is busy with
    the first outcome for 1 s, and the window lets only one task run), so the pool is broken
    when the map submits the next task. Before the fix ``submit`` raised BrokenProcessPool out
    of the map; now the map starts a new pool, and since the next task never ran it is not
    charged with the death: every task ends with its value."""
    ex = LocalExecutor(2, max_retries=0)  # a charged death would fail its task at once
    got = []
    with ex.map_ordered(_die_soon_after_returning, [0, 1, 2], window=1) as stream:
        for out in stream:
            got.append((out.index, out.value, out.error))
            if out.index == 0:
                time.sleep(1.0)  # the killer acts while the driver is away
    ex.close()
    assert got == [(0, 0, None), (1, 10, None), (2, 20, None)]
    assert ex.pool_starts == 2  # the broken pool was replaced once
