"""Which inputs the fuzzer reads: the kinds, the run's seed, and input ``i`` of a kind.

Input ``i`` of a kind is drawn from its own generator, seeded with the run's seed, the kind and
``i``, so that one input can be made again alone (``GESTUREDATA_FUZZ_REPLAY``). About 70 % of
the inputs of a kind with structural mutators are structural (a few of them with byte edits on
top), the rest byte programs (:mod:`fuzz_bytes`).

The run's seed: ``GESTUREDATA_FUZZ_SEED`` (an integer, or ``date`` for today's date as
``YYYYMMDD``, UTC), else :data:`FIXED_SEED`.
"""

from __future__ import annotations

import datetime
import os
import random
from collections.abc import Callable
from typing import Any

import fuzz_bag
import fuzz_bvh
import fuzz_bytes
import fuzz_csv
import fuzz_json
import fuzz_mcap
from fuzz_seeds import Seed

FIXED_SEED = 13
"""The seed of ``make test-slow`` and CI (the inputs are the same on every run)."""

KINDS: dict[str, float] = {
    "mcap": 3.0,
    "mcap_salvage": 2.0,
    "ros1": 2.0,
    "ros1_salvage": 2.0,
    "rosbag2_sqlite3": 1.0,
    "rosbag2_mcap": 1.5,
    "openpose": 1.5,
    "mediapipe": 1.0,
    "qianim": 0.7,
    "xar": 0.7,
    "py": 0.7,
    "bvh": 2.0,
    "questionnaire": 2.0,
}
"""Kind -> its share of the time budget (relative)."""

STRUCTURAL: dict[str, str] = {
    "mcap": "mcap",
    "mcap_salvage": "mcap",
    "rosbag2_mcap": "mcap",
    "ros1": "bag",
    "ros1_salvage": "bag",
    "openpose": "openpose",
    "mediapipe": "csv",
    "bvh": "bvh",
    "questionnaire": "csv",
}
"""Kind -> the structural mutators applied to its seed file (kinds not listed: bytes only)."""


def run_seed() -> tuple[int, str]:
    """(seed, where it came from: ``fixed``, ``date`` or ``GESTUREDATA_FUZZ_SEED``)."""
    value = os.environ.get("GESTUREDATA_FUZZ_SEED", "").strip()
    if not value:
        return FIXED_SEED, "fixed"
    if value.lower() == "date":
        today = datetime.datetime.now(datetime.UTC).date()
        return int(today.strftime("%Y%m%d")), "date"
    return int(value), "GESTUREDATA_FUZZ_SEED"


def replay_indexes(kind: str) -> list[int] | None:
    """The inputs of ``kind`` named by ``GESTUREDATA_FUZZ_REPLAY=kind:i[,j...][;kind:...]``
    (None when it is unset: the whole run)."""
    value = os.environ.get("GESTUREDATA_FUZZ_REPLAY", "").strip()
    if not value:
        return None
    out: list[int] = []
    for part in value.split(";"):
        name, _, idx = part.partition(":")
        if name.strip() == kind:
            out += [int(x) for x in idx.split(",") if x.strip()]
    return out


class Inputs:
    """The inputs of one kind, made from its seed contents."""

    def __init__(self, kind: str, seed: Seed, run: int) -> None:
        self.kind = kind
        self.seed = seed
        self.run = run
        self.how = STRUCTURAL.get(kind)
        self._models: dict[int, Any] = {}

    def _model(self, k: int) -> Any:
        if k not in self._models:
            data = self.seed.contents[k]
            if self.how == "mcap":
                self._models[k] = fuzz_mcap.parse(data)
            elif self.how == "bag":
                self._models[k] = fuzz_bag.parse(data)
            else:
                self._models[k] = data.decode("utf-8", "surrogateescape")
        return self._models[k]

    def make(self, i: int) -> tuple[bytes, str]:
        """Input ``i``: its bytes and how it was made (mutator names)."""
        rng = random.Random(f"{self.run}:{self.kind}:{i}")
        k = rng.randrange(len(self.seed.contents))
        base = self.seed.contents[k]
        if self.how is None or rng.random() >= 0.7:
            prog = fuzz_bytes.program(rng)
            return fuzz_bytes.mutate(base, prog), f"seed {k}, bytes {prog}"
        data, names = _STRUCTURAL[self.how](self._model(k), rng)
        how = f"seed {k}, {self.how} {'+'.join(names)}"
        if rng.random() < 0.15:
            prog = fuzz_bytes.program(rng, 1)
            data = fuzz_bytes.mutate(data, prog)
            how += f", then bytes {prog}"
        return data, how


def _openpose(text: str, rng: random.Random) -> tuple[bytes, list[str]]:
    data = text.encode("utf-8", "surrogateescape")
    try:
        return fuzz_json.mutate_openpose(data, rng), ["json"]
    except (ValueError, IndexError):  # nothing to change where it looked
        return data, ["json (unchanged)"]


_STRUCTURAL: dict[str, Callable[[Any, random.Random], tuple[bytes, list[str]]]] = {
    "mcap": fuzz_mcap.mutate,
    "bag": fuzz_bag.mutate,
    "openpose": _openpose,
    "csv": fuzz_csv.mutate,
    "bvh": fuzz_bvh.mutate,
}
