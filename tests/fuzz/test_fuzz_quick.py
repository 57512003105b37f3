"""A short fuzz pass in ``make test``: the first inputs of every kind at the fixed seed
(:data:`fuzz_inputs.FIXED_SEED`, whatever ``GESTUREDATA_FUZZ_SEED`` says), each read under the
same bounds as the long run (:mod:`test_fuzz_readers`, ``-m fuzz``), whose first inputs they
are. The inputs are fixed, so a failure here is a regression, replayed with
``GESTUREDATA_FUZZ_SEED=13 GESTUREDATA_FUZZ_REPLAY=kind:i,j pytest -m fuzz tests/fuzz -k kind``.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from fuzz_harness import Worker, fuzz_kind
from fuzz_inputs import FIXED_SEED, KINDS
from fuzz_seeds import Seed

QUICK_INPUTS = 20
"""Inputs per kind (each kind mixes structural and byte mutations from its first input on)."""


@pytest.mark.parametrize("kind", list(KINDS))
def test_first_inputs_at_the_fixed_seed(
    tmp_path: Path, workers: list[Worker], seeds: dict[str, Seed], kind: str
) -> None:
    todo = list(range(QUICK_INPUTS))
    tally = fuzz_kind(kind, seeds[kind], FIXED_SEED, "fixed", todo, 1e9, workers, tmp_path)
    assert tally.done == QUICK_INPUTS
