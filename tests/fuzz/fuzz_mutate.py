"""How the structured fuzzers (:mod:`fuzz_bag`, :mod:`fuzz_mcap`, :mod:`fuzz_bvh`) pick the
mutators of one input: one to three names of a table, drawn with the fuzzer's weights."""

from __future__ import annotations

import contextlib
import copy
import random
import struct
from collections.abc import Callable, Mapping
from typing import TypeVar

T = TypeVar("T")


def pick_mutators(
    mutators: Mapping[str, object], weights: Mapping[str, int], rng: random.Random
) -> list[str]:
    """One to three names of ``mutators`` (one in most inputs), drawn with ``weights`` (1 for a
    name it does not list); a name may come twice."""
    names = list(mutators)
    return rng.choices(names, [weights.get(n, 1) for n in names], k=rng.choice((1, 1, 1, 2, 3)))


def mutated_copy(
    model: T,
    mutators: Mapping[str, Callable[[T, random.Random], None]],
    weights: Mapping[str, int],
    rng: random.Random,
) -> tuple[T, list[str]]:
    """A deep copy of a container ``model`` with :func:`pick_mutators`' mutators applied in place,
    and their names. A mutator that meets a field an earlier one broke (``struct.error``,
    ``IndexError``, ``ValueError``) is skipped."""
    out = copy.deepcopy(model)
    picked = pick_mutators(mutators, weights, rng)
    for name in picked:
        with contextlib.suppress(struct.error, IndexError, ValueError):
            mutators[name](out, rng)
    return out, picked
