"""The one orchestration of both verbs: every fold run (here or by the caller's map), pooled."""

from __future__ import annotations

import json
import pickle
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, get_type_hints

import pytest
from generator_helpers import make_dataset

from gesturedata.dataset import read_dataset
from gesturedata.evaluation import (
    FoldEvaluation,
    FoldEvaluator,
    Protocol,
    Split,
    SplitSpec,
    continuous_system,
    cross_validated_document,
    evaluate_cross_validated,
    evaluate_systems,
    load_reference_trajectories,
    make_folds,
    played_system,
    random_units,
)
from gesturedata.evaluation.document import (
    Diversity,
    FoldRecord,
    FoldSystemScores,
    MemorisationRecord,
    MetricsDocument,
    PairwiseRow,
    ParametersRecord,
    PooledSanity,
    ProtocolRecord,
    RankAgreement,
    ReferenceDescription,
    SanityVerdict,
    ScoreSummary,
    SpaceRecord,
    SplitDescription,
    SystemRecord,
)
from gesturedata.evaluation.evaluate import EvaluationResult
from gesturedata.evaluation.motion_scores import SystemMotion
from gesturedata.evaluation.sanity import DEGRADATIONS, judge_battery

PROTOCOL = Protocol(spaces=("kinematic",), default_space="kinematic", fits=1, n_boot=60,
                    sanity=False)  # fmt: skip


@pytest.fixture(scope="module")
def folds_and_reference(
    tmp_path_factory: pytest.TempPathFactory, reference_path: Path
) -> tuple[list[Split], Any]:
    """Three speakers, one fold each (leave-one-speaker-out), and the reference set."""
    out = tmp_path_factory.mktemp("cross_validation") / "human"
    human = read_dataset(make_dataset(out, frames_per_recording=600, recordings=3))
    folds = make_folds(human, SplitSpec(method="leave-one-speaker-out"))
    ref, desc = load_reference_trajectories(
        reference_path, rate_hz=float(human.units.rate_hz), joints=human.units.joints
    )
    return folds, (ref, desc)


@pytest.fixture()
def folds_and_evaluator(
    folds_and_reference: tuple[list[Split], Any],
) -> tuple[list[Split], FoldEvaluator]:
    """The folds and the evaluator of :data:`PROTOCOL` against their reference set."""
    folds, (ref, desc) = folds_and_reference
    return folds, FoldEvaluator(ref, PROTOCOL, desc)


def _scored(evaluator: FoldEvaluator) -> Callable[[Split], FoldEvaluation]:
    """The plain fold run: ``evaluator`` over the fold's systems of :func:`_systems`."""
    return lambda split: evaluator(split, _systems(split))


def _systems(split: Split) -> dict[str, SystemMotion]:
    u = split.train_units
    return {
        "human": continuous_system("human", "train part", split.train, split.train_units),
        "random": played_system(
            "random", "uniform random", random_units(u, 120, seed=0), rate_hz=float(u.rate_hz),
            joints=tuple(u.joints), robot=str(u.robot), transition="minjerk",
        ),
    }  # fmt: skip


def _text(doc: Any) -> str:
    """The document as JSON text (NaN compares equal to NaN; keys in order)."""
    return json.dumps(doc, default=str)


@dataclass(frozen=True)
class _CallerRecord:
    """A caller's own record of a fold (as the report's FoldRun): it holds the evaluation."""

    tag: str
    evaluation: FoldEvaluation

    @property
    def description(self) -> SplitDescription:
        return self.evaluation.description

    @property
    def result(self) -> EvaluationResult:
        return self.evaluation.result


def test_the_document_is_the_folds_pooled(folds_and_reference: tuple[list[Split], Any]) -> None:
    folds, (ref, desc) = folds_and_reference
    assert len(folds) == 3
    got = evaluate_cross_validated(folds, _scored(FoldEvaluator(ref, PROTOCOL, desc)), PROTOCOL)
    direct = [
        (s.description, evaluate_systems(s, _systems(s), ref, PROTOCOL, reference_description=desc))
        for s in folds
    ]
    expected = cross_validated_document(direct, default_space="kinematic", alpha=PROTOCOL.alpha)
    assert _text(got.document) == _text(expected)
    assert [f.description for f in got.folds] == [s.description for s in folds]
    assert got.document["protocol"]["n_folds"] == 3
    assert set(got.document["systems"]) == {"human", "random"}


def test_the_callers_map_and_records_come_back_in_fold_order(
    folds_and_evaluator: tuple[list[Split], FoldEvaluator],
) -> None:
    folds, evaluator = folds_and_evaluator
    seen: list[str] = []

    def run_fold(split: Split) -> _CallerRecord:
        tag = ",".join(split.description["test_speakers"])
        return _CallerRecord(tag, evaluator(split, _systems(split)))

    def backwards(
        fn: Callable[[Split], _CallerRecord], items: Sequence[Split]
    ) -> Iterable[_CallerRecord]:
        # runs the folds last first (as a pool may), returns them in fold order
        done = {i: fn(items[i]) for i in reversed(range(len(items)))}
        seen.extend(done[i].tag for i in done)
        return [done[i] for i in range(len(items))]

    got = evaluate_cross_validated(folds, run_fold, PROTOCOL, map_folds=backwards)
    plain = evaluate_cross_validated(folds, _scored(evaluator), PROTOCOL)
    assert seen == ["speaker2", "speaker1", "speaker0"]
    assert [r.tag for r in got.folds] == ["speaker0", "speaker1", "speaker2"]
    assert _text(got.document) == _text(plain.document)
    assert [f["name"] for f in got.document["folds"]] == ["speaker0", "speaker1", "speaker2"]


def test_a_generator_map_is_consumed_before_pooling(
    folds_and_evaluator: tuple[list[Split], FoldEvaluator],
) -> None:
    """The report's worker map is a generator that prints each fold's lines as it arrives."""
    folds, evaluator = folds_and_evaluator
    events: list[str] = []

    def lazily(fn: Callable[[Split], FoldEvaluation], items: Sequence[Split]) -> Iterator[Any]:
        for item in items:
            out = fn(item)
            events.append(str(out.description["test_speakers"]))
            yield out
        events.append("all folds")

    got = evaluate_cross_validated(folds, _scored(evaluator), PROTOCOL, map_folds=lazily)
    assert events == ["['speaker0']", "['speaker1']", "['speaker2']", "all folds"]
    assert len(got.folds) == 3


def test_the_evaluator_pickles(folds_and_reference: tuple[list[Split], Any]) -> None:
    """A fold may run in a spawned worker: the evaluator travels to it."""
    _, (ref, desc) = folds_and_reference
    again = pickle.loads(pickle.dumps(FoldEvaluator(ref, PROTOCOL, desc)))
    assert again.protocol == PROTOCOL and again.reference_description == desc
    assert len(again.reference) == len(ref)


def _keys(record_type: Any) -> set[str]:
    return set(get_type_hints(record_type))


def test_the_document_holds_the_keys_its_types_name(
    folds_and_reference: tuple[list[Split], Any],
) -> None:
    """Every record of the pooled document has only keys its TypedDict names (so a reader
    typed against document.py sees every key metrics.json holds)."""
    folds, (ref, desc) = folds_and_reference
    protocol = Protocol(spaces=("kinematic", "posvel"), default_space="kinematic", fits=1,
                        n_boot=60)  # fmt: skip
    doc = evaluate_cross_validated(
        folds, _scored(FoldEvaluator(ref, protocol, desc)), protocol
    ).document
    assert set(doc) <= _keys(MetricsDocument)
    assert set(doc["protocol"]) <= _keys(ProtocolRecord)
    assert set(doc["parameters"]) <= _keys(ParametersRecord)
    assert set(doc["parameters"]["reference"]) <= _keys(ReferenceDescription)
    for record in doc["systems"].values():
        assert set(record) <= _keys(SystemRecord)
        for score in (record["fgd"], *record["fgd_spaces"].values()):
            assert set(score) <= _keys(ScoreSummary)
        assert set(record["memorisation"]) <= _keys(MemorisationRecord)
        for per_fold in record["memorisation"]["per_fold"].values():
            assert set(per_fold) <= _keys(MemorisationRecord)
        assert set(record["diversity"]) <= _keys(Diversity)
    for pooled in doc["sanity"].values():
        assert set(pooled) == _keys(PooledSanity)
        for verdict in pooled["per_fold"].values():
            assert verdict is not None and set(verdict) <= _keys(SanityVerdict)
    for space in doc["spaces"].values():
        assert set(space) <= _keys(SpaceRecord)
    for agreement in doc["protocol"]["rank_agreement_spaces"].values():
        assert set(agreement) == _keys(RankAgreement)
    for fold in doc["folds"]:
        assert set(fold) == _keys(FoldRecord)
        for scores in fold["systems"].values():
            assert set(scores) == _keys(FoldSystemScores)
        assert set(fold["split"]) <= _keys(SplitDescription)
    for row in doc["pairwise"]:
        assert set(row) <= _keys(PairwiseRow)


def test_the_sanity_verdict_names_every_degradation() -> None:
    """SanityVerdict lists the degradations by name (a TypedDict needs literal keys): the two
    lists agree, and a verdict holds only the keys the type names."""
    degradation_keys = {k for k, t in get_type_hints(SanityVerdict).items() if t is float} - {
        "noise_floor", "human_train"
    }  # fmt: skip
    assert degradation_keys == set(DEGRADATIONS)
    values = {k: 1.0 + i for i, k in enumerate(DEGRADATIONS)}
    verdict = judge_battery(values, dict.fromkeys(DEGRADATIONS, 0.1), 0.5, [0.4, 0.6], float("nan"))
    assert set(verdict) <= _keys(SanityVerdict)
    assert list(verdict)[: len(DEGRADATIONS)] == list(DEGRADATIONS)
    assert verdict["not_judged"] and verdict["passed"]
