"""Fuzzing of every reader: the outcome on each input is ``ok`` or a GestureDataError, within a
CPU, a wall-clock and a memory bound per input.

Kinds (:data:`fuzz_inputs.KINDS`): MCAP (also with ``salvage=True``), ROS 1 bags (also with
``salvage=True``), rosbag2 folders (sqlite3 and MCAP storage), OpenPose JSON folders, MediaPipe
CSV trials, ``.qianim``, ``.xar``, Choregraphe Python, BVH, and questionnaire CSVs through
``gesturedata stats``. Seeds: :mod:`fuzz_seeds`. Mutations: structural ones per format
(:mod:`fuzz_mcap`, :mod:`fuzz_bag`, :mod:`fuzz_json`, :mod:`fuzz_bvh`, :mod:`fuzz_csv`) and byte
programs (:mod:`fuzz_bytes`), drawn from a generator seeded with the run's seed
(:func:`fuzz_inputs.run_seed`: :data:`fuzz_inputs.FIXED_SEED` unless ``GESTUREDATA_FUZZ_SEED``
says otherwise; ``make test-all`` passes the date). The seed is printed in the session header.

Each input is read in a worker process (:mod:`fuzz_worker`) under a cap of 2 GiB of new address
space (over what the worker holds before the input), 1 GiB of resident-set growth, ``CPU_S``
seconds of CPU and ``WALL_S`` seconds of wall-clock time; a worker that dies or stops answering
counts as a failure too. Every kind gets up to
``GESTUREDATA_FUZZ_INPUTS`` inputs within its share of ``GESTUREDATA_FUZZ_BUDGET_S``.

Replay: a failure names the seed, the kind and the input numbers and keeps the inputs (in
``GESTUREDATA_FUZZ_KEEP`` when set); ``GESTUREDATA_FUZZ_SEED=S GESTUREDATA_FUZZ_REPLAY=kind:i,j
pytest -m fuzz tests/fuzz -k kind`` reads exactly those inputs again.
"""

from __future__ import annotations

import sys
from contextlib import nullcontext
from pathlib import Path

import pytest
from fuzz_harness import BUDGET_S, INPUTS_PER_KIND, Worker, fuzz_kind
from fuzz_inputs import KINDS, replay_indexes, run_seed
from fuzz_seeds import Seed

pytestmark = pytest.mark.fuzz


@pytest.fixture(scope="module", autouse=True)
def _say_seed(request: pytest.FixtureRequest) -> None:
    """The run's seed, printed before the first input (with -q too), for a replay."""
    run, source = run_seed()
    line = (
        f"fuzz seed {run} ({source}); replay with GESTUREDATA_FUZZ_SEED={run} "
        "[GESTUREDATA_FUZZ_REPLAY=kind:i,j] pytest -m fuzz tests/fuzz"
    )
    reporter = request.config.pluginmanager.get_plugin("terminalreporter")
    capture = request.config.pluginmanager.get_plugin("capturemanager")
    if reporter is None:
        print(line, file=sys.stderr)
        return
    with capture.global_and_fixture_disabled() if capture is not None else nullcontext():
        reporter.write_line("")
        reporter.write_line(line)


@pytest.mark.parametrize("kind", list(KINDS))
def test_inputs_give_ok_or_a_gesturedata_error_within_bounds(
    tmp_path: Path, workers: list[Worker], seeds: dict[str, Seed], kind: str
) -> None:
    run, source = run_seed()
    replay = replay_indexes(kind)
    todo = list(range(INPUTS_PER_KIND)) if replay is None else replay
    budget = BUDGET_S * KINDS[kind] / sum(KINDS.values()) if replay is None else 1e9
    tally = fuzz_kind(kind, seeds[kind], run, source, todo, budget, workers, tmp_path)
    assert tally.done >= min(len(todo), 50), f"only {tally.done} inputs ran within {budget:.0f} s"
