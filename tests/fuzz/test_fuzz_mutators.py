"""The fuzzer's own parts, quickly (in ``make test``): its MCAP and ROS 1 bag writers give files
that the readers and the real libraries read like the seeds, its mutators are deterministic and
change what they say, and the run's seed comes from the environment as documented."""

from __future__ import annotations

import json
import random
import re
from pathlib import Path

import fuzz_bag
import fuzz_bvh
import fuzz_csv
import fuzz_json
import fuzz_mcap
import pytest
from fuzz_inputs import FIXED_SEED, KINDS, STRUCTURAL, Inputs, replay_indexes, run_seed
from fuzz_seeds import KP_TOPIC, OP_TOPIC, Seed, build_seeds

from gesturedata.ingest import read

# several seconds each (child processes, real conversions): in the fuller target, which CI runs
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def seeds(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Seed]:
    return build_seeds(tmp_path_factory.mktemp("seeds"))


def _mcap_messages(path: Path) -> list[tuple[str, int, bytes]]:
    from mcap.reader import make_reader

    with path.open("rb") as fh:
        return [
            (ch.topic, msg.log_time, msg.data)
            for _, ch, msg in make_reader(fh).iter_messages(log_time_order=False)
        ]


def test_mcap_model_writes_back_the_same_messages(seeds: dict[str, Seed], tmp_path: Path) -> None:
    seed = seeds["mcap"]
    again = tmp_path / "again.mcap"
    again.write_bytes(fuzz_mcap.write(fuzz_mcap.parse(seed.contents[0])))
    assert _mcap_messages(again) == _mcap_messages(seed.reader)
    for topic in (KP_TOPIC, OP_TOPIC):
        a, b = read(seed.reader, topic=topic), read(again, topic=topic)
        assert a.people is not None and b.people is not None
        assert a.counts == b.counts
    # indexed: the summary's chunk indexes and statistics are what the mcap library expects
    from mcap.reader import make_reader

    with again.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == 12
    assert len(summary.chunk_indexes) >= 2


def test_bag_model_writes_back_the_same_messages(seeds: dict[str, Seed], tmp_path: Path) -> None:
    from rosbags.rosbag1 import Reader

    seed = seeds["ros1"]
    again = tmp_path / "again.bag"
    again.write_bytes(fuzz_bag.write(fuzz_bag.parse(seed.contents[0])))
    got = []
    for path in (seed.reader, again):
        with Reader(path) as r:
            got.append([(c.topic, t, d) for c, t, d in r.messages()])
    assert got[0] == got[1] and len(got[0]) == 9
    assert read(again).counts == read(seed.reader).counts


@pytest.mark.parametrize(
    ("module", "kind"),
    [(fuzz_mcap, "mcap"), (fuzz_mcap, "rosbag2_mcap"), (fuzz_bag, "ros1")],
    ids=["mcap", "rosbag2_mcap", "ros1"],
)
def test_container_mutators_are_deterministic_and_change_the_file(
    seeds: dict[str, Seed], module: object, kind: str
) -> None:
    data = seeds[kind].contents[0]
    model = module.parse(data)  # type: ignore[attr-defined]
    plain = module.write(model)  # type: ignore[attr-defined]
    for name, mut in module.MUTATORS.items():  # type: ignore[attr-defined]
        changed = 0
        for k in range(12):
            outs = []
            for _ in range(2):
                m = __import__("copy").deepcopy(model)
                mut(m, random.Random(f"{name}-{k}"))
                outs.append(module.write(m))  # type: ignore[attr-defined]
            assert outs[0] == outs[1], f"{name} is not deterministic"
            assert outs[0][:4] == plain[:4], f"{name} lost the magic"
            changed += outs[0] != plain
        assert changed >= 3, f"{kind}: {name} changed {changed} of 12 files"


def test_bvh_mutators_change_the_text_and_the_seed_reads(tmp_path: Path) -> None:
    text = fuzz_bvh.seed_bvh()
    path = tmp_path / "seed.bvh"
    path.write_text(text)
    assert read(path).counts["frames"] == 12
    for name, mut in fuzz_bvh.MUTATORS.items():
        outs = [mut(text, random.Random(f"{name}-{k}")) for k in range(12)]
        assert outs == [mut(text, random.Random(f"{name}-{k}")) for k in range(12)]
        assert sum(o != text for o in outs) >= 6, name
    # the named cases of the issue are among the values drawn
    times = {
        re.search(r"Frame Time: (.*)", fuzz_bvh.mut_frame_time(text, random.Random(k)))[1]  # type: ignore[index]
        for k in range(300)
    }
    assert {"0", "1e300", "-1", "nan"} <= times


def test_csv_mutators_change_the_questionnaires(tmp_path: Path) -> None:
    files = fuzz_csv.seed_questionnaires(tmp_path)
    for path in files:
        rows = fuzz_csv.read_rows(path.read_text())
        for name, mut in fuzz_csv.MUTATORS.items():
            outs = [mut([list(r) for r in rows], random.Random(f"{name}-{k}")) for k in range(12)]
            assert sum(o != rows for o in outs) >= 4, f"{path.name}: {name}"


def test_json_mutators_reach_the_limits_and_the_bad_tokens() -> None:
    doc = {
        "stamp_ns": 1,
        "layout": "BODY_25",
        "space": "pixel",
        "frame_id": "",
        "people": [{"points": [[1.0, 2.0]] * 25, "confidence": [0.5] * 25}],
    }
    data = json.dumps(doc).encode()
    people: set[int] = set()
    tokens = 0
    for k in range(400):
        out = fuzz_json.mutate_keypoints(data, random.Random(k))
        try:
            got = json.loads(out)
        except (ValueError, RecursionError):
            tokens += 1  # NaN, 1e309, nesting past any limit: still JSON-shaped
            continue
        if isinstance(got, dict) and isinstance(got.get("people"), list):
            people.add(len(got["people"]))
    assert {0, 1024, 1025} <= people
    assert tokens >= 10
    op = json.dumps({"version": 1.3, "people": [{"pose_keypoints_2d": [0.5] * 75}]}).encode()
    outs = {fuzz_json.mutate_openpose(op, random.Random(k)) for k in range(50)}
    assert len(outs) >= 30


def test_inputs_are_the_same_for_a_seed_and_differ_between_seeds(
    seeds: dict[str, Seed],
) -> None:
    assert set(STRUCTURAL) <= set(KINDS)
    for kind in ("mcap", "ros1", "bvh", "questionnaire", "openpose"):
        a = [Inputs(kind, seeds[kind], 13).make(i) for i in range(20)]
        assert a == [Inputs(kind, seeds[kind], 13).make(i) for i in range(20)]
        b = [Inputs(kind, seeds[kind], 14).make(i) for i in range(20)]
        assert a != b
        # input i alone is input i of the whole sequence (replays make one input)
        assert Inputs(kind, seeds[kind], 13).make(7) == a[7]


def test_run_seed_comes_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("GESTUREDATA_FUZZ_SEED", raising=False)
    assert run_seed() == (FIXED_SEED, "fixed")
    monkeypatch.setenv("GESTUREDATA_FUZZ_SEED", "date")
    seed, source = run_seed()
    assert source == "date" and re.fullmatch(r"20\d{6}", str(seed))
    monkeypatch.setenv("GESTUREDATA_FUZZ_SEED", "4711")
    assert run_seed() == (4711, "GESTUREDATA_FUZZ_SEED")
    monkeypatch.setenv("GESTUREDATA_FUZZ_REPLAY", "mcap:3,5;bvh:9")
    assert replay_indexes("mcap") == [3, 5] and replay_indexes("bvh") == [9]
    assert replay_indexes("ros1") == []
    monkeypatch.delenv("GESTUREDATA_FUZZ_REPLAY")
    assert replay_indexes("mcap") is None


def test_making_inputs_never_fails(seeds: dict[str, Seed]) -> None:
    """A mutator with nothing to change (an empty row, a field an earlier one broke) is skipped,
    never an exception that would end a kind's run (seed 777 once stopped the BVH kind so)."""
    for kind in KINDS:
        for run in (777, 20261224):
            inputs = Inputs(kind, seeds[kind], run)
            for i in range(60):
                data, how = inputs.make(i)
                assert isinstance(data, bytes) and how
