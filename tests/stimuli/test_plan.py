"""The study plan: balanced Latin squares (checked by brute force), windows, neutral names."""

from __future__ import annotations

from collections import Counter
from itertools import permutations

import pytest

from gesturedata.errors import ConfigError
from gesturedata.stimuli import make_plan, williams_square
from gesturedata.stimuli.plan import order_of_systems


@pytest.mark.parametrize("n", range(1, 9))
def test_williams_square_is_balanced(n: int) -> None:
    rows = williams_square(n)
    assert rows.shape == (n if n % 2 == 0 or n == 1 else 2 * n, n)
    for row in rows:
        assert sorted(row.tolist()) == list(range(n))  # each row is an order of all conditions
    # every condition equally often at every position
    for pos in range(n):
        counts = Counter(rows[:, pos].tolist())
        assert set(counts) == set(range(n))
        assert len(set(counts.values())) == 1
    # every ordered pair of distinct conditions adjacent equally often (first-order carry-over)
    if n > 1:
        adj = Counter((int(r[k]), int(r[k + 1])) for r in rows for k in range(n - 1))
        assert set(adj) == set(permutations(range(n), 2))
        assert len(set(adj.values())) == 1


def test_two_systems_give_the_seeds_two_orders() -> None:
    plan = make_plan({"OpenPose_GAN": 70.0, "OpenNI_GAN": 65.0}, n_clips=1, clip_s=60.0)
    assert len(plan.versions) == 2
    assert order_of_systems(plan, 1) == [("OpenPose_GAN",), ("OpenNI_GAN",)]
    assert order_of_systems(plan, 2) == [("OpenNI_GAN",), ("OpenPose_GAN",)]
    assert {c.start_s for c in plan.clips} == {0.0} and {c.stop_s for c in plan.clips} == {60.0}


def test_single_layout_windows_and_names() -> None:
    systems = {"a": 40.0, "b": 40.0, "c": 40.0}
    plan = make_plan(systems, n_clips=3, clip_s=10.0, start_s=5.0, seed=3)
    assert len(plan.clips) == 9
    assert len(plan.versions) == 6  # three conditions: the square and its mirror
    # the same windows for every system, half-open and back to back
    for s in systems:
        windows = sorted((c.start_s, c.stop_s) for c in plan.clips if c.systems == (s,))
        assert windows == [(5.0, 15.0), (15.0, 25.0), (25.0, 35.0)]
    for order in plan.versions:  # every clip once per version
        assert sorted(order) == sorted(c.name for c in plan.clips)
    # neutral names: clip-NN, and the numbering does not follow the systems
    assert all(c.name.startswith("clip-") for c in plan.clips)
    first_names = [c.systems[0] for c in plan.clips]
    assert first_names != sorted(first_names)
    # another seed, another naming; the same seed, the same plan
    assert make_plan(systems, n_clips=3, clip_s=10.0, start_s=5.0, seed=3) == plan
    assert make_plan(systems, n_clips=3, clip_s=10.0, start_s=5.0, seed=4).clips != plan.clips


def test_pair_layout_counterbalances_sides() -> None:
    plan = make_plan({"a": 30.0, "b": 30.0}, n_clips=2, clip_s=10.0, layout="pair")
    assert len(plan.versions) == 2
    v1, v2 = order_of_systems(plan, 1), order_of_systems(plan, 2)
    assert v1 == [("a", "b"), ("b", "a")] and v2 == [("b", "a"), ("a", "b")]
    clip = plan.clips[0]
    assert clip.targets() == (f"{clip.name}-A", f"{clip.name}-B")
    # three systems: every pair, both sides, over the versions
    plan3 = make_plan({"a": 30.0, "b": 30.0, "c": 30.0}, n_clips=1, clip_s=10.0, layout="pair")
    shown = {c.systems for c in plan3.clips}
    assert shown == {(x, y) for x in "abc" for y in "abc" if x != y}


def test_more_clips_than_seconds_names_system_seconds_and_clips() -> None:
    with pytest.raises(ConfigError) as err:
        make_plan({"long": 100.0, "short_gan": 25.0}, n_clips=3, clip_s=10.0)
    msg = str(err.value)
    assert "'short_gan'" in msg and "25.00 s" in msg and "3 clips of 10 s" in msg
    assert "at most 2 clips" in msg
    with pytest.raises(ConfigError, match="at least two systems"):
        make_plan({"a": 10.0}, n_clips=1, clip_s=5.0, layout="pair")
