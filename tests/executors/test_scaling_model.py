"""The scaling benchmark's model (``benchmarks/bench_convert_ray.py``): its event-driven replay
against a second implementation that steps time in small increments."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks.bench_convert_ray import _Model, _replay

DT = 2e-4  # seconds per step of the stepped simulation


def _stepped(
    tasks: list[float], stores: list[float], workers: int, first: float, later: float
) -> float:
    """The replay's rules, simulated step by step: a worker takes the next task once it is free
    and the result ``2 * workers`` back is stored; while two or more tasks run, the first
    ``workers`` tasks run ``first`` times slower and the rest ``later`` times; the driver stores
    results in input order."""
    n = len(tasks)
    left = list(tasks)
    started = [False] * n
    arrived: list[float | None] = [None] * n
    store_end: list[float] = []
    running: list[int] = []
    t = 0.0
    while len(store_end) < n:
        while len(store_end) < n and arrived[len(store_end)] is not None:
            i = len(store_end)
            begin = max(arrived[i] or 0.0, store_end[-1] if store_end else 0.0)
            store_end.append(begin + stores[i])
        if len(store_end) == n:
            break
        nxt = started.index(False) if False in started else n
        while len(running) < workers and nxt < n:
            gate = (
                0.0
                if nxt < 2 * workers
                else (
                    store_end[nxt - 2 * workers] if nxt - 2 * workers < len(store_end) else math.inf
                )
            )
            if gate > t + 1e-12:
                break
            started[nxt] = True
            running.append(nxt)
            nxt += 1
        k = len(running)
        for i in list(running):
            slow = 1.0 if k < 2 else (first if i < workers else later)
            left[i] -= DT / slow
            if left[i] <= 1e-12:
                running.remove(i)
                arrived[i] = t + DT
        t += DT
    return store_end[-1]


@pytest.mark.parametrize("seed", range(10))
def test_the_replay_equals_a_stepped_simulation_of_its_rules(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 9))
    workers = int(rng.integers(1, 4)) + 1
    tasks = [float(x) for x in rng.uniform(0.05, 0.6, n)]
    # stores as long as tasks at times, so that the window (2 w results) holds workers back
    stores = [float(x) for x in rng.uniform(0.0, 0.8, n)]
    first, later = float(rng.uniform(1.0, 2.5)), float(rng.uniform(1.0, 2.0))

    def speed(k: int, i: int) -> float:
        return 1.0 if k < 2 else 1.0 / (first if i < workers else later)

    got = _replay(tasks, stores, workers, speed)
    want = _stepped(tasks, stores, workers, first, later)
    # each step can end a task up to DT late, and a chain holds at most n tasks and n stores
    assert got == pytest.approx(want, abs=2 * n * DT)


def test_the_model_adds_the_fixed_parts_and_one_worker_is_the_plain_sum() -> None:
    m = _Model(
        tasks=[1.0, 1.0],
        stores=[0.1, 0.1],
        setup_s=0.2,
        finish_s=0.5,
        pool_s=0.05,
        slowdown=1.0,
        first_slowdown=2.0,
    )
    assert m.wall(1) == pytest.approx(0.2 + 0.5 + 2.0 + 0.2)
    # two first tasks side by side, each twice as slow: both end at 2.0, then two stores
    assert m.wall(2) == pytest.approx(0.2 + 0.5 + 0.05 + 2.0 + 0.2)
    # repeated: tasks 3 and 4 are later tasks (factor 1), started once 1 and 2 end at 2.0
    assert m.wall(2, repeat=2) == pytest.approx(2 * 0.7 + 0.05 + 3.0 + 0.1 + 0.1)


def test_a_task_beyond_the_window_waits_for_the_store_two_workers_back() -> None:
    # 2 workers: task 4 may start once result 0 is stored (0.1 s + 1.0 s), not when a worker
    # frees at 0.2 s; it then runs alone for 2 s
    tasks, stores = [0.1, 0.1, 0.1, 0.1, 2.0], [1.0, 0.0, 0.0, 0.0, 0.0]
    assert _replay(tasks, stores, 2, lambda k, i: 1.0) == pytest.approx(3.1)
    assert _stepped(tasks, stores, 2, 1.0, 1.0) == pytest.approx(3.1, abs=10 * DT)
